// The binary container of .tern artifacts and of solve checkpoints: an 8-byte magic and
// a version of its own per kind of file, then named, typed sections, each one zstd
// frame under FNV-1a sums. The layout is described in container.cpp. Every integer is
// written byte by byte, little-endian, so a file reads the same on any host.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "tern/gen/solution.hpp"

namespace tern::gen {

// A file that is not a usable artifact or checkpoint: the message says which file, what
// is wrong (truncated, checksum mismatch in section X, version N not supported, ...) and
// what to do.
class ArtifactError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline void put_u32(std::vector<uint8_t>& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
inline void put_u64(std::vector<uint8_t>& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
}
inline uint32_t get_u32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline uint64_t get_u64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline uint32_t float_bits(float f) {
  static_assert(sizeof(float) == 4, "the container stores IEEE-754 binary32");
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}
inline float bits_float(uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

// Section element types, as stored in the section table.
enum class Dtype : uint32_t { kText = 1, kF32 = 2, kI8 = 3, kU8 = 4, kSweepRecords = 5 };

// Largest raw sizes a reader accepts, checked before anything is allocated.
inline constexpr uint64_t kMaxTextSection = uint64_t{1} << 20;  // meta and spec are a few KiB
inline constexpr uint64_t kMaxSection = uint64_t{16} << 30;     // any other section: 16 GiB

struct SectionKind {
  const char* name;  // at most 16 printable ASCII characters
  Dtype dtype;
  bool required;
  int zstd_level = 0;  // 0: the format's
};

// What the reader found wrong, so that each kind of file words its own advice.
enum class Flaw {
  kForeign,    // the magic is not this kind of file's
  kTooLarge,   // larger than any such file can be
  kTruncated,  // shorter than its own header says
  kVersion,    // another version of the format
  kCorrupt,    // anything else
};

struct ContainerFormat {
  uint8_t magic[8];
  uint32_t version;
  const char* noun;  // "artifact": "unsupported artifact format version 2"
  const SectionKind* sections;  // in write order; a reader accepts any order
  size_t section_count;
  int zstd_level;  // ZSTD_compress is single-threaded, so a fixed level is deterministic (a section kind may set its own)
  // The whole message of the ArtifactError for a flaw in the file at origin; detail says
  // what is wrong, e.g. "header checksum mismatch (file corrupted)".
  std::string (*explain)(const std::string& origin, Flaw flaw, const std::string& detail);
};

// A section's raw bytes: its own (raw), or a view of the caller's (view, view_size), which
// must stay alive until write_container returns. A view spares copying a large array
// that is already in the section's byte order (f32_section, byte_section).
struct SectionData {
  size_t kind;  // index into ContainerFormat::sections
  std::vector<uint8_t> raw;
  const uint8_t* view = nullptr;
  size_t view_size = 0;
  const uint8_t* data() const { return view ? view : raw.data(); }
  size_t size() const { return view ? view_size : raw.size(); }
};

// The file's bytes: sections in the order given. Throws std::invalid_argument for a
// section that is not of the format (a caller bug) and std::runtime_error if zstd fails.
std::vector<uint8_t> write_container(const ContainerFormat& format,
                                     const std::vector<SectionData>& sections);

// A verified container whose sections are decompressed on demand.
class ContainerReader {
 public:
  // Checks, in this order, the magic, version, section count, header checksum, section
  // table (names, dtypes, size limits), file length, each payload's checksum and the
  // presence of the required sections. Throws ArtifactError worded by format.explain.
  // bytes must outlive the reader.
  ContainerReader(const ContainerFormat& format, const std::vector<uint8_t>& bytes,
                  std::string origin);

  bool has(size_t kind) const { return entries_[kind].present; }
  uint64_t raw_size(size_t kind) const { return entries_[kind].raw_size; }
  // The raw bytes of a present section, its zstd frame and raw checksum verified.
  std::vector<uint8_t> decompress(size_t kind) const;
  // A content error the caller found; worded as Flaw::kCorrupt.
  [[noreturn]] void fail(const std::string& detail) const;
  const std::string& origin() const { return origin_; }

 private:
  struct Entry {
    bool present = false;
    uint64_t raw_size = 0, stored_size = 0, stored_sum = 0, raw_sum = 0;
    size_t offset = 0;  // of the payload in the file
  };
  [[noreturn]] void fail(Flaw flaw, const std::string& detail) const;

  const ContainerFormat& format_;
  const std::vector<uint8_t>& bytes_;
  std::string origin_;
  std::vector<Entry> entries_;  // indexed like format_.sections
};

// The whole file at path. Throws std::runtime_error ("cannot read <path>: <reason>") when
// it cannot be opened or read, an I/O problem rather than a bad file, and ArtifactError
// (Flaw::kTooLarge) when it is larger than any container this tern writes.
std::vector<uint8_t> read_container_file(const ContainerFormat& format, const std::string& path);

// Writes bytes to path atomically (path.tmp.<pid>, fsync, rename): every file tern writes.
void write_file_atomic(const std::string& path, const void* data, size_t size);

// Section payloads, shared so that a value, a policy or a log reads the same in every file.
constexpr size_t kSweepRecordSize = 12;  // u32 sweep, f32 max_delta, u32 changed
std::vector<uint8_t> f32_bytes(const std::vector<float>& v);
std::vector<float> f32_values(const std::vector<uint8_t>& raw);  // raw.size() % 4 == 0
// f32_bytes(v), and v's bytes, as sections: views of v where its memory already holds those
// bytes (little-endian IEEE floats; bytes always). v must outlive the write_container call.
SectionData f32_section(size_t kind, const std::vector<float>& v);
SectionData byte_section(size_t kind, const std::vector<int8_t>& v);
SectionData byte_section(size_t kind, const std::vector<uint8_t>& v);
std::vector<uint8_t> sweep_record_bytes(const std::vector<SweepRecord>& log);
std::vector<SweepRecord> sweep_records(const std::vector<uint8_t>& raw);  // whole records

// A meta text section: one "key=value\n" line per key, printable ASCII. Calls
// accept(index into keys, value) for each line and fails the reader on a malformed line,
// an unknown or repeated key, a value accept refuses, or a missing key.
void read_meta_text(const ContainerReader& reader, const std::vector<uint8_t>& raw,
                    const std::vector<const char*>& keys,
                    const std::function<bool(size_t, std::string_view)>& accept);

}  // namespace tern::gen
