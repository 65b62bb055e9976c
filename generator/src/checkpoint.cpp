// Solve checkpoints: enough state to continue value iteration after a kill, in the
// container of container.hpp (magic "TERNCKPT", kVersion).
//
// Sections (all required):
//   meta    text, "spec_hash=<16 lowercase hex digits>\n" then "sweeps=<decimal u32>\n"
//   values  f32 per entry of the ghost-extended value array (IEEE-754 bits, little-endian)
//   policy  i8 per node, in {-1, 0, +1}
//   log     SweepRecord per sweep, as in the artifact; exactly `sweeps` of them
#include "tern/gen/checkpoint.hpp"

#include "tern/gen/container.hpp"
#include "tern/gen/text.hpp"

namespace tern::gen {
namespace {

// Version 1 was a container of its own; it shares the magic, so such a file is
// reported as an unsupported version.
constexpr uint32_t kVersion = 2;

enum Kind : size_t { kMeta, kValues, kPolicy, kLog };
constexpr SectionKind kSections[] = {
    {"meta", Dtype::kText, true},
    {"values", Dtype::kF32, true},
    {"policy", Dtype::kI8, true},
    {"log", Dtype::kSweepRecords, true},
};

std::string explain(const std::string& origin, Flaw, const std::string& detail) {
  return origin + ": not a usable checkpoint (" + detail + "); delete it and solve from the start";
}

// Level 1: checkpoints are written during the solve, so speed beats size.
constexpr ContainerFormat kFormat = {
    {'T', 'E', 'R', 'N', 'C', 'K', 'P', 'T'}, kVersion, "checkpoint",
    kSections, sizeof kSections / sizeof kSections[0], 1, explain};

}  // namespace

void write_checkpoint(const SolveState& s, const std::string& path) {
  const std::string meta = "spec_hash=" + hex64(s.spec_hash) + "\n" +
                           "sweeps=" + std::to_string(s.sweeps) + "\n";
  const std::vector<uint8_t> bytes = write_container(
      kFormat, {{kMeta, {meta.begin(), meta.end()}},
                f32_section(kValues, s.values),
                byte_section(kPolicy, s.policy),
                {kLog, sweep_record_bytes(s.log)}});
  write_file_atomic(path, bytes.data(), bytes.size());
}

SolveState read_checkpoint(const std::string& path) {
  const std::vector<uint8_t> bytes = read_container_file(kFormat, path);
  const ContainerReader file(kFormat, bytes, path);
  SolveState s;
  read_meta_text(file, file.decompress(kMeta), {"spec_hash", "sweeps"},
                 [&](size_t key, std::string_view value) {
                   return key == 0 ? parse_hex64(value, &s.spec_hash) : parse_u32(value, &s.sweeps);
                 });
  if (file.raw_size(kValues) % 4 != 0)
    file.fail("values section size " + std::to_string(file.raw_size(kValues)) +
              " is not a whole number of 4-byte floats");
  if (file.raw_size(kLog) != uint64_t{s.sweeps} * kSweepRecordSize)
    file.fail("log section size " + std::to_string(file.raw_size(kLog)) + " is not " +
              std::to_string(s.sweeps) + " sweep records of 12 bytes");
  s.values = f32_values(file.decompress(kValues));
  const std::vector<uint8_t> policy = file.decompress(kPolicy);
  s.policy.resize(policy.size());
  for (size_t i = 0; i < policy.size(); ++i) {
    s.policy[i] = static_cast<int8_t>(policy[i]);
    if (s.policy[i] < -1 || s.policy[i] > 1)
      file.fail("policy entry at node " + std::to_string(i) + " is " + std::to_string(s.policy[i]) +
                ", not -1, 0 or +1");
  }
  s.log = sweep_records(file.decompress(kLog));
  return s;
}

}  // namespace tern::gen
