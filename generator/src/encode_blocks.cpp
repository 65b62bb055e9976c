// The blocks encoder: a multi-level block dictionary (a DAG over the 4-D grid) with
// determinisation by admissible sets. The layout is documented in tern/formats.hpp.
//
// Bottom-up, level by level (the leaf level first):
//   - a box whose nodes (or sub-boxes) share an admissible action is uniform: it is
//     not stored, its parent holds the code directly (the set of actions it could
//     take, the AND of its masks, stays open until the parent is stored);
//   - any other box first looks for a stored record it agrees with (the same
//     sub-records where it has them, and where it is open a code it admits):
//     admissible-aware block matching;
//   - failing that it becomes a new record: every still-open entry takes the action
//     most of the record's open entries admit (ties: 0, +1, -1), so records repeat;
//     identical records are stored once (hash-consing), numbered in scan order.
// Each inner level is then written plain or tagged, whichever is smaller, and the
// level shapes are searched (encode_blocks_best) for the smallest table, preferring
// fewer levels (faster lookups) within 4%.
// Everything is a pure function of the masks and the shape: same input, same bytes.
#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "tern/formats.hpp"
#include "tern/gen/encode.hpp"

namespace tern::gen {
namespace {

// Code c (0: action 0, 1: +1, 2: -1) <-> admissible bit.
constexpr uint8_t kCodeBit[3] = {kAdmitZero, kAdmitPos, kAdmitNeg};
constexpr uint32_t kRef = 8;  // items >= kRef are record ids + kRef; below: an open mask 1..7

uint32_t bits_for(uint64_t max_value) {  // bits to hold 0..max_value
  uint32_t b = 0;
  while (b < 64 && (max_value >> b) != 0) ++b;
  return b;
}

struct Geometry {
  uint32_t dims = 0;
  uint32_t count[kMaxAxes] = {1, 1, 1, 1};
  uint32_t total[kMaxAxes] = {0, 0, 0, 0};  // B_d
  uint32_t levels = 0;
  uint32_t s[fmt::kBlocksMaxLevels][kMaxAxes] = {};
  uint32_t below[fmt::kBlocksMaxLevels + 1][kMaxAxes] = {};  // bits covered by a level-l box
  uint32_t boxes[fmt::kBlocksMaxLevels][kMaxAxes] = {};      // level-l boxes per axis over the grid
};

Geometry geometry(const GridSpec& g, const BlocksShape& shape) {
  Geometry G;
  G.dims = g.dims;
  G.levels = shape.levels;
  if (g.dims < 1 || g.dims > static_cast<uint32_t>(kMaxAxes))
    throw std::invalid_argument("encode_blocks: the grid has " + std::to_string(g.dims) + " axes");
  if (shape.levels < 1 || shape.levels > fmt::kBlocksMaxLevels)
    throw std::invalid_argument("encode_blocks: " + std::to_string(shape.levels) + " levels (1 to 16)");
  for (uint32_t d = 0; d < g.dims; ++d) G.count[d] = g.axis[d].count;
  for (uint32_t l = 0; l < shape.levels; ++l) {
    uint32_t fan = 0;
    for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) {
      G.s[l][d] = shape.shift[l][d];
      if (d >= g.dims && G.s[l][d] != 0) throw std::invalid_argument("encode_blocks: a shift on an unused axis");
      fan += G.s[l][d];
    }
    if (fan > fmt::kBlocksMaxFanoutBits) throw std::invalid_argument("encode_blocks: a level of more than 2^24 entries");
  }
  for (uint32_t l = shape.levels; l-- > 0;)
    for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) G.below[l][d] = G.below[l + 1][d] + G.s[l][d];
  for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) {
    G.total[d] = G.below[0][d];
    if (G.total[d] > fmt::kBlocksMaxAxisBits || ((uint64_t{G.count[d]} - 1) >> G.total[d]) != 0)
      throw std::invalid_argument("encode_blocks: axis " + std::to_string(d) + " of " + std::to_string(G.count[d]) +
                                  " nodes does not fit " + std::to_string(G.total[d]) + " bits (at most 15)");
    for (uint32_t l = 0; l < shape.levels; ++l)
      G.boxes[l][d] = static_cast<uint32_t>((uint64_t{G.count[d]} + (uint64_t{1} << G.below[l][d]) - 1) >> G.below[l][d]);
  }
  return G;
}

