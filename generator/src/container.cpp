// The container of artifacts and checkpoints: writer, verifying reader, section payloads.
//
// File layout (all integers little-endian, written byte by byte):
//
//   offset  size  field
//   0       8     magic, one per kind of file (ContainerFormat::magic)
//   8       4     u32 format version (ContainerFormat::version)
//   12      4     u32 section count n (1..kMaxSections)
//   16      56*n  section table, one entry per section:
//                   16  name, ASCII, zero-padded ("meta", "values", ...)
//                    4  u32 dtype code (Dtype)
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

#include "tern/gen/container.hpp"
#include "tern/gen/text.hpp"
#include "tern/checksum.hpp"

#include <zstd.h>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>

namespace tern::gen {
namespace {

constexpr size_t kPreambleSize = 16;  // magic, version, section count
constexpr size_t kNameSize = 16;
constexpr size_t kEntrySize = 56;
constexpr uint32_t kMaxSections = 16;
constexpr uint64_t kMaxFileSize = uint64_t{64} << 30;  // refuse to slurp anything larger

std::string code(Dtype d) { return std::to_string(static_cast<uint32_t>(d)); }

}  // namespace

// ---------------------------------------------------------------------------
// Writing

std::vector<uint8_t> write_container(const ContainerFormat& format,
                                     const std::vector<SectionData>& sections) {
  if (sections.empty() || sections.size() > kMaxSections)
    throw std::invalid_argument("write_container: " + std::to_string(sections.size()) +
                                " sections, not 1.." + std::to_string(kMaxSections));
  for (const SectionData& s : sections)
    if (s.kind >= format.section_count)
      throw std::invalid_argument("write_container: no section kind " + std::to_string(s.kind));
  // Each section is its own single-threaded zstd frame, so compressing them side by side
  // gives the same bytes as one after the other; the largest go first, and the checksums
  // of the raw bytes after them, so that the large ones' (0.13 s for the acrobot's values)
  // run beside the compression of the largest rather than after it.
  const size_t count = sections.size();
  std::vector<size_t> order(count);
  for (size_t i = 0; i < count; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return sections[a].size() > sections[b].size(); });
  // Compression bounds exceed the frames: left unwritten, their tails are never faulted in.
  std::vector<std::unique_ptr<uint8_t[]>> stored(count);
  std::vector<size_t> stored_size(count, 0);
  std::vector<uint64_t> stored_hash(count), raw_hash(count);
  std::vector<std::string> failure(count);
  const int64_t jobs = static_cast<int64_t>(2 * count);
#pragma omp parallel for schedule(dynamic, 1)
  for (int64_t job = 0; job < jobs; ++job) {
    const size_t i = order[static_cast<size_t>(job) % count];
    const SectionData& s = sections[i];
    if (static_cast<size_t>(job) >= count) {
      raw_hash[i] = fnv1a64(s.data(), s.size());
      continue;
    }
    const size_t bound = ZSTD_compressBound(s.size());
    stored[i].reset(new uint8_t[bound]);
    const int level = format.sections[s.kind].zstd_level ? format.sections[s.kind].zstd_level : format.zstd_level;
    const size_t n = ZSTD_compress(stored[i].get(), bound, s.data(), s.size(), level);
    if (ZSTD_isError(n)) {
      failure[i] = std::string("cannot compress ") + format.noun + " section '" + format.sections[s.kind].name +
                   "': " + ZSTD_getErrorName(n);
      continue;
    }
    stored_size[i] = n;
    stored_hash[i] = fnv1a64(stored[i].get(), n);
  }
  for (const std::string& f : failure)
    if (!f.empty()) throw std::runtime_error(f);

