// Table formats: names, admissible masks, encode_table (encode + verify through the
// runtime's decoder) and decode_table.
#include <zstd.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "tern/gen/encode.hpp"
#include "tern/gen/grid_nodes.hpp"
#include "tern/policy.hpp"

namespace tern::gen {

const char* table_format_name(TableFormat f) {
  switch (f) {
    case TableFormat::automatic: return "auto";
    case TableFormat::packed2: return "packed2";
    case TableFormat::base3: return "base3";
    case TableFormat::blocks: return "blocks";
    case TableFormat::blocks_flat: return "blocks-flat";
    case TableFormat::runs: return "runs";
  }
  return "unknown";
}

std::vector<TableFormat> concrete_table_formats() {
  return {TableFormat::packed2, TableFormat::base3, TableFormat::blocks_flat, TableFormat::blocks, TableFormat::runs};
}

std::optional<TableFormat> parse_table_format(std::string_view text) {
  if (text == "auto") return TableFormat::automatic;
  for (TableFormat f : concrete_table_formats())
    if (text == table_format_name(f)) return f;
  return std::nullopt;
}

Encoding encoding_of(TableFormat f) {
  switch (f) {
    case TableFormat::packed2: return Encoding::packed2;
    case TableFormat::base3: return Encoding::base3;
    case TableFormat::blocks:
    case TableFormat::blocks_flat: return Encoding::blocks;
    case TableFormat::runs: return Encoding::runs;
    case TableFormat::automatic: break;
  }
  throw std::invalid_argument("encoding_of: the automatic format has no encoding of its own");
}

namespace {
uint8_t bit_of(int8_t a) { return a > 0 ? kAdmitPos : (a < 0 ? kAdmitNeg : kAdmitZero); }
}  // namespace

std::vector<uint8_t> action_masks(const std::vector<int8_t>& policy, const std::vector<uint8_t>& admissible,
                                  bool lossless) {
  const bool use = !lossless && !admissible.empty();
  if (use && admissible.size() != policy.size())
    throw std::invalid_argument("action_masks: " + std::to_string(admissible.size()) + " admissible sets for " +
                                std::to_string(policy.size()) + " nodes");
  std::vector<uint8_t> m(policy.size());
  for (size_t i = 0; i < policy.size(); ++i) {
    const int8_t p = policy[i];
    if (p < -1 || p > 1)
      throw std::invalid_argument("action_masks: action " + std::to_string(static_cast<int>(p)) + " at node " +
                                  std::to_string(i) + " is not -1, 0 or +1");
    m[i] = bit_of(p);
    if (use) {
      // Not necessarily holding the policy's action: the solver's greedy rule gives 0
      // on an exact tie of -torque and +torque, even when 0 itself is not admissible.
      if (admissible[i] == 0 || admissible[i] > 7)
        throw std::invalid_argument("action_masks: node " + std::to_string(i) + " has admissible bits " +
                                    std::to_string(admissible[i]) + "; the artifact is inconsistent: solve it again");
      m[i] = admissible[i];
    }
  }
  return m;
}

std::vector<int8_t> decode_table(const GridSpec& g, Encoding e, const std::vector<uint8_t>& bytes, size_t* bad) {
  const PolicyView v{&g, 1.0f, e, bytes.data(), static_cast<uint32_t>(bytes.size())};
  if (bytes.empty() || check_view(v) != Status::ok)
    throw std::invalid_argument(std::string("decode_table: the table fails check_view"));
  const uint32_t n = grid_size(g);
  std::vector<int8_t> out(n);
  uint32_t idx[kMaxAxes] = {0, 0, 0, 0};
  size_t reserved_nodes = 0;
  for (uint32_t i = 0; i < n; ++i) {
    bool reserved = false;
    out[i] = detail::decode(v, i, &reserved, idx);
    reserved_nodes += reserved;
    for (uint32_t d = g.dims; d-- > 0;) {  // next node: last axis fastest
      if (++idx[d] < g.axis[d].count) break;
      idx[d] = 0;
    }
  }
  if (bad) *bad = reserved_nodes;
  return out;
}

EncodedTable encode_table(const GridSpec& g, const std::vector<int8_t>& policy, const std::vector<uint8_t>& masks,
                          TableFormat format) {
  if (format == TableFormat::automatic) {
    EncodedTable best;
    bool have = false;
    for (TableFormat f : concrete_table_formats()) {
      EncodedTable t;
      try {
        t = encode_table(g, policy, masks, f);
      } catch (const std::invalid_argument&) {
        if (f == TableFormat::packed2) throw;  // the reference must always encode
        continue;  // a grid this format cannot hold (e.g. blocks: an axis over 2^15 nodes)
      }
      if (!have || t.bytes.size() < best.bytes.size()) best = std::move(t), have = true;
    }
    return best;
  }
  if (masks.size() != policy.size() || policy.size() != grid_size(g))
    throw std::invalid_argument("encode_table: " + std::to_string(policy.size()) + " actions and " +
                                std::to_string(masks.size()) + " masks for a grid of " + std::to_string(grid_size(g)) +
                                " nodes");
  // Seam nodes (the mirror axis at 0 or pi) come in pairs that the mirror contract
  // ties together, u(Mx) = -u(x): they keep the policy's own actions (which the solver
  // made agree), so that no choice among admissible actions can break the contract.
  std::vector<uint8_t> free = masks;
  std::vector<std::pair<uint32_t, uint32_t>> seam;
  for (const auto& pair : mirror_pairs(g)) {
    free[pair.first] = bit_of(policy[pair.first]);
    seam.push_back(pair);
  }
  EncodedTable t;
  t.format = format;
  t.encoding = encoding_of(format);
  switch (format) {
    case TableFormat::packed2:
      t.bytes = encode_packed2(policy);
      t.layout = "packed2: 4 nodes per byte";
      break;
    case TableFormat::base3:
      t.bytes = encode_base3(policy);
      t.layout = "base3: 5 nodes per byte";
      break;
    case TableFormat::blocks:
    case TableFormat::blocks_flat: {
      BlocksShape shape;
      t.bytes = encode_blocks_best(g, free, format == TableFormat::blocks_flat, &shape);
      t.layout = std::string(table_format_name(format)) + ": " + describe(shape, g.dims);
      break;
    }
    case TableFormat::runs:
      t.bytes = encode_runs(g, policy, free);
      t.layout = "runs: rows of " + std::to_string(g.axis[g.dims - 1].count) + " nodes along the last axis";
      break;
    case TableFormat::automatic: break;
  }
  size_t bad = 0;
  const std::vector<int8_t> back = decode_table(g, t.encoding, t.bytes, &bad);
  if (bad) throw std::logic_error("encode_table: " + std::to_string(bad) + " nodes decode to the reserved code");
  // Lossless formats store the policy itself (checked below), whose action may lie
  // outside its admissible set (the -torque/+torque tie rule); the others must give
  // an admissible action everywhere.
  const bool lossless = format == TableFormat::packed2 || format == TableFormat::base3;
  bool exact = true;
  for (size_t i = 0; i < back.size(); ++i) {
    if (!lossless && (bit_of(back[i]) & free[i]) == 0)
      throw std::logic_error(std::string("encode_table: ") + table_format_name(format) + " (" + t.layout +
                             ") decodes node " + std::to_string(i) + " to " + std::to_string(back[i]) +
                             ", outside its admissible set " + std::to_string(free[i]) + " (internal error)");
    if (back[i] != policy[i]) exact = false;
  }
  for (const auto& [i, m] : seam)
    if (back[m] != -back[i])
      throw std::logic_error("encode_table: the table breaks the mirror contract at node " + std::to_string(i) +
                             " (internal error)");
  if (lossless && !exact)
    throw std::logic_error("encode_table: a lossless format does not decode to the policy (internal error)");
  t.exact = exact;
  return t;
}

size_t zstd_size(const std::vector<uint8_t>& bytes, int level) {
  std::vector<uint8_t> out(ZSTD_compressBound(bytes.size()));
  const size_t n = ZSTD_compress(out.data(), out.size(), bytes.data(), bytes.size(), level);
  if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
  return n;
}

std::vector<uint8_t> blocks_path_lengths(const GridSpec& g, const std::vector<uint8_t>& t) {
  const uint32_t n = grid_size(g);
  std::vector<uint8_t> depth(n, 0);
  uint32_t idx[kMaxAxes] = {0, 0, 0, 0};
  for (uint32_t i = 0; i < n; ++i) {
    uint32_t levels = 0;
    fmt::blocks_walk(t.data(), t.size(), idx, &levels);  // the runtime's own walk
    depth[i] = static_cast<uint8_t>(levels);
    for (uint32_t d = g.dims; d-- > 0;) {
      if (++idx[d] < g.axis[d].count) break;
      idx[d] = 0;
    }
  }
  return depth;
}

std::vector<uint32_t> runs_entries_read(const GridSpec& g, const std::vector<uint8_t>& t) {
  const uint32_t n = grid_size(g), last = g.axis[g.dims - 1].count;
  std::vector<uint32_t> reads(n, 0);
  for (uint32_t i = 0; i < n; ++i) fmt::runs_code(t.data(), t.size(), n / last, last, i / last, i % last, &reads[i]);
  return reads;
}

}  // namespace tern::gen
