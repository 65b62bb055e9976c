#include "tern/gen/exchange.hpp"

#include <cstdlib>
#include <cstring>

namespace tern::gen {

void Exchange::abort(int code) { std::_Exit(code); }

void Exchange::gather(const void* slice, NodeRange range, size_t width, void* all) {
  char* to = static_cast<char*>(all) + static_cast<size_t>(range.first) * width;
  if (slice != to) std::memmove(to, slice, static_cast<size_t>(range.size()) * width);
}

int launched_ranks() {
  // Open MPI, MPICH/Hydra (and Intel MPI), a SLURM job step.
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"})
    if (const char* v = std::getenv(name)) {
      const int n = std::atoi(v);
      if (n > 0) return n;
    }
  return 1;
}

}  // namespace tern::gen
