// Steps mode ([solver] value = "steps"): V = -(holds to the goal), exact for long
// times, against a brute-force BFS over the grid's nodes on grids where one hold moves
// a node exactly onto a node (no interpolation). And the discounted representation
// with gamma = 0.9 on the same problem, which does not keep the ordering of long times.
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "exact_grid.hpp"

using namespace tern;
using namespace tern::gen;
using namespace tern::gen::exact;

namespace {

// x_dot = u on [-200/64, 200/64] with step 1/64, dt 1/64, torque 1: one hold moves
// exactly one node (dyadic numbers, so node positions are exact in float), and the
// farthest nodes are 200 holds from the goal |x| <= 0.005 (below half a step).
ProblemSpec integrator_1d(ValueKind value) {
  ProblemSpec s;
  s.name = "integrator-1d-long";
  s.plant = "integrator";
  s.goal_params = {{"tolerance", 0.005}};
  s.axes = {rad_axis("x", 200.0 / 64.0, 1.0 / 64.0)};
  s.torque = 1.0;
  s.dt = 1.0 / 64.0;
  s.substeps_min = s.substeps_max = 4;
  if (value == ValueKind::steps) {
    s.value = ValueKind::steps;
    s.gamma = 1.0;
  }
  s.max_sweeps = 2000;
  validate(s);
  return s;
}

struct Timed {
  SolveResult r;
  double seconds;
};
Timed timed_solve(const ProblemSpec& s, int threads = 0) {
  SolveOptions o;
  o.threads = threads;
  const auto t0 = std::chrono::steady_clock::now();
  SolveResult r = solve(s, o);
  return {std::move(r), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
}

}  // namespace

TEST_CASE("steps mode solves a 200-hold 1-D problem exactly: V = -BFS holds, greedy optimal at every node") {
  const ProblemSpec s = integrator_1d(ValueKind::steps);
  const Reference ref = reference(s);
  const uint32_t n = static_cast<uint32_t>(ref.dist.size());
  REQUIRE(n == 401);
  // The reference itself: node i is |i - 200| holds away (node 200, the goal, takes one).
  int longest = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const int k = std::abs(static_cast<int>(i) - 200);
    CHECK(ref.dist[i] == std::max(1, k));
    longest = std::max(longest, ref.dist[i]);
  }
  CHECK(longest == 200);

  const Timed t = timed_solve(s);
  const SolveResult& r = t.r;
  REQUIRE(r.converged);
  MESSAGE("1-D steps: " << r.sweeps << " sweeps, " << t.seconds << " s");
  CHECK(r.sweeps <= 202);  // from -horizon: sweep k settles the nodes k holds away
  double worst = 0;
  int not_optimal = 0;
  for (uint32_t i = 0; i < n; ++i) {
    CAPTURE(i);
    worst = std::max(worst, std::fabs(static_cast<double>(r.values[i]) + ref.dist[i]));
    if (action_cost(ref, i, r.policy[i]) != ref.dist[i]) ++not_optimal;
    CHECK(closed_loop_holds(ref, r.policy, i, 1000) == ref.dist[i]);
  }
  MESSAGE("1-D steps: max |V + BFS holds| = " << worst);
  CHECK(worst < 1e-3);
  CHECK(not_optimal == 0);

  // Admissible sets are in holds: delta 0.5 admits only the optimal actions here.
  ProblemSpec tight = s;
  tight.admissible_delta = 0.5;
  const SolveResult rt = solve(tight);
  for (uint32_t i = 0; i < n; ++i)
    for (int8_t u = -1; u <= 1; ++u) {
      const uint8_t bit = u < 0 ? kAdmitNeg : u == 0 ? kAdmitZero : kAdmitPos;
      const bool optimal = action_cost(ref, i, u) == ref.dist[i];
      CAPTURE(i);
      CAPTURE(int(u));
      CHECK(((rt.admissible[i] & bit) != 0) == optimal);
    }
}