// Distinct records of one level: entries are codes 0..2 or 3 + record of the next level.
struct Dictionary {
  uint32_t fan = 0;
  std::vector<uint32_t> entries;  // records * fan
  std::unordered_map<uint64_t, uint32_t> head;
  std::vector<uint32_t> next;     // chain of records with the same hash
  uint32_t records = 0;

  // Records grouped by their skeleton: where their entries point to records of the
  // next level, and which (entries holding codes 0..2 are "open" in the skeleton).
  std::unordered_map<uint64_t, std::vector<uint32_t>> groups;

  static uint64_t mix(uint64_t h, uint64_t v) { return h ^ (v + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2)); }

  // A record that agrees with `in` (items: open masks < kRef, or refs): the same refs
  // at the same entries, and at every open entry a code the mask admits. The first
  // such record in creation order, or UINT32_MAX. Scans at most kMaxScan records.
  static constexpr size_t kMaxScan = 4096;
  uint32_t find_compatible(const uint32_t* in, uint64_t skeleton) const {
    auto it = groups.find(skeleton);
    if (it == groups.end()) return UINT32_MAX;
    size_t scanned = 0;
    for (uint32_t r : it->second) {
      if (++scanned > kMaxScan) break;
      const uint32_t* e = &entries[size_t{r} * fan];
      bool ok = true;
      for (uint32_t k = 0; k < fan && ok; ++k) {
        if (in[k] >= kRef) ok = e[k] == in[k] - kRef + 3;
        else ok = e[k] < 3 && (in[k] & kCodeBit[e[k]]) != 0;
      }
      if (ok) return r;
    }
    return UINT32_MAX;
  }

  uint64_t skeleton_of(const uint32_t* in) const {
    uint64_t h = 0x51ED270B27A7C3A5ull ^ fan;
    for (uint32_t k = 0; k < fan; ++k) h = mix(h, in[k] >= kRef ? in[k] : 0);
    return h;
  }

  uint32_t add(const uint32_t* in, const uint32_t* closed) {
    const uint32_t r = find_or_add(closed);
    if (r + 1 == records) groups[skeleton_of(in)].push_back(r);
    return r;
  }

  uint32_t find_or_add(const uint32_t* e) {
    uint64_t h = 0x9E3779B97F4A7C15ull ^ fan;
    for (uint32_t k = 0; k < fan; ++k) {
      h ^= e[k] + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    }
    auto it = head.find(h);
    if (it != head.end()) {
      for (uint32_t r = it->second; r != UINT32_MAX; r = next[r])
        if (std::memcmp(&entries[size_t{r} * fan], e, sizeof(uint32_t) * fan) == 0) return r;
    }
    const uint32_t r = records++;
    entries.insert(entries.end(), e, e + fan);
    next.push_back(it != head.end() ? it->second : UINT32_MAX);
    head[h] = r;
    return r;
  }
};

// Gives every open entry (< kRef) a code: the action most open entries admit first.
void close_entries(const uint32_t* in, uint32_t fan, uint32_t* out) {
  uint32_t votes[3] = {0, 0, 0};
  for (uint32_t k = 0; k < fan; ++k)
    if (in[k] < kRef)
      for (int c = 0; c < 3; ++c) votes[c] += (in[k] & kCodeBit[c]) != 0;
  int order[3] = {0, 1, 2};
  std::stable_sort(order, order + 3, [&](int a, int b) { return votes[a] > votes[b]; });
  for (uint32_t k = 0; k < fan; ++k) {
    const uint32_t v = in[k];
    if (v >= kRef) {
      out[k] = v - kRef + 3;
      continue;
    }
    uint32_t code = 0;
    for (int c : order)
      if (v & kCodeBit[c]) {
        code = static_cast<uint32_t>(c);
        break;
      }
    out[k] = code;
  }
}

struct Built {
  Geometry geo;
  std::vector<Dictionary> dict;  // per level
};

