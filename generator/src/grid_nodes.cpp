#include "tern/gen/grid_nodes.hpp"

namespace tern::gen {

void node_state(const GridSpec& g, uint32_t node, float* x) {
  for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) {
    const uint32_t i = node % g.axis[d].count;
    node /= g.axis[d].count;
    x[d] = g.axis[d].min + g.axis[d].step * static_cast<float>(i);
  }
}

int64_t mirror_partner(const GridSpec& g, uint32_t node) {
  if (mirror_axis(g) < 0) return -1;
  float x[kMaxAxes] = {0, 0, 0, 0}, y[kMaxAxes] = {0, 0, 0, 0};
  node_state(g, node, x);
  const float t = x[mirror_axis(g)], seam = 1e-5f;
  if (t > seam && t < kPi - seam) return -1;  // off the seams: its reflection is folded back
  for (uint32_t d = 0; d < g.dims; ++d) y[d] = -x[d];
  const NodeRef r = nearest_node(g, y);
  return r.sign > 0 && r.status == Status::ok ? static_cast<int64_t>(r.index) : -1;
}

}  // namespace tern::gen
