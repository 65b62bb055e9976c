// The interpolated value of a state on a 2-D grid, through the runtime's fold and
// locate, in double: the brute-force Bellman references of the value-iteration and
// robust-backup tests.
#pragma once

#include <cstdint>
#include <vector>

#include "tern/tern.hpp"

namespace tern::test {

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