// Level l's items from its children's (the grid's masks for the leaf level).
std::vector<uint32_t> build_level(const Geometry& G, uint32_t l, const std::vector<uint32_t>& child, const uint32_t* cbound,
                                  Dictionary& dict, bool force_record) {
  const uint32_t* s = G.s[l];
  const uint32_t fan = 1u << (s[0] + s[1] + s[2] + s[3]);
  dict.fan = fan;
  uint64_t cstride[kMaxAxes];
  cstride[3] = 1;
  for (int d = 2; d >= 0; --d) cstride[d] = cstride[d + 1] * cbound[d + 1];
  // Per entry: its digit along each axis and its offset in the child array.
  std::vector<uint32_t> jd(size_t{fan} * kMaxAxes);
  std::vector<uint64_t> off(fan);
  for (uint32_t e = 0; e < fan; ++e) {
    uint32_t rest = e;
    uint64_t o = 0;
    for (int d = kMaxAxes - 1; d >= 0; --d) {
      const uint32_t j = rest & ((1u << s[d]) - 1u);
      rest >>= s[d];
      jd[size_t{e} * kMaxAxes + d] = j;
      o += j * cstride[d];
    }
    off[e] = o;
  }
  const uint32_t* nb = G.boxes[l];
  std::vector<uint32_t> items(size_t{nb[0]} * nb[1] * nb[2] * nb[3]);
  std::vector<uint32_t> in(fan), out(fan);
  size_t item = 0;
  uint32_t b[kMaxAxes];
  for (b[0] = 0; b[0] < nb[0]; ++b[0])
    for (b[1] = 0; b[1] < nb[1]; ++b[1])
      for (b[2] = 0; b[2] < nb[2]; ++b[2])
        for (b[3] = 0; b[3] < nb[3]; ++b[3]) {
          uint64_t base = 0;
          bool edge = false;
          for (int d = 0; d < kMaxAxes; ++d) {
            const uint64_t lo = uint64_t{b[d]} << s[d];
            base += lo * cstride[d];
            if (lo + (1u << s[d]) > cbound[d]) edge = true;
          }
          uint32_t all = 7;
          bool refs = false;
          for (uint32_t e = 0; e < fan; ++e) {
            uint32_t v = 7;  // padding beyond the grid: any action
            bool inside = true;
            if (edge)
              for (int d = 0; d < kMaxAxes; ++d)
                if ((b[d] << s[d]) + jd[size_t{e} * kMaxAxes + d] >= cbound[d]) inside = false;
            if (inside) v = child[base + off[e]];
            in[e] = v;
            if (v >= kRef) refs = true;
            else all &= v;
          }
          if (!refs && all != 0 && !force_record) {
            items[item++] = all;
            continue;
          }
          const uint32_t match = dict.find_compatible(in.data(), dict.skeleton_of(in.data()));
          if (match != UINT32_MAX) {
            items[item++] = match + kRef;
            continue;
          }
          close_entries(in.data(), fan, out.data());
          items[item++] = dict.add(in.data(), out.data()) + kRef;
        }
  return items;
}

void put_bits(std::vector<uint8_t>& out, uint64_t bit, uint32_t value, uint32_t width) {
  for (uint32_t k = 0; k < width; ++k, ++bit)
    if ((value >> k) & 1u) out[bit >> 3] |= static_cast<uint8_t>(1u << (bit & 7u));
}

Built build(const GridSpec& g, const std::vector<uint8_t>& masks, const BlocksShape& shape) {
  Built B;
  B.geo = geometry(g, shape);
  const Geometry& G = B.geo;
  if (masks.size() != grid_size(g))
    throw std::invalid_argument("encode_blocks: " + std::to_string(masks.size()) + " masks for " +
                                std::to_string(grid_size(g)) + " nodes");
  B.dict.resize(G.levels);
  std::vector<uint32_t> items(masks.begin(), masks.end());
  for (uint8_t m : masks)
    if (m == 0 || m > 7) throw std::invalid_argument("encode_blocks: a node with no admissible action");
  const uint32_t* bound = G.count;
  for (uint32_t l = G.levels; l-- > 0;) {
    items = build_level(G, l, items, bound, B.dict[l], l == 0);
    bound = G.boxes[l];
  }
  return B;
}

// How a level is stored: plain (fixed-width entries) or tagged (2-bit tags, then the
// record numbers of the tag-3 entries; records grouped by that count), whichever is
// smaller. The root and the leaf level are always plain.
struct LevelPlan {
  bool tagged = false;
  uint32_t width = 2;
  std::vector<uint32_t> order;        // tagged: new position -> record
  std::vector<uint32_t> renumber;     // tagged: record -> new position (empty: identity)
  std::vector<uint32_t> class_start;  // tagged: first record of class c = 0..E
  std::vector<uint64_t> class_bit;    // tagged: first bit of class c
  uint64_t array_bytes = 0;
  uint64_t bytes = 0;                 // descriptor + array
};

