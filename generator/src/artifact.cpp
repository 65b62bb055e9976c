// The .tern artifact container, .npy export and atomic file writes.
//
// File layout (all integers little-endian, written byte by byte):
//
//   offset  size  field
//   0       8     magic "TERN\x1a\n\0\0" (the \x1a and \n catch text-mode mangling)
//   8       4     u32 format version (kArtifactVersion)
//   12      4     u32 section count n (1..kMaxSections)
//   16      56*n  section table, one entry per section:
//                   16  name, ASCII, zero-padded ("meta", "spec", ...)
//                    4  u32 dtype code (Dtype below)
//                    4  u32 reserved, must be 0
//                    8  u64 raw (decompressed) byte size
//                    8  u64 stored (compressed) byte size
//                    8  u64 FNV-1a 64 of the stored bytes
//                    8  u64 FNV-1a 64 of the raw bytes
//   16+56n  8     u64 FNV-1a 64 of bytes [0, 16+56n): the header checksum
//   ...           the payloads, in table order, back to back, each one zstd frame
//                 (with its content size); the file ends exactly after the last one.
//
// Why every single-byte corruption is caught: the magic and version are checked
// by value; every other header byte is under the header checksum; every payload
// byte is under its section's stored checksum. FNV-1a maps a one-byte change at a
// fixed length to a different hash with certainty (each step h -> (h ^ b) * p is a
// bijection of h for fixed b, and a bijection of b for fixed h), so those checks
// never miss one. A corrupted section count moves the checksum's position and
// fails it (or the truncation check) with probability 1 - 2^-64.
//
// Sections:
//   meta        text, one "key=value\n" line per key in this order:
//               generator_version (printable ASCII), sweeps (decimal u32),
//               converged (true|false), spec_hash (16 lowercase hex digits)
//   spec        text, the canonical TOML of the spec (to_toml)
//   values      f32 per node (IEEE-754 bits, little-endian)
//   policy      i8 per node, in {-1, 0, +1}
//   admissible  u8 per node, kAdmit* bits; present only when non-empty
//   log         SweepRecord per sweep: u32 sweep, f32 max_delta, u32 changed (12 bytes)

#include "tern/gen/artifact.hpp"
#include "tern/gen/text.hpp"
#include "tern/checksum.hpp"

#include <zstd.h>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>
#include <string_view>

