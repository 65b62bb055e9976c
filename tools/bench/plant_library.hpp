// `tern bench`'s plant-library row: the transitions of a model compiled into a plant
// library (tern_add_plant(), `tern --plants`) against the same model built into tern,
// on the same grid, in this process. The library is tools/'s tern_bench_pendulum_library
// (tern::plants::Pendulum4 registered as "pendulum-library"), built beside tern.
//
// Measured: Plant::hold() for every sampled node of the grid (at most max_nodes, evenly
// strided) and each of the three actions, in batches of gen::kLanes as the solver
// integrates them, one thread; the two plants alternate, repetitions times, and each
// gives its fastest pass (other work on a shared machine only adds time). ns per state-action = time / (nodes x 3). The first pass of each
// (a warm-up) also records every end state: the two must agree bit for bit.
#pragma once

#include <cstdint>
#include <string>

#include "tern/gen/spec.hpp"

namespace tern::bench {

struct PlantLibraryFigures {
  std::string what;           // e.g. "plant library vs built in: pendulum-4d transitions"
  std::string library;        // the file loaded
  std::string builtin, loaded;  // the two plant names
  uint64_t grid_nodes = 0, state_actions = 0;  // the grid's, and per timed pass
  int repetitions = 0;
  double ns_builtin = 0, ns_library = 0;  // ns per state-action, fastest pass
  bool identical = false;  // the same end states and hold ends, bit for bit
  double ratio() const { return ns_builtin > 0 ? ns_library / ns_builtin : 0; }
};

// Loads `library` (unless its plant is registered already) and times spec's plant
// against the library's plant `loaded` on spec's grid. Throws std::runtime_error with
// the reason when the library is missing, refused or lacks that plant.
PlantLibraryFigures bench_plant_library(const std::string& library, const std::string& loaded,
                                        const gen::ProblemSpec& spec, uint64_t max_nodes, int repetitions);

}  // namespace tern::bench