TEST_CASE("discounted values (gamma 0.9) lose the ordering of long times on the same problem") {
  const ProblemSpec s = integrator_1d(ValueKind::discounted);
  const Reference ref = reference(s);
  const Timed t = timed_solve(s);
  const SolveResult& r = t.r;
  REQUIRE(r.converged);
  int not_optimal = 0, never_arrive = 0, farthest_ok = 0;
  for (uint32_t i = 0; i < ref.dist.size(); ++i) {
    if (action_cost(ref, i, r.policy[i]) != ref.dist[i]) ++not_optimal;
    else farthest_ok = std::max(farthest_ok, ref.dist[i]);
    if (closed_loop_holds(ref, r.policy, i, 1000) == kUnreached) ++never_arrive;
  }
  MESSAGE("1-D discounted: " << r.sweeps << " sweeps, " << t.seconds << " s; " << not_optimal
                             << " of 401 nodes act sub-optimally, " << never_arrive
                             << " never reach the goal; optimal only up to " << farthest_ok << " holds");
  // 1000 * 0.9^(k - 1) falls below epsilon = 0.001 beyond k = 132: those nodes keep V = 0,
  // all three actions tie and the policy holds still.
  CHECK(not_optimal > 0);
  CHECK(never_arrive > 0);
  CHECK(farthest_ok < 150);
}

TEST_CASE("steps mode clamps at the horizon: nodes farther than horizon holds are worth -horizon") {
  ProblemSpec s = integrator_1d(ValueKind::steps);
  s.horizon = 120;
  const Reference ref = reference(s);
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  MESSAGE("1-D steps, horizon 120: " << r.sweeps << " sweeps");
  for (uint32_t i = 0; i < ref.dist.size(); ++i) {
    CAPTURE(i);
    const double expected = ref.dist[i] < 120 ? -ref.dist[i] : -120.0;
    CHECK(r.values[i] == doctest::Approx(expected).epsilon(1e-6));
    CHECK(r.values[i] >= -120.0f);
    if (ref.dist[i] < 120) CHECK(action_cost(ref, i, r.policy[i]) == ref.dist[i]);
  }
}

TEST_CASE("steps mode on a 2-D double integrator: V = -BFS holds, and the closed loop takes the BFS optimum") {
  const ProblemSpec s = double_integrator_2d();
  const Reference ref = reference(s);
  const GridSpec g = grid_of(s);
  const uint32_t n = grid_size(g), nv = g.axis[1].count;
  REQUIRE(n == 321 * 33);
  // The reference's successors are the exact lattice map (i + 2j + s, j + s) inside.
  for (uint32_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      const Reference::Next& nx = ref.next[static_cast<size_t>(i) * 3 + static_cast<size_t>(a)];
      if (nx.kind != Reference::node) continue;
      const int ix = static_cast<int>(i / nv) - 160, iv = static_cast<int>(i % nv) - 16, u = a - 1;
      CHECK(static_cast<int>(nx.node / nv) - 160 == ix + 2 * iv + u);
      CHECK(static_cast<int>(nx.node % nv) - 16 == iv + u);
    }

  const Timed t = timed_solve(s);
  const SolveResult& r = t.r;
  REQUIRE(r.converged);
  int longest = 0, reached = 0, ties = 0, sign_ties = 0, not_optimal = 0, wrong_loop = 0;
  double worst = 0;
  for (uint32_t i = 0; i < n; ++i) {
    CAPTURE(i);
    if (ref.dist[i] == kUnreached) {
      CHECK(r.values[i] == -1000.0f);  // cannot reach the goal: as bad as leaving
      continue;
    }
    ++reached;
    longest = std::max(longest, ref.dist[i]);
    worst = std::max(worst, std::fabs(static_cast<double>(r.values[i]) + ref.dist[i]));
    int best_actions = 0;
    for (int8_t u = -1; u <= 1; ++u) best_actions += action_cost(ref, i, u) == ref.dist[i];
    ties += best_actions > 1;
    // -torque and +torque both optimal, 0 not: the discounted tie-break would answer 0.
    sign_ties += action_cost(ref, i, -1) == ref.dist[i] && action_cost(ref, i, 1) == ref.dist[i] &&
                 action_cost(ref, i, 0) != ref.dist[i];
    if (action_cost(ref, i, r.policy[i]) != ref.dist[i]) ++not_optimal;
    if (closed_loop_holds(ref, r.policy, i, 1000) != ref.dist[i]) ++wrong_loop;
  }
  MESSAGE("2-D steps: " << r.sweeps << " sweeps, " << t.seconds << " s; " << reached << " of " << n
                        << " nodes reach the goal, longest " << longest << " holds, " << ties
                        << " with tied optimal actions (" << sign_ties << " where only -torque and +torque tie)"
                        << "; max |V + BFS holds| = " << worst);
  CHECK(reached > 3000);
  CHECK(longest >= 30);
  CHECK(ties > 100);
  CHECK(worst < 1e-3);
  CHECK(not_optimal == 0);
  CHECK(wrong_loop == 0);
}

