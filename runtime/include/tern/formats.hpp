// tern runtime: the compressed table encodings beyond packed2, and their decoders.
//
// tern/policy.hpp dispatches on PolicyView::encoding to the decoders here. Each
// decoder is allocation-free, reads only inside [table, table + table_bytes) and
// runs in bounded time (no loop over the data: base3 reads one byte; blocks walks
// at most kBlocksMaxLevels = 16 levels, each one entry read, plus for a tagged level
// a 5-step binary search and a second read), whatever the table holds: a corrupt
// table gives the reserved code (action 0, Status::reserved_code), never undefined
// behaviour. check_view() also validates a blocks table's header and class tables.
//
//   base3   5 actions per byte (lossless, 1.6 bits per node).
//   blocks  a multi-level block dictionary: a 2^k-ary tree over the 4-D grid whose
//           identical subtrees are stored once (a DAG), uniform subtrees cut off.
// docs/COMPRESSION.md explains the formats and the encoder's choices.
//
// Freestanding C++17: only <stdint.h>/<stddef.h>; no heap, no exceptions, no libm.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace tern::fmt {

// Codes shared by every encoding (the packed2 codes of tern/policy.hpp):
// 0 = action 0, 1 = +1, 2 = -1, 3 = reserved / corrupt.
inline constexpr uint32_t kCodeBad = 3u;

// ---------------------------------------------------------------------------------
// base3: node i is base-3 digit i % 5 (least significant first) of byte i / 5; a
// digit is a code 0, 1 or 2. Bytes 243..255 are not valid (reserved code).
// ---------------------------------------------------------------------------------
inline constexpr uint64_t base3_bytes(uint64_t nodes) { return (nodes + 4u) / 5u; }

// floor(b / 3^k) = (b * kBase3Mul[k]) >> 16 for every b < 243 (checked below).
inline constexpr uint32_t kBase3Mul[5] = {65536u, 21846u, 7282u, 2428u, 810u};

inline constexpr uint32_t base3_code(const uint8_t* table, uint32_t node) {
  const uint32_t b = table[node / 5u];
  if (b >= 243u) return kCodeBad;
  return ((b * kBase3Mul[node % 5u]) >> 16) % 3u;
}

namespace detail {
inline constexpr bool base3_mul_exact() {
  uint32_t p = 1;
  for (uint32_t k = 0; k < 5; ++k, p *= 3u)
    for (uint32_t b = 0; b < 243u; ++b)
      if (((b * kBase3Mul[k]) >> 16) != b / p) return false;
  return true;
}
static_assert(base3_mul_exact(), "base3 multiply-shift digits are not exact");
}  // namespace detail

// ---------------------------------------------------------------------------------
// blocks: levels 0 .. N-1 (N <= kBlocksMaxLevels). Every coordinate i_d of a node
// has B_d bits (2^B_d >= count_d); level l takes the next s_{l,d} bits of each axis
// from the top (sum over levels of s_{l,d} = B_d). A level-l record has E = 2^F_l
// entries, F_l = sum_d s_{l,d}, indexed by the level's digits concatenated (axis 0
// highest). Level 0 holds one record (the root). An entry says: the whole sub-box
// takes code 0, 1 or 2 (uniform), or it is record k of the next level. The last
// level's entries are 2-bit codes. An inner level stores its records in one of two
// kinds:
//   plain   every entry `width` bits: 0, 1, 2 = a code, 3 + k = record k;
//   tagged  (E <= 16) a record is E 2-bit tags (0, 1, 2 = a code, 3 = a record),
//           then one `width`-bit record number per tag 3, in entry order. Records
//           are grouped by their count c of tag-3 entries (class c, c = 0..E), class
//           by class, so that record r is found from the classes' first records.
//
// Layout (little-endian; entries and tags packed LSB first, each level's array
// starting on a byte):
//   0  'T' 'B' version(2) N dims flags(0)
//   6  u16: B_d, one nibble per axis (axis d at bits 4d)
//   8  u16: bytes of the level descriptors that follow
//  10  N level descriptors, level 0 first: u16 s_{l,d} nibbles, u8 width, u8 kind
//      (0 plain, 1 tagged), u24 records; tagged: then u32 the level's array bytes,
//      and for each class c = 0..E: u24 its first record, u32 its first bit
//      (records nondecreasing from 0, bits = the sizes of the classes before it)
//   then the levels' arrays, level 0 first.
// ---------------------------------------------------------------------------------
inline constexpr uint32_t kBlocksMaxLevels = 16u;
inline constexpr uint32_t kBlocksHeader = 10u, kBlocksLevelBytes = 7u;
inline constexpr uint32_t kBlocksTaggedBytes = 4u, kBlocksClassBytes = 7u;  // tagged extras: u32, then per class
inline constexpr uint32_t kBlocksMaxFanoutBits = 24u, kBlocksMaxTaggedFanoutBits = 4u;
inline constexpr uint32_t kBlocksMaxAxisBits = 15u;
inline constexpr uint8_t kBlocksMagic0 = 0x54u, kBlocksMagic1 = 0x42u, kBlocksVersion = 2u;
inline constexpr uint8_t kBlocksPlain = 0u, kBlocksTagged = 1u;
// The smallest table: the header and one level.
inline constexpr uint64_t kBlocksMinBytes = kBlocksHeader + kBlocksLevelBytes;

