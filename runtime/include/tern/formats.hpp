// tern runtime: the compressed table encodings beyond packed2, and their decoders.
//
// tern/policy.hpp dispatches on PolicyView::encoding to the decoders here. Each
// decoder is allocation-free, reads only inside [table, table + table_bytes) and
// runs in bounded time (base3 reads one byte; blocks walks at most kBlocksMaxLevels =
// 16 levels, each one entry read, plus for a tagged level a 5-step binary search and a
// second read; runs reads at most one entry per run of the node's row, and never more
// than the row's nodes), whatever the table holds: a corrupt
// table gives the reserved code (action 0, Status::reserved_code), never undefined
// behaviour. check_view() also validates a blocks table's header and class tables.
//
//   base3   5 actions per byte (lossless, 1.6 bits per node).
//   blocks  a multi-level block dictionary: a 2^k-ary tree over the 4-D grid whose
//           identical subtrees are stored once (a DAG), uniform subtrees cut off.
//   runs    each row of the grid along its last axis as runs of one action: a row
//           index, then per row the first code and each later run's start position.
//           A lookup reads the row's runs up to the node (at most the row's run count).
// docs/COMPRESSION.md explains the formats and the encoder's choices.
//
// Freestanding C++17: only <stdint.h>/<stddef.h>; no heap, no exceptions, no libm.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "tern/grid.hpp"  // TERN_ALWAYS_INLINE: the planned walk's levels fold into one function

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

// ---------------------------------------------------------------------------------
// BlocksPlan: a blocks table's level descriptors, parsed. The generator writes it into
// a generated header beside the table (kBlocksPlan, PolicyView::blocks), so that the
// compiled lookup (blocks_code_planned) folds every level's split, width, kind, array
// offset and class table into constants: no descriptor is parsed per lookup, offsets
// are 32-bit, a tagged level's class is found by a compare tree over constants. The
// table itself is unchanged (it stays self-describing); check_view() holds a view's
// plan to it (blocks_plan_matches), and the planned walk checks every read against
// table_bytes, so a plan that disagrees with its table gives wrong or corrupt codes,
// never an out-of-bounds read.
// ---------------------------------------------------------------------------------
inline constexpr uint32_t kBlocksMaxClasses = (1u << kBlocksMaxTaggedFanoutBits) + 1u;  // E + 1 <= 17

struct BlocksLevelPlan {
  uint32_t shifts;   // s_{l,d}, one nibble per axis (as in the descriptor)
  uint32_t width;    // bits per entry (plain) or per record number (tagged)
  uint32_t kind;     // kBlocksPlain or kBlocksTagged
  uint32_t records;  // records of the level
  uint32_t base;     // the level's array: its first byte in the table
  uint32_t bytes;    // and its size
  uint32_t class_first[kBlocksMaxClasses] = {};  // tagged: class c's first record
  uint32_t class_bit[kBlocksMaxClasses] = {};    // tagged: class c's first bit in the array
};

struct BlocksPlan {
  uint32_t levels;     // 1..kBlocksMaxLevels; 0 for a table that is not valid
  uint32_t axis_bits;  // B_d, one nibble per axis
  BlocksLevelPlan level[kBlocksMaxLevels];
};

