// Modified policy iteration ([solver] evaluation_sweeps): full sweeps interleaved with
// sweeps that hold each node's best action. The same fixed point as value iteration in
// fewer full sweeps, on the dense, sparse (K > 1), robust and steps paths (thread
// identity: test_value_iteration); resume; the spec key round-trips and is refused out of range.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "exact_grid.hpp"
#include "solve_agreement.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

using test::Agreement;
using test::compare;

void check_same_fixed_point(ProblemSpec s, double tolerance) {
  const SolveResult vi = solve(s);
  s.evaluation_sweeps = 4;
  const SolveResult mpi = solve(s);
  REQUIRE(vi.converged);
  REQUIRE(mpi.converged);
  const Agreement g = compare(vi, mpi);
  MESSAGE(s.name << ": value iteration " << vi.sweeps << " sweeps; with 4 held: " << mpi.sweeps << " full + "
                 << mpi.evaluation_sweeps << " held; max |dV| " << g.max_dv << ", actions differing " << g.differ
                 << " (not ties: " << g.differ_not_tie << ") of " << vi.values.size());
  CHECK(mpi.evaluation_sweeps == 4 * (mpi.sweeps - 1));  // every full sweep but the converging one
  CHECK(mpi.sweeps < vi.sweeps);
  CHECK(g.max_dv < tolerance);
  CHECK(g.differ_not_tie == 0);
}

}  // namespace

TEST_CASE("held sweeps reach value iteration's fixed point (dense, one sample per cell)") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;
  // Both stop within epsilon of the fixed point: |V - V*| <= epsilon * gamma / (1 - gamma).
  check_same_fixed_point(s, 2 * s.epsilon * s.gamma / (1 - s.gamma));
}

TEST_CASE("held sweeps reach value iteration's fixed point (sparse rows, K = 16)") {
  const ProblemSpec s = preset("pendulum");
  REQUIRE(s.samples_per_cell == 16);
  check_same_fixed_point(s, 2 * s.epsilon * s.gamma / (1 - s.gamma));
}

TEST_CASE("held sweeps reach value iteration's fixed point (robust: mean and worst over parameter sets)") {
  for (const RobustBackup backup : {RobustBackup::mean, RobustBackup::worst}) {
    const ProblemSpec s = test::robust_pendulum(backup);
    check_same_fixed_point(s, 2 * s.epsilon * s.gamma / (1 - s.gamma));
  }
}

TEST_CASE("held sweeps in steps mode give the exact holds to the goal") {
  ProblemSpec s = exact::double_integrator_2d();
  const exact::Reference ref = exact::reference(s);
  s.evaluation_sweeps = 3;
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  exact::check_exact_holds(ref, r.values);
}

TEST_CASE("held sweeps resume bit-identically from a checkpoint") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;
  s.evaluation_sweeps = 2;
  test::check_resumes_bit_identically(s, 5);
}

TEST_CASE("evaluation_sweeps: written only when set, round-trips, refused out of range with its key") {
  ProblemSpec s = preset("pendulum");
  CHECK(to_toml(s).find("evaluation_sweeps") == std::string::npos);  // every older spec keeps its text
  s.evaluation_sweeps = 4;
  const std::string text = to_toml(s);
  CHECK(text.find("evaluation_sweeps = 4") != std::string::npos);
  CHECK(parse_spec(text, "t.toml").evaluation_sweeps == 4);
  CHECK(spec_hash(s) != spec_hash(preset("pendulum")));
  s.evaluation_sweeps = 1001;
  try {
    validate(s);
    FAIL("1001 held sweeps accepted");
  } catch (const SpecError& e) {
    CHECK(std::string(e.what()).find("solver.evaluation_sweeps") != std::string::npos);
  }
}
