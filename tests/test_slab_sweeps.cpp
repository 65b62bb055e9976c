// Gauss-Seidel over the first axis's slabs ([solver] sweep_order = "slabs"): the fixed point
// of a brute-force Bellman iteration and of Jacobi sweeps (ties only may differ) in fewer
// sweeps, on the dense, sparse (K > 1), robust and steps paths; bit-identical for any
// thread count; the spec key round-trips and an unknown order is refused with its key.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

#include "brute_force_2d.hpp"
#include "exact_grid.hpp"
#include "solve_agreement.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

using test::Agreement;
using test::compare;

// Jacobi against slabs on the same spec: the same fixed point, fewer backups.
void check_same_fixed_point(ProblemSpec s) {
  const SolveResult jacobi = solve(s);
  s.sweep_order = SweepOrder::slabs;
  const SolveResult slabs = solve(s);
  REQUIRE(jacobi.converged);
  REQUIRE(slabs.converged);
  const Agreement g = compare(jacobi, slabs);
  MESSAGE(s.name << " (held " << s.evaluation_sweeps << "): Jacobi " << jacobi.sweeps << " + " << jacobi.evaluation_sweeps
                 << " held, slabs " << slabs.sweeps << " + " << slabs.evaluation_sweeps << " held; max |dV| "
                 << g.max_dv << ", actions differing " << g.differ << " (not ties: " << g.differ_not_tie << ") of "
                 << jacobi.values.size());
  CHECK(slabs.sweeps + slabs.evaluation_sweeps < jacobi.sweeps + jacobi.evaluation_sweeps);
  // Both stop within epsilon of the fixed point: |V - V*| <= epsilon * gamma / (1 - gamma).
  CHECK(g.max_dv < 2 * s.epsilon * s.gamma / (1 - s.gamma));
  CHECK(g.differ_not_tie == 0);
}

}  // namespace

TEST_CASE("slab sweeps converge to the brute-force Bellman fixed point") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;  // the brute force below is the deterministic backup
  s.sweep_order = SweepOrder::slabs;
  s.epsilon = 1e-4;
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  // Brute force (brute_force_2d.hpp): the same plant's holds, corners through corner_node,
  // Jacobi in double until it stops moving.
  const GridSpec g = grid_of(s);
  const uint32_t n = grid_size(g);
  const auto plant = make_plant(s);
  const std::vector<test::End> next = test::ends_of(s, *plant);
  std::vector<double> v(n, 0.0), w(n);
  for (int k = 0; k < 400; ++k) {
    for (uint32_t i = 0; i < n; ++i) {
      double best = -1e300;
      for (int a = 0; a < 3; ++a) {
        const test::End& t = next[i * 3 + a];
        const double q = t.kind == 1 ? s.reward_goal : t.kind == 2 ? s.reward_out : s.gamma * test::interpolate_2d(g, v, t.x);
        best = std::max(best, q);
      }
      w[i] = best;
    }
    v.swap(w);
  }
  double worst = 0;
  for (uint32_t i = 0; i < n; ++i) worst = std::max(worst, std::fabs(v[i] - r.values[i]));
  MESSAGE("slabs: " << r.sweeps << " sweeps; max |V_tern - V_bruteforce| " << worst);
  CHECK(worst < 0.05);  // float values and 16-bit fractions against double, as test_value_iteration
}

TEST_CASE("slab sweeps reach Jacobi's fixed point in fewer sweeps (dense, with and without held sweeps)") {
  for (const uint32_t held : {0u, 4u}) {
    ProblemSpec s = preset("pendulum");
    s.samples_per_cell = 1;
    s.evaluation_sweeps = held;
    check_same_fixed_point(s);
  }
}

TEST_CASE("slab sweeps reach Jacobi's fixed point in fewer sweeps (sparse rows, K = 16)") {
  const ProblemSpec s = preset("pendulum");
  REQUIRE(s.samples_per_cell == 16);
  check_same_fixed_point(s);
}