uint64_t tagged_desc_bytes(uint32_t fan) {
  return fmt::kBlocksLevelBytes + fmt::kBlocksTaggedBytes + uint64_t{fmt::kBlocksClassBytes} * (fan + 1);
}

uint32_t stored_records(const Dictionary& D) { return std::max<uint32_t>(D.records, 1); }

LevelPlan plan_level(const Dictionary& D, uint64_t child_records, bool leaf, bool root) {
  LevelPlan p;
  const uint32_t fan = D.fan;
  p.width = leaf ? 2 : std::max<uint32_t>(2, bits_for(child_records + 2));
  // A level with no records (every box above it uniform) still stores one, all zeros:
  // the format (fmt::detail::read_level) wants at least one record per level.
  p.bytes = fmt::kBlocksLevelBytes + (uint64_t{stored_records(D)} * fan * p.width + 7) / 8;
  if (leaf || root || fan > (1u << fmt::kBlocksMaxTaggedFanoutBits) || child_records == 0 || D.records == 0) return p;
  const uint32_t tw = std::max<uint32_t>(1, bits_for(child_records - 1));
  std::vector<uint32_t> refs(D.records, 0);
  uint64_t bits = 0;
  for (uint32_t r = 0; r < D.records; ++r) {
    for (uint32_t k = 0; k < fan; ++k) refs[r] += D.entries[size_t{r} * fan + k] >= 3;
    bits += 2u * fan + uint64_t{refs[r]} * tw;
  }
  const uint64_t desc = tagged_desc_bytes(fan);
  const uint64_t tagged = desc + (bits + 7) / 8;
  if (tagged >= p.bytes) return p;
  p.tagged = true;
  p.width = tw;
  p.bytes = tagged;
  p.array_bytes = (bits + 7) / 8;
  p.order.resize(D.records);
  for (uint32_t r = 0; r < D.records; ++r) p.order[r] = r;
  std::stable_sort(p.order.begin(), p.order.end(), [&](uint32_t a, uint32_t b) { return refs[a] < refs[b]; });
  p.renumber.resize(D.records);
  for (uint32_t i = 0; i < D.records; ++i) p.renumber[p.order[i]] = i;
  // class_start[c]: the first new position whose record has at least c refs.
  p.class_start.assign(fan + 1, D.records);
  p.class_start[0] = 0;
  for (uint32_t c = 1; c <= fan; ++c)
    for (uint32_t i = 0; i < D.records; ++i)
      if (refs[p.order[i]] >= c) {
        p.class_start[c] = i;
        break;
      }
  p.class_bit.assign(fan + 1, 0);
  for (uint32_t c = 1; c <= fan; ++c)
    p.class_bit[c] = p.class_bit[c - 1] + uint64_t{p.class_start[c] - p.class_start[c - 1]} * (2u * fan + (c - 1) * tw);
  return p;
}

std::vector<LevelPlan> plan(const Built& B) {
  const uint32_t n = B.geo.levels;
  std::vector<LevelPlan> plans(n);
  for (uint32_t l = n; l-- > 0;)
    plans[l] = plan_level(B.dict[l], l + 1 < n ? B.dict[l + 1].records : 0, l + 1 == n, l == 0);
  return plans;
}

uint64_t built_bytes(const std::vector<LevelPlan>& plans) {
  uint64_t n = fmt::kBlocksHeader;
  for (const LevelPlan& p : plans) n += p.bytes;
  return n;
}

void put24(uint8_t* d, uint32_t v) {
  d[0] = static_cast<uint8_t>(v);
  d[1] = static_cast<uint8_t>(v >> 8);
  d[2] = static_cast<uint8_t>(v >> 16);
}

void put32(uint8_t* d, uint32_t v) {
  put24(d, v);
  d[3] = static_cast<uint8_t>(v >> 24);
}