  size_t total = kPreambleSize + kEntrySize * count + 8;
  for (const size_t z : stored_size) total += z;
  std::vector<uint8_t> out;
  out.reserve(total);
  out.assign(format.magic, format.magic + sizeof format.magic);
  put_u32(out, format.version);
  put_u32(out, static_cast<uint32_t>(sections.size()));
  for (size_t i = 0; i < sections.size(); ++i) {
    const SectionKind& kind = format.sections[sections[i].kind];
    const size_t len = std::strlen(kind.name);
    for (size_t c = 0; c < kNameSize; ++c)
      out.push_back(c < len ? static_cast<uint8_t>(kind.name[c]) : 0);
    put_u32(out, static_cast<uint32_t>(kind.dtype));
    put_u32(out, 0);
    put_u64(out, sections[i].size());
    put_u64(out, stored_size[i]);
    put_u64(out, stored_hash[i]);
    put_u64(out, raw_hash[i]);
  }
  put_u64(out, fnv1a64(out.data(), out.size()));
  for (size_t i = 0; i < count; ++i) out.insert(out.end(), stored[i].get(), stored[i].get() + stored_size[i]);
  return out;
}

// ---------------------------------------------------------------------------
// Reading

void ContainerReader::fail(Flaw flaw, const std::string& detail) const {
  throw ArtifactError(format_.explain(origin_, flaw, detail));
}

void ContainerReader::fail(const std::string& detail) const { fail(Flaw::kCorrupt, detail); }

ContainerReader::ContainerReader(const ContainerFormat& format, const std::vector<uint8_t>& bytes,
                                 std::string origin)
    : format_(format), bytes_(bytes), origin_(std::move(origin)), entries_(format.section_count) {
  const uint64_t size = bytes.size();
  const std::string has = ", file has " + std::to_string(size) + ")";

  // Magic: a short file that starts like this kind of file is truncated, else it is not one.
  const size_t magic_len = size < sizeof format.magic ? static_cast<size_t>(size) : sizeof format.magic;
  if (size == 0 || std::memcmp(bytes.data(), format.magic, magic_len) != 0)
    fail(Flaw::kForeign, "bad magic bytes");
  if (size < kPreambleSize)
    fail(Flaw::kTruncated, "truncated (expected at least " + std::to_string(kPreambleSize) + " bytes" + has);
  const uint32_t version = get_u32(&bytes[8]);
  if (version != format.version)
    fail(Flaw::kVersion, "unsupported " + std::string(format.noun) + " format version " +
                             std::to_string(version) + " (this tern reads version " +
                             std::to_string(format.version) + ")");
  const uint32_t count = get_u32(&bytes[12]);
  if (count < 1 || count > kMaxSections)
    fail("implausible section count " + std::to_string(count) + " (at most " +
         std::to_string(kMaxSections) + "; file corrupted)");
  const size_t table_end = kPreambleSize + kEntrySize * count;
  const size_t header_end = table_end + 8;
  if (size < header_end)
    fail(Flaw::kTruncated, "truncated (expected at least " + std::to_string(header_end) + " bytes" + has);
  if (fnv1a64(bytes.data(), table_end) != get_u64(&bytes[table_end]))
    fail("header checksum mismatch (file corrupted)");

  // The section table. Sizes are bounded here, so the sum below cannot overflow.
  std::vector<size_t> order;
  uint64_t total = header_end;
  for (uint32_t i = 0; i < count; ++i) {
    const uint8_t* e = &bytes[kPreambleSize + kEntrySize * i];
    size_t len = 0;
    while (len < kNameSize && e[len] != 0) ++len;
    const std::string name(reinterpret_cast<const char*>(e), len);
    bool padded = len > 0 && printable_ascii(name);
    for (size_t c = len; c < kNameSize; ++c) padded = padded && e[c] == 0;
    if (!padded) fail("section " + std::to_string(i) + " has a malformed name");
    size_t k = 0;
    while (k < format.section_count && name != format.sections[k].name) ++k;
    if (k == format.section_count) fail("unknown section '" + name + "' (written by a newer tern?)");
    Entry& s = entries_[k];
    if (s.present) fail("section '" + name + "' appears twice (file corrupted)");
    s.present = true;
    const Dtype want = format.sections[k].dtype;
    const uint32_t dtype = get_u32(e + 16);
    if (dtype != static_cast<uint32_t>(want))
      fail("section '" + name + "' has dtype " + std::to_string(dtype) + ", expected " + code(want));
    if (get_u32(e + 20) != 0) fail("section '" + name + "' has a non-zero reserved field");
    s.raw_size = get_u64(e + 24);
    s.stored_size = get_u64(e + 32);
    s.stored_sum = get_u64(e + 40);
    s.raw_sum = get_u64(e + 48);
    const uint64_t limit = want == Dtype::kText ? kMaxTextSection : kMaxSection;
    if (s.raw_size > limit)
      fail("section '" + name + "' claims " + std::to_string(s.raw_size) +
           " bytes, more than the limit of " + std::to_string(limit) + " (file corrupted)");
    // zstd never expands by more than a small margin over the raw size.
    if (s.stored_size > ZSTD_compressBound(static_cast<size_t>(s.raw_size)))
      fail("section '" + name + "' has a stored size " + std::to_string(s.stored_size) +
           " too large for its raw size (file corrupted)");
    total += s.stored_size;
    order.push_back(k);
  }
  if (size < total)
    fail(Flaw::kTruncated, "truncated (expected " + std::to_string(total) + " bytes" + has);
  if (size > total)
    fail(std::to_string(size - total) + " unexpected bytes after the last section (expected " +
         std::to_string(total) + " bytes" + has);
  size_t offset = header_end;
  for (size_t k : order) {
    Entry& s = entries_[k];
    s.offset = offset;
    offset += static_cast<size_t>(s.stored_size);
    if (fnv1a64(bytes.data() + s.offset, static_cast<size_t>(s.stored_size)) != s.stored_sum)
      fail(std::string("section '") + format.sections[k].name + "' checksum mismatch (file corrupted)");
  }
  for (size_t k = 0; k < format.section_count; ++k)
    if (format.sections[k].required && !entries_[k].present)
      fail(std::string("missing required section '") + format.sections[k].name + "'");
}

