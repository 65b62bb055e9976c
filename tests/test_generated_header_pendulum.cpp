// Headers generated at build time, compiled into this test, against the artifact.
//
// tests/CMakeLists.txt runs `tern solve --preset pendulum` and `tern compile` in all
// three table forms (array, string, incbin with its .S assembled into this
// executable) into TERN_GENERATED_DIR. This test #includes those headers and checks,
// against the artifact read at run time: the grid (bit for bit), torque, spec hash,
// sizes and table bytes; lookup() at every node of both halves through each
// header's kView; and that rerunning `tern compile` gives byte-identical files.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "policy_pendulum.hpp"
#include "policy_pendulum_incbin.hpp"
#include "policy_pendulum_string.hpp"
#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/tern.hpp"

namespace fs = std::filesystem;
using namespace tern;
using namespace tern::gen;

namespace {

const std::string kDir = TERN_GENERATED_DIR;

const Artifact& artifact() {
  static const Artifact a = read_artifact(kDir + "/pendulum.tern");
  return a;
}

uint32_t bits(float f) {
  uint32_t b = 0;
  std::memcpy(&b, &f, sizeof b);
  return b;
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  REQUIRE_MESSAGE(static_cast<bool>(in), "cannot read " << p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct Header {
  const char* name;
  PolicyView view;
  uint32_t nodes, table_bytes;
  uint64_t spec_hash;
  const GridSpec* grid;
  float torque;
};

std::vector<Header> headers() {
  return {
      {"array", tern_policy_pendulum::kView, tern_policy_pendulum::kNodes, tern_policy_pendulum::kTableBytes,
       tern_policy_pendulum::kSpecHash, &tern_policy_pendulum::kGrid, tern_policy_pendulum::kTorque},
      {"string", tern_policy_pendulum_string::kView, tern_policy_pendulum_string::kNodes,
       tern_policy_pendulum_string::kTableBytes, tern_policy_pendulum_string::kSpecHash,
       &tern_policy_pendulum_string::kGrid, tern_policy_pendulum_string::kTorque},
      {"incbin", tern_policy_pendulum_incbin::kView, tern_policy_pendulum_incbin::kNodes,
       tern_policy_pendulum_incbin::kTableBytes, tern_policy_pendulum_incbin::kSpecHash,
       &tern_policy_pendulum_incbin::kGrid, tern_policy_pendulum_incbin::kTorque},
  };
}

}  // namespace

TEST_CASE("generated headers carry the artifact's grid, torque, hash and table exactly") {
  const Artifact& a = artifact();
  const GridSpec g = grid_of(a.spec);
  const std::vector<uint8_t> table = encode_packed2(a.policy);
  static_assert(tern_policy_pendulum::kFormatVersion == TERN_FORMAT_VERSION, "");
  static_assert(tern_policy_pendulum::kEncoding == Encoding::packed2, "");
  CHECK(std::string(tern_policy_pendulum::kGeneratorVersion) == TERN_VERSION);
  CHECK(std::string(tern_policy_pendulum::kName) == "pendulum");
  CHECK(std::string(tern_policy_pendulum::kAxisNames[0]) == a.spec.axes[0].name);
  CHECK(tern_policy_pendulum::kDims == 2u);
  for (const Header& h : headers()) {
    CAPTURE(h.name);
    CHECK(h.nodes == a.policy.size());
    CHECK(h.table_bytes == table.size());
    CHECK(h.spec_hash == a.spec_hash);
    CHECK(bits(h.torque) == bits(static_cast<float>(a.spec.torque)));
    REQUIRE(h.grid->dims == g.dims);
    for (uint32_t d = 0; d < g.dims; ++d) {
      CAPTURE(d);
      CHECK(bits(h.grid->axis[d].min) == bits(g.axis[d].min));
      CHECK(bits(h.grid->axis[d].step) == bits(g.axis[d].step));
      CHECK(h.grid->axis[d].count == g.axis[d].count);
      CHECK(h.grid->axis[d].kind == g.axis[d].kind);
    }
    CHECK(check_view(h.view) == Status::ok);
    CHECK(std::memcmp(h.view.table, table.data(), table.size()) == 0);
  }
  CHECK(reinterpret_cast<uintptr_t>(tern_policy_pendulum::kTable) % 16 == 0);
  CHECK(reinterpret_cast<uintptr_t>(tern_policy_pendulum_string::kTable) % 16 == 0);
  CHECK(reinterpret_cast<uintptr_t>(tern_policy_pendulum_incbin::kTable) % 16 == 0);
}

TEST_CASE("lookup through each generated header equals the artifact's policy at every node of both halves") {
  const Artifact& a = artifact();
  const GridSpec g = grid_of(a.spec);
  for (const Header& h : headers()) {
    CAPTURE(h.name);
    int failed = 0;
    for (uint32_t i = 0; i < grid_size(g); ++i) {
      float x[4] = {0, 0, 0, 0}, mx[4] = {0, 0, 0, 0};
      node_state(g, i, x);
      for (uint32_t d = 0; d < g.dims; ++d) mx[d] = -x[d];
      for (LookupMode mode : {LookupMode::nearest, LookupMode::vote}) {
        const Action p = lookup(h.view, x, mode), q = lookup(h.view, mx, mode);
        if (p.sign != a.policy[i] || p.status != Status::ok) ++failed;
        if (q.sign != -a.policy[i] || q.status != Status::ok) ++failed;
        if (p.torque != static_cast<float>(p.sign) * h.torque) ++failed;
      }
    }
    CHECK(failed == 0);
  }
}

TEST_CASE("rerunning tern compile gives byte-identical files") {
  const fs::path dir = fs::temp_directory_path() / ("tern-test-pendulum-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  struct Case {
    const char* file;
    const char* args;
  };
  for (const Case& c : {Case{"policy_pendulum.hpp", "--name pendulum"},
                        Case{"policy_pendulum_string.hpp", "--name pendulum_string --table-form string"},
                        Case{"policy_pendulum_incbin.hpp", "--name pendulum_incbin --table-form incbin"}}) {
    CAPTURE(c.file);
    const std::string cmd = std::string("'") + TERN_TOOL + "' compile '" + kDir + "/pendulum.tern' -o '" +
                            (dir / c.file).string() + "' " + c.args + " 2>/dev/null";
    const int st = std::system(cmd.c_str());
    REQUIRE(WIFEXITED(st));
    REQUIRE(WEXITSTATUS(st) == 0);
    CHECK(read_file(dir / c.file) == read_file(fs::path(kDir) / c.file));
  }
  CHECK(read_file(dir / "policy_pendulum_incbin.S") == read_file(fs::path(kDir) / "policy_pendulum_incbin.S"));
  CHECK(read_file(dir / "policy_pendulum_incbin.bin") == read_file(fs::path(kDir) / "policy_pendulum_incbin.bin"));
  // Exit codes: a missing artifact is an I/O error (4), a bad name a usage error (2).
  const std::string tool = std::string("'") + TERN_TOOL + "' compile ";
  int st = std::system((tool + "'" + (dir / "nope.tern").string() + "' -o '" + (dir / "x.hpp").string() +
                        "' 2>/dev/null").c_str());
  CHECK(WEXITSTATUS(st) == 4);
  st = std::system((tool + "'" + kDir + "/pendulum.tern' -o '" + (dir / "x.hpp").string() + "' --name 9x 2>/dev/null").c_str());
  CHECK(WEXITSTATUS(st) == 2);
  st = std::system((tool + "'" + kDir + "/pendulum.tern' -o '" + (dir / "x.hpp").string() +
                    "' --table-form hex 2>/dev/null").c_str());
  CHECK(WEXITSTATUS(st) == 2);
  CHECK_FALSE(fs::exists(dir / "x.hpp"));
  // A file that is not an artifact is bad input (3).
  std::ofstream(dir / "junk.tern") << "not an artifact";
  st = std::system((tool + "'" + (dir / "junk.tern").string() + "' -o '" + (dir / "x.hpp").string() +
                    "' 2>/dev/null").c_str());
  CHECK(WEXITSTATUS(st) == 3);
  fs::remove_all(dir);
}