std::vector<uint8_t> serialize(const Built& B) {
  const Geometry& G = B.geo;
  const std::vector<LevelPlan> plans = plan(B);
  std::vector<uint8_t> t(built_bytes(plans), 0);
  t[0] = fmt::kBlocksMagic0;
  t[1] = fmt::kBlocksMagic1;
  t[2] = fmt::kBlocksVersion;
  t[3] = static_cast<uint8_t>(G.levels);
  t[4] = static_cast<uint8_t>(G.dims);
  t[5] = 0;
  uint32_t total = 0;
  for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) total |= G.total[d] << (4 * d);
  t[6] = static_cast<uint8_t>(total);
  t[7] = static_cast<uint8_t>(total >> 8);
  size_t desc = fmt::kBlocksHeader, base = fmt::kBlocksHeader;  // base: where the arrays start
  for (uint32_t l = 0; l < G.levels; ++l) base += plans[l].tagged ? tagged_desc_bytes(B.dict[l].fan) : fmt::kBlocksLevelBytes;
  if (base - fmt::kBlocksHeader > 0xFFFF) throw std::invalid_argument("encode_blocks: descriptors too long");
  t[8] = static_cast<uint8_t>(base - fmt::kBlocksHeader);
  t[9] = static_cast<uint8_t>((base - fmt::kBlocksHeader) >> 8);
  for (uint32_t l = 0; l < G.levels; ++l) {
    const Dictionary& D = B.dict[l];
    const LevelPlan& P = plans[l];
    const LevelPlan* child = l + 1 < G.levels ? &plans[l + 1] : nullptr;
    if (D.records >= (1u << 24)) throw std::invalid_argument("encode_blocks: a level of more than 2^24 records");
    uint8_t* d = &t[desc];
    uint32_t sh = 0;
    for (uint32_t a = 0; a < static_cast<uint32_t>(kMaxAxes); ++a) sh |= G.s[l][a] << (4 * a);
    d[0] = static_cast<uint8_t>(sh);
    d[1] = static_cast<uint8_t>(sh >> 8);
    d[2] = static_cast<uint8_t>(P.width);
    d[3] = P.tagged ? fmt::kBlocksTagged : fmt::kBlocksPlain;
    put24(d + 4, stored_records(D));
    desc += fmt::kBlocksLevelBytes;
    auto child_id = [&](uint32_t e) {  // entry (3 + record of the next level) -> stored number
      const uint32_t r = e - 3;
      return child && !child->renumber.empty() ? child->renumber[r] : r;
    };
    std::vector<uint8_t> level(P.tagged ? P.array_bytes : P.bytes - fmt::kBlocksLevelBytes, 0);
    if (!P.tagged) {
      for (size_t k = 0; k < D.entries.size(); ++k) {
        const uint32_t e = D.entries[k];
        put_bits(level, k * P.width, e < 3 ? e : 3 + child_id(e), P.width);
      }
    } else {
      if (P.array_bytes > 0xFFFFFFFFu || P.class_bit.back() > 0xFFFFFFFFu)
        throw std::invalid_argument("encode_blocks: a tagged level over 4 GB");
      put32(&t[desc], static_cast<uint32_t>(P.array_bytes));
      desc += fmt::kBlocksTaggedBytes;
      for (uint32_t c = 0; c <= D.fan; ++c) {
        put24(&t[desc], P.class_start[c]);
        put32(&t[desc + 3], static_cast<uint32_t>(P.class_bit[c]));
        desc += fmt::kBlocksClassBytes;
      }
      uint64_t bit = 0;
      for (uint32_t r : P.order) {
        const uint32_t* e = &D.entries[size_t{r} * D.fan];
        for (uint32_t k = 0; k < D.fan; ++k) put_bits(level, bit + 2 * k, e[k] < 3 ? e[k] : 3, 2);
        bit += 2u * D.fan;
        for (uint32_t k = 0; k < D.fan; ++k)
          if (e[k] >= 3) {
            put_bits(level, bit, child_id(e[k]), P.width);
            bit += P.width;
          }
      }
    }
    std::copy(level.begin(), level.end(), t.begin() + static_cast<std::ptrdiff_t>(base));
    base += level.size();
  }
  if (base != t.size()) throw std::logic_error("encode_blocks: layout size mismatch (internal error)");
  return t;
}

