// The header generator: golden files for a tiny grid, byte-identical output, the
// packed2 layout, exact hex floats, names and the checks made before compiling.
//
// Golden files (tests/golden/): tiny.hpp (array form), tiny_string.hpp (string
// form), tiny_incbin.hpp + tiny_incbin.S + tiny_incbin.bin (incbin form), all from
// tests/golden/tiny.toml and a fixed synthetic policy (not a solve, so that a change
// in the solver's numerics does not show up here; the solved policy is checked by
// test_runtime_lookup_matches_generator and test_generated_header_pendulum).
// A change in the header format fails this test. After a deliberate change:
//   TERN_UPDATE_GOLDEN=1 ./test_generated_header_golden    (from the build's tests/ folder)
// then review `git diff tests/golden` and commit it with the change.
// runtime/check/strict.cpp compiles these same golden headers under firmware flags.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/spec.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

const std::string kGoldenDir = std::string(TERN_SOURCE_DIR) + "/tests/golden/";

bool updating() {
  const char* e = std::getenv("TERN_UPDATE_GOLDEN");
  return e && std::string(e) == "1";
}

std::string read_file(const std::string& path, bool* found) {
  std::ifstream in(path, std::ios::binary);
  *found = static_cast<bool>(in);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The synthetic policy: every action and every bit position, no pattern aligned to bytes.
int8_t synthetic_action(uint64_t i) { return static_cast<int8_t>(static_cast<int>((i * 5 + i / 7) % 3) - 1); }

Artifact tiny_artifact() {
  Artifact a;
  a.generator_version = TERN_VERSION;
  a.spec = load_spec_file(kGoldenDir + "tiny.toml");
  a.spec_toml = to_toml(a.spec);
  a.spec_hash = spec_hash(a.spec);
  a.sweeps = 0;
  a.converged = false;
  const uint64_t n = node_count(a.spec);
  for (uint64_t i = 0; i < n; ++i) a.policy.push_back(synthetic_action(i));
  a.values.assign(n, 0.0f);
  return a;
}

void check_golden(const std::string& name, const std::string& fresh) {
  const std::string path = kGoldenDir + name;
  if (updating()) {
    write_file_atomic(path, fresh.data(), fresh.size());
    MESSAGE("TERN_UPDATE_GOLDEN=1: wrote " << path << "; review `git diff tests/golden` before committing");
    return;
  }
  bool found = false;
  const std::string golden = read_file(path, &found);
  if (!found) {
    FAIL_CHECK(path << " is missing; create it with TERN_UPDATE_GOLDEN=1 ./test_generated_header_golden");
    return;
  }
  if (golden == fresh) return;
  // Report the first differing line.
  std::istringstream g(golden), f(fresh);
  std::string gl, fl;
  int line = 0;
  while (true) {
    ++line;
    const bool gm = static_cast<bool>(std::getline(g, gl)), fm = static_cast<bool>(std::getline(f, fl));
    if (!gm && !fm) break;
    if (!gm || !fm || gl != fl) break;
  }
  FAIL_CHECK(name << " differs from what the generator writes now, first at line " << line << ":\n  golden:    " << gl
                  << "\n  generated: " << fl
                  << "\nIf the change is deliberate: TERN_UPDATE_GOLDEN=1 ./test_generated_header_golden, review "
                     "`git diff tests/golden`, commit.");
}

CompileOptions options(const char* name, TableStorage form) {
  CompileOptions o;
  o.name = name;
  o.table_storage = form;
  if (form == TableStorage::incbin) o.incbin_file = std::string(name) + ".bin";
  return o;
}

size_t count_of(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("the headers generated for the tiny grid match tests/golden") {
  const Artifact a = tiny_artifact();
  REQUIRE(a.policy.size() == 72u);
  check_golden("tiny.hpp", generate_header(a, options("tiny", TableStorage::automatic)));
  check_golden("tiny_string.hpp", generate_header(a, options("tiny_string", TableStorage::string)));
  const CompiledPolicy inc = compile_policy(a, options("tiny_incbin", TableStorage::incbin));
  check_golden("tiny_incbin.hpp", inc.header);
  check_golden("tiny_incbin.S", inc.assembly);
  check_golden("tiny_incbin.bin", std::string(inc.table.begin(), inc.table.end()));
}

TEST_CASE("same input, byte-identical output; values and timing do not enter the header") {
  const Artifact a = tiny_artifact();
  for (TableStorage form : {TableStorage::array, TableStorage::string, TableStorage::incbin}) {
    CAPTURE(table_storage_name(form));
    const CompiledPolicy x = compile_policy(a, options("tiny", form));
    Artifact b = a;
    b.values.assign(b.values.size(), 123.0f);
    b.log.push_back(SweepRecord{1, 0.5f, 3});
    const CompiledPolicy y = compile_policy(b, options("tiny", form));
    CHECK(x.header == y.header);
    CHECK(x.assembly == y.assembly);
    CHECK(x.table == y.table);
  }
}

TEST_CASE("the header carries banner, version guard, grid, torque, encoding, sizes and the table") {
  const Artifact a = tiny_artifact();
  const std::string h = generate_header(a, options("tiny", TableStorage::array));
  CHECK(h.rfind("// tern_policy_tiny: the ternary policy \"tiny\", generated by tern " TERN_VERSION, 0) == 0);
  CHECK(count_of(h, "DO NOT EDIT") == 1);
  char hash[40];
  std::snprintf(hash, sizeof hash, "0x%016llxull", static_cast<unsigned long long>(a.spec_hash));
  CHECK(count_of(h, std::string("inline constexpr uint64_t kSpecHash = ") + hash + ";") == 1);
  CHECK(count_of(h, "static_assert(TERN_FORMAT_VERSION == 1,") == 1);
  CHECK(count_of(h, "#if TERN_FORMAT_VERSION == 1") == 1);
  CHECK(count_of(h, "Regenerate this header") == 1);
  CHECK(count_of(h, "inline constexpr tern::Encoding kEncoding = tern::Encoding::packed2;") == 1);
  CHECK(count_of(h, "inline constexpr uint32_t kNodes = 72u;") == 1);
  CHECK(count_of(h, "inline constexpr uint32_t kTableBytes = 18u;") == 1);
  CHECK(count_of(h, "alignas(16) inline constexpr uint8_t kTable[kTableBytes] = {") == 1);
  CHECK(count_of(h, "inline constexpr tern::PolicyView kView = {&kGrid, kTorque, kEncoding, kTable, kTableBytes};") == 1);
  const GridSpec g = grid_of(a.spec);
  for (uint32_t d = 0; d < g.dims; ++d)
    CHECK(count_of(h, "{" + hex_float_literal(g.axis[d].min) + ", " + hex_float_literal(g.axis[d].step) + ", " +
                          std::to_string(g.axis[d].count) + "u, ") == 1);
  CHECK(count_of(h, "inline constexpr float kTorque = 0x1.4p+2f;") == 1);
  CHECK(h.find(TERN_SOURCE_DIR) == std::string::npos);  // no paths
}

TEST_CASE("packed2: node i in byte i/4 at bits 2*(i%4), 00 = 0, 01 = +1, 10 = -1") {
  const std::vector<uint8_t> t = encode_packed2({0, 1, -1, 0, 1});
  REQUIRE(t.size() == 2u);
  CHECK(t[0] == 0x24);  // node 1: 01 << 2, node 2: 10 << 4
  CHECK(t[1] == 0x01);  // node 4: 01, unused bits 0
  CHECK(encode_packed2({}).empty());
  CHECK(encode_packed2({-1, -1, -1, -1}) == std::vector<uint8_t>{0xaa});
  CHECK_THROWS_AS(encode_packed2({0, 2}), std::invalid_argument);
  CHECK_THROWS_AS(encode_packed2({-2}), std::invalid_argument);
  std::vector<int8_t> p;
  for (int i = 0; i < 1001; ++i) p.push_back(synthetic_action(static_cast<uint64_t>(i)));
  CHECK(decode_packed2(encode_packed2(p), p.size()) == p);
  CHECK(decode_packed2({0xff}, 4) == std::vector<int8_t>{0, 0, 0, 0});  // reserved decodes as 0
  CHECK_THROWS_AS(decode_packed2({0x00}, 5), std::invalid_argument);
}

TEST_CASE("hex-float literals are exact") {
  CHECK(hex_float_literal(1.0f) == "0x1p+0f");
  CHECK(hex_float_literal(5.0f) == "0x1.4p+2f");
  CHECK(hex_float_literal(-0.5f) == "-0x1p-1f");
  CHECK(hex_float_literal(0.0f) == "0x0p+0f");
  CHECK(hex_float_literal(-0.0f) == "-0x0p+0f");
  CHECK(hex_float_literal(kPi) == "0x1.921fb6p+1f");
  CHECK_THROWS_AS(hex_float_literal(std::numeric_limits<float>::infinity()), std::invalid_argument);
  CHECK_THROWS_AS(hex_float_literal(std::numeric_limits<float>::quiet_NaN()), std::invalid_argument);
  std::vector<float> values = {0.0872664601f, -6.19591904f, 0.174532935f, 1e-40f, std::numeric_limits<float>::min(),
                               std::numeric_limits<float>::max(), std::numeric_limits<float>::denorm_min(), 3.0e-39f};
  for (const AxisSpec& ax : preset("acrobot").axes) {
    values.push_back(static_cast<float>(ax.min_rad()));
    values.push_back(static_cast<float>(ax.step_rad()));
  }
  for (float v : values) {
    const std::string lit = hex_float_literal(v);
    CAPTURE(lit);
    const float back = std::strtof(lit.substr(0, lit.size() - 1).c_str(), nullptr);
    uint32_t a = 0, b = 0;
    std::memcpy(&a, &v, 4);
    std::memcpy(&b, &back, 4);
    CHECK(a == b);
  }
}

TEST_CASE("policy names: derived from the spec, validated as C identifiers") {
  ProblemSpec s = preset("pendulum-4d");
  CHECK(default_policy_name(s) == "pendulum_4d");
  s.name = "4-link arm";
  CHECK(default_policy_name(s) == "p_4_link_arm");
  s.name = "--";
  CHECK(default_policy_name(s) == "policy");
  s.name = "_acro__bot_";
  CHECK(default_policy_name(s) == "acro_bot");
  for (const char* ok : {"acrobot", "Pendulum_v2", "a", "x1_2"}) CHECK_NOTHROW(validate_policy_name(ok));
  for (const char* bad : {"", "1a", "_a", "a-b", "a b", "a__b", "acrobot.hpp", "ä"}) {
    CAPTURE(bad);
    CHECK_THROWS_AS(validate_policy_name(bad), CompileError);
  }
  CHECK_THROWS_AS(validate_policy_name(std::string(49, 'a')), CompileError);
  CHECK_NOTHROW(validate_policy_name(std::string(48, 'a')));
}

TEST_CASE("artifacts that cannot be compiled are refused with a message") {
  const Artifact good = tiny_artifact();
  Artifact bad = good;
  bad.policy[40] = 2;
  try {
    compile_policy(bad, options("tiny", TableStorage::automatic));
    FAIL("a policy value of 2 was compiled");
  } catch (const CompileError& e) {
    const std::string m = e.what();
    CHECK(m.find("node 40") != std::string::npos);
    CHECK(m.find("-1, 0, +1") != std::string::npos);
  }
  bad = good;
  bad.policy.pop_back();
  CHECK_THROWS_AS(compile_policy(bad, options("tiny", TableStorage::automatic)), CompileError);
  CHECK_THROWS_AS(compile_policy(good, options("a__b", TableStorage::automatic)), CompileError);
  CompileOptions quote = options("tiny", TableStorage::incbin);
  quote.incbin_file = "a\"b.bin";
  CHECK_THROWS_AS(compile_policy(good, quote), CompileError);
  // The name defaults to the spec's.
  CHECK(compile_policy(good, CompileOptions{}).name == "tiny");
}

TEST_CASE("table forms: auto is an array up to 64 KiB, a string literal above") {
  CHECK(resolve_table_storage(TableStorage::automatic, 0) == TableStorage::array);
  CHECK(resolve_table_storage(TableStorage::automatic, kArrayStorageMaxBytes) == TableStorage::array);
  CHECK(resolve_table_storage(TableStorage::automatic, kArrayStorageMaxBytes + 1) == TableStorage::string);
  CHECK(resolve_table_storage(TableStorage::incbin, 1) == TableStorage::incbin);
  CHECK(resolve_table_storage(TableStorage::array, 1u << 30) == TableStorage::array);
  for (TableStorage f : {TableStorage::automatic, TableStorage::array, TableStorage::string, TableStorage::incbin})
    CHECK(parse_table_storage(table_storage_name(f)) == f);
  CHECK_FALSE(parse_table_storage("hex").has_value());
  // A string-form table splits into lines of 64 bytes and keeps every byte.
  Artifact a = tiny_artifact();
  const std::string h = generate_header(a, options("tiny", TableStorage::string));
  CHECK(count_of(h, "\\x") == 18u);
  CHECK(count_of(h, "alignas(16) inline constexpr uint8_t kTable[kTableBytes + 1u] =") == 1);
}
