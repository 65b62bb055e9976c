// The .tern container: round trips, atomic writes, .npy export, and rejection of
// every kind of damaged or inconsistent file with a precise message.
#include <doctest/doctest.h>
#include <zstd.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "tern/gen/artifact.hpp"
#include "tern/gen/container.hpp"
#include "tern/gen/spec.hpp"

namespace fs = std::filesystem;
using namespace tern::gen;

namespace {

Artifact small_artifact(bool with_admissible = true) {
  Artifact a;
  a.generator_version = "0.1.0-test";
  a.spec = preset("pendulum");
  a.spec_toml = to_toml(a.spec);
  a.spec_hash = spec_hash(a.spec);
  a.sweeps = 7;
  a.converged = true;
  const uint32_t n = tern::grid_size(grid_of(a.spec));
  for (uint32_t i = 0; i < n; ++i) {
    a.values.push_back(static_cast<float>(1000.0 * std::sin(0.013 * i) - 0.25 * i));
    a.policy.push_back(static_cast<int8_t>(static_cast<int>((i * 7) % 3) - 1));
    if (with_admissible) a.admissible.push_back(static_cast<uint8_t>(1 + i % 7));
  }
  for (uint32_t s = 1; s <= 7; ++s)
    a.log.push_back(SweepRecord{s, 1000.0f / static_cast<float>(s * s), 100 / s});
  return a;
}

void check_equal(const Artifact& a, const Artifact& b) {
  CHECK(a.generator_version == b.generator_version);
  CHECK(to_toml(a.spec) == to_toml(b.spec));
  CHECK(a.spec_toml == b.spec_toml);
  CHECK(a.spec_hash == b.spec_hash);
  CHECK(a.sweeps == b.sweeps);
  CHECK(a.converged == b.converged);
  CHECK(a.values == b.values);
  CHECK(a.policy == b.policy);
  CHECK(a.admissible == b.admissible);
  REQUIRE(a.log.size() == b.log.size());
  for (size_t i = 0; i < a.log.size(); ++i) {
    CHECK(a.log[i].sweep == b.log[i].sweep);
    CHECK(a.log[i].max_delta == b.log[i].max_delta);
    CHECK(a.log[i].changed == b.log[i].changed);
  }
}

// The message of the ArtifactError that parsing `bytes` throws ("" if none).
std::string rejection(const std::vector<uint8_t>& bytes, const std::string& origin = "x.tern") {
  try {
    parse_artifact(bytes, origin);
  } catch (const ArtifactError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

// An independent implementation of the container layout documented in
// container.cpp: it unpacks a valid file into sections and packs them back with
// correct checksums, so tests can plant bad *content* behind valid checksums.
uint64_t fnv(const std::vector<uint8_t>& v, size_t n) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ v[i]) * 0x100000001b3ull;
  return h;
}
uint64_t le(const std::vector<uint8_t>& v, size_t at, int bytes) {
  uint64_t x = 0;
  for (int i = bytes - 1; i >= 0; --i) x = (x << 8) | v[at + i];
  return x;
}
void put(std::vector<uint8_t>& v, uint64_t x, int bytes) {
  for (int i = 0; i < bytes; ++i) v.push_back(static_cast<uint8_t>(x >> (8 * i)));
}

struct RawSection {
  std::string name;
  uint32_t dtype;
  std::vector<uint8_t> raw;
};

std::vector<RawSection> unpack(const std::vector<uint8_t>& f) {
  std::vector<RawSection> out;
  const uint32_t n = static_cast<uint32_t>(le(f, 12, 4));
  size_t off = 16 + 56 * n + 8;
  for (uint32_t i = 0; i < n; ++i) {
    const size_t e = 16 + 56 * i;
    RawSection s;
    s.name = std::string(reinterpret_cast<const char*>(&f[e]));
    s.dtype = static_cast<uint32_t>(le(f, e + 16, 4));
    const size_t raw = le(f, e + 24, 8), stored = le(f, e + 32, 8);
    s.raw.resize(raw);
    REQUIRE(ZSTD_decompress(s.raw.data(), raw, &f[off], stored) == raw);
    off += stored;
    out.push_back(s);
  }
  REQUIRE(off == f.size());
  return out;
}

std::vector<uint8_t> pack(const std::vector<RawSection>& secs) {
  std::vector<uint8_t> f = {'T', 'E', 'R', 'N', 0x1a, '\n', 0, 0};
  put(f, 1, 4);
  put(f, secs.size(), 4);
  std::vector<std::vector<uint8_t>> stored;
  for (const RawSection& s : secs) {
    std::vector<uint8_t> z(ZSTD_compressBound(s.raw.size()));
    z.resize(ZSTD_compress(z.data(), z.size(), s.raw.data(), s.raw.size(), 3));
    for (size_t c = 0; c < 16; ++c) f.push_back(c < s.name.size() ? s.name[c] : 0);
    put(f, s.dtype, 4);
    put(f, 0, 4);
    put(f, s.raw.size(), 8);
    put(f, z.size(), 8);
    put(f, fnv(z, z.size()), 8);
    put(f, fnv(s.raw, s.raw.size()), 8);
    stored.push_back(z);
  }
  put(f, fnv(f, f.size()), 8);
  for (const auto& z : stored) f.insert(f.end(), z.begin(), z.end());
  return f;
}

RawSection& section(std::vector<RawSection>& secs, const std::string& name) {
  for (RawSection& s : secs)
    if (s.name == name) return s;
  FAIL("no section " << name);
  throw;
}

std::vector<uint8_t> slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

fs::path scratch_dir(const char* tag) {
  const fs::path d = fs::temp_directory_path() /
                     ("tern-test-artifact-" + std::string(tag) + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST_CASE("the pendulum preset gives the 18x72 grid these tests assume") {
  const tern::GridSpec g = grid_of(preset("pendulum"));
  REQUIRE(g.dims == 2);
  CHECK(tern::grid_size(g) == 18u * 72u);
}

TEST_CASE("serialize -> parse gives the same artifact and byte-identical re-serialization") {
  for (bool adm : {true, false}) {
    CAPTURE(adm);
    const Artifact a = small_artifact(adm);
    const std::vector<uint8_t> bytes = serialize_artifact(a);
    CHECK(serialize_artifact(a) == bytes);  // deterministic
    const Artifact b = parse_artifact(bytes, "mem.tern");
    check_equal(a, b);
    CHECK(serialize_artifact(b) == bytes);
    CHECK(b.admissible.empty() == !adm);
  }
}

TEST_CASE("value and policy sections hold their little-endian bytes, whether viewed or copied") {
  const std::vector<float> v = {0.0f, -0.0f, 1000.0f, -631.25f, std::numeric_limits<float>::infinity(),
                                std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::denorm_min()};
  std::vector<uint8_t> le;
  for (const float x : v) {
    uint32_t u;
    std::memcpy(&u, &x, 4);
    for (int b = 0; b < 4; ++b) le.push_back(static_cast<uint8_t>(u >> (8 * b)));
  }
  const tern::gen::SectionData f = tern::gen::f32_section(2, v);
  CHECK(f.kind == 2);
  CHECK(std::vector<uint8_t>(f.data(), f.data() + f.size()) == le);
  CHECK(tern::gen::f32_bytes(v) == le);
  const std::vector<int8_t> p = {-1, 0, 1};
  const tern::gen::SectionData s = tern::gen::byte_section(3, p);
  CHECK(std::vector<uint8_t>(s.data(), s.data() + s.size()) == std::vector<uint8_t>{0xff, 0x00, 0x01});
  const tern::gen::SectionData owned{4, {7, 8}};
  CHECK(owned.size() == 2);
  CHECK(owned.data()[1] == 8);
}

TEST_CASE("serialize fills in spec_toml and spec_hash, and refuses inconsistent artifacts") {
  Artifact a = small_artifact();
  const std::vector<uint8_t> bytes = serialize_artifact(a);
  Artifact bare = a;
  bare.spec_toml.clear();
  bare.spec_hash = 0;
  CHECK(serialize_artifact(bare) == bytes);

  Artifact bad = a;
  bad.policy[5] = 2;
  CHECK_THROWS_AS(serialize_artifact(bad), std::invalid_argument);
  bad = a;
  bad.values.pop_back();
  CHECK_THROWS_AS(serialize_artifact(bad), std::invalid_argument);
  bad = a;
  bad.values[3] = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(serialize_artifact(bad), std::invalid_argument);
  bad = a;
  bad.spec_hash ^= 1;
  CHECK_THROWS_AS(serialize_artifact(bad), std::invalid_argument);
  bad = a;
  bad.generator_version = "0.1\n";
  CHECK_THROWS_AS(serialize_artifact(bad), std::invalid_argument);
}

TEST_CASE("write_artifact is atomic and read_artifact reads it back") {
  const fs::path dir = scratch_dir("atomic");
  const fs::path path = dir / "p.tern";
  const Artifact a = small_artifact();
  write_artifact(a, path.string());
  check_equal(a, read_artifact(path.string()));
  // Overwrite in place: still exactly one file, no temporary left behind.
  write_artifact(a, path.string());
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  CHECK(names == std::vector<std::string>{"p.tern"});
  CHECK(slurp(path) == serialize_artifact(a));

  // Failure: the message names the path, and no temporary remains.
  const fs::path missing = dir / "no-such-dir" / "q.tern";
  try {
    write_artifact(a, missing.string());
    FAIL("write into a missing directory succeeded");
  } catch (const std::runtime_error& e) {
    CHECK(contains(e.what(), "cannot write " + missing.string()));
  }
  names.clear();
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  CHECK(names == std::vector<std::string>{"p.tern"});

  // A missing file is an I/O error, not a corrupt artifact.
  try {
    read_artifact((dir / "absent.tern").string());
    FAIL("reading a missing file succeeded");
  } catch (const ArtifactError&) {
    FAIL("a missing file was reported as a bad artifact");
  } catch (const std::runtime_error& e) {
    CHECK(contains(e.what(), "absent.tern"));
  }
  fs::remove_all(dir);
}

TEST_CASE("write_npy writes a valid .npy v1.0 header and little-endian float32 data") {
  const fs::path dir = scratch_dir("npy");
  std::vector<float> data(18 * 72);
  for (size_t i = 0; i < data.size(); ++i) data[i] = 0.5f * static_cast<float>(i) - 3.0f;
  write_npy((dir / "v.npy").string(), data, {18, 72});
  const std::vector<uint8_t> f = slurp(dir / "v.npy");
  REQUIRE(f.size() > 10);
  CHECK(std::memcmp(f.data(), "\x93NUMPY\x01\x00", 8) == 0);
  const size_t hlen = f[8] | (f[9] << 8);
  CHECK((10 + hlen) % 64 == 0);
  REQUIRE(f.size() == 10 + hlen + 4 * data.size());
  const std::string header(f.begin() + 10, f.begin() + 10 + hlen);
  const std::string dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (18, 72), }";
  CHECK(header.compare(0, dict.size(), dict) == 0);
  CHECK(header.back() == '\n');
  CHECK(header.find_first_not_of(' ', dict.size()) == hlen - 1);
  for (size_t i : {size_t{0}, size_t{1}, data.size() - 1}) {
    uint32_t bits = 0;
    for (int b = 3; b >= 0; --b) bits = (bits << 8) | f[10 + hlen + 4 * i + b];
    float v;
    std::memcpy(&v, &bits, 4);
    CHECK(v == data[i]);
  }

  write_npy((dir / "w.npy").string(), {1, 2, 3, 4, 5}, {5});
  const std::vector<uint8_t> g = slurp(dir / "w.npy");
  const size_t glen = g[8] | (g[9] << 8);
  CHECK((10 + glen) % 64 == 0);
  CHECK(contains(std::string(g.begin() + 10, g.begin() + 10 + glen), "'shape': (5,), }"));

  CHECK_THROWS_AS(write_npy((dir / "x.npy").string(), data, {18, 71}), std::invalid_argument);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  CHECK(names.size() == 2);  // v.npy, w.npy: no temporaries, no x.npy
  fs::remove_all(dir);
}

TEST_CASE("every truncation is rejected as truncated") {
  const std::vector<uint8_t> bytes = serialize_artifact(small_artifact());
  CHECK(contains(rejection({}), "not a tern artifact"));
  for (size_t len = 1; len < bytes.size(); ++len) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + len);
    const std::string msg = rejection(cut, "cut.tern");
    CAPTURE(len);
    REQUIRE(contains(msg, "cut.tern: truncated (expected "));
    REQUIRE(contains(msg, "file has " + std::to_string(len) + ")"));
  }
}