// Candidate shapes: a leaf block of `leaf` bits per axis, then inner levels taking
// `step` bits each (from the axes with the most bits left; ties: the later axis),
// then the root with the rest. Inner levels are added while they pay.
BlocksShape make_shape(uint32_t dims, const uint32_t* total, const uint32_t* leaf, uint32_t inner, uint32_t step) {
  BlocksShape sh;
  uint32_t rem[kMaxAxes] = {0, 0, 0, 0};
  for (uint32_t d = 0; d < dims; ++d) rem[d] = total[d] - leaf[d];
  std::vector<std::vector<uint32_t>> levels;  // bottom-up
  levels.push_back({leaf[0], leaf[1], leaf[2], leaf[3]});
  for (uint32_t k = 0; k < inner; ++k) {
    std::vector<uint32_t> s(kMaxAxes, 0);
    for (uint32_t q = 0; q < step; ++q) {
      int best = -1;
      for (int d = static_cast<int>(dims) - 1; d >= 0; --d)
        if (rem[d] > 0 && (best < 0 || rem[d] - s[d] > rem[best] - s[best])) best = d;
      if (best < 0 || rem[best] - s[best] == 0) break;
      ++s[best];
    }
    for (uint32_t d = 0; d < dims; ++d) rem[d] -= s[d];
    levels.push_back(s);
  }
  levels.push_back({rem[0], rem[1], rem[2], rem[3]});
  sh.levels = static_cast<uint32_t>(levels.size());
  for (uint32_t l = 0; l < sh.levels; ++l)
    for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d)
      sh.shift[l][d] = static_cast<uint8_t>(levels[sh.levels - 1 - l][d]);
  return sh;
}

}  // namespace

BlocksShape blocks_shape_for_search(uint32_t dims, const uint32_t* total, const uint32_t* leaf, uint32_t inner, uint32_t step) {
  return make_shape(dims, total, leaf, inner, step);
}

std::string describe(const BlocksShape& s, uint32_t dims) {
  std::string out = std::to_string(s.levels) + " level" + (s.levels == 1 ? "" : "s") + ":";
  for (uint32_t l = 0; l < s.levels; ++l) {
    out += l ? " / " : " ";
    for (uint32_t d = 0; d < dims; ++d) out += (d ? "x" : "") + std::to_string(1u << s.shift[l][d]);
  }
  return out + " (root first, leaf blocks last)";
}

std::vector<uint8_t> encode_blocks(const GridSpec& g, const std::vector<uint8_t>& masks, const BlocksShape& shape) {
  return serialize(build(g, masks, shape));
}

