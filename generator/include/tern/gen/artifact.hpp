// The .tern artifact: everything a solve produced, in one versioned, checksummed,
// zstd-compressed container. Written atomically (temporary file, then rename).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tern/gen/container.hpp"  // ArtifactError
#include "tern/gen/solution.hpp"
#include "tern/gen/spec.hpp"

namespace tern::gen {

inline constexpr uint32_t kArtifactVersion = 1;

struct Artifact {
  std::string generator_version;  // e.g. "0.1.0"
  ProblemSpec spec;               // parsed from the stored canonical TOML
  std::string spec_toml;          // canonical TOML text (to_toml(spec))
  uint64_t spec_hash = 0;         // spec_hash(spec)
  uint32_t sweeps = 0;
  bool converged = false;
  std::vector<float> values;      // one per node of the stored half, last axis fastest
  std::vector<int8_t> policy;     // one per node: -1, 0, +1 (times spec.torque)
  std::vector<uint8_t> admissible;  // optional, one per node: kAdmit* bits
  std::vector<SweepRecord> log;
};

// The artifact of a finished solve of spec: its values, policy, admissible sets and log
// (moved out of result), stamped with this generator's version and the spec's hash.
Artifact make_artifact(const ProblemSpec& spec, SolveResult&& result);

// Writes atomically; throws std::runtime_error naming the path on I/O failure.
void write_artifact(const Artifact& a, const std::string& path);
// Reads and verifies every section; throws ArtifactError on anything wrong.
// A file that cannot be opened or read throws plain std::runtime_error ("cannot read
// <path>: <reason>"): an I/O problem, not a bad artifact.
Artifact read_artifact(const std::string& path);
Artifact parse_artifact(const std::vector<uint8_t>& bytes, const std::string& origin);
// Deterministic: equal artifacts give equal bytes. spec_toml and spec_hash are derived
// from spec (empty/0 are filled in). Throws std::invalid_argument for an artifact the
// reader would reject (sizes not matching the grid, policy outside {-1,0,1}, ...).
std::vector<uint8_t> serialize_artifact(const Artifact& a);

// numpy .npy export (float32, C order) of the value function.
void write_npy(const std::string& path, const std::vector<float>& data,
               const std::vector<uint32_t>& shape);


}  // namespace tern::gen
