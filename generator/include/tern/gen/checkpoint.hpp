// Checkpoints of a running solve (SolveState), so that `tern solve --resume` continues
// after any kill and ends bit-identical to an uninterrupted solve.
#pragma once

#include <string>

#include "tern/gen/solver.hpp"

namespace tern::gen {

// Checkpoint files: versioned, checksummed, zstd-compressed; written atomically.
void write_checkpoint(const SolveState& s, const std::string& path);
SolveState read_checkpoint(const std::string& path);  // throws ArtifactError when unusable

}  // namespace tern::gen