std::vector<uint8_t> ContainerReader::decompress(size_t kind) const {
  const Entry& s = entries_[kind];
  const std::string where = std::string("section '") + format_.sections[kind].name + "': ";
  const uint8_t* src = bytes_.data() + s.offset;
  const size_t n = static_cast<size_t>(s.stored_size);
  const unsigned long long content = ZSTD_getFrameContentSize(src, n);
  if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN)
    fail(where + "not a zstd frame with a known size (file corrupted)");
  if (content != s.raw_size)
    fail(where + "zstd frame holds " + std::to_string(content) + " bytes, the table says " +
         std::to_string(s.raw_size) + " (file corrupted)");
  const size_t frame = ZSTD_findFrameCompressedSize(src, n);
  if (ZSTD_isError(frame) || frame != n)
    fail(where + "payload is not exactly one zstd frame (file corrupted)");
  std::vector<uint8_t> raw(static_cast<size_t>(s.raw_size));
  const size_t got = ZSTD_decompress(raw.data(), raw.size(), src, n);
  if (ZSTD_isError(got))
    fail(where + "zstd error: " + ZSTD_getErrorName(got) + " (file corrupted)");
  if (got != raw.size())
    fail(where + "decompressed to " + std::to_string(got) + " bytes, expected " +
         std::to_string(raw.size()) + " (file corrupted)");
  if (fnv1a64(raw.data(), raw.size()) != s.raw_sum)
    fail(where + "checksum mismatch in the decompressed data (file corrupted)");
  return raw;
}

std::vector<uint8_t> read_container_file(const ContainerFormat& format, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot read " + path + ": " + std::strerror(errno));
  std::vector<uint8_t> bytes;
  uint8_t buf[1 << 16];
  for (;;) {
    const size_t got = std::fread(buf, 1, sizeof buf, f);
    bytes.insert(bytes.end(), buf, buf + got);
    if (bytes.size() > kMaxFileSize) {
      std::fclose(f);
      throw ArtifactError(format.explain(
          path, Flaw::kTooLarge, "larger than " + std::to_string(kMaxFileSize >> 30) + " GiB"));
    }
    if (got < sizeof buf) break;
  }
  if (std::ferror(f)) {
    const int err = errno;
    std::fclose(f);
    throw std::runtime_error("cannot read " + path + ": " + std::strerror(err));
  }
  std::fclose(f);
  return bytes;
}

