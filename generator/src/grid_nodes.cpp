#include "tern/gen/grid_nodes.hpp"

#include <algorithm>

namespace tern::gen {

void node_state(const GridSpec& g, uint32_t node, float* x) {
  for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) {
    const uint32_t i = node % g.axis[d].count;
    node /= g.axis[d].count;
    x[d] = g.axis[d].min + g.axis[d].step * static_cast<float>(i);
  }
}

namespace {

constexpr float kSeam = 1e-5f;

// Off the seams a node's reflection is folded back.
bool on_seam(float theta) { return !(theta > kSeam && theta < kPi - kSeam); }

}  // namespace

int64_t mirror_partner(const GridSpec& g, uint32_t node) {
  if (mirror_axis(g) < 0) return -1;
  float x[kMaxAxes] = {0, 0, 0, 0}, y[kMaxAxes] = {0, 0, 0, 0};
  node_state(g, node, x);
  if (!on_seam(x[mirror_axis(g)])) return -1;
  for (uint32_t d = 0; d < g.dims; ++d) y[d] = -x[d];
  const NodeRef r = nearest_node(g, y);
  return r.sign > 0 && r.status == Status::ok ? static_cast<int64_t>(r.index) : -1;
}

std::vector<std::pair<uint32_t, uint32_t>> mirror_pairs(const GridSpec& g) {
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  const int m = mirror_axis(g);
  if (m < 0) return pairs;
  uint32_t outer = 1, inner = 1;
  for (int d = 0; d < m; ++d) outer *= g.axis[d].count;
  for (uint32_t d = static_cast<uint32_t>(m) + 1; d < g.dims; ++d) inner *= g.axis[d].count;
  const Axis& a = g.axis[m];
  std::vector<uint32_t> seam;
  for (uint32_t k = 0; k < a.count; ++k) {
    float x[kMaxAxes] = {0, 0, 0, 0};
    node_state(g, k * inner, x);  // the slab's first node, as mirror_partner places it
    if (!on_seam(x[m])) continue;
    for (uint32_t o = 0; o < outer; ++o)
      for (uint32_t i = 0; i < inner; ++i) seam.push_back((o * a.count + k) * inner + i);
  }
  std::sort(seam.begin(), seam.end());
  for (const uint32_t node : seam) {
    const int64_t p = mirror_partner(g, node);
    if (p >= 0) pairs.emplace_back(node, static_cast<uint32_t>(p));
  }
  return pairs;
}

}  // namespace tern::gen