namespace tern::gen {
namespace {

constexpr uint8_t kMagic[8] = {'T', 'E', 'R', 'N', 0x1a, '\n', 0, 0};
constexpr size_t kPreambleSize = 16;  // magic, version, section count
constexpr size_t kNameSize = 16;
constexpr size_t kEntrySize = 56;
constexpr uint32_t kMaxSections = 16;
// Bounds applied before anything is allocated from sizes read out of a file.
constexpr uint64_t kMaxRawSize = uint64_t{16} << 30;   // 16 GiB per section
constexpr uint64_t kMaxTextSize = uint64_t{1} << 20;   // meta and spec are a few KiB
constexpr uint64_t kMaxFileSize = uint64_t{64} << 30;  // refuse to slurp anything larger
constexpr int kZstdLevel = 9;  // fixed, and ZSTD_compress is single-threaded: deterministic
constexpr size_t kSweepRecordSize = 12;

constexpr const char* kRegenerate = "regenerate it with `tern solve`";

enum Dtype : uint32_t { kText = 1, kF32 = 2, kI8 = 3, kU8 = 4, kSweepRecords = 5 };

struct SectionKind {
  const char* name;
  Dtype dtype;
  bool required;
};
// Write order; reading accepts any order but each name at most once.
constexpr SectionKind kSections[] = {
    {"meta", kText, true},         {"spec", kText, true},
    {"values", kF32, true},        {"policy", kI8, true},
    {"admissible", kU8, false},    {"log", kSweepRecords, true},
};
constexpr size_t kSectionKinds = sizeof(kSections) / sizeof(kSections[0]);

void put_u32(std::vector<uint8_t>& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
void put_u64(std::vector<uint8_t>& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
uint32_t get_u32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
uint64_t get_u64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
uint32_t float_bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}
float bits_float(uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

bool printable_ascii(std::string_view s) {
  for (char c : s)
    if (c < 0x20 || c > 0x7e) return false;
  return true;
}

[[noreturn]] void fail(const std::string& origin, const std::string& problem) {
  throw ArtifactError(origin + ": " + problem);
}

// grid_size(grid_of(spec)), computed without uint32 overflow; 0 if the grid is unusable.
uint64_t grid_nodes(const ProblemSpec& spec) {
  const GridSpec g = grid_of(spec);
  if (g.dims < 1 || g.dims != spec.axes.size()) return 0;
  uint64_t n = 1;
  for (uint32_t d = 0; d < g.dims; ++d) {
    n *= g.axis[d].count;
    if (n == 0 || n > std::numeric_limits<uint32_t>::max()) return 0;
  }
  return n;
}

// ---------------------------------------------------------------------------
// Writing

struct OutSection {
  const char* name;
  Dtype dtype;
  std::vector<uint8_t> raw;
};

std::vector<uint8_t> compress(const std::vector<uint8_t>& raw, const char* name) {
  std::vector<uint8_t> out(ZSTD_compressBound(raw.size()));
  const size_t n = ZSTD_compress(out.data(), out.size(), raw.data(), raw.size(), kZstdLevel);
  if (ZSTD_isError(n))
    throw std::runtime_error(std::string("cannot compress artifact section '") + name +
                             "': " + ZSTD_getErrorName(n));
  out.resize(n);
  return out;
}

// The writer refuses anything the reader would reject, so that a bug in a caller
// shows up when the artifact is made, not when it is loaded onto a device.
uint64_t check_writable(const Artifact& a, const std::string& toml, uint64_t hash) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("cannot serialize artifact: " + what);
  };
  if (a.generator_version.empty() || !printable_ascii(a.generator_version) ||
      a.generator_version.size() > 256)
    bad("generator_version must be 1..256 printable ASCII characters");
  if (!a.spec_toml.empty() && a.spec_toml != toml)
    bad("spec_toml is not to_toml(spec); leave it empty or set it from the spec");
  if (a.spec_hash != 0 && a.spec_hash != hash)
    bad("spec_hash is not spec_hash(spec); leave it 0 or set it from the spec");
  if (toml.size() > kMaxTextSize) bad("spec TOML is larger than 1 MiB");
  const uint64_t n = grid_nodes(a.spec);
  if (n == 0) bad("the spec's grid is empty or larger than 2^32 nodes");
  if (a.values.size() != n)
    bad("values has " + std::to_string(a.values.size()) + " entries, the grid has " +
        std::to_string(n) + " nodes");
  if (a.policy.size() != n)
    bad("policy has " + std::to_string(a.policy.size()) + " entries, the grid has " +
        std::to_string(n) + " nodes");
  if (!a.admissible.empty() && a.admissible.size() != n)
    bad("admissible has " + std::to_string(a.admissible.size()) +
        " entries, the grid has " + std::to_string(n) + " nodes (or leave it empty)");
  for (size_t i = 0; i < a.values.size(); ++i)
    if (!std::isfinite(a.values[i])) bad("value at node " + std::to_string(i) + " is not finite");
  for (size_t i = 0; i < a.policy.size(); ++i)
    if (a.policy[i] < -1 || a.policy[i] > 1)
      bad("policy at node " + std::to_string(i) + " is " + std::to_string(a.policy[i]) +
          ", not -1, 0 or +1");
  for (size_t i = 0; i < a.admissible.size(); ++i)
    if (a.admissible[i] > (kAdmitNeg | kAdmitZero | kAdmitPos))
      bad("admissible bits at node " + std::to_string(i) + " are " +
          std::to_string(a.admissible[i]) + ", more than kAdmit* allows");
  return n;
}

std::vector<uint8_t> text_bytes(const std::string& s) { return {s.begin(), s.end()}; }

std::string meta_text(const Artifact& a, uint64_t hash) {
  return "generator_version=" + a.generator_version + "\n" +
         "sweeps=" + std::to_string(a.sweeps) + "\n" +
         "converged=" + (a.converged ? "true" : "false") + "\n" +
         "spec_hash=" + hex64(hash) + "\n";
}

// ---------------------------------------------------------------------------
// Reading

struct InSection {
  const SectionKind* kind = nullptr;
  uint64_t raw_size = 0, stored_size = 0, stored_sum = 0, raw_sum = 0;
  size_t offset = 0;  // of the payload in the file
};

std::vector<uint8_t> decompress(const std::vector<uint8_t>& file, const InSection& s,
                                const std::string& origin) {
  const std::string where = std::string("section '") + s.kind->name + "': ";
  const uint8_t* src = file.data() + s.offset;
  const size_t n = static_cast<size_t>(s.stored_size);
  const unsigned long long content = ZSTD_getFrameContentSize(src, n);
  if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN)
    fail(origin, where + "not a zstd frame with a known size (file corrupted); " + kRegenerate);
  if (content != s.raw_size)
    fail(origin, where + "zstd frame holds " + std::to_string(content) +
                     " bytes, the table says " + std::to_string(s.raw_size) +
                     " (file corrupted); " + kRegenerate);
  const size_t frame = ZSTD_findFrameCompressedSize(src, n);
  if (ZSTD_isError(frame) || frame != n)
    fail(origin, where + "payload is not exactly one zstd frame (file corrupted); " + kRegenerate);
  std::vector<uint8_t> raw(static_cast<size_t>(s.raw_size));
  const size_t got = ZSTD_decompress(raw.data(), raw.size(), src, n);
  if (ZSTD_isError(got))
    fail(origin, where + "zstd error: " + ZSTD_getErrorName(got) + " (file corrupted); " +
                     kRegenerate);
  if (got != raw.size())
    fail(origin, where + "decompressed to " + std::to_string(got) + " bytes, expected " +
                     std::to_string(raw.size()) + " (file corrupted); " + kRegenerate);
  if (fnv1a64(raw.data(), raw.size()) != s.raw_sum)
    fail(origin, where + "checksum mismatch in the decompressed data (file corrupted); " +
                     kRegenerate);
  return raw;
}

bool parse_u32(std::string_view s, uint32_t* out) {
  if (s.empty() || s.size() > 10) return false;
  uint64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<uint64_t>(c - '0');
  }
  if (v > std::numeric_limits<uint32_t>::max()) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

bool parse_hex64(std::string_view s, uint64_t* out) {
  if (s.size() != 16) return false;
  uint64_t v = 0;
  for (char c : s) {
    int d;
    if (c >= '0' && c <= '9') d = c - '0';
    else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
    else return false;
    v = (v << 4) | static_cast<uint64_t>(d);
  }
  *out = v;
  return true;
}

// Parses the meta section into a; returns the spec hash it records.
uint64_t parse_meta(const std::vector<uint8_t>& raw, Artifact& a, const std::string& origin) {
  const std::string_view text(reinterpret_cast<const char*>(raw.data()), raw.size());
  static const char* const keys[] = {"generator_version", "sweeps", "converged", "spec_hash"};
  bool seen[4] = {false, false, false, false};
  uint64_t hash = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos)
      fail(origin, "meta section: last line has no newline (file corrupted); " +
                       std::string(kRegenerate));
    const std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    const size_t eq = line.find('=');
    if (eq == std::string_view::npos || !printable_ascii(line))
      fail(origin, "meta section: malformed line (file corrupted); " + std::string(kRegenerate));
    const std::string_view key = line.substr(0, eq), value = line.substr(eq + 1);
    int k = -1;
    for (int i = 0; i < 4; ++i)
      if (key == keys[i]) k = i;
    if (k < 0)
      fail(origin, "meta section: unknown key '" + std::string(key) + "'; " + kRegenerate);
    if (seen[k])
      fail(origin, "meta section: key '" + std::string(key) + "' appears twice; " + kRegenerate);
    seen[k] = true;
    bool ok = true;
    switch (k) {
      case 0:
        ok = !value.empty();
        a.generator_version = std::string(value);
        break;
      case 1: ok = parse_u32(value, &a.sweeps); break;
      case 2:
        ok = value == "true" || value == "false";
        a.converged = value == "true";
        break;
      case 3: ok = parse_hex64(value, &hash); break;
    }
    if (!ok)
      fail(origin, "meta section: bad value '" + std::string(value) + "' for " +
                       std::string(key) + "; " + kRegenerate);
  }
  for (int i = 0; i < 4; ++i)
    if (!seen[i])
      fail(origin, std::string("meta section: missing key '") + keys[i] + "'; " + kRegenerate);
  return hash;
}

}  // namespace

