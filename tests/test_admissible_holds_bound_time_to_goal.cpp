// Admissible sets by time ([solver] admissible_holds = m): on a grid where every hold
// lands exactly on a node (tests/exact_grid.hpp), the BFS gives each (node, action) its
// true holds to the goal. On every node, the admissible set is exactly the actions at
// most m holds slower than the best, in steps and in discounted mode, and the compressed
// tables (blocks, blocks-flat), which choose among them, never store a slower action.
// The Q-value margin admissible_delta = 100 (the acrobot preset's) does admit slower ones.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "exact_grid.hpp"
#include "tern/gen/encode.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

using namespace tern;
using namespace tern::gen;
using namespace tern::gen::exact;

namespace {

uint8_t bit_of(int8_t u) { return u < 0 ? kAdmitNeg : u == 0 ? kAdmitZero : kAdmitPos; }

ProblemSpec discounted(ProblemSpec s) {
  s.value = ValueKind::discounted;
  s.gamma = 0.9;
  s.horizon = ProblemSpec{}.horizon;
  return s;
}

// Discounted values 1000 * 0.9^(k-1) are within epsilon / (1 - gamma) of the truth; up to
// this many holds that error is under 1% of V, well inside the 5% of gamma^0.5.
constexpr int kDiscountedReliable = 60;

}  // namespace

TEST_CASE("admissible_holds: admitted actions and compressed tables are at most m holds slower, on every node") {
  const ProblemSpec base = double_integrator_2d();
  const Reference ref = reference(base);
  const GridSpec g = grid_of(base);
  const uint32_t n = grid_size(g);
  for (const bool steps : {true, false}) {
    for (const double m : {0.0, 0.5, 1.5, 2.5}) {  // off the integers: no Q on the boundary
      CAPTURE(steps);
      CAPTURE(m);
      ProblemSpec s = steps ? base : discounted(base);
      s.admissible_holds = m;
      validate(s);
      const SolveResult r = solve(s);
      REQUIRE(r.converged);
      const int cap = steps ? 1 << 30 : kDiscountedReliable;
      int checked = 0, wrong_set = 0, slower_admitted = 0;
      for (uint32_t i = 0; i < n; ++i) {
        if (ref.dist[i] == kUnreached || ref.dist[i] > cap) continue;
        ++checked;
        for (int8_t u = -1; u <= 1; ++u) {
          const int c = action_cost(ref, i, u);
          const bool within = c != kUnreached && c <= ref.dist[i] + m;
          const bool admitted = (r.admissible[i] & bit_of(u)) != 0;
          wrong_set += admitted != within;
          slower_admitted += admitted && c != ref.dist[i];
        }
      }
      MESSAGE(std::string(steps ? "steps" : "discounted") << ", m = " << m << ": " << checked << " nodes checked, "
                                               << slower_admitted << " admitted actions slower than the best");
      CHECK(checked > 3000);
      CHECK(wrong_set == 0);
      if (m >= 1) CHECK(slower_admitted > 0);  // the margin gives the compressor freedom
      else CHECK(slower_admitted == 0);

      const std::vector<uint8_t> masks = action_masks(r.policy, r.admissible, false);
      for (const TableFormat f : {TableFormat::blocks, TableFormat::blocks_flat}) {
        CAPTURE(std::string(table_format_name(f)));
        const EncodedTable t = encode_table(g, r.policy, masks, f);
        const std::vector<int8_t> got = decode_table(g, t.encoding, t.bytes);
        REQUIRE(got.size() == n);
        int too_slow = 0, slower = 0;
        for (uint32_t i = 0; i < n; ++i) {
          if (ref.dist[i] == kUnreached || ref.dist[i] > cap) continue;
          const int c = action_cost(ref, i, got[i]);
          too_slow += c == kUnreached || c > ref.dist[i] + m;
          slower += c != ref.dist[i];
        }
        MESSAGE("  " << std::string(table_format_name(f)) << ": " << t.bytes.size() << " bytes, " << slower
                     << " nodes store a slower action");
        CHECK(too_slow == 0);
      }
    }
  }
}

TEST_CASE("admissible_delta = 100 (a Q-value margin) admits actions several holds slower on the same grid") {
  ProblemSpec s = discounted(double_integrator_2d());
  s.admissible_delta = 100;
  validate(s);
  const Reference ref = reference(s);
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  int worst = 0;
  for (uint32_t i = 0; i < ref.dist.size(); ++i) {
    if (ref.dist[i] == kUnreached || ref.dist[i] > kDiscountedReliable) continue;
    for (int8_t u = -1; u <= 1; ++u) {
      const int c = action_cost(ref, i, u);
      if (c != kUnreached && (r.admissible[i] & bit_of(u))) worst = std::max(worst, c - ref.dist[i]);
    }
  }
  MESSAGE("admissible_delta = 100: admitted actions up to " << worst << " holds slower");
  CHECK(worst >= 2);
}

TEST_CASE("admissible_holds in discounted mode: negative and zero best values") {
  // A node whose every action leaves the grid (all Q = reward_out) admits all three; the
  // greedy action is always admitted whatever m.
  ProblemSpec s = discounted(double_integrator_2d());
  s.admissible_holds = 0.0;
  validate(s);
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  for (size_t i = 0; i < r.policy.size(); ++i) {
    CAPTURE(i);
    CHECK((r.admissible[i] & bit_of(r.policy[i])) != 0);
    if (r.values[i] == static_cast<float>(s.reward_out)) CHECK(r.admissible[i] == 7);
  }
}
