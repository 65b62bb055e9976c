// Solve checkpoints: exact round trips, the container layout shared with artifacts, and
// rejection of every damaged, foreign or old file with the checkpoint's own advice.
#include <doctest/doctest.h>
#include <zstd.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "tern/gen/artifact.hpp"
#include "tern/gen/checkpoint.hpp"

namespace fs = std::filesystem;
using namespace tern::gen;

namespace {

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}
float from_bits(uint32_t u) {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

SolveState small_state() {
  SolveState s;
  s.spec_hash = 0x0123456789abcdefull;
  s.sweeps = 5;
  // Bit patterns a value array may hold, and some it should survive anyway.
  s.values = {0.0f, -0.0f, 1.5f, -1234.5678f, std::numeric_limits<float>::denorm_min(),
              std::numeric_limits<float>::max(), std::numeric_limits<float>::infinity(),
              -std::numeric_limits<float>::infinity(), from_bits(0x7fc00123u), from_bits(0xffbfffffu)};
  for (int i = 0; i < 200; ++i) s.values.push_back(static_cast<float>(i) * 0.37f - 20.0f);
  for (int i = 0; i < 150; ++i) s.policy.push_back(static_cast<int8_t>(i % 3 - 1));
  for (uint32_t k = 1; k <= s.sweeps; ++k) s.log.push_back(SweepRecord{k, 100.0f / static_cast<float>(k), 40 - k});
  return s;
}

void check_same(const SolveState& a, const SolveState& b) {
  CHECK(a.spec_hash == b.spec_hash);
  CHECK(a.sweeps == b.sweeps);
  REQUIRE(a.values.size() == b.values.size());
  for (size_t i = 0; i < a.values.size(); ++i) CHECK(bits(a.values[i]) == bits(b.values[i]));
  CHECK(a.policy == b.policy);
  REQUIRE(a.log.size() == b.log.size());
  for (size_t i = 0; i < a.log.size(); ++i) {
    CHECK(a.log[i].sweep == b.log[i].sweep);
    CHECK(bits(a.log[i].max_delta) == bits(b.log[i].max_delta));
    CHECK(a.log[i].changed == b.log[i].changed);
  }
}

std::vector<uint8_t> slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void spit(const fs::path& p, const std::vector<uint8_t>& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// The message of the ArtifactError that reading the file throws ("" if none).
std::string rejection(const fs::path& p) {
  try {
    read_checkpoint(p.string());
  } catch (const ArtifactError& e) {
    return e.what();
  }
  return "";
}

bool is_checkpoint_advice(const std::string& msg, const fs::path& p) {
  const std::string head = p.string() + ": not a usable checkpoint (";
  const std::string tail = "); delete it and solve from the start";
  return msg.size() > head.size() + tail.size() && msg.compare(0, head.size(), head) == 0 &&
         msg.compare(msg.size() - tail.size(), tail.size(), tail) == 0;
}

uint64_t le(const std::vector<uint8_t>& v, size_t at, int n) {
  uint64_t x = 0;
  for (int i = n - 1; i >= 0; --i) x = (x << 8) | v[at + i];
  return x;
}

fs::path scratch_dir() {
  const fs::path d = fs::temp_directory_path() / ("tern-test-checkpoint-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST_CASE("a checkpoint reads back bit for bit, and equal states give equal files") {
  const fs::path dir = scratch_dir();
  const SolveState s = small_state();
  write_checkpoint(s, (dir / "a.ckpt").string());
  check_same(s, read_checkpoint((dir / "a.ckpt").string()));
  write_checkpoint(s, (dir / "b.ckpt").string());
  CHECK(slurp(dir / "a.ckpt") == slurp(dir / "b.ckpt"));
  fs::remove_all(dir);
}

TEST_CASE("the checkpoint is the artifact's container: little-endian, byte by byte") {
  const fs::path dir = scratch_dir();
  const SolveState s = small_state();
  write_checkpoint(s, (dir / "c.ckpt").string());
  const std::vector<uint8_t> f = slurp(dir / "c.ckpt");
  REQUIRE(f.size() > 16);
  CHECK(std::memcmp(f.data(), "TERNCKPT", 8) == 0);
  CHECK(le(f, 8, 4) == 2);
  const uint64_t n = le(f, 12, 4);
  REQUIRE(n == 4);
  size_t off = 16 + 56 * n + 8;
  std::vector<std::string> names;
  for (size_t i = 0; i < n; ++i) {
    const size_t e = 16 + 56 * i;
    const std::string name(reinterpret_cast<const char*>(&f[e]));
    names.push_back(name);
    std::vector<uint8_t> raw(le(f, e + 24, 8));
    const size_t stored = le(f, e + 32, 8);
    REQUIRE(ZSTD_decompress(raw.data(), raw.size(), &f[off], stored) == raw.size());
    off += stored;
    if (name == "meta") CHECK(std::string(raw.begin(), raw.end()) == "spec_hash=0123456789abcdef\nsweeps=5\n");
    if (name == "values") {
      REQUIRE(raw.size() == 4 * s.values.size());
      for (size_t v = 0; v < s.values.size(); ++v) CHECK(le(raw, 4 * v, 4) == bits(s.values[v]));
    }
    if (name == "log") {
      REQUIRE(raw.size() == 12 * s.log.size());
      CHECK(le(raw, 12, 4) == 2);
      CHECK(le(raw, 16, 4) == bits(50.0f));
      CHECK(le(raw, 20, 4) == 38);
    }
  }
  CHECK(off == f.size());
  CHECK(names == std::vector<std::string>{"meta", "values", "policy", "log"});
  fs::remove_all(dir);
}

TEST_CASE("every truncation and single-byte corruption is refused with the checkpoint's advice") {
  const fs::path dir = scratch_dir();
  write_checkpoint(small_state(), (dir / "good.ckpt").string());
  const std::vector<uint8_t> good = slurp(dir / "good.ckpt");
  const fs::path bad = dir / "bad.ckpt";
  for (size_t len = 0; len < good.size(); ++len) {
    spit(bad, std::vector<uint8_t>(good.begin(), good.begin() + static_cast<long>(len)));
    CAPTURE(len);
    REQUIRE(is_checkpoint_advice(rejection(bad), bad));
  }
  for (size_t i = 0; i < good.size(); ++i) {
    std::vector<uint8_t> b = good;
    b[i] ^= 0x41;
    spit(bad, b);
    CAPTURE(i);
    REQUIRE(is_checkpoint_advice(rejection(bad), bad));
  }
  std::vector<uint8_t> extra = good;
  extra.push_back(0);
  spit(bad, extra);
  CHECK(rejection(bad).find("unexpected bytes after the last section") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("old, foreign, inconsistent and missing checkpoints") {
  const fs::path dir = scratch_dir();
  // Version 1 (its own container before this one) shares the magic.
  std::vector<uint8_t> v1 = {'T', 'E', 'R', 'N', 'C', 'K', 'P', 'T', 1, 0, 0, 0};
  v1.resize(100, 0);
  spit(dir / "v1.ckpt", v1);
  CHECK(rejection(dir / "v1.ckpt") ==
        (dir / "v1.ckpt").string() +
            ": not a usable checkpoint (unsupported checkpoint format version 1 (this tern reads "
            "version 2)); delete it and solve from the start");

  Artifact a;
  a.generator_version = "0.1.0-test";
  a.spec = preset("pendulum");
  const uint32_t n = tern::grid_size(grid_of(a.spec));
  a.values.assign(n, 0.0f);
  a.policy.assign(n, 0);
  write_artifact(a, (dir / "art.ckpt").string());
  CHECK(rejection(dir / "art.ckpt") == (dir / "art.ckpt").string() +
                                           ": not a usable checkpoint (bad magic bytes); delete it "
                                           "and solve from the start");

  SolveState s = small_state();
  s.sweeps = 4;  // the log has 5 records
  write_checkpoint(s, (dir / "log.ckpt").string());
  CHECK(rejection(dir / "log.ckpt").find("(log section size 60 is not 4 sweep records of 12 bytes)") !=
        std::string::npos);
  s = small_state();
  s.policy[7] = 3;
  write_checkpoint(s, (dir / "pol.ckpt").string());
  CHECK(rejection(dir / "pol.ckpt").find("(policy entry at node 7 is 3, not -1, 0 or +1)") !=
        std::string::npos);

  // A file that cannot be read is an I/O error, not a bad checkpoint.
  try {
    read_checkpoint((dir / "absent.ckpt").string());
    FAIL("reading a missing checkpoint succeeded");
  } catch (const ArtifactError&) {
    FAIL("a missing file was reported as a bad checkpoint");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("cannot read " + (dir / "absent.ckpt").string()) == 0);
  }
  fs::remove_all(dir);
}
