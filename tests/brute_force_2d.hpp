// The pieces of a brute-force Bellman iteration on a small grid, shared by the
// value-iteration and robust-backup tests: where one hold from every node ends, in the
// solver's batches, and the interpolated value of a state (2-D) through the runtime's
// fold and locate, in double.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/tern.hpp"

namespace tern::test {

// Where one hold of action a from node i ends: next[i * 3 + a]. Same batches of kLanes
// consecutive nodes as the solver (the sub-step count is chosen per batch), so the
// tests compare sweeps, not integrators.
struct End {
  int kind;  // gen::HoldEnd
  float x[4];
};
inline std::vector<End> ends_of(const gen::ProblemSpec& s, const gen::Plant& plant) {
  using namespace gen;
  const GridSpec g = grid_of(s);
  const uint32_t n = grid_size(g);
  std::vector<End> next(static_cast<size_t>(n) * 3);
  for (uint32_t first = 0; first < n; first += kLanes)
    for (int a = 0; a < 3; ++a) {
      const int lanes = static_cast<int>(std::min<uint32_t>(kLanes, n - first));
      Batch b{};
      for (int l = 0; l < lanes; ++l) {
        float x[4] = {0, 0, 0, 0};
        node_state(g, first + static_cast<uint32_t>(l), x);
        for (uint32_t d = 0; d < g.dims; ++d) b.x[d][l] = x[d];
      }
      HoldEnd end[kLanes];
      plant.hold(b, lanes, static_cast<float>(s.torque) * static_cast<float>(a - 1), end);
      for (int l = 0; l < lanes; ++l) {
        End& e = next[(first + static_cast<uint32_t>(l)) * 3 + static_cast<uint32_t>(a)];
        e.kind = static_cast<int>(end[l]);
        for (uint32_t d = 0; d < g.dims; ++d) e.x[d] = b.x[d][l];
      }
    }
  return next;
}

inline double interpolate_2d(const GridSpec& g, const std::vector<double>& v, const float* x) {
  const Folded f = fold(g, x);
  bool out = false;
  const AxisCell c0 = locate(g.axis[0], f.x[0], &out), c1 = locate(g.axis[1], f.x[1], &out);
  double acc = 0;
  for (int corner = 0; corner < 4; ++corner) {
    const int32_t idx[4] = {c0.cell + (corner >> 1), c1.cell + (corner & 1), 0, 0};
    const double w = ((corner >> 1) ? c0.frac : 1 - c0.frac) * ((corner & 1) ? c1.frac : 1 - c1.frac);
    acc += w * v[corner_node(g, idx).index];
  }
  return acc;
}

}  // namespace tern::test
