// Value iteration: analytic answers, a brute-force reference, the mirror trick
// against a full grid, and determinism across thread counts.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

#include "brute_force_2d.hpp"
#include "solve_agreement.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

ProblemSpec integrator_1d() {
  ProblemSpec s;
  s.name = "integrator-1d";
  s.plant = "integrator";
  s.goal_params = {{"tolerance", 0.05}};
  AxisSpec x;
  x.name = "x";
  x.kind = AxisKind::bounded;
  x.degrees = false;
  x.min = -1.0;
  x.max = 1.0;
  x.step = 0.1;
  s.axes = {x};
  s.torque = 1.0;  // speed 1: one hold of 0.1 s moves exactly one cell
  s.dt = 0.1;
  s.substeps_min = s.substeps_max = 10;
  validate(s);
  return s;
}

ProblemSpec coarse_pendulum(bool mirrored) {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;
  s.name = mirrored ? "pendulum-mirror" : "pendulum-full";
  if (!mirrored) {
    s.axes[0].kind = AxisKind::periodic;
    s.axes[0].min = 5.0;
    s.axes[0].max = 355.0;
  }
  validate(s);
  return s;
}

}  // namespace

TEST_CASE("1-D minimum time: V = 1000 * gamma^(steps - 1) and the policy points home") {
  const ProblemSpec s = integrator_1d();
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  for (uint32_t i = 0; i < 21; ++i) {
    const int k = std::abs(static_cast<int>(i) - 10);  // cells from the goal
    const double expected = 1000.0 * std::pow(0.9, std::max(0, k - 1));
    CAPTURE(i);
    CHECK(r.values[i] == doctest::Approx(expected).epsilon(1e-4));
    CHECK(r.policy[i] == (k == 0 ? 0 : (i < 10 ? 1 : -1)));
  }
}

TEST_CASE("sweeps agree with a brute-force Bellman iteration using the runtime's corners") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;  // the brute force below is the deterministic backup
  s.max_sweeps = 30;
  s.epsilon = 1e-9;
  const SolveResult r = solve(s);
  // Brute force: integrate each node with the same plant, interpolate through
  // corner_node (no ghost layers, no strides), iterate in double.
  const GridSpec g = grid_of(s);
  const uint32_t n = grid_size(g);
  const auto plant = make_plant(s);
  const std::vector<test::End> next = test::ends_of(s, *plant);
  std::vector<double> v(n, 0.0), w(n);
  for (uint32_t k = 0; k < s.max_sweeps; ++k) {
    for (uint32_t i = 0; i < n; ++i) {
      double best = -1e300;
      for (int a = 0; a < 3; ++a) {
        const test::End& t = next[i * 3 + a];
        double q;
        if (t.kind == 1) q = s.reward_goal;
        else if (t.kind == 2) q = s.reward_out;
        else {
          q = s.gamma * test::interpolate_2d(g, v, t.x);
        }
        best = std::max(best, q);
      }
      w[i] = best;
    }
    v.swap(w);
  }
  double worst = 0;
  for (uint32_t i = 0; i < n; ++i) worst = std::max(worst, std::fabs(v[i] - r.values[i]));
  MESSAGE("max |V_tern - V_bruteforce| after 30 sweeps: " << worst);
  CHECK(worst < 0.05);  // float values and 16-bit fractions against double
}

TEST_CASE("the mirror-folded solve equals a solve over the full circle") {
  const SolveResult half = solve(coarse_pendulum(true));
  const SolveResult full = solve(coarse_pendulum(false));
  REQUIRE(half.converged);
  REQUIRE(full.converged);
  const GridSpec gh = grid_of(coarse_pendulum(true)), gf = grid_of(coarse_pendulum(false));
  double worst = 0;
  int disagree = 0, checked = 0;
  for (uint32_t i = 0; i < grid_size(gf); ++i) {
    float x[4] = {0, 0, 0, 0};
    node_state(gf, i, x);
    const NodeRef h = nearest_node(gh, x);
    worst = std::max(worst, static_cast<double>(std::fabs(full.values[i] - half.values[h.index])));
    ++checked;
    if (full.policy[i] != h.sign * half.policy[h.index]) ++disagree;
  }
  MESSAGE("full vs mirrored: max |dV| " << worst << ", policy disagreements " << disagree << " of " << checked);
  CHECK(worst < 0.5);
  CHECK(disagree <= checked / 200);  // near-ties may flip under float rounding
}

TEST_CASE("results are bit-identical whatever the thread count") {
  // Value iteration, and modified policy iteration (4 held sweeps after each full one).
  for (const uint32_t held : {0u, 4u}) {
    ProblemSpec s = preset("pendulum");
    s.evaluation_sweeps = held;
    CAPTURE(held);
    test::check_thread_count_independent(s);
  }
}

