// Table encodings: a policy (one action per node) -> the bytes of a table that the
// runtime's decoders read (tern/policy.hpp, tern/formats.hpp), and back. Downstream of
// the solve's output (policy, admissible sets), upstream of header generation.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tern/gen/solution.hpp"
#include "tern/gen/spec.hpp"
#include "tern/policy.hpp"

namespace tern::gen {

// Table formats (`tern compile --format`); the encoders live in encode_*.cpp.
//
//   packed2      2 bits per node (lossless), the reference.
//   base3        5 nodes per byte (lossless, 1.6 bits per node).
//   blocks       a multi-level block dictionary (Encoding::blocks): a 2^k-ary tree over
//                the grid, uniform sub-boxes cut off, identical sub-boxes stored once;
//                the level shapes are searched for the smallest table.
//   blocks-flat  the same encoding with two levels only: one index of block ids over the
//                grid and a dictionary of distinct packed blocks (the classic block
//                dictionary; kept for comparison).
//   runs         each row along the last axis as runs of one action (Encoding::runs): a
//                row index, then per row the first action and each later run's start; the
//                fewest runs the admissible sets allow, then the most nodes on the policy's
//                own action. Small 2-D tables (the pendulum's), not 4-D ones.
//   auto         the smallest of the above.
// Unless lossless is asked for, every encoder may give a node any action of its
// admissible set (the artifact's kAdmit* bits: Q within admissible_delta of the best),
// and picks the ones that compress best ("determinisation"); base3 and packed2 store
// the policy's own actions.
enum class TableFormat : uint8_t { automatic = 0, packed2 = 1, base3 = 2, blocks = 3, blocks_flat = 4, runs = 5 };

const char* table_format_name(TableFormat f);                     // "auto", "packed2", ...
std::optional<TableFormat> parse_table_format(std::string_view text);
std::vector<TableFormat> concrete_table_formats();                // every format but auto
Encoding encoding_of(TableFormat f);                              // automatic: throws std::invalid_argument

// Per node, the actions an encoder may store (kAdmit* bits): the artifact's admissible
// sets (std::invalid_argument for an empty one), or, when `admissible` is empty or
// `lossless` is set, just the policy's action. An admissible set need not hold the
// policy's action: on an exact tie of -torque and +torque the solver's greedy rule
// picks 0 (mirror symmetry), admissible or not.
std::vector<uint8_t> action_masks(const std::vector<int8_t>& policy, const std::vector<uint8_t>& admissible,
                                  bool lossless);

// The shape of a blocks table: levels (1..fmt::kBlocksMaxLevels), and per level the
// bits of each axis it takes (level 0 first, the leaf level last).
struct BlocksShape {
  uint32_t levels = 0;
  uint8_t shift[fmt::kBlocksMaxLevels][kMaxAxes] = {};
};
std::string describe(const BlocksShape& s, uint32_t dims);  // e.g. "4 levels: 2x2x2x3 / 1x1x1x1 / ... (leaf)"

struct EncodedTable {
  TableFormat format = TableFormat::packed2;
  Encoding encoding = Encoding::packed2;
  std::vector<uint8_t> bytes;
  bool exact = true;        // decodes to the policy itself at every node
  std::string layout;       // one line for the header comment and `tern bench`
};

// Encodes and then decodes every node with the runtime's decoder, checking that it
// gives the policy's action (packed2, base3) or an action of masks[node] (blocks,
// blocks-flat, runs; seam nodes, on theta1 = 0 or pi, keep the policy's action so that the
// mirror contract holds): a failure is an internal error (std::logic_error).
// automatic: the smallest format.
EncodedTable encode_table(const GridSpec& g, const std::vector<int8_t>& policy, const std::vector<uint8_t>& masks,
                          TableFormat format);

// base3: node i is digit i % 5 of byte i / 5 (codes as packed2). Throws std::invalid_argument
// for an action other than -1, 0, +1.
std::vector<uint8_t> encode_base3(const std::vector<int8_t>& policy);
// blocks with a given shape (std::invalid_argument when it does not fit the grid), and
// the search over shapes: flat = two levels only. *shape_out gets the shape used.
std::vector<uint8_t> encode_blocks(const GridSpec& g, const std::vector<uint8_t>& masks, const BlocksShape& shape);
std::vector<uint8_t> encode_blocks_best(const GridSpec& g, const std::vector<uint8_t>& masks, bool flat,
                                        BlocksShape* shape_out = nullptr);

// runs: per row along the last axis, the fewest runs of one action with every node's
// action in masks[node], and among those the most nodes on policy[node].
std::vector<uint8_t> encode_runs(const GridSpec& g, const std::vector<int8_t>& policy, const std::vector<uint8_t>& masks);

// Every node's action through the runtime's decoder (tern/policy.hpp), for any encoding.
// *bad counts nodes that decode to the reserved code (a corrupt table).
std::vector<int8_t> decode_table(const GridSpec& g, Encoding e, const std::vector<uint8_t>& bytes,
                                 size_t* bad = nullptr);

// zstd at `level` of some bytes: a size reference without random access (`tern bench`).
size_t zstd_size(const std::vector<uint8_t>& bytes, int level);
// Per node, how many levels a blocks lookup reads (1 .. levels), for timing the worst case.
std::vector<uint8_t> blocks_path_lengths(const GridSpec& g, const std::vector<uint8_t>& table);
// Per node, how many run entries a runs lookup reads (the runtime's own loop), likewise.
std::vector<uint32_t> runs_entries_read(const GridSpec& g, const std::vector<uint8_t>& table);

// packed2: node i at byte i/4, bits 2*(i%4) (LSB first); 00 = 0, 01 = +1, 10 = -1.
// Throws std::invalid_argument for a value other than -1, 0, +1.
std::vector<uint8_t> encode_packed2(const std::vector<int8_t>& policy);
// The inverse, by the runtime's decoder (reserved code 11 -> 0).
std::vector<int8_t> decode_packed2(const std::vector<uint8_t>& table, size_t nodes);

}  // namespace tern::gen