TEST_CASE("steps mode is bit-identical across thread counts, deterministic and stochastic") {
  for (uint32_t k : {1u, 4u}) {
    CAPTURE(k);
    ProblemSpec s = double_integrator_2d();
    s.samples_per_cell = k;
    const SolveResult a = timed_solve(s, 1).r, b = timed_solve(s, 2).r;
    REQUIRE(a.values.size() == b.values.size());
    CHECK(std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(float)) == 0);
    CHECK(a.policy == b.policy);
    CHECK(a.admissible == b.admissible);
    CHECK(a.sweeps == b.sweeps);
  }
}

TEST_CASE("steps mode with stochastic backups: values are holds, within a fraction of a hold, policy optimal") {
  // K = 2 samples at +-1/4 of a cell on the 1-D problem: each lands a quarter cell off a
  // node. The cell average smears the kink of V at the goal outwards by a fraction of a
  // hold, which neither grows with the distance nor changes the best action.
  ProblemSpec s = integrator_1d(ValueKind::steps);
  s.samples_per_cell = 2;
  const Reference ref = reference(integrator_1d(ValueKind::steps));
  const Timed t = timed_solve(s);
  const SolveResult& r = t.r;
  REQUIRE(r.converged);
  MESSAGE("1-D steps, K = 2: " << r.sweeps << " sweeps, " << t.seconds << " s");
  double worst = 0;
  for (uint32_t i = 0; i < ref.dist.size(); ++i) {
    CAPTURE(i);
    CHECK(r.values[i] <= -1.0f);
    CHECK(r.values[i] >= -1000.0f);
    if (ref.dist[i] >= 4 && ref.dist[i] <= 196) {
      worst = std::max(worst, std::fabs(static_cast<double>(r.values[i]) + ref.dist[i]));
      CHECK(action_cost(ref, i, r.policy[i]) == ref.dist[i]);
    }
  }
  MESSAGE("1-D steps, K = 2: max |V + BFS holds| away from the goal and edges = " << worst);
  CHECK(worst < 0.75);
  // And on the 2-D problem with K = 4 every value stays a (fractional) count of holds.
  ProblemSpec s2 = double_integrator_2d();
  s2.samples_per_cell = 4;
  const Timed t2 = timed_solve(s2);
  REQUIRE(t2.r.converged);
  MESSAGE("2-D steps, K = 4: " << t2.r.sweeps << " sweeps, " << t2.seconds << " s");
  for (float v : t2.r.values) {
    CHECK(v <= -1.0f);
    CHECK(v >= -1000.0f);
  }
}

TEST_CASE("steps mode's greedy action breaks a -torque/+torque tie towards +torque, not to a worse 0") {
  const float sign_tie[3] = {-5.0f, -6.0f, -5.0f};
  CHECK(greedy_action(sign_tie) == 0);  // discounted mode's symmetric rule (unchanged)
  CHECK(greedy_action_steps(sign_tie) == 1);
  const float all_tie[3] = {-5.0f, -5.0f, -5.0f};
  CHECK(greedy_action_steps(all_tie) == 0);
  const float zero_and_pos[3] = {-7.0f, -5.0f, -5.0f};
  CHECK(greedy_action_steps(zero_and_pos) == 0);
  const float neg[3] = {-4.0f, -5.0f, -6.0f};
  CHECK(greedy_action_steps(neg) == -1);
  const float lost[3] = {-1000.0f, -1000.0f, -1000.0f};  // nothing reaches the goal: hold still
  CHECK(greedy_action_steps(lost) == 0);
}

TEST_CASE("steps mode: a solve interrupted and resumed ends bit-identical to an uninterrupted one") {
  const ProblemSpec s = double_integrator_2d();
  const SolveResult whole = solve(s);
  SolveState saved;
  int sweeps_seen = 0;
  SolveOptions o;
  o.on_sweep = [&](const SweepProgress&) { ++sweeps_seen; };
  o.stop_requested = [&] { return sweeps_seen >= 10; };
  o.on_checkpoint = [&](const SolveState& st) { saved = st; };
  const SolveResult cut = solve(s, o);
  REQUIRE(cut.interrupted);
  REQUIRE(saved.sweeps == 10);
  SolveOptions again;
  again.resume = &saved;
  const SolveResult resumed = solve(s, again);
  REQUIRE(resumed.converged);
  CHECK(resumed.sweeps == whole.sweeps);
  REQUIRE(resumed.values.size() == whole.values.size());
  CHECK(std::memcmp(resumed.values.data(), whole.values.data(), whole.values.size() * sizeof(float)) == 0);
  CHECK(resumed.policy == whole.policy);
  CHECK(resumed.admissible == whole.admissible);
}
