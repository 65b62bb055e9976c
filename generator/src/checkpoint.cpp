// Solve checkpoints: enough state to continue value iteration after a kill.
//
// Layout (little-endian): "TERNCKPT" | u32 version | u64 spec_hash | u32 sweeps |
// u64 value count | u64 policy count | u32 log count | u64 payload bytes (zstd) |
// u64 FNV-1a of the raw payload | payload | u64 FNV-1a of everything before.
// The raw payload is the value array (f32), the policy (i8) and the log (u32, f32, u32).
#include <zstd.h>

#include <cstring>
#include <fstream>
#include <iterator>

#include "tern/checksum.hpp"
#include "tern/gen/artifact.hpp"  // ArtifactError, write_file_atomic
#include "tern/gen/checkpoint.hpp"

namespace tern::gen {
namespace {

static_assert(sizeof(float) == 4, "checkpoints store IEEE float32");
constexpr char kMagic[8] = {'T', 'E', 'R', 'N', 'C', 'K', 'P', 'T'};
constexpr uint32_t kVersion = 1;
constexpr size_t kHeader = 8 + 4 + 8 + 4 + 8 + 8 + 4 + 8 + 8;

template <class T>
void put(std::vector<uint8_t>& out, T v) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // little-endian hosts only (x86-64, AArch64)
  out.insert(out.end(), b, b + sizeof(T));
}

template <class T>
T get(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

}  // namespace

void write_checkpoint(const SolveState& s, const std::string& path) {
  std::vector<uint8_t> raw;
  raw.reserve(s.values.size() * 4 + s.policy.size() + s.log.size() * 12);
  for (float v : s.values) put(raw, v);
  for (int8_t p : s.policy) put(raw, p);
  for (const SweepRecord& r : s.log) {
    put(raw, r.sweep);
    put(raw, r.max_delta);
    put(raw, r.changed);
  }
  std::vector<uint8_t> packed(ZSTD_compressBound(raw.size()));
  const size_t z = ZSTD_compress(packed.data(), packed.size(), raw.data(), raw.size(), 1);
  if (ZSTD_isError(z)) throw std::runtime_error(std::string("checkpoint compression failed: ") + ZSTD_getErrorName(z));
  std::vector<uint8_t> out(kMagic, kMagic + 8);
  put(out, kVersion);
  put(out, s.spec_hash);
  put(out, s.sweeps);
  put(out, static_cast<uint64_t>(s.values.size()));
  put(out, static_cast<uint64_t>(s.policy.size()));
  put(out, static_cast<uint32_t>(s.log.size()));
  put(out, static_cast<uint64_t>(z));
  put(out, fnv1a64(raw.data(), raw.size()));
  out.insert(out.end(), packed.begin(), packed.begin() + static_cast<int64_t>(z));
  put(out, fnv1a64(out.data(), out.size()));
  write_file_atomic(path, out.data(), out.size());
}

SolveState read_checkpoint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path + ": no such checkpoint");
  const std::vector<uint8_t> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto bad = [&](const std::string& why) {
    return ArtifactError(path + ": not a usable checkpoint (" + why + "); delete it and solve from the start");
  };
  if (b.size() < kHeader + 8 || std::memcmp(b.data(), kMagic, 8) != 0) throw bad("bad magic or truncated");
  if (get<uint32_t>(&b[8]) != kVersion) throw bad("unsupported version");
  if (get<uint64_t>(&b[b.size() - 8]) != fnv1a64(b.data(), b.size() - 8)) throw bad("checksum mismatch");
  SolveState s;
  s.spec_hash = get<uint64_t>(&b[12]);
  s.sweeps = get<uint32_t>(&b[20]);
  const uint64_t nv = get<uint64_t>(&b[24]), np = get<uint64_t>(&b[32]);
  const uint32_t nl = get<uint32_t>(&b[40]);
  const uint64_t z = get<uint64_t>(&b[44]), raw_hash = get<uint64_t>(&b[52]);
  if (z != b.size() - kHeader - 8) throw bad("payload size mismatch");
  if (nv > (uint64_t{1} << 34) || np > (uint64_t{1} << 32) || nl > 1000000) throw bad("absurd sizes");
  const uint64_t raw_size = nv * 4 + np + uint64_t{nl} * 12;
  std::vector<uint8_t> raw(raw_size);
  const size_t got = ZSTD_decompress(raw.data(), raw.size(), &b[kHeader], z);
  if (ZSTD_isError(got) || got != raw_size || fnv1a64(raw.data(), raw.size()) != raw_hash) throw bad("corrupt payload");
  const uint8_t* p = raw.data();
  s.values.resize(nv);
  for (auto& v : s.values) v = get<float>(p), p += 4;
  s.policy.resize(np);
  for (auto& v : s.policy) v = get<int8_t>(p), p += 1;
  s.log.resize(nl);
  for (auto& r : s.log) {
    r.sweep = get<uint32_t>(p);
    r.max_delta = get<float>(p + 4);
    r.changed = get<uint32_t>(p + 8);
    p += 12;
  }
  return s;
}

}  // namespace tern::gen