namespace detail {

inline constexpr uint32_t rd16(const uint8_t* p) { return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8); }
inline constexpr uint32_t rd24(const uint8_t* p) { return rd16(p) | (static_cast<uint32_t>(p[2]) << 16); }

inline constexpr uint32_t rd32(const uint8_t* p) { return rd16(p) | (rd16(p + 2) << 16); }

// `width` (1..32) bits at bit offset `bit` of the array starting at byte `base`;
// *bad when that reaches past `bytes`. Away from the end, one 8-byte window (which
// compilers turn into a single load where unaligned loads are cheap).
inline constexpr uint32_t read_bits(const uint8_t* t, uint64_t bytes, uint64_t base, uint64_t bit, uint32_t width,
                                    bool* bad) {
  const uint64_t at = base + (bit >> 3);
  const uint32_t shift = static_cast<uint32_t>(bit & 7u);
  const uint64_t mask = (uint64_t{1} << width) - 1u;
  if (at + 8u <= bytes) {
    const uint8_t* p = t + at;
    const uint64_t v = static_cast<uint64_t>(p[0]) | (static_cast<uint64_t>(p[1]) << 8) |
                       (static_cast<uint64_t>(p[2]) << 16) | (static_cast<uint64_t>(p[3]) << 24) |
                       (static_cast<uint64_t>(p[4]) << 32) | (static_cast<uint64_t>(p[5]) << 40) |
                       (static_cast<uint64_t>(p[6]) << 48) | (static_cast<uint64_t>(p[7]) << 56);
    return static_cast<uint32_t>((v >> shift) & mask);
  }
  const uint32_t need = (shift + width + 7u) >> 3;  // at most 5
  if (at + need > bytes) {
    *bad = true;
    return 0u;
  }
  uint64_t v = 0;
  for (uint32_t k = 0; k < need; ++k) v |= static_cast<uint64_t>(t[at + k]) << (8u * k);
  return static_cast<uint32_t>((v >> shift) & mask);
}

inline constexpr uint64_t level_bytes(uint32_t records, uint32_t fanout_bits, uint32_t width) {
  return ((static_cast<uint64_t>(records) << fanout_bits) * width + 7u) >> 3;
}

inline constexpr uint32_t popcount32(uint32_t x) {
  x = x - ((x >> 1) & 0x55555555u);
  x = (x & 0x33333333u) + ((x >> 2) & 0x33333333u);
  x = (x + (x >> 4)) & 0x0F0F0F0Fu;
  return (x * 0x01010101u) >> 24;
}

// One level descriptor, read and checked against what any lookup needs.
struct Level {
  uint32_t shifts, width, kind, records, fanout_bits, entries;
  uint32_t desc_bytes;  // this descriptor's size
  bool ok;
};

inline constexpr Level read_level(const uint8_t* t, uint64_t bytes, uint64_t at) {
  Level v{0u, 0u, 0u, 0u, 0u, 0u, kBlocksLevelBytes, false};
  if (at + kBlocksLevelBytes > bytes) return v;
  v.shifts = rd16(t + at);
  v.width = t[at + 2];
  v.kind = t[at + 3];
  v.records = rd24(t + at + 4);
  for (uint32_t a = 0; a < 4u; ++a) v.fanout_bits += (v.shifts >> (4u * a)) & 15u;
  if (v.fanout_bits > kBlocksMaxFanoutBits || v.records < 1u || v.width < 1u || v.width > 32u) return v;
  v.entries = 1u << v.fanout_bits;
  if (v.kind == kBlocksTagged) {
    if (v.fanout_bits > kBlocksMaxTaggedFanoutBits) return v;
    v.desc_bytes = kBlocksLevelBytes + kBlocksTaggedBytes + kBlocksClassBytes * (v.entries + 1u);
    if (at + v.desc_bytes > bytes) return v;
  } else if (v.kind != kBlocksPlain || v.width < 2u) {
    return v;
  }
  v.ok = true;
  return v;
}