TEST_CASE("the pendulum converges and its policy uses all three actions") {
  const SolveResult r = solve(preset("pendulum"));
  CHECK(r.converged);
  int count[3] = {0, 0, 0};
  for (int8_t u : r.policy) ++count[u + 1];
  CHECK(count[0] > 0);
  CHECK(count[1] > 0);
  CHECK(count[2] > 0);
}

TEST_CASE("a solve's total time holds its transitions, sweeps and care region") {
  ProblemSpec spec = preset("pendulum");
  spec.care.trials = 16;
  spec.care.rates = {5.0};
  validate(spec);
  const SolveResult r = solve(spec);
  double sweeps = r.evaluation_seconds;
  for (const double s : r.sweep_seconds) sweeps += s;
  CHECK(r.transition_stats.seconds > 0.0);
  CHECK(sweeps > 0.0);
  CHECK(r.care.seconds > 0.0);
  CHECK(r.total_seconds >= r.transition_stats.seconds + sweeps + r.care.seconds);
}

TEST_CASE("mirror_pairs lists what mirror_partner finds over every node, in node order") {
  for (const char* name : {"pendulum", "pendulum-4d"}) {
    ProblemSpec s = preset(name);
    for (const auto& [lo, hi] : {std::pair{0.0, 180.0}, std::pair{5.0, 175.0}}) {
      s.axes[0].min = lo;
      s.axes[0].max = hi;
      validate(s);
      const GridSpec g = grid_of(s);
      std::vector<std::pair<uint32_t, uint32_t>> every;
      for (uint32_t i = 0; i < grid_size(g); ++i)
        if (const int64_t m = mirror_partner(g, i); m >= 0) every.emplace_back(i, static_cast<uint32_t>(m));
      CAPTURE(name);
      CAPTURE(lo);
      CHECK(mirror_pairs(g) == every);
      CHECK((lo == 0.0) == !every.empty());
    }
  }
  CHECK(mirror_pairs(grid_of(preset("cartpole"))).empty());
}

TEST_CASE("values copy out of the extended layout and back, node by node") {
  const ProblemSpec s = preset("pendulum-4d");
  const GridSpec g = grid_of(s);
  const ExtendedLayout e = extended_layout(g);
  const uint32_t n = grid_size(g);
  std::vector<float> ext(e.size, -1.0f), real(n), back(e.size, -1.0f);
  for (uint32_t i = 0; i < n; ++i) ext[extended_index(g, e, i)] = static_cast<float>(i);
  const uint32_t first = 1234, last = n - 77;  // not on row boundaries
  copy_out_of_extended(g, e, ext.data(), first, last, real.data());
  bool same = true;
  for (uint32_t i = first; i < last; ++i) same = same && real[i - first] == static_cast<float>(i);
  CHECK(same);
  copy_into_extended(g, e, real.data(), first, last, back.data());
  uint32_t written = 0;
  for (size_t x = 0; x < e.size; ++x) written += back[x] != -1.0f;
  CHECK(written == last - first);
  same = true;
  for (uint32_t i = first; i < last; ++i) same = same && back[extended_index(g, e, i)] == static_cast<float>(i);
  CHECK(same);
}

TEST_CASE("nodes on the mirror seams obey u(Mx) = -u(x) and the compiler checks it") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;
  s.axes[0].min = 0.0;  // nodes on theta = 0 and 180 deg: they meet their reflections
  s.axes[0].max = 180.0;
  validate(s);
  const SolveResult r = solve(s);
  const GridSpec g = grid_of(s);
  int pairs = 0;
  for (uint32_t i = 0; i < grid_size(g); ++i) {
    const int64_t m = mirror_partner(g, i);
    if (m < 0) continue;
    ++pairs;
    CHECK(r.policy[static_cast<size_t>(m)] == -r.policy[i]);
  }
  // theta = 0 for every velocity; at 180 deg float rounding may fold the reflection
  // back onto the node itself, which the runtime then negates on its own
  CHECK(pairs >= 72);

  Artifact a = make_artifact(s, SolveResult(r));
  CompileOptions o;
  o.name = "seam";
  CHECK_NOTHROW(compile_policy(a, o));
  for (uint32_t i = 0; i < grid_size(g); ++i)
    if (mirror_partner(g, i) > static_cast<int64_t>(i) && a.policy[i] != 0) {
      a.policy[i] = static_cast<int8_t>(-a.policy[i]);  // now equal to its reflection's: broken
      break;
    }
  CHECK_THROWS_WITH_AS(compile_policy(a, o), doctest::Contains("mirror contract"), CompileError);
}
