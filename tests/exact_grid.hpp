// Grids on which one hold moves a node exactly onto a node (no interpolation), with a
// brute-force reference: every (node, action)'s successor and each node's holds to the
// goal by BFS. Shared by the tests of steps mode and of admissible sets by time.
#pragma once

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/spec.hpp"

namespace tern::gen::exact {

inline constexpr int kUnreached = -1;

inline AxisSpec rad_axis(const char* name, double half, double step) {
  AxisSpec a;
  a.name = name;
  a.kind = AxisKind::bounded;
  a.degrees = false;
  a.min = -half;
  a.max = half;
  a.step = step;
  return a;
}

// x_ddot = u with torque 1, dt 1/8: velocity step 1/8 (= u dt) and position step
// 1/128 (= u dt^2 / 2), so a hold from node (i, j) lands on node (i + 2j + s, j + s)
// exactly. Goal |x|, |v| <= 0.003: only node (0, 0), which a hold cannot pass through
// mid-way. Several actions tie at many nodes (bang-bang with a discrete grid).
inline ProblemSpec double_integrator_2d() {
  ProblemSpec s;
  s.name = "double-integrator-2d";
  s.plant = "integrator";
  s.goal_params = {{"tolerance", 0.003}};
  s.axes = {rad_axis("x", 160.0 / 128.0, 1.0 / 128.0), rad_axis("v", 16.0 / 8.0, 1.0 / 8.0)};
  s.torque = 1.0;
  s.dt = 1.0 / 8.0;
  s.substeps_min = s.substeps_max = 4;
  s.value = ValueKind::steps;
  s.gamma = 1.0;
  s.horizon = 1000;
  validate(s);
  return s;
}

// Where a hold takes each (node, action): the goal, out, or a node (the end state
// must sit on a node within 1e-3 of a step: the grid is interpolation-free).
struct Reference {
  enum Kind { node, goal, out };
  struct Next {
    Kind kind;
    uint32_t node;
  };
  std::vector<Next> next;  // [node * 3 + action]
  std::vector<int> dist;   // holds to the goal, kUnreached if none
};

inline Reference reference(const ProblemSpec& s) {
  const GridSpec g = grid_of(s);
  const uint32_t n = grid_size(g);
  const auto plant = make_plant(s);
  Reference ref;
  ref.next.resize(static_cast<size_t>(n) * 3);
  for (uint32_t first = 0; first < n; first += kLanes)
    for (int a = 0; a < 3; ++a) {
      const int lanes = static_cast<int>(std::min<uint32_t>(kLanes, n - first));
      Batch b{};
      for (int l = 0; l < lanes; ++l) {
        float x[kMaxAxes] = {0, 0, 0, 0};
        node_state(g, first + static_cast<uint32_t>(l), x);
        for (uint32_t d = 0; d < g.dims; ++d) b.x[d][l] = x[d];
      }
      HoldEnd end[kLanes];
      plant->hold(b, lanes, static_cast<float>(s.torque) * static_cast<float>(a - 1), end);
      for (int l = 0; l < lanes; ++l) {
        Reference::Next& nx = ref.next[(first + static_cast<size_t>(l)) * 3 + static_cast<size_t>(a)];
        if (end[l] != HoldEnd::inside) {
          nx = {end[l] == HoldEnd::goal ? Reference::goal : Reference::out, 0};
          continue;
        }
        uint32_t idx = 0;
        for (uint32_t d = 0; d < g.dims; ++d) {
          const float t = (b.x[d][l] - g.axis[d].min) / g.axis[d].step;
          const float r = std::round(t);
          REQUIRE(std::fabs(t - r) < 1e-3f);  // lands on a node
          REQUIRE(r >= 0.0f);
          REQUIRE(r <= static_cast<float>(g.axis[d].count - 1));
          idx = idx * g.axis[d].count + static_cast<uint32_t>(r);
        }
        nx = {Reference::node, idx};
      }
    }
  // BFS backwards from the goal: a node whose some action reaches the goal is 1 hold away.
  std::vector<std::vector<uint32_t>> pred(n);
  ref.dist.assign(n, kUnreached);
  std::deque<uint32_t> queue;
  for (uint32_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const Reference::Next& nx = ref.next[static_cast<size_t>(i) * 3 + static_cast<size_t>(a)];
      if (nx.kind == Reference::node) pred[nx.node].push_back(i);
      if (nx.kind == Reference::goal && ref.dist[i] == kUnreached) {
        ref.dist[i] = 1;
        queue.push_back(i);
      }
    }
  while (!queue.empty()) {
    const uint32_t j = queue.front();
    queue.pop_front();
    for (uint32_t i : pred[j])
      if (ref.dist[i] == kUnreached) {
        ref.dist[i] = ref.dist[j] + 1;
        queue.push_back(i);
      }
  }
  return ref;
}

// The holds an action takes to the goal from node i, acting optimally afterwards.
inline int action_cost(const Reference& ref, uint32_t i, int8_t u) {
  const Reference::Next& nx = ref.next[static_cast<size_t>(i) * 3 + static_cast<size_t>(u + 1)];
  if (nx.kind == Reference::goal) return 1;
  if (nx.kind == Reference::out || ref.dist[nx.node] == kUnreached) return kUnreached;
  return 1 + ref.dist[nx.node];
}

// Holds the policy takes from node i to the goal (kUnreached after `cap` holds or on leaving).
inline int closed_loop_holds(const Reference& ref, const std::vector<int8_t>& policy, uint32_t i, int cap) {
  for (int k = 1; k <= cap; ++k) {
    const Reference::Next& nx = ref.next[static_cast<size_t>(i) * 3 + static_cast<size_t>(policy[i] + 1)];
    if (nx.kind == Reference::goal) return k;
    if (nx.kind == Reference::out) return kUnreached;
    i = nx.node;
  }
  return kUnreached;
}

// A steps-mode solve's values are minus the exact holds to the goal at every node that
// reaches it (a solve's own result, whatever its sweep scheme).
inline void check_exact_holds(const Reference& ref, const std::vector<float>& values) {
  int checked = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    if (ref.dist[i] == kUnreached) continue;
    CHECK(values[i] == -static_cast<float>(ref.dist[i]));
    ++checked;
  }
  CHECK(checked > 1000);
}

}  // namespace tern::gen::exact