// ---------------------------------------------------------------------------

std::vector<uint8_t> serialize_artifact(const Artifact& a) {
  const std::string toml = to_toml(a.spec);
  const uint64_t hash = spec_hash(a.spec);
  check_writable(a, toml, hash);

  std::vector<OutSection> secs;
  secs.push_back({"meta", kText, text_bytes(meta_text(a, hash))});
  secs.push_back({"spec", kText, text_bytes(toml)});
  {
    std::vector<uint8_t> raw;
    raw.reserve(a.values.size() * 4);
    for (float v : a.values) put_u32(raw, float_bits(v));
    secs.push_back({"values", kF32, std::move(raw)});
  }
  {
    std::vector<uint8_t> raw;
    raw.reserve(a.policy.size());
    for (int8_t p : a.policy) raw.push_back(static_cast<uint8_t>(p));
    secs.push_back({"policy", kI8, std::move(raw)});
  }
  if (!a.admissible.empty()) secs.push_back({"admissible", kU8, a.admissible});
  {
    std::vector<uint8_t> raw;
    raw.reserve(a.log.size() * kSweepRecordSize);
    for (const SweepRecord& r : a.log) {
      put_u32(raw, r.sweep);
      put_u32(raw, float_bits(r.max_delta));
      put_u32(raw, r.changed);
    }
    secs.push_back({"log", kSweepRecords, std::move(raw)});
  }

  std::vector<std::vector<uint8_t>> stored;
  for (const OutSection& s : secs) stored.push_back(compress(s.raw, s.name));

  std::vector<uint8_t> out(kMagic, kMagic + sizeof kMagic);
  put_u32(out, kArtifactVersion);
  put_u32(out, static_cast<uint32_t>(secs.size()));
  for (size_t i = 0; i < secs.size(); ++i) {
    const size_t len = std::strlen(secs[i].name);
    for (size_t c = 0; c < kNameSize; ++c)
      out.push_back(c < len ? static_cast<uint8_t>(secs[i].name[c]) : 0);
    put_u32(out, secs[i].dtype);
    put_u32(out, 0);
    put_u64(out, secs[i].raw.size());
    put_u64(out, stored[i].size());
    put_u64(out, fnv1a64(stored[i].data(), stored[i].size()));
    put_u64(out, fnv1a64(secs[i].raw.data(), secs[i].raw.size()));
  }
  put_u64(out, fnv1a64(out.data(), out.size()));
  for (const auto& s : stored) out.insert(out.end(), s.begin(), s.end());
  return out;
}