// A tagged level: where record r starts (bits from the level's start) and how many
// tag-3 entries it has (its class). Bounded: a binary search of at most 5 steps.
struct TaggedRecord {
  uint64_t bit;
  uint32_t refs;
};

inline constexpr TaggedRecord tagged_record(const uint8_t* t, uint64_t desc, const Level& v, uint32_t r) {
  const uint8_t* cls = t + desc + kBlocksLevelBytes + kBlocksTaggedBytes;
  // The last class whose first record is <= r: a binary search over classes 0..E
  // (E + 1 <= 17 of them, so at most 5 steps).
  uint32_t lo = 0, hi = v.entries + 1u;  // class lo starts at or before r; classes >= hi after
  while (hi - lo > 1u) {
    const uint32_t mid = (lo + hi) >> 1;
    if (rd24(cls + kBlocksClassBytes * mid) <= r) lo = mid;
    else hi = mid;
  }
  const uint32_t c = lo;
  const uint32_t first = rd24(cls + kBlocksClassBytes * c);
  const uint64_t size = 2u * v.entries + uint64_t{c} * v.width;
  return TaggedRecord{rd32(cls + kBlocksClassBytes * c + 3u) + uint64_t{r - first} * size, c};
}

// A tagged level's array bytes, or 0 when its class table is inconsistent.
inline constexpr uint64_t tagged_level_bytes(const uint8_t* t, uint64_t desc, const Level& v) {
  const uint8_t* cls = t + desc + kBlocksLevelBytes + kBlocksTaggedBytes;
  uint64_t bit = 0;
  uint32_t first = 0;
  for (uint32_t c = 0; c <= v.entries; ++c) {
    const uint32_t start = rd24(cls + kBlocksClassBytes * c), at = rd32(cls + kBlocksClassBytes * c + 3u);
    if (start < first || start > v.records || (c == 0u && start != 0u)) return 0u;
    const uint64_t prev_size = c == 0u ? 0u : 2u * v.entries + uint64_t{c - 1u} * v.width;
    bit += uint64_t{start - first} * prev_size;
    if (at != bit) return 0u;
    first = start;
  }
  bit += uint64_t{v.records - first} * (2u * v.entries + uint64_t{v.entries} * v.width);
  const uint64_t bytes = (bit + 7u) >> 3;
  return bytes == rd32(t + desc + kBlocksLevelBytes) && bytes != 0u ? bytes : 0u;
}

}  // namespace detail

// The full size a blocks table declares, from its header; 0 when the header is not
// a valid blocks header for a grid of `dims` axes of `count` nodes. O(levels x 16):
// used by check_view and the generated headers' static_asserts.
inline constexpr uint64_t blocks_declared_bytes(const uint8_t* t, uint64_t bytes, uint32_t dims, const uint32_t* count) {
  if (t == nullptr || bytes < kBlocksMinBytes) return 0u;
  if (t[0] != kBlocksMagic0 || t[1] != kBlocksMagic1 || t[2] != kBlocksVersion) return 0u;
  const uint32_t n = t[3];
  if (n < 1u || n > kBlocksMaxLevels || t[4] != dims || t[5] != 0u || dims < 1u || dims > 4u) return 0u;
  const uint32_t total = detail::rd16(t + 6);
  const uint64_t data = kBlocksHeader + uint64_t{detail::rd16(t + 8)};
  uint32_t sum[4] = {0u, 0u, 0u, 0u};
  uint64_t desc = kBlocksHeader, size = data;
  for (uint32_t l = 0; l < n; ++l) {
    const detail::Level v = detail::read_level(t, bytes, desc);
    if (!v.ok) return 0u;
    for (uint32_t a = 0; a < 4u; ++a) sum[a] += (v.shifts >> (4u * a)) & 15u;
    if (l == 0u && v.records != 1u) return 0u;
    if (l + 1u == n && (v.width != 2u || v.kind != kBlocksPlain)) return 0u;
    if (v.kind == kBlocksTagged) {
      const uint64_t b = detail::tagged_level_bytes(t, desc, v);
      if (b == 0u) return 0u;
      size += b;
    } else {
      size += detail::level_bytes(v.records, v.fanout_bits, v.width);
    }
    desc += v.desc_bytes;
  }
  if (desc != data) return 0u;
  for (uint32_t a = 0; a < 4u; ++a) {
    const uint32_t b = (total >> (4u * a)) & 15u;
    if (sum[a] != b || b > kBlocksMaxAxisBits) return 0u;
    if (a >= dims ? b != 0u : (count[a] < 1u || ((count[a] - 1u) >> b) != 0u)) return 0u;
  }
  return size;
}

