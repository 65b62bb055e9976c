// Stochastic backups: sample layout, probability conservation of the merged rows,
// determinism, and that the policy they give is a sound one.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <set>
#include <vector>

#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

using namespace tern;
using namespace tern::gen;

TEST_CASE("sample offsets are sub-cell centres for 2^m samples and a spread set otherwise") {
  const std::vector<float> o = sample_offsets(4, 16);
  std::set<std::vector<float>> distinct;
  for (int i = 0; i < 16; ++i) {
    std::vector<float> p(o.begin() + i * 4, o.begin() + i * 4 + 4);
    for (float v : p) CHECK(std::fabs(std::fabs(v) - 0.25f) < 1e-7f);
    distinct.insert(p);
  }
  CHECK(distinct.size() == 16);
  const std::vector<float> h = sample_offsets(4, 5);
  std::set<std::vector<float>> hd;
  for (int i = 0; i < 5; ++i) {
    std::vector<float> p(h.begin() + i * 4, h.begin() + i * 4 + 4);
    for (float v : p) CHECK((v > -0.5f && v < 0.5f));
    hd.insert(p);
  }
  CHECK(hd.size() == 5);
  const std::vector<float> one = sample_offsets(2, 1);
  CHECK(one[0] == 0.0f);
  CHECK(one[1] == 0.0f);
}

TEST_CASE("each merged row carries exactly the probability of its samples") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 8;
  const auto plant = make_plant(s);
  const SparseTransitions t = compute_sparse_transitions(s, *plant, SolveOptions{});
  const uint32_t n = grid_size(grid_of(s));
  double worst = 0;
  for (size_t node = 0; node < n; ++node)
    for (int a = 0; a < 3; ++a) {
      const SparseTransitions::Row r = t.row(node, a);
      double mass = 0;
      int64_t previous = -1;
      r.for_each([&](uint32_t corner, uint32_t weight) {
        CHECK(weight > 0u);
        CHECK(static_cast<int64_t>(corner) > previous);  // merged: each corner once
        previous = corner;
        mass += weight / 65535.0;
      });
      // terminal = p_goal * 1000 + p_out * (-1000) with p_goal + p_out = 1 - mass,
      // so |terminal| <= 1000 * (1 - mass); the stored mass is rounded to under half
      // a unit of 1/65535.
      worst = std::max(worst, std::fabs(r.terminal) - 1000.0 * (1.0 - mass));
      CHECK(mass <= 1.0 + 0.5 / 65535 + 1e-9);
    }
  CHECK(worst < 1e-2);
}

TEST_CASE("stochastic solves are bit-identical whatever the thread count, in both row layouts") {
  for (const StochasticRows rows : {StochasticRows::merged, StochasticRows::samples}) {
    ProblemSpec s = preset("pendulum");
    s.samples_per_cell = 4;
    s.stochastic_rows = rows;
    SolveOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const SolveResult a = solve(s, one), b = solve(s, two);
    CHECK(std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(float)) == 0);
    CHECK(a.policy == b.policy);
  }
}

TEST_CASE("per-sample rows and merged rows give the same values up to their rounding") {
  // The same holds either way (batched alike); merged rows keep 16-bit weights, per-sample
  // rows 16-bit fractions per axis, so values agree to a few hundredths on +-1000, and the
  // policies wherever the actions are not near-ties.
  for (const uint32_t k : {4u, 16u}) {
    ProblemSpec s = preset("pendulum");
    s.samples_per_cell = k;
    s.stochastic_rows = StochasticRows::merged;
    const SolveResult merged = solve(s);
    s.stochastic_rows = StochasticRows::samples;
    const SolveResult samples = solve(s);
    REQUIRE(merged.converged);
    REQUIRE(samples.converged);
    CHECK(merged.transition_stats.goal == samples.transition_stats.goal);
    CHECK(merged.transition_stats.substeps_total == samples.transition_stats.substeps_total);
    double worst = 0;
    for (size_t i = 0; i < merged.values.size(); ++i)
      worst = std::max(worst, static_cast<double>(std::fabs(merged.values[i] - samples.values[i])));
    size_t differ = 0;
    for (size_t i = 0; i < merged.policy.size(); ++i) differ += merged.policy[i] != samples.policy[i];
    MESSAGE("K = " << k << ": max |V_merged - V_samples| " << worst << ", actions differing " << differ << " of "
                   << merged.policy.size());
    CHECK(worst < 0.1);
    CHECK(differ <= merged.policy.size() / 100);
  }
}

TEST_CASE("the automatic row layout keeps samples for K <= 16, merges above") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;
  CHECK_FALSE(per_sample_rows(s));
  s.samples_per_cell = 16;
  CHECK(per_sample_rows(s));
  s.samples_per_cell = 17;
  CHECK_FALSE(per_sample_rows(s));
  s.stochastic_rows = StochasticRows::samples;
  CHECK(per_sample_rows(s));
  s.samples_per_cell = 4;
  s.stochastic_rows = StochasticRows::merged;
  CHECK_FALSE(per_sample_rows(s));
}

TEST_CASE("stochastic backups converge to values close to the deterministic ones") {
  ProblemSpec s = preset("pendulum");
  s.samples_per_cell = 1;
  const SolveResult det = solve(s);
  s.samples_per_cell = 16;
  const SolveResult sto = solve(s);
  REQUIRE(sto.converged);
  int agree = 0;
  for (size_t i = 0; i < det.policy.size(); ++i) agree += det.policy[i] == sto.policy[i];
  MESSAGE("K=16 vs K=1 pendulum policies agree on " << agree << " of " << det.policy.size() << " nodes");
  CHECK(agree > static_cast<int>(det.policy.size() * 6 / 10));
  CHECK(agree < static_cast<int>(det.policy.size()));  // averaging really changes something
}