TEST_CASE("slab sweeps reach Jacobi's fixed point in fewer sweeps (robust: mean and worst over parameter sets)") {
  for (const RobustBackup backup : {RobustBackup::mean, RobustBackup::worst}) {
    const ProblemSpec s = test::robust_pendulum(backup);
    check_same_fixed_point(s);
  }
}

TEST_CASE("slab sweeps in steps mode give the exact holds to the goal") {
  ProblemSpec s = exact::double_integrator_2d();
  const exact::Reference ref = exact::reference(s);
  s.sweep_order = SweepOrder::slabs;
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  exact::check_exact_holds(ref, r.values);
}

TEST_CASE("slab sweeps where the mirror axis is not the first: its ghosts stand for nodes of other slabs") {
  // The cartpole's mirror axis is its second: the ghosts beside theta = 0 and pi in slab
  // x_i stand for reflected nodes in slab x_(n-1-i), refreshed when that slab is copied.
  ProblemSpec s = preset("cartpole");
  check_same_fixed_point(s);
  s.sweep_order = SweepOrder::slabs;
  test::check_thread_count_independent(s);
}

TEST_CASE("slab sweeps, held sweeps included, resume bit-identically from a checkpoint") {
  // The value array a checkpoint holds is the one the slabs update in place, ghosts included.
  ProblemSpec s = preset("cartpole");  // a mirror axis that is not the first: ghosts across slabs
  s.sweep_order = SweepOrder::slabs;
  s.evaluation_sweeps = 2;
  test::check_resumes_bit_identically(s, 5);
}

TEST_CASE("slab sweeps are bit-identical whatever the thread count") {
  // pendulum-4d: slabs of 186,624 nodes, so each slab's backup and copy run in parallel.
  for (const uint32_t held : {0u, 4u}) {
    ProblemSpec s = preset("pendulum-4d");
    s.sweep_order = SweepOrder::slabs;
    s.evaluation_sweeps = held;
    CAPTURE(held);
    test::check_thread_count_independent(s);
  }
}

TEST_CASE("sweep_order: written only when set, round-trips, an unknown order refused with its key") {
  ProblemSpec s = preset("pendulum");
  CHECK(to_toml(s).find("sweep_order") == std::string::npos);  // every older spec keeps its text
  s.sweep_order = SweepOrder::slabs;
  const std::string text = to_toml(s);
  CHECK(text.find("sweep_order = \"slabs\"") != std::string::npos);
  CHECK(parse_spec(text, "t.toml").sweep_order == SweepOrder::slabs);
  CHECK(spec_hash(s) != spec_hash(preset("pendulum")));
  std::string bad = text;
  bad.replace(bad.find("\"slabs\""), 7, "\"slab\"");
  try {
    parse_spec(bad, "bad.toml");
    FAIL("sweep_order = \"slab\" accepted");
  } catch (const SpecError& e) {
    const std::string what = e.what();
    CHECK(what.find("solver.sweep_order") != std::string::npos);
    CHECK(what.find("slabs") != std::string::npos);  // the suggestion
  }
}

// The slabs go from the end of the first axis nearer the goal: the pendulum's goal is at
// theta = 180 deg, the high end of its mirror axis, so its slabs are swept in descending
// order, the same for any thread count.
TEST_CASE("slab sweeps start at the first axis's end nearer the goal") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;
  s.sweep_order = SweepOrder::slabs;
  const GridSpec g = grid_of(s);
  SolveOptions one, two;
  one.threads = 1, two.threads = 2;
  const SolveResult r = solve(s, one), r2 = solve(s, two);
  REQUIRE(r.slab_order.size() == g.axis[0].count);
  for (size_t k = 0; k < r.slab_order.size(); ++k) CHECK(r.slab_order[k] == g.axis[0].count - 1 - k);
  CHECK(r2.slab_order == r.slab_order);
  CHECK(r2.values == r.values);
  CHECK(solve(preset("pendulum")).slab_order.empty());  // Jacobi has no slabs
}