TEST_CASE("every single-byte corruption is rejected") {
  const std::vector<uint8_t> bytes = serialize_artifact(small_artifact());
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (uint8_t mask : {uint8_t{0x01}, uint8_t{0x80}, uint8_t{0xff}}) {
      std::vector<uint8_t> bad = bytes;
      bad[i] ^= mask;
      const std::string msg = rejection(bad, "flip.tern");
      CAPTURE(i);
      CAPTURE(int{mask});
      REQUIRE(contains(msg, "flip.tern: "));
    }
  }
  std::vector<uint8_t> extra = bytes;
  extra.push_back(0);
  CHECK(contains(rejection(extra), "unexpected bytes after the last section"));
}

TEST_CASE("wrong magic and wrong version give precise messages") {
  std::vector<uint8_t> bytes = serialize_artifact(small_artifact());
  std::vector<uint8_t> bad = bytes;
  bad[0] = 'X';
  CHECK(rejection(bad, "m.tern") ==
        "m.tern: not a tern artifact (bad magic bytes); expected a .tern file written by "
        "`tern solve`");
  const std::string text = "[plant]\nname = \"pendulum\"\n";
  CHECK(contains(rejection({text.begin(), text.end()}), "not a tern artifact"));

  bad = bytes;
  bad[8] = 2;
  const std::string msg = rejection(bad, "v.tern");
  CHECK(contains(msg, "v.tern: unsupported artifact format version 2"));
  CHECK(contains(msg, "this tern reads version 1"));
  CHECK(contains(msg, "regenerate it with `tern solve`"));
}