std::vector<uint8_t> encode_blocks_best(const GridSpec& g, const std::vector<uint8_t>& masks, bool flat,
                                        BlocksShape* shape_out) {
  if (g.dims < 1 || g.dims > static_cast<uint32_t>(kMaxAxes))
    throw std::invalid_argument("encode_blocks: the grid has " + std::to_string(g.dims) + " axes");
  const uint32_t D = g.dims;
  uint32_t total[kMaxAxes] = {0, 0, 0, 0};
  uint32_t all = 0;
  for (uint32_t d = 0; d < D; ++d) all += total[d] = bits_for(uint64_t{g.axis[d].count} - 1);
  // Leaf blocks: a few small shapes over the last (fastest) axes, measured to be where
  // the candidates that win lie; then inner levels of `step` bits while they pay.
  // A flat table (root index + one level of blocks) wants bigger blocks.
  static const std::vector<std::vector<uint32_t>> kLeaves = {{0, 0, 0, 1}, {0, 0, 1, 1}, {0, 0, 0, 2}, {0, 0, 1, 2},
                                                             {0, 0, 2, 2}, {0, 1, 1, 1}, {1, 1, 1, 1}, {0, 0, 2, 3}};
  static const std::vector<std::vector<uint32_t>> kFlatLeaves = {
      {0, 0, 2, 2}, {0, 1, 2, 2}, {1, 1, 2, 2}, {1, 2, 2, 2}, {2, 2, 2, 2}, {1, 1, 1, 2},
      {0, 0, 2, 3}, {0, 1, 2, 3}, {1, 1, 2, 3}, {1, 2, 2, 3}, {0, 1, 1, 2}, {2, 2, 2, 3}};
  uint64_t best_bytes = UINT64_MAX;
  BlocksShape best_shape;
  std::vector<std::pair<uint64_t, BlocksShape>> candidates;  // (bytes, shape), in search order
  for (const auto& pattern : flat ? kFlatLeaves : kLeaves) {
    uint32_t leaf[kMaxAxes] = {0, 0, 0, 0};
    uint32_t leaf_bits = 0;
    for (uint32_t d = 0; d < D; ++d) {
      leaf[d] = std::min(total[d], pattern[kMaxAxes - D + d]);
      leaf_bits += leaf[d];
    }
    if (leaf_bits == 0 && all > 0) continue;
    // The leaf level depends on the leaf shape only: built once, shared by the steps.
    const uint32_t max_inner = flat ? 0u : fmt::kBlocksMaxLevels - 2;
    Dictionary leaf_dict;
    std::vector<uint32_t> leaf_items;
    {
      const Geometry G0 = geometry(g, make_shape(D, total, leaf, max_inner, 1));
      leaf_items = build_level(G0, G0.levels - 1, std::vector<uint32_t>(masks.begin(), masks.end()), G0.count,
                               leaf_dict, false);
    }
    for (uint32_t step = 1; step <= (flat ? 1u : 4u); ++step) {
      const BlocksShape full = make_shape(D, total, leaf, max_inner, step);
      const Geometry G = geometry(g, full);
      // Bottom-up over `full`; after the leaf level and after each inner level, the
      // cost of closing with a root that takes every bit left.
      std::vector<uint32_t> items;
      const uint32_t* bound = G.count;
      uint64_t bytes_below = 0, prev_records = 0;
      Dictionary below;  // the level built last
      uint32_t rem[kMaxAxes];
      for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) rem[d] = total[d];
      for (uint32_t k = 0; k + 1 < full.levels; ++k) {  // k = levels built so far, minus 1
        const uint32_t l = full.levels - 1 - k;
        uint32_t fan_bits = 0;
        for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) fan_bits += G.s[l][d], rem[d] -= G.s[l][d];
        if (k > 0 && fan_bits == 0) break;
        Dictionary dict;
        if (k == 0) {
          dict = leaf_dict;
          items = leaf_items;
        } else {
          items = build_level(G, l, items, bound, dict, false);
        }
        bound = G.boxes[l];
        bytes_below += plan_level(dict, prev_records, k == 0, false).bytes;
        prev_records = dict.records;
        below = std::move(dict);
        uint32_t root_bits = 0;
        for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) root_bits += rem[d];
        if (root_bits > fmt::kBlocksMaxFanoutBits) continue;
        const uint64_t root_width = std::max<uint32_t>(2, bits_for(prev_records + 2));
        const uint64_t bytes = fmt::kBlocksHeader + fmt::kBlocksLevelBytes + bytes_below +
                               ((uint64_t{1} << root_bits) * root_width + 7) / 8;
        candidates.push_back({bytes, make_shape(D, total, leaf, k, step)});
        // Everything above may be uniform (no records): inner levels still pay, as they
        // shrink the root to a dummy record each.
      }
      // The whole grid as one leaf record (tiny grids).
      if (all <= 8 && step == 1) {
        const uint64_t bytes = fmt::kBlocksMinBytes + ((uint64_t{1} << all) * 2 + 7) / 8;
        BlocksShape one;
        one.levels = 1;
        for (uint32_t d = 0; d < D; ++d) one.shift[0][d] = static_cast<uint8_t>(total[d]);
        candidates.push_back({bytes, one});
      }
    }
  }
  // The smallest table; but fewer levels (faster lookups, each level is one dependent
  // read) win when they cost at most kDepthSlack more bytes.
  constexpr double kDepthSlack = 0.04;
  for (const auto& [bytes, shape] : candidates) best_bytes = std::min(best_bytes, bytes);
  if (best_bytes == UINT64_MAX) throw std::invalid_argument("encode_blocks: no shape fits the grid");
  uint64_t chosen = UINT64_MAX;
  for (const auto& [bytes, shape] : candidates) {
    if (static_cast<double>(bytes) > static_cast<double>(best_bytes) * (1.0 + kDepthSlack)) continue;
    if (chosen == UINT64_MAX || shape.levels < best_shape.levels || (shape.levels == best_shape.levels && bytes < chosen)) {
      chosen = bytes;
      best_shape = shape;
    }
  }
  best_bytes = chosen;
  std::vector<uint8_t> t = encode_blocks(g, masks, best_shape);
  if (t.size() != best_bytes) throw std::logic_error("encode_blocks: the size estimate disagrees with the table");
  if (shape_out) *shape_out = best_shape;
  return t;
}

}  // namespace tern::gen