Artifact parse_artifact(const std::vector<uint8_t>& bytes, const std::string& origin) {
  const uint64_t size = bytes.size();
  const std::string has = ", file has " + std::to_string(size) + ")";
  const std::string cut =
      "; the file was cut short (interrupted write or copy?): copy it again or " +
      std::string(kRegenerate);

  // Magic: a short file that starts like an artifact is truncated, else it is not one.
  const size_t magic_len = size < sizeof kMagic ? static_cast<size_t>(size) : sizeof kMagic;
  if (size == 0 || std::memcmp(bytes.data(), kMagic, magic_len) != 0)
    fail(origin, "not a tern artifact (bad magic bytes); expected a .tern file written by "
                 "`tern solve`");
  if (size < kPreambleSize)
    fail(origin, "truncated (expected at least " + std::to_string(kPreambleSize) + " bytes" +
                     has + cut);
  const uint32_t version = get_u32(&bytes[8]);
  if (version != kArtifactVersion)
    fail(origin, "unsupported artifact format version " + std::to_string(version) +
                     " (this tern reads version " + std::to_string(kArtifactVersion) + "); " +
                     kRegenerate + " from its spec");
  const uint32_t count = get_u32(&bytes[12]);
  if (count < 1 || count > kMaxSections)
    fail(origin, "implausible section count " + std::to_string(count) + " (at most " +
                     std::to_string(kMaxSections) + "; file corrupted); " + kRegenerate);
  const size_t table_end = kPreambleSize + kEntrySize * count;
  const size_t header_end = table_end + 8;
  if (size < header_end)
    fail(origin, "truncated (expected at least " + std::to_string(header_end) + " bytes" + has +
                     cut);
  if (fnv1a64(bytes.data(), table_end) != get_u64(&bytes[table_end]))
    fail(origin, "header checksum mismatch (file corrupted); " + std::string(kRegenerate));

  // The section table. Sizes are bounded here, so the sum below cannot overflow.
  InSection found[kSectionKinds];
  std::vector<InSection*> order;
  uint64_t total = header_end;
  for (uint32_t i = 0; i < count; ++i) {
    const uint8_t* e = &bytes[kPreambleSize + kEntrySize * i];
    size_t len = 0;
    while (len < kNameSize && e[len] != 0) ++len;
    const std::string name(reinterpret_cast<const char*>(e), len);
    bool padded = len > 0 && printable_ascii(name);
    for (size_t c = len; c < kNameSize; ++c) padded = padded && e[c] == 0;
    if (!padded) fail(origin, "section " + std::to_string(i) + " has a malformed name; " + kRegenerate);
    size_t k = 0;
    while (k < kSectionKinds && name != kSections[k].name) ++k;
    if (k == kSectionKinds)
      fail(origin, "unknown section '" + name + "' (written by a newer tern?); " + kRegenerate);
    InSection& s = found[k];
    if (s.kind)
      fail(origin, "section '" + name + "' appears twice (file corrupted); " + kRegenerate);
    s.kind = &kSections[k];
    const uint32_t dtype = get_u32(e + 16);
    if (dtype != s.kind->dtype)
      fail(origin, "section '" + name + "' has dtype " + std::to_string(dtype) + ", expected " +
                       std::to_string(s.kind->dtype) + "; " + kRegenerate);
    if (get_u32(e + 20) != 0)
      fail(origin, "section '" + name + "' has a non-zero reserved field; " + kRegenerate);
    s.raw_size = get_u64(e + 24);
    s.stored_size = get_u64(e + 32);
    s.stored_sum = get_u64(e + 40);
    s.raw_sum = get_u64(e + 48);
    const uint64_t limit = s.kind->dtype == kText ? kMaxTextSize : kMaxRawSize;
    if (s.raw_size > limit)
      fail(origin, "section '" + name + "' claims " + std::to_string(s.raw_size) +
                       " bytes, more than the limit of " + std::to_string(limit) +
                       " (file corrupted); " + kRegenerate);
    // zstd never expands by more than a small margin over the raw size.
    if (s.stored_size > ZSTD_compressBound(static_cast<size_t>(s.raw_size)))
      fail(origin, "section '" + name + "' has a stored size " + std::to_string(s.stored_size) +
                       " too large for its raw size (file corrupted); " + kRegenerate);
    total += s.stored_size;
    order.push_back(&s);
  }
  if (size < total)
    fail(origin, "truncated (expected " + std::to_string(total) + " bytes" + has + cut);
  if (size > total)
    fail(origin, std::to_string(size - total) + " unexpected bytes after the last section "
                 "(expected " + std::to_string(total) + " bytes" + has + "; " + kRegenerate);
  size_t offset = header_end;
  for (InSection* s : order) {
    s->offset = offset;
    offset += static_cast<size_t>(s->stored_size);
    if (fnv1a64(bytes.data() + s->offset, static_cast<size_t>(s->stored_size)) != s->stored_sum)
      fail(origin, std::string("section '") + s->kind->name +
                       "' checksum mismatch (file corrupted); " + kRegenerate);
  }
  for (size_t k = 0; k < kSectionKinds; ++k)
    if (kSections[k].required && !found[k].kind)
      fail(origin, std::string("missing required section '") + kSections[k].name + "'; " +
                       kRegenerate);

  // Meta and spec first: the spec fixes the sizes of the large sections, which are
  // checked before those are decompressed.
  // found[] is indexed like kSections: meta, spec, values, policy, admissible, log.
  Artifact a;
  const uint64_t meta_hash = parse_meta(decompress(bytes, found[0], origin), a, origin);
  {
    const std::vector<uint8_t> raw = decompress(bytes, found[1], origin);
    a.spec_toml.assign(raw.begin(), raw.end());
  }
  try {
    a.spec = parse_spec(a.spec_toml, origin + " (embedded spec)");
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    fail(origin, std::string("the embedded spec does not parse: ") + e.what() + "; " +
                     kRegenerate);
  }
  // The hash is that of the stored text (spec_hash = FNV-1a of to_toml at write time),
  // not of today's canonical form: an artifact stays readable when a later tern adds
  // a spec key (with a default) and so prints the canonical TOML differently.
  a.spec_hash = fnv1a64(reinterpret_cast<const uint8_t*>(a.spec_toml.data()), a.spec_toml.size());
  if (a.spec_hash != meta_hash)
    fail(origin, "spec hash in meta (" + hex64(meta_hash) + ") does not match the embedded "
                 "spec (" + hex64(a.spec_hash) + "; file corrupted or edited); " + kRegenerate);
  const uint64_t n = grid_nodes(a.spec);
  if (n == 0)
    fail(origin, "the embedded spec's grid is empty or larger than 2^32 nodes; " +
                     std::string(kRegenerate));

  auto check_entries = [&](const InSection& s, uint64_t entry_size) {
    if (s.raw_size != n * entry_size)
      fail(origin, std::string("section '") + s.kind->name + "' holds " +
                       std::to_string(s.raw_size / entry_size) + " entries (" +
                       std::to_string(s.raw_size) + " bytes) but the spec's grid has " +
                       std::to_string(n) + " nodes; " + kRegenerate);
  };

  const InSection& vs = found[2];
  check_entries(vs, 4);
  {
    const std::vector<uint8_t> raw = decompress(bytes, vs, origin);
    a.values.resize(static_cast<size_t>(n));
    for (size_t i = 0; i < a.values.size(); ++i) {
      a.values[i] = bits_float(get_u32(&raw[4 * i]));
      if (!std::isfinite(a.values[i]))
        fail(origin, "value at node " + std::to_string(i) + " is not finite; " + kRegenerate);
    }
  }
  const InSection& ps = found[3];
  check_entries(ps, 1);
  {
    const std::vector<uint8_t> raw = decompress(bytes, ps, origin);
    a.policy.resize(static_cast<size_t>(n));
    for (size_t i = 0; i < a.policy.size(); ++i) {
      const int8_t p = static_cast<int8_t>(raw[i]);
      if (p < -1 || p > 1)
        fail(origin, "policy entry at node " + std::to_string(i) + " is " + std::to_string(p) +
                         ", not -1, 0 or +1; " + kRegenerate);
      a.policy[i] = p;
    }
  }
  if (found[4].kind) {
    check_entries(found[4], 1);
    a.admissible = decompress(bytes, found[4], origin);
    for (size_t i = 0; i < a.admissible.size(); ++i)
      if (a.admissible[i] > (kAdmitNeg | kAdmitZero | kAdmitPos))
        fail(origin, "admissible bits at node " + std::to_string(i) + " are " +
                         std::to_string(a.admissible[i]) + ", beyond the three actions; " +
                         kRegenerate);
    // An empty admissible section is never written (absent means "none").
    if (a.admissible.empty())
      fail(origin, "admissible section is present but empty; " + std::string(kRegenerate));
  }
  const InSection& ls = found[5];
  if (ls.raw_size % kSweepRecordSize != 0)
    fail(origin, "log section size " + std::to_string(ls.raw_size) +
                     " is not a whole number of 12-byte sweep records; " + kRegenerate);
  {
    const std::vector<uint8_t> raw = decompress(bytes, ls, origin);
    a.log.resize(raw.size() / kSweepRecordSize);
    for (size_t i = 0; i < a.log.size(); ++i) {
      const uint8_t* r = &raw[kSweepRecordSize * i];
      a.log[i].sweep = get_u32(r);
      a.log[i].max_delta = bits_float(get_u32(r + 4));
      a.log[i].changed = get_u32(r + 8);
    }
  }
  return a;
}