// ---------------------------------------------------------------------------
// Section payloads

std::vector<uint8_t> f32_bytes(const std::vector<float>& v) {
  std::vector<uint8_t> raw(v.size() * 4);  // value arrays run to millions: no push_back
  for (size_t i = 0; i < v.size(); ++i) {
    const uint32_t u = float_bits(v[i]);
    for (int b = 0; b < 4; ++b) raw[4 * i + b] = static_cast<uint8_t>(u >> (8 * b));
  }
  return raw;
}

std::vector<float> f32_values(const std::vector<uint8_t>& raw) {
  std::vector<float> v(raw.size() / 4);
  for (size_t i = 0; i < v.size(); ++i) v[i] = bits_float(get_u32(&raw[4 * i]));
  return v;
}

SectionData f32_section(size_t kind, const std::vector<float>& v) {
  // The acrobot's 121 MB of values: copying them took 0.29 s, mostly the copy's page faults.
  if constexpr (std::numeric_limits<float>::is_iec559 && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__)
    return SectionData{kind, {}, reinterpret_cast<const uint8_t*>(v.data()), v.size() * sizeof(float)};
  else
    return SectionData{kind, f32_bytes(v)};
}

SectionData byte_section(size_t kind, const std::vector<int8_t>& v) {
  return SectionData{kind, {}, reinterpret_cast<const uint8_t*>(v.data()), v.size()};
}

SectionData byte_section(size_t kind, const std::vector<uint8_t>& v) { return SectionData{kind, {}, v.data(), v.size()}; }

std::vector<uint8_t> sweep_record_bytes(const std::vector<SweepRecord>& log) {
  std::vector<uint8_t> raw;
  raw.reserve(log.size() * kSweepRecordSize);
  for (const SweepRecord& r : log) {
    put_u32(raw, r.sweep);
    put_u32(raw, float_bits(r.max_delta));
    put_u32(raw, r.changed);
  }
  return raw;
}

std::vector<SweepRecord> sweep_records(const std::vector<uint8_t>& raw) {
  std::vector<SweepRecord> log(raw.size() / kSweepRecordSize);
  for (size_t i = 0; i < log.size(); ++i) {
    const uint8_t* r = &raw[kSweepRecordSize * i];
    log[i].sweep = get_u32(r);
    log[i].max_delta = bits_float(get_u32(r + 4));
    log[i].changed = get_u32(r + 8);
  }
  return log;
}

void read_meta_text(const ContainerReader& reader, const std::vector<uint8_t>& raw,
                    const std::vector<const char*>& keys,
                    const std::function<bool(size_t, std::string_view)>& accept) {
  const std::string_view text(reinterpret_cast<const char*>(raw.data()), raw.size());
  std::vector<bool> seen(keys.size(), false);
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos)
      reader.fail("meta section: last line has no newline (file corrupted)");
    const std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    const size_t eq = line.find('=');
    if (eq == std::string_view::npos || !printable_ascii(line))
      reader.fail("meta section: malformed line (file corrupted)");
    const std::string_view key = line.substr(0, eq), value = line.substr(eq + 1);
    size_t k = 0;
    while (k < keys.size() && key != keys[k]) ++k;
    if (k == keys.size()) reader.fail("meta section: unknown key '" + std::string(key) + "'");
    if (seen[k]) reader.fail("meta section: key '" + std::string(key) + "' appears twice");
    seen[k] = true;
    if (!accept(k, value))
      reader.fail("meta section: bad value '" + std::string(value) + "' for " + std::string(key));
  }
  for (size_t k = 0; k < keys.size(); ++k)
    if (!seen[k]) reader.fail(std::string("meta section: missing key '") + keys[k] + "'");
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

}  // namespace tern::gen
