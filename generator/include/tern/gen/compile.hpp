// The policy compiler: artifact -> encoded table (tern/gen/encode.hpp) -> C++ header
// for firmware.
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
#include "tern/gen/encode.hpp"
#include "tern/gen/text.hpp"  // hex_float_literal
#include "tern/policy.hpp"

namespace tern::gen {

// An artifact or option that cannot be compiled: the message says what and what to do.
class CompileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// How the table is stored in the generated code.
enum class TableStorage : uint8_t {
  automatic = 0,  // array up to kArrayStorageMaxBytes, string above
  array = 1,      // alignas(16) constexpr uint8_t kTable[] = {0x.., ...}: readable, slow to compile when big
  string = 2,     // the same bytes as one string literal of \xNN escapes: ~10x faster to compile
  incbin = 3,     // the bytes in a .bin beside the header, pulled into .rodata by a .S (.incbin)
};
inline constexpr size_t kArrayStorageMaxBytes = 64 * 1024;

const char* table_storage_name(TableStorage f);
std::optional<TableStorage> parse_table_storage(std::string_view text);  // "auto", "array", "string", "incbin"
TableStorage resolve_table_storage(TableStorage requested, size_t table_bytes);  // automatic -> array or string

// A lookup measured on a target: one record of tools/embedded.sh's results.txt.
struct MeasuredLookup {
  std::string record;   // the record kind: lookup (seeded states), lookup_edges, lookup_worst, lookup_nodes
  std::string cpu;      // e.g. cortex-m4f
  std::string mode;     // compiled, fixed, ...
  uint64_t table_bytes = 0;
  uint32_t table_fnv1a = 0;
  uint32_t states = 0, instr_max = 0;
};

struct CompileOptions {
  // C identifier naming namespace tern_policy_<name>: a letter, then letters, digits
  // and single underscores, at most 48 characters. Empty: derived from spec.name.
  std::string name;
  TableStorage table_storage = TableStorage::automatic;
  // The table's format (see TableFormat); lossless: no admissible freedom.
  TableFormat format = TableFormat::packed2;
  bool lossless = false;
  // incbin only: the .bin file name the .S refers to (looked up on the assembler's
  // include path). Empty: "policy_<name>.bin".
  std::string incbin_file;
  // Lookups measured on the target (tools/embedded.sh's records, `tern compile
  // --embedded-results`): when given, the header states the Cortex-M4F worst case of the
  // records of its own table (matched by size and FNV-1a), and compiling fails when none is.
  std::vector<MeasuredLookup> measured;
};

// The name `tern compile` uses when --name is not given: spec.name with every
// character outside [A-Za-z0-9_] turned into '_' (runs collapsed), "p_" before a
// leading digit or underscore, "policy" when nothing is left.
std::string default_policy_name(const ProblemSpec& spec);
// Throws CompileError naming the rule broken and a valid alternative.
void validate_policy_name(const std::string& name);

struct CompiledPolicy {
  std::string name;            // validated identifier
  TableStorage storage = TableStorage::array;  // resolved, never automatic
  uint32_t nodes = 0;
  TableFormat format = TableFormat::packed2;  // resolved, never automatic
  Encoding encoding = Encoding::packed2;
  bool exact = true;           // the table decodes to the artifact's policy itself
  std::string layout;          // what encode_table said about the table
  std::vector<uint8_t> table;  // the encoded table (the .bin content for incbin)
  std::string header;          // the C++ header
  std::string assembly;        // incbin only: the .S that defines the table symbol
  std::string incbin_file;     // incbin only: the .bin name the .S refers to
  // From CompileOptions::measured: the Cortex-M4F worst cases of this table's records
  // (0: none measured), over `worst_states` states of the record kinds in worst_records.
  uint32_t worst_compiled = 0, worst_fixed = 0, worst_states = 0;
  std::string worst_records;
};

// Verifies the artifact (policy size equals the grid's node count, every action is
// -1/0/+1, the torque is finite and positive, the grid passes tern::check_view) and
// generates the header (and, for incbin, the assembly). Throws CompileError.
CompiledPolicy compile_policy(const Artifact& a, const CompileOptions& options);
std::string generate_header(const Artifact& a, const CompileOptions& options);

}  // namespace tern::gen