Artifact make_artifact(const ProblemSpec& spec, SolveResult&& result) {
  Artifact a;
  a.generator_version = TERN_VERSION;
  a.spec = spec;
  a.spec_toml = to_toml(spec);
  a.spec_hash = spec_hash(spec);
  a.sweeps = result.sweeps;
  a.converged = result.converged;
  a.values = std::move(result.values);
  a.policy = std::move(result.policy);
  a.admissible = std::move(result.admissible);
  a.log = std::move(result.log);
  return a;
}

void write_artifact(const Artifact& a, const std::string& path) {
  const std::vector<uint8_t> bytes = serialize_artifact(a);
  write_file_atomic(path, bytes.data(), bytes.size());
}

Artifact read_artifact(const std::string& path) {
  // Open/read failures are I/O errors (std::runtime_error), not ArtifactError:
  // the file may be fine, it just could not be read.
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot read " + path + ": " + std::strerror(errno));
  std::vector<uint8_t> bytes;
  uint8_t buf[1 << 16];
  for (;;) {
    const size_t got = std::fread(buf, 1, sizeof buf, f);
    bytes.insert(bytes.end(), buf, buf + got);
    if (bytes.size() > kMaxFileSize) {
      std::fclose(f);
      throw ArtifactError(path + ": larger than " + std::to_string(kMaxFileSize >> 30) +
                          " GiB, not a plausible tern artifact");
    }
    if (got < sizeof buf) break;
  }
  if (std::ferror(f)) {
    const int err = errno;
    std::fclose(f);
    throw std::runtime_error("cannot read " + path + ": " + std::strerror(err));
  }
  std::fclose(f);
  return parse_artifact(bytes, path);
}