namespace detail {

inline constexpr uint32_t fanout_bits_of(uint32_t shifts) {
  return (shifts & 15u) + ((shifts >> 4) & 15u) + ((shifts >> 8) & 15u) + ((shifts >> 12) & 15u);
}

// Reads a blocks table's header and descriptors, checks them as blocks_declared_bytes()
// documents, and calls visit(l, plan of level l) for each level (visit returning false
// rejects the table). Returns the declared size, 0 when the table is not valid. O(levels x 17).
template <class Visit>
inline constexpr uint64_t blocks_scan(const uint8_t* t, uint64_t bytes, uint32_t dims, const uint32_t* count,
                                      Visit&& visit) {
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
    BlocksLevelPlan p{v.shifts, v.width, v.kind, v.records, static_cast<uint32_t>(size), 0u};
    uint64_t level = 0;
    if (v.kind == kBlocksTagged) {
      level = detail::tagged_level_bytes(t, desc, v);
      if (level == 0u) return 0u;
      const uint8_t* cls = t + desc + kBlocksLevelBytes + kBlocksTaggedBytes;
      for (uint32_t c = 0; c <= v.entries; ++c) {
        p.class_first[c] = rd24(cls + kBlocksClassBytes * c);
        p.class_bit[c] = rd32(cls + kBlocksClassBytes * c + 3u);
      }
    } else {
      level = detail::level_bytes(v.records, v.fanout_bits, v.width);
    }
    if (size + level > 0xFFFFFFFFu) return 0u;  // a table's offsets are 32-bit (PolicyView::table_bytes)
    p.bytes = static_cast<uint32_t>(level);
    if (!visit(l, p)) return 0u;
    size += level;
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

inline constexpr bool level_plans_equal(const BlocksLevelPlan& a, const BlocksLevelPlan& b) {
  if (a.shifts != b.shifts || a.width != b.width || a.kind != b.kind || a.records != b.records || a.base != b.base ||
      a.bytes != b.bytes)
    return false;
  for (uint32_t c = 0; c < kBlocksMaxClasses; ++c)
    if (a.class_first[c] != b.class_first[c] || a.class_bit[c] != b.class_bit[c]) return false;
  return true;
}

}  // namespace detail

// The full size a blocks table declares, from its header; 0 when the header is not
// a valid blocks header for a grid of `dims` axes of `count` nodes. O(levels x 17):
// used by check_view and the generated headers' static_asserts.
inline constexpr uint64_t blocks_declared_bytes(const uint8_t* t, uint64_t bytes, uint32_t dims, const uint32_t* count) {
  return detail::blocks_scan(t, bytes, dims, count, [](uint32_t, const BlocksLevelPlan&) { return true; });
}

// The plan of a valid blocks table (levels = 0 when blocks_declared_bytes() rejects it).
inline constexpr BlocksPlan blocks_plan(const uint8_t* t, uint64_t bytes, uint32_t dims, const uint32_t* count) {
  BlocksPlan plan{};
  const uint64_t size = detail::blocks_scan(t, bytes, dims, count, [&plan](uint32_t l, const BlocksLevelPlan& p) {
    plan.level[l] = p;
    return true;
  });
  if (size == 0u) return BlocksPlan{};
  plan.levels = t[3];
  plan.axis_bits = detail::rd16(t + 6);
  return plan;
}

// Whether `plan` is exactly the plan of the (valid) table: what check_view() requires of
// a view that carries one. Level by level, without a BlocksPlan on the stack.
inline constexpr bool blocks_plan_matches(const BlocksPlan& plan, const uint8_t* t, uint64_t bytes, uint32_t dims,
                                          const uint32_t* count) {
  if (t == nullptr || bytes < kBlocksMinBytes || plan.levels != t[3] || plan.axis_bits != detail::rd16(t + 6)) return false;
  return detail::blocks_scan(t, bytes, dims, count, [&plan](uint32_t l, const BlocksLevelPlan& p) {
           return detail::level_plans_equal(plan.level[l], p);
         }) != 0u;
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

// ---------------------------------------------------------------------------------
// The planned walk: blocks_code() for a table whose plan P is a compile-time constant
// (a generated header's kBlocksPlan). The same code for every node as blocks_code() on
// the table P was made from; unrolled over the levels, each level's split, width, kind,
// offsets and class table folded in. Per level: the digit (shifts and masks), one entry
// read (plain) or a compare tree over the non-empty classes, the tag read and a
// popcount, and the record read (tagged). Reads are one byte (entries of 1, 2, 4 or 8
// bits) or 32-bit little-endian windows (64-bit where an entry can span more than 32
// bits); plan_walkable() proves each read inside its level's array, so only a window
// that could reach past the table's end is checked (bytes past it read as 0, which only
// reaches bits above the entry). Memory-safe whatever the table's bytes hold: every read
// is inside the kBytes the plan was checked against.
// ---------------------------------------------------------------------------------
namespace detail {

// Whether the planned walk can use P for a table of kBytes bytes: a plan as blocks_plan()
// makes them (levels, splits, widths, kinds, class tables consistent), every level's
// array inside the table and every bit offset inside 32 bits. Then a lookup's reads lie
// inside its level's array by construction (record < records and rank < refs are checked
// at run time), which is what lets planned_bits() skip the bounds checks it can prove.
// Otherwise blocks_code_planned() is the generic walk.
inline constexpr bool plan_walkable(const BlocksPlan& P, uint32_t kBytes) {
  if (P.levels < 1u || P.levels > kBlocksMaxLevels) return false;
  uint32_t sum[4] = {0u, 0u, 0u, 0u};
  for (uint32_t l = 0; l < P.levels; ++l) {
    const BlocksLevelPlan& p = P.level[l];
    const uint32_t fan = fanout_bits_of(p.shifts);
    for (uint32_t a = 0; a < 4u; ++a) sum[a] += (p.shifts >> (4u * a)) & 15u;
    if (fan > kBlocksMaxFanoutBits || p.width < 1u || p.width > 32u || p.records < 1u) return false;
    if (p.kind == kBlocksTagged ? fan > kBlocksMaxTaggedFanoutBits : (p.kind != kBlocksPlain || p.width < 2u)) return false;
    if ((l == 0u && p.records != 1u) || (l + 1u == P.levels && (p.kind != kBlocksPlain || p.width != 2u))) return false;
    if (uint64_t{p.base} + p.bytes > kBytes || uint64_t{p.base} + p.bytes >= (uint64_t{1} << 29)) return false;
    const uint64_t entries = uint64_t{1} << fan;
    uint64_t bits = 0;  // the level's array, in bits, as its records need it
    if (p.kind == kBlocksPlain) {
      bits = uint64_t{p.records} * entries * p.width;
    } else {
      for (uint32_t c = 0; c <= entries; ++c) {
        const uint32_t end = c < entries ? p.class_first[c + 1u] : p.records;
        if ((c == 0u && p.class_first[0] != 0u) || end < p.class_first[c] || end > p.records) return false;
        if (p.class_bit[c] != bits) return false;
        bits += uint64_t{end - p.class_first[c]} * (2u * entries + uint64_t{c} * p.width);
      }
    }
    if (bits > uint64_t{p.bytes} * 8u) return false;
  }
  for (uint32_t a = 0; a < 4u; ++a)
    if (sum[a] != ((P.axis_bits >> (4u * a)) & 15u)) return false;
  return true;
}

// Bits of axis a below level l's digit (what is left for the levels after it).
inline constexpr uint32_t plan_rem(const BlocksPlan& P, uint32_t l, uint32_t a) {
  uint32_t rem = (P.axis_bits >> (4u * a)) & 15u;
  for (uint32_t k = 0; k <= l; ++k) rem -= (P.level[k].shifts >> (4u * a)) & 15u;
  return rem;
}

// Four bytes from `at`, little-endian, unchecked: the caller has proven them inside the
// table. At run time, where unaligned loads are allowed and the target is little-endian
// (Cortex-M3/M4/M7, x86-64, AArch64), a 4-byte copy: one load (GCC 12 does not merge the
// portable form's four byte reads on the M4). Elsewhere (Cortex-M0/M0+) the byte reads.
TERN_ALWAYS_INLINE constexpr uint32_t word_at(const uint8_t* t, uint32_t at) {
#if defined(__GNUC__) && defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__ && \
    (defined(__ARM_FEATURE_UNALIGNED) || defined(__x86_64__) || defined(__i386__) || defined(__aarch64__))
  if (!__builtin_is_constant_evaluated()) {
    uint32_t v = 0;
    __builtin_memcpy(&v, t + at, 4u);
    return v;
  }
#endif
  return static_cast<uint32_t>(t[at]) | (static_cast<uint32_t>(t[at + 1u]) << 8) |
         (static_cast<uint32_t>(t[at + 2u]) << 16) | (static_cast<uint32_t>(t[at + 3u]) << 24);
}

inline constexpr uint32_t window32(const uint8_t* t, uint32_t bytes, uint32_t at) {
  if (at < bytes && bytes - at >= 4u) return word_at(t, at);
  uint32_t v = 0;
  for (uint32_t k = 0; k < 4u; ++k)
    if (uint64_t{at} + k < bytes) v |= static_cast<uint32_t>(t[at + k]) << (8u * k);
  return v;
}

// `W` (1..32) bits at bit `bit` of a level's array, which starts at byte `base` and ends
// at byte kEnd (exclusive) of a kBytes-byte table; the bits lie inside the array. A plain
// level of 1, 2, 4 or 8-bit entries (kAligned) never spans two bytes: one byte read.
// Otherwise a 4-byte window (8 when W + 7 > 32) from the bits' first byte, unchecked when
// it ends inside the table (every level but those at its very end), else checked.
template <uint32_t W, uint32_t kEnd, uint32_t kBytes, bool kAligned>
TERN_ALWAYS_INLINE constexpr uint32_t planned_bits(const uint8_t* t, uint32_t base, uint32_t bit) {
  constexpr uint32_t mask = W >= 32u ? 0xFFFFFFFFu : (1u << W) - 1u;
  constexpr uint32_t window = W + 7u <= 32u ? 4u : 8u;
  const uint32_t at = base + (bit >> 3);
  const uint32_t shift = bit & 7u;
  if constexpr (kAligned && (W == 1u || W == 2u || W == 4u || W == 8u)) {
    return (static_cast<uint32_t>(t[at]) >> shift) & mask;
  } else if constexpr (uint64_t{kEnd} + window - 1u <= kBytes && window == 4u) {
    return (word_at(t, at) >> shift) & mask;
  } else if constexpr (uint64_t{kEnd} + window - 1u <= kBytes) {
    const uint64_t v = word_at(t, at) | (static_cast<uint64_t>(word_at(t, at + 4u)) << 32);
    return static_cast<uint32_t>(v >> shift) & mask;
  } else if constexpr (window == 4u) {
    return (window32(t, kBytes, at) >> shift) & mask;
  } else {
    const uint64_t v = window32(t, kBytes, at) | (static_cast<uint64_t>(window32(t, kBytes, at + 4u)) << 32);
    return static_cast<uint32_t>(v >> shift) & mask;
  }
}

// The level's digit: axis by axis (axis 0 highest), s bits of idx[a] above rem.
template <const BlocksPlan& P, uint32_t L, uint32_t A>
TERN_ALWAYS_INLINE constexpr uint32_t planned_digit(const uint32_t* idx, uint32_t digit) {
  if constexpr (A >= 4u) {
    return digit;
  } else {
    constexpr uint32_t s = (P.level[L].shifts >> (4u * A)) & 15u;
    if constexpr (s == 0u) {
      return planned_digit<P, L, A + 1u>(idx, digit);
    } else {
      constexpr uint32_t rem = plan_rem(P, L, A);
      return planned_digit<P, L, A + 1u>(idx, (digit << s) | ((idx[A] >> rem) & ((1u << s) - 1u)));
    }
  }
}

// A tagged level's non-empty classes, in order: the leaves of the compare tree.
struct ClassList {
  uint32_t n;
  uint32_t c[kBlocksMaxClasses];
};

inline constexpr ClassList nonempty_classes(const BlocksLevelPlan& p) {
  ClassList list{0u, {}};
  const uint32_t classes = (1u << fanout_bits_of(p.shifts)) + 1u;
  for (uint32_t c = 0; c < classes; ++c) {
    const uint32_t end = c + 1u < classes ? p.class_first[c + 1u] : p.records;
    if (p.class_first[c] < end) list.c[list.n++] = c;
  }
  return list;
}

template <const BlocksPlan& P, uint32_t L>
inline constexpr ClassList kPlanClasses = nonempty_classes(P.level[L]);

struct PlannedRecord {
  uint32_t bit;   // the record's first bit in its level's array
  uint32_t refs;  // its class: the number of tag-3 entries
};

// Record r's class, by a compare tree over the first records of the non-empty classes
// [Lo, Hi) (r below the level's record count, checked by the caller).
template <const BlocksPlan& P, uint32_t L, uint32_t Lo, uint32_t Hi>
TERN_ALWAYS_INLINE constexpr PlannedRecord planned_record(uint32_t r) {
  constexpr const ClassList& list = kPlanClasses<P, L>;
  if constexpr (Hi - Lo <= 1u) {
    constexpr uint32_t c = list.c[Lo];
    constexpr uint32_t size = 2u * (1u << fanout_bits_of(P.level[L].shifts)) + c * P.level[L].width;
    return PlannedRecord{P.level[L].class_bit[c] + (r - P.level[L].class_first[c]) * size, c};
  } else {
    constexpr uint32_t mid = (Lo + Hi) / 2u;
    if (r < P.level[L].class_first[list.c[mid]]) return planned_record<P, L, Lo, mid>(r);
    return planned_record<P, L, mid, Hi>(r);
  }
}

template <const BlocksPlan& P, uint32_t kBytes, uint32_t L>
TERN_ALWAYS_INLINE constexpr uint32_t planned_walk(const uint8_t* t, const uint32_t* idx, uint32_t record) {
  constexpr const BlocksLevelPlan& p = P.level[L];
  constexpr uint32_t end = p.base + p.bytes;
  constexpr bool last = L + 1u == P.levels;
  constexpr uint32_t fan = fanout_bits_of(p.shifts);
  const uint32_t digit = planned_digit<P, L, 0u>(idx, 0u);
  if (record >= p.records) return kCodeBad;
  if constexpr (p.kind == kBlocksPlain) {
    const uint32_t e = planned_bits<p.width, end, kBytes, true>(t, p.base, ((record << fan) | digit) * p.width);
    if (e < 3u) return e;
    if constexpr (last) return kCodeBad;  // a 2-bit leaf entry of 3
    else return planned_walk<P, kBytes, L + 1u>(t, idx, e - 3u);
  } else if constexpr (last) {
    return kCodeBad;  // plan_walkable() excludes it
  } else {
    constexpr uint32_t entries = 1u << fan;
    const PlannedRecord c = planned_record<P, L, 0u, kPlanClasses<P, L>.n>(record);
    const uint32_t tags = planned_bits<2u * entries, end, kBytes, false>(t, p.base, c.bit);
    const uint32_t tag = (tags >> (2u * digit)) & 3u;
    if (tag < 3u) return tag;
    const uint32_t before = tags & ((1u << (2u * digit)) - 1u);  // digit < 16: at most 30 bits
    const uint32_t rank = popcount32(before & (before >> 1) & 0x55555555u);
    if (rank >= c.refs) return kCodeBad;
    const uint32_t next =
        planned_bits<p.width, end, kBytes, false>(t, p.base, c.bit + 2u * entries + rank * p.width);
    return planned_walk<P, kBytes, L + 1u>(t, idx, next);
  }
}

}  // namespace detail

// Not forced inline (its levels are, into it): the compiled vote calls it for 2^D corners,
// and a copy per corner would multiply its code by 16 on a 4-D grid.
// t must hold kBytes bytes (a generated header's kTable and kTableBytes).
template <const BlocksPlan& P, uint32_t kBytes>
inline constexpr uint32_t blocks_code_planned(const uint8_t* t, const uint32_t* idx) {
  if constexpr (detail::plan_walkable(P, kBytes)) return detail::planned_walk<P, kBytes, 0u>(t, idx, 0u);
  else return blocks_code(t, kBytes, idx);
}

// ---------------------------------------------------------------------------------
// runs: the grid's rows along its last axis (count_last nodes each, rows = nodes /
// count_last, in node order), each as runs of one code. Fields are packed LSB first;
// a field of w bits at bit b holds bits b .. b + w - 1 (bit b is bit b % 8 of byte b / 8).
//   0  'R', version 1, L, B: L = bits of a position in a row (the bit width of
//      count_last - 1, at least 1; an entry is W = L + 1 bits), B = bits of an entry
//      number: the bit width of the most W-bit entries the table's bytes could hold
//      (runs_entry_bits: a function of the table's size, so that a compiled lookup
//      knows it from kTableBytes alone, whatever form the table takes)
//   4  the row index: rows + 1 records of B + 2 bits, record r = row r's first entry
//      (B bits) and the code of its first run (2 bits above them, 0, 1 or 2); record
//      rows holds the number of entries (its code bits 0)
//   E  (the first byte after the index) the entries, W bits each from bit 8 E: an entry
//      is a run after a row's first, its first position s (L bits, increasing along the
//      row, 0 < s < count_last) and one bit t above it: its code is (previous code + 1 +
//      t) % 3 (runs alternate, so a code that repeats the previous one is never stored).
//      Row r's entries are [record r, record r + 1). The table ends after the last entry.
// A node at position p of row r takes the code of the last run starting at or before p.
// ---------------------------------------------------------------------------------
inline constexpr uint32_t kRunsHeader = 4u;
inline constexpr uint32_t kRunsVersion = 1u;

// The bits a position along an axis of `count` nodes takes (at least 1).
inline constexpr uint32_t runs_position_bits(uint32_t count) {
  uint32_t b = 1;
  while (b < 31u && (count - 1u) >> b != 0u) ++b;
  return b;
}

// B of a runs table of `bytes` bytes and W-bit entries: the bit width of bytes * 8 / W
// (at least 1, at most 30).
inline constexpr uint32_t runs_entry_bits(uint64_t bytes, uint32_t W) {
  const uint64_t most = bytes * 8u / (W == 0u ? 1u : W);
  uint32_t b = 1;
  while (b < 30u && (most >> b) != 0u) ++b;
  return b;
}

// The byte where the entries of a runs table of `rows` rows with B-bit entry numbers start.
inline constexpr uint64_t runs_entries_at(uint64_t rows, uint32_t B) {
  return (32u + (rows + 1u) * (B + 2u) + 7u) / 8u;
}

namespace detail {
// w (1..32) bits at bit `bit` (the caller checks they lie inside the table).
inline constexpr uint32_t runs_read(const uint8_t* t, uint64_t bit, uint32_t w) {
  const uint64_t first = bit >> 3;
  const uint32_t shift = static_cast<uint32_t>(bit & 7u);
  const uint32_t n = (shift + w + 7u) >> 3;  // <= 5 bytes
  uint64_t v = 0;
  for (uint32_t k = 0; k < n; ++k) v |= static_cast<uint64_t>(t[first + k]) << (8u * k);
  return static_cast<uint32_t>((v >> shift) & ((uint64_t{1} << w) - 1u));
}

// The header's L and B when they are a runs table's for a row of count_last nodes and
// its index fits `bytes`; false otherwise.
inline constexpr bool runs_header(const uint8_t* t, uint64_t bytes, uint64_t rows, uint32_t count_last, uint32_t* L,
                                  uint32_t* B) {
  if (t == nullptr || bytes < kRunsHeader || t[0] != 'R' || t[1] != kRunsVersion) return false;
  *L = t[2];
  *B = t[3];
  return *L == runs_position_bits(count_last) && *B >= 1u && *B <= 30u && runs_entries_at(rows, *B) <= bytes;
}

// Row r's first code and entries [begin, end) from index records r and r + 1 (B + 2 bits
// each from bit 32, inside the table: the caller checked the index fits); ok = false for
// a code 3 or a range that is reversed or reaches past the `fit` entries the table holds.
struct RunsRow {
  uint32_t code, begin, end;
  bool ok;
};
TERN_ALWAYS_INLINE constexpr RunsRow runs_row(const uint8_t* t, uint32_t r, uint32_t B, uint64_t fit) {
  const uint32_t R = B + 2u, maskB = (1u << B) - 1u;
  const uint32_t a = runs_read(t, 32u + static_cast<uint64_t>(r) * R, R);
  const uint32_t b = runs_read(t, 32u + (static_cast<uint64_t>(r) + 1u) * R, R) & maskB;
  const uint32_t code = a >> B, begin = a & maskB;
  return RunsRow{code, begin, b, code < 3u && begin <= b && b <= fit};
}

// The row's code at position p from its first code and entries [begin, end) (entry k at
// bit 8 at + k W); read(k) gives entry k. Bounded by count_last entries.
template <class Read>
TERN_ALWAYS_INLINE constexpr uint32_t runs_scan(uint32_t code, uint32_t begin, uint32_t end, uint32_t L,
                                                uint32_t count_last, uint32_t p, Read&& read, uint32_t* reads) {
  const uint32_t mask = (1u << L) - 1u;
  uint32_t n = 0;
  for (uint32_t k = begin; k < end && n < count_last; ++k) {
    const uint32_t e = read(k);
    ++n;
    if ((e & mask) > p) break;
    code += 1u + (e >> L);
    code = code >= 3u ? code - 3u : code;
  }
  if (reads != nullptr) *reads = n;
  return code;
}
}  // namespace detail

// The bytes a runs table declares (through its last entry), or 0 when its header is not
// one for this grid (rows x count_last nodes) or its index does not fit `bytes` or
// does not start at entry 0: what check_view() reads. Records that decrease or point
// past the end are caught per lookup (the reserved code).
inline constexpr uint64_t runs_declared_bytes(const uint8_t* t, uint64_t bytes, uint64_t nodes, uint32_t count_last) {
  if (count_last == 0u || nodes == 0u || nodes % count_last != 0u) return 0u;
  const uint64_t rows = nodes / count_last;
  uint32_t L = 0, B = 0;
  if (!detail::runs_header(t, bytes, rows, count_last, &L, &B)) return 0u;
  const uint32_t R = B + 2u, maskB = (1u << B) - 1u;
  const uint32_t first = detail::runs_read(t, 32u, R), last = detail::runs_read(t, 32u + rows * R, R);
  if ((first & maskB) != 0u || (first >> B) >= 3u || (last >> B) != 0u) return 0u;
  const uint64_t declared = runs_entries_at(rows, B) + (static_cast<uint64_t>(last) * (L + 1u) + 7u) / 8u;
  return B == runs_entry_bits(declared, L + 1u) ? declared : 0u;
}

// The code of position p of row r (rows rows of count_last nodes). Bounded: one entry
// read per run of the row up to p, and the one after, at most count_last; every read
// inside `bytes`. *reads (if given) gets the number of entries read.
inline constexpr uint32_t runs_code(const uint8_t* t, uint64_t bytes, uint32_t rows, uint32_t count_last, uint32_t r,
                                    uint32_t p, uint32_t* reads = nullptr) {
  uint32_t L = 0, B = 0;
  if (r >= rows || !detail::runs_header(t, bytes, rows, count_last, &L, &B)) return kCodeBad;
  const uint32_t W = L + 1u;
  const uint64_t at = runs_entries_at(rows, B), fit = (bytes - at) * 8u / W;  // entries inside the table
  const detail::RunsRow row = detail::runs_row(t, r, B, fit);
  if (!row.ok) return kCodeBad;
  return detail::runs_scan(row.code, row.begin, row.end, L, count_last, p,
                           [&](uint32_t k) { return detail::runs_read(t, at * 8u + static_cast<uint64_t>(k) * W, W); },
                           reads);
}

// runs_code() for a table of kBytes bytes, the size known at compile time (a generated
// header's kTableBytes, in any table form): L and B follow from the grid and kBytes and
// are folded in (the table's own are checked to match), entries of 8 bits are read as
// bytes. The same code as runs_code() for every node of a table check_view() accepts.
template <uint32_t kRows, uint32_t kCountLast, uint32_t kBytes>
TERN_ALWAYS_INLINE constexpr uint32_t runs_code_planned(const uint8_t* t, uint32_t r, uint32_t p) {
  constexpr uint32_t L = runs_position_bits(kCountLast), W = L + 1u, B = runs_entry_bits(kBytes, W);
  if constexpr (runs_entries_at(kRows, B) > kBytes) {
    return kCodeBad;  // too short to be a runs table for this grid (check_view says so too)
  } else {
    if (t[2] != L || t[3] != B) return kCodeBad;  // kBytes >= the index: inside the table
    constexpr uint32_t at = static_cast<uint32_t>(runs_entries_at(kRows, B));
    constexpr uint64_t fit = (static_cast<uint64_t>(kBytes) - at) * 8u / W;  // entries inside the table
    if (r >= kRows) return kCodeBad;
    const detail::RunsRow row = detail::runs_row(t, r, B, fit);
    if (!row.ok) return kCodeBad;
    if constexpr (W == 8u) {
      return detail::runs_scan(row.code, row.begin, row.end, L, kCountLast, p,
                               [&](uint32_t k) { return uint32_t{t[at + k]}; }, nullptr);
    } else {
      return detail::runs_scan(row.code, row.begin, row.end, L, kCountLast, p,
                               [&](uint32_t k) { return detail::runs_read(t, at * 8u + static_cast<uint64_t>(k) * W, W); },
                               nullptr);
    }
  }
}

}  // namespace tern::fmt
