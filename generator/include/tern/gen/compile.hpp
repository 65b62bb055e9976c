// The policy compiler: artifact -> packed table -> C++ header for firmware.
//
// The header defines, in namespace tern_policy_<name>, constexpr data for
// tern/policy.hpp: kGrid, kTorque, kEncoding, kNodes, kTableBytes, kTable, kSpecHash
// and kView (a tern::PolicyView), plus a banner, a format-version static_assert
// and compile-time checks of its own consistency. Same artifact and options ->
// byte-identical output (no timestamps, no paths, floats as exact hex literals).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "tern/gen/artifact.hpp"
#include "tern/policy.hpp"

namespace tern::gen {

// An artifact or option that cannot be compiled: the message says what and what to do.
class CompileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How the table is written out.
enum class TableForm : uint8_t {
  automatic = 0,  // array up to kArrayFormMaxBytes, string above
  array = 1,      // alignas(16) constexpr uint8_t kTable[] = {0x.., ...}: readable, slow to compile when big
  string = 2,     // the same bytes as one string literal of \xNN escapes: ~10x faster to compile
  incbin = 3,     // the bytes in a .bin beside the header, pulled into .rodata by a .S (.incbin)
};
inline constexpr size_t kArrayFormMaxBytes = 64 * 1024;

const char* table_form_name(TableForm f);
std::optional<TableForm> parse_table_form(std::string_view text);  // "auto", "array", "string", "incbin"
TableForm resolve_table_form(TableForm requested, size_t table_bytes);  // automatic -> array or string

// ---- Table formats (`tern compile --format`); the encoders live in encode_*.cpp ----
//
//   packed2      2 bits per node (lossless), the reference.
//   base3        5 nodes per byte (lossless, 1.6 bits per node).
//   blocks       a multi-level block dictionary (Encoding::blocks): a 2^k-ary tree over
//                the grid, uniform sub-boxes cut off, identical sub-boxes stored once;
//                the level shapes are searched for the smallest table.
//   blocks-flat  the same encoding with two levels only: one index of block ids over the
//                grid and a dictionary of distinct packed blocks (the classic block
//                dictionary; kept for comparison).
//   auto         the smallest of the above.
// Unless lossless is asked for, every encoder may give a node any action of its
// admissible set (the artifact's kAdmit* bits: Q within admissible_delta of the best),
// and picks the ones that compress best ("determinisation"); base3 and packed2 store
// the policy's own actions.
enum class TableFormat : uint8_t { automatic = 0, packed2 = 1, base3 = 2, blocks = 3, blocks_flat = 4 };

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
// blocks-flat; seam nodes, on theta1 = 0 or pi, keep the policy's action so that the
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

// Every node's action through the runtime's decoder (tern/policy.hpp), for any encoding.
// *bad counts nodes that decode to the reserved code (a corrupt table).
std::vector<int8_t> decode_table(const GridSpec& g, Encoding e, const std::vector<uint8_t>& bytes,
                                 size_t* bad = nullptr);

// zstd at `level` of some bytes: a size reference without random access (`tern bench`).
size_t zstd_size(const std::vector<uint8_t>& bytes, int level);
// Per node, how many levels a blocks lookup reads (1 .. levels), for timing the worst case.
std::vector<uint8_t> blocks_path_lengths(const GridSpec& g, const std::vector<uint8_t>& table);

struct CompileOptions {
  // C identifier naming namespace tern_policy_<name>: a letter, then letters, digits
  // and single underscores, at most 48 characters. Empty: derived from spec.name.
  std::string name;
  TableForm table_form = TableForm::automatic;
  // The table's format (see TableFormat); lossless: no admissible freedom.
  TableFormat format = TableFormat::packed2;
  bool lossless = false;
  // incbin only: the .bin file name the .S refers to (looked up on the assembler's
  // include path). Empty: "policy_<name>.bin".
  std::string incbin_file;
};

// The name `tern compile` uses when --name is not given: spec.name with every
// character outside [A-Za-z0-9_] turned into '_' (runs collapsed), "p_" before a
// leading digit or underscore, "policy" when nothing is left.
std::string default_policy_name(const ProblemSpec& spec);
// Throws CompileError naming the rule broken and a valid alternative.
void validate_policy_name(const std::string& name);

// packed2: node i at byte i/4, bits 2*(i%4) (LSB first); 00 = 0, 01 = +1, 10 = -1.
// Throws std::invalid_argument for a value other than -1, 0, +1.
std::vector<uint8_t> encode_packed2(const std::vector<int8_t>& policy);
// The inverse, by the runtime's decoder (reserved code 11 -> 0).
std::vector<int8_t> decode_packed2(const std::vector<uint8_t>& table, size_t nodes);

struct CompiledPolicy {
  std::string name;            // validated identifier
  TableForm form = TableForm::array;  // resolved, never automatic
  uint32_t nodes = 0;
  TableFormat format = TableFormat::packed2;  // resolved, never automatic
  Encoding encoding = Encoding::packed2;
  bool exact = true;           // the table decodes to the artifact's policy itself
  std::string layout;          // what encode_table said about the table
  std::vector<uint8_t> table;  // the encoded table (the .bin content for incbin)
  std::string header;          // the C++ header
  std::string assembly;        // incbin only: the .S that defines the table symbol
  std::string incbin_file;     // incbin only: the .bin name the .S refers to
};

// Verifies the artifact (policy size equals the grid's node count, every action is
// -1/0/+1, the torque is finite and positive, the grid passes tern::check_view) and
// generates the header (and, for incbin, the assembly). Throws CompileError.
CompiledPolicy compile_policy(const Artifact& a, const CompileOptions& options);
std::string generate_header(const Artifact& a, const CompileOptions& options);

// A float as an exact C++ hex-float literal with the f suffix, e.g. 0x1.921fb6p+1f.
// Throws std::invalid_argument for NaN or infinity.
std::string hex_float_literal(float f);

}  // namespace tern::gen