void write_file_atomic(const std::string& path, const void* data, size_t size) {
  const std::string tmp = path + ".tmp." + std::to_string(static_cast<long>(::getpid()));
  auto failed = [&](int err, std::FILE* f) {
    if (f) std::fclose(f);
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write " + path + ": " + std::strerror(err));
  };
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) failed(errno, nullptr);
  if (size > 0 && std::fwrite(data, 1, size, f) != size) failed(errno, f);
  if (std::fflush(f) != 0) failed(errno, f);
  if (::fsync(::fileno(f)) != 0) failed(errno, f);
  if (std::fclose(f) != 0) failed(errno, nullptr);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) failed(errno, nullptr);
  // Make the rename itself durable; best effort, the data is already safe.
  const size_t slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_npy(const std::string& path, const std::vector<float>& data,
               const std::vector<uint32_t>& shape) {
  uint64_t n = 1;
  std::string dims;
  for (uint32_t d : shape) {
    n *= d;
    if (n > (uint64_t{1} << 40)) throw std::invalid_argument("write_npy: shape too large");
    dims += std::to_string(d) + ", ";
  }
  if (n != data.size())
    throw std::invalid_argument("write_npy: shape holds " + std::to_string(n) +
                                " elements, data has " + std::to_string(data.size()));
  // Python tuple syntax: "()", "(5,)", "(18, 72)".
  if (shape.size() == 1) dims.pop_back();                   // "5,"
  else if (shape.size() > 1) dims.resize(dims.size() - 2);  // "18, 72"
  std::string header =
      "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  // npy v1.0: magic(6) + version(2) + u16 header length, then the header padded with
  // spaces and ended by '\n' so that the data starts on a multiple of 64 bytes.
  const size_t prefix = 10;
  size_t total = prefix + header.size() + 1;
  total = (total + 63) / 64 * 64;
  header.append(total - prefix - header.size() - 1, ' ');
  header.push_back('\n');
  if (header.size() > 0xffff) throw std::invalid_argument("write_npy: header too long");

  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  out.push_back(static_cast<uint8_t>(header.size() & 0xff));
  out.push_back(static_cast<uint8_t>(header.size() >> 8));
  out.insert(out.end(), header.begin(), header.end());
  out.reserve(out.size() + data.size() * 4);
  for (float v : data) put_u32(out, float_bits(v));
  write_file_atomic(path, out.data(), out.size());
}

}  // namespace tern::gen
