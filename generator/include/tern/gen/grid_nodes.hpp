// Grid helpers the generator needs beyond the runtime's index math (tern/grid.hpp):
// where a node sits, and which stored node the mirror maps it onto. Pure functions of
// the grid; the solver, the encoders and the header compiler all read them.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "tern/gen/spec.hpp"

namespace tern::gen {

// Node coordinates (radians, rad/s) of a flat node index.
void node_state(const GridSpec& g, uint32_t node, float* x);

// The stored node that node's reflection Mx lands on without being folded back, or
// -1. Only nodes on theta1 = 0 or pi (grids with nodes there) have one; the mirror
// contract then requires policy[partner] = -policy[node] (a self-mirror node: 0).
int64_t mirror_partner(const GridSpec& g, uint32_t node);

// Every node that has a mirror partner, with it, in node order: what a loop of
// mirror_partner over all nodes finds, from the seam slabs alone.
std::vector<std::pair<uint32_t, uint32_t>> mirror_pairs(const GridSpec& g);

}  // namespace tern::gen