TEST_CASE("content errors behind valid checksums are rejected") {
  const std::vector<uint8_t> good = serialize_artifact(small_artifact());
  const std::vector<RawSection> secs = unpack(good);
  {
    // The independent packer reproduces an acceptable file.
    const Artifact a = parse_artifact(pack(secs), "repacked.tern");
    check_equal(a, small_artifact());
  }
  auto with = [&](auto edit) {
    std::vector<RawSection> s = secs;
    edit(s);
    return rejection(pack(s), "c.tern");
  };
  CHECK(contains(with([](auto& s) { section(s, "policy").raw[10] = 2; }),
                 "policy entry at node 10 is 2, not -1, 0 or +1"));
  CHECK(contains(with([](auto& s) { section(s, "policy").raw[0] = 0x80; }), "is -128"));
  CHECK(contains(with([](auto& s) {
                   auto& v = section(s, "values").raw;
                   v[4 * 3 + 2] = 0xc0, v[4 * 3 + 3] = 0x7f;  // NaN
                 }),
                 "value at node 3 is not finite"));
  CHECK(contains(with([](auto& s) { section(s, "values").raw.resize(4 * 100); }),
                 "section 'values' holds 100 entries (400 bytes) but the spec's grid has 1296 nodes"));
  CHECK(contains(with([](auto& s) { section(s, "policy").raw.push_back(0); }),
                 "section 'policy' holds 1297 entries"));
  CHECK(contains(with([](auto& s) { section(s, "admissible").raw[1] = 8; }),
                 "admissible bits at node 1"));
  CHECK(contains(with([](auto& s) { section(s, "log").raw.pop_back(); }),
                 "not a whole number of 12-byte sweep records"));
  CHECK(contains(with([](auto& s) { s.erase(s.begin() + 2); }),
                 "missing required section 'values'"));
  CHECK(contains(with([](auto& s) { s.pop_back(); }), "missing required section 'log'"));
  CHECK(contains(with([](auto& s) { s.push_back(s[0]); }), "section 'meta' appears twice"));
  CHECK(contains(with([](auto& s) { s[0].name = "mystery"; }), "unknown section 'mystery'"));
  CHECK(contains(with([](auto& s) { section(s, "values").dtype = 3; }),
                 "section 'values' has dtype 3, expected 2"));
  CHECK(contains(with([](auto& s) {
                   const std::string t = "[[[ not toml";
                   section(s, "spec").raw.assign(t.begin(), t.end());
                 }),
                 "c.tern: the embedded spec does not parse: "));
  CHECK(contains(with([](auto& s) {
                   auto& m = section(s, "meta").raw;
                   std::string t(m.begin(), m.end());
                   const size_t at = t.find("spec_hash=") + 10;
                   t[at] = t[at] == '0' ? '1' : '0';
                   m.assign(t.begin(), t.end());
                 }),
                 "spec hash in meta"));
  CHECK(contains(with([](auto& s) {
                   const std::string t = "generator_version=1\nsweeps=3\nconverged=true\n";
                   section(s, "meta").raw.assign(t.begin(), t.end());
                 }),
                 "meta section: missing key 'spec_hash'"));
  CHECK(contains(with([](auto& s) {
                   auto& m = section(s, "meta").raw;
                   std::string t(m.begin(), m.end());
                   t.replace(t.find("sweeps=7"), 8, "sweeps=-7");
                   m.assign(t.begin(), t.end());
                 }),
                 "meta section: bad value '-7' for sweeps"));
  {
    // Decompressible garbage in place of a zstd frame, checksums made valid.
    std::vector<uint8_t> f = good;
    const size_t payload = 16 + 56 * 6 + 8;  // meta is the first payload
    f[payload] ^= 0xff;                      // break the zstd magic
    const size_t stored = le(f, 16 + 32, 8);
    std::vector<uint8_t> z(f.begin() + payload, f.begin() + payload + stored);
    std::vector<uint8_t> fixed(f.begin(), f.begin() + 16 + 40);
    put(fixed, fnv(z, z.size()), 8);
    fixed.insert(fixed.end(), f.begin() + 16 + 48, f.begin() + 16 + 56 * 6);
    put(fixed, fnv(fixed, fixed.size()), 8);
    fixed.insert(fixed.end(), f.begin() + payload, f.end());
    CHECK(contains(rejection(fixed), "section 'meta': not a zstd frame"));
  }
}

TEST_CASE("absurd sizes are refused before allocating") {
  std::vector<uint8_t> f = serialize_artifact(small_artifact());
  // values entry (third): raw size 2^40, header checksum recomputed.
  const size_t e = 16 + 56 * 2;
  for (int i = 0; i < 8; ++i) f[e + 24 + i] = static_cast<uint8_t>((uint64_t{1} << 40) >> (8 * i));
  const size_t table_end = 16 + 56 * 6;
  const uint64_t h = fnv(f, table_end);
  for (int i = 0; i < 8; ++i) f[table_end + i] = static_cast<uint8_t>(h >> (8 * i));
  CHECK(contains(rejection(f), "section 'values' claims 1099511627776 bytes, more than the limit"));
}
