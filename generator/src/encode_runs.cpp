// The runs encoder (Encoding::runs, tern/formats.hpp): each row along the last axis
// as runs of one action. Per row a dynamic programme over (node, action) finds the
// fewest runs in which every node's action is admissible (masks), and among those the
// one that keeps the most nodes on the policy's own action; ties keep the run going,
// then take the lowest code, so the table is a function of its inputs alone.
#include <array>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "tern/formats.hpp"
#include "tern/gen/encode.hpp"

namespace tern::gen {
namespace {

// Codes 0, 1, 2 as the packed2 codes (0, +1, -1) and their admissible bits.
constexpr uint8_t kMaskOfCode[3] = {kAdmitZero, kAdmitPos, kAdmitNeg};
constexpr uint64_t kRun = uint64_t{1} << 32;  // one more run outweighs any number of disagreements
constexpr uint64_t kNever = std::numeric_limits<uint64_t>::max();

// Appends w bits of v, LSB first.
struct BitWriter {
  std::vector<uint8_t> bytes;
  uint64_t bits = 0;
  void put(uint64_t v, uint32_t w) {
    for (uint32_t k = 0; k < w; ++k, ++bits) {
      if ((bits & 7u) == 0) bytes.push_back(0);
      if ((v >> k) & 1u) bytes.back() = static_cast<uint8_t>(bytes.back() | (1u << (bits & 7u)));
    }
  }
};

// The codes of one row of n nodes (masks m, policy codes own).
std::vector<uint8_t> row_codes(const uint8_t* m, const uint8_t* own, uint32_t n) {
  std::vector<std::array<uint64_t, 3>> cost(n);
  std::vector<std::array<uint8_t, 3>> from(n);  // the previous node's code on the best path
  for (uint32_t j = 0; j < n; ++j)
    for (uint8_t a = 0; a < 3; ++a) {
      cost[j][a] = kNever;
      if ((m[j] & kMaskOfCode[a]) == 0) continue;
      const uint64_t miss = own[j] != a ? 1u : 0u;
      if (j == 0) {
        cost[j][a] = kRun + miss;
        from[j][a] = a;
        continue;
      }
      uint64_t best = cost[j - 1][a];
      uint8_t prev = a;
      for (uint8_t b = 0; b < 3; ++b)
        if (b != a && cost[j - 1][b] != kNever && (best == kNever || cost[j - 1][b] + kRun < best))
          best = cost[j - 1][b] + kRun, prev = b;
      if (best == kNever) continue;
      cost[j][a] = best + miss;
      from[j][a] = prev;
    }
  uint8_t a = 0;
  for (uint8_t b = 1; b < 3; ++b)
    if (cost[n - 1][b] < cost[n - 1][a]) a = b;
  if (cost[n - 1][a] == kNever) throw std::invalid_argument("encode_runs: a node has no admissible action");
  std::vector<uint8_t> codes(n);
  for (uint32_t j = n; j-- > 0;) {
    codes[j] = a;
    a = from[j][a];
  }
  return codes;
}

}  // namespace

std::vector<uint8_t> encode_runs(const GridSpec& g, const std::vector<int8_t>& policy, const std::vector<uint8_t>& masks) {
  const uint32_t nodes = grid_size(g);
  if (policy.size() != nodes || masks.size() != nodes)
    throw std::invalid_argument("encode_runs: " + std::to_string(policy.size()) + " actions and " +
                                std::to_string(masks.size()) + " masks for a grid of " + std::to_string(nodes) + " nodes");
  const uint32_t last = g.axis[g.dims - 1].count, rows = nodes / last;
  const uint32_t L = fmt::runs_position_bits(last);
  std::vector<uint8_t> own(nodes);
  for (uint32_t i = 0; i < nodes; ++i) {
    if (policy[i] < -1 || policy[i] > 1)
      throw std::invalid_argument("encode_runs: action " + std::to_string(static_cast<int>(policy[i])) + " at node " +
                                  std::to_string(i) + " is not -1, 0 or +1");
    own[i] = packed2_code(policy[i]);
  }
  // Per row its first code, and an entry per later run: (start | turn << L).
  std::vector<uint8_t> first(rows);
  std::vector<uint32_t> entries;
  std::vector<uint64_t> begin(static_cast<size_t>(rows) + 1, 0);
  for (uint32_t r = 0; r < rows; ++r) {
    const size_t at = static_cast<size_t>(r) * last;
    const std::vector<uint8_t> codes = row_codes(&masks[at], &own[at], last);
    first[r] = codes[0];
    for (uint32_t j = 1; j < last; ++j)
      if (codes[j] != codes[j - 1]) entries.push_back(j | (codes[j] == (codes[j - 1] + 1u) % 3u ? 0u : 1u) << L);
    begin[r + 1] = entries.size();
  }
  // B is the bit width of the most entries the table's bytes could hold (the runtime's
  // runs_entry_bits of the final size): grow it from the entries' own width until the
  // size it gives asks for no more (sizes grow with B, so this ends within a few steps).
  const uint32_t W = L + 1;
  uint32_t B = 1;
  while (B < 30 && (entries.size() >> B) != 0) ++B;
  for (;;) {
    const uint64_t size = fmt::runs_entries_at(rows, B) + (entries.size() * W + 7) / 8;
    const uint32_t need = fmt::runs_entry_bits(size, W);
    if (need <= B) break;
    B = need;
  }
  if ((entries.size() >> B) != 0 || B != fmt::runs_entry_bits(fmt::runs_entries_at(rows, B) + (entries.size() * W + 7) / 8, W))
    throw std::invalid_argument("encode_runs: " + std::to_string(entries.size()) + " runs do not fit 30-bit entry numbers");
  BitWriter t;
  t.put('R', 8);
  t.put(fmt::kRunsVersion, 8);
  t.put(L, 8);
  t.put(B, 8);
  for (uint32_t r = 0; r <= rows; ++r) t.put(begin[r] | static_cast<uint64_t>(r < rows ? first[r] : 0u) << B, B + 2);
  t.put(0, static_cast<uint32_t>((8 - t.bits % 8) % 8));  // the entries start on a byte
  for (uint32_t e : entries) t.put(e, L + 1);
  return t.bytes;
}

}  // namespace tern::gen
