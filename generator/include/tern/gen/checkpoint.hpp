// Checkpoints of a running solve (SolveState), so that `tern solve --resume` continues
// after any kill and ends bit-identical to an uninterrupted solve.
#pragma once

#include <string>

#include "tern/gen/solver.hpp"

namespace tern::gen {

// Checkpoint files, in the artifact's container (versioned, checksummed, zstd-compressed,
// the same bytes on any host); written atomically.
void write_checkpoint(const SolveState& s, const std::string& path);
// Throws ArtifactError ("<path>: not a usable checkpoint (...); delete it and solve from
// the start") for a damaged or foreign file, std::runtime_error when it cannot be read.
SolveState read_checkpoint(const std::string& path);

}  // namespace tern::gen