// The code of the node with per-axis indices idx[0..3] (unused axes 0); *levels (if
// given) gets the number of levels read. Bounded: at most kBlocksMaxLevels levels,
// each one entry (plain) or one class scan of <= 17 steps and two reads (tagged);
// every read is checked against `bytes` (a class table that lies gives a corrupt
// code, not an out-of-bounds read: check_view verifies the tables).
namespace detail {
template <bool kCount>
inline constexpr uint32_t blocks_walk(const uint8_t* t, uint64_t bytes, const uint32_t* idx, uint32_t* levels) {
  if (bytes < kBlocksMinBytes) return kCodeBad;
  const uint32_t n = t[3];
  if (n < 1u || n > kBlocksMaxLevels) return kCodeBad;
  const uint32_t total = detail::rd16(t + 6);
  uint32_t rem[4] = {total & 15u, (total >> 4) & 15u, (total >> 8) & 15u, (total >> 12) & 15u};
  uint64_t desc = kBlocksHeader, base = kBlocksHeader + uint64_t{detail::rd16(t + 8)};
  uint32_t record = 0;
  for (uint32_t l = 0; l < n; ++l) {
    if constexpr (kCount) *levels = l + 1u;
    const detail::Level v = detail::read_level(t, bytes, desc);
    if (!v.ok || record >= v.records) return kCodeBad;
    uint32_t digit = 0;
    for (uint32_t a = 0; a < 4u; ++a) {
      const uint32_t s = (v.shifts >> (4u * a)) & 15u;
      if (s == 0u) continue;  // this level does not split axis a
      if (s > rem[a]) return kCodeBad;
      rem[a] -= s;
      digit = (digit << s) | ((idx[a] >> rem[a]) & ((1u << s) - 1u));
    }
    bool bad = false;
    const bool last = l + 1u == n;
    if (v.kind == kBlocksPlain) {
      const uint64_t entry = (static_cast<uint64_t>(record) << v.fanout_bits) | digit;
      const uint32_t e = detail::read_bits(t, bytes, base, entry * v.width, v.width, &bad);
      if (bad) return kCodeBad;
      if (e < 3u) return e;
      if (last) return kCodeBad;  // a 2-bit leaf entry of 3
      record = e - 3u;
      base += detail::level_bytes(v.records, v.fanout_bits, v.width);
    } else {
      if (last) return kCodeBad;
      const detail::TaggedRecord c = detail::tagged_record(t, desc, v, record);
      const uint32_t tags = detail::read_bits(t, bytes, base, c.bit, 2u * v.entries, &bad);
      if (bad) return kCodeBad;
      const uint32_t tag = (tags >> (2u * digit)) & 3u;
      if (tag < 3u) return tag;
      const uint32_t before = tags & ((1u << (2u * digit)) - 1u);  // digit < 16: at most 30 bits
      const uint32_t rank = detail::popcount32(before & (before >> 1) & 0x55555555u);
      if (rank >= c.refs) return kCodeBad;
      record = detail::read_bits(t, bytes, base, c.bit + 2u * v.entries + uint64_t{rank} * v.width, v.width, &bad);
      if (bad) return kCodeBad;
      base += detail::rd32(t + desc + kBlocksLevelBytes);
    }
    desc += v.desc_bytes;
  }
  return kCodeBad;  // unreachable: the last level returns
}
}  // namespace detail

inline constexpr uint32_t blocks_walk(const uint8_t* t, uint64_t bytes, const uint32_t* idx, uint32_t* levels) {
  return detail::blocks_walk<true>(t, bytes, idx, levels);
}

inline constexpr uint32_t blocks_code(const uint8_t* t, uint64_t bytes, const uint32_t* idx) {
  return detail::blocks_walk<false>(t, bytes, idx, nullptr);
}

}  // namespace tern::fmt
