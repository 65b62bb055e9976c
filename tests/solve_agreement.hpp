// How far two solves of the same grid are apart, shared by the tests of sweep schemes
// that must reach value iteration's fixed point (held sweeps, slab sweeps): the largest
// value difference, and the nodes whose actions differ, split into ties and the rest;
// and the checks that two solves are identical to the bit (thread counts, a resume).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include <doctest/doctest.h>

#include "tern/gen/solution.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

namespace tern::test {

// The pendulum preset planned over 4 parameter sets (m and l off), one sample per cell:
// the robust backups both sweep schemes must handle.
inline gen::ProblemSpec robust_pendulum(gen::RobustBackup backup) {
  gen::ProblemSpec s = gen::preset("pendulum");
  s.samples_per_cell = 1;
  s.robust.sets = 4;
  s.robust.backup = backup;
  s.robust.params = {{"m", 0.8, 1.2}, {"l", 0.9, 1.1}};
  return s;
}

struct Agreement {
  double max_dv = 0;
  uint32_t differ = 0, differ_not_tie = 0;
};

// A differing action counts as a tie when each solve admits the other's action (its Q
// within the spec's margin).
inline Agreement compare(const gen::SolveResult& a, const gen::SolveResult& b) {
  Agreement g;
  auto bit = [](int8_t u) { return u < 0 ? gen::kAdmitNeg : u == 0 ? gen::kAdmitZero : gen::kAdmitPos; };
  for (size_t i = 0; i < a.values.size(); ++i) {
    g.max_dv = std::max(g.max_dv, static_cast<double>(std::fabs(a.values[i] - b.values[i])));
    if (a.policy[i] == b.policy[i]) continue;
    ++g.differ;
    if (!((a.admissible[i] & bit(b.policy[i])) && (b.admissible[i] & bit(a.policy[i])))) ++g.differ_not_tie;
  }
  return g;
}

// Two solves of one spec with different thread counts: identical to the bit.
inline void check_bit_identical(const gen::SolveResult& a, const gen::SolveResult& b) {
  REQUIRE(a.values.size() == b.values.size());
  CHECK(std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(float)) == 0);
  CHECK(a.policy == b.policy);
  CHECK(a.admissible == b.admissible);
  CHECK(a.sweeps == b.sweeps);
  CHECK(a.evaluation_sweeps == b.evaluation_sweeps);
}

// The spec solved whole, and solved again stopped after stop_after full sweeps (with a
// checkpoint after each) and resumed from the last checkpoint: identical to the bit.
inline void check_resumes_bit_identically(const gen::ProblemSpec& s, int stop_after) {
  const gen::SolveResult whole = gen::solve(s);
  REQUIRE(whole.converged);
  gen::SolveState saved;
  gen::SolveOptions first;
  int sweeps = 0;
  first.checkpoint_seconds = 1e-9;  // a checkpoint after every full sweep
  first.on_checkpoint = [&](const gen::SolveState& st) { saved = st; };
  first.stop_requested = [&] { return ++sweeps >= stop_after; };
  REQUIRE(gen::solve(s, first).interrupted);
  gen::SolveOptions rest;
  rest.resume = &saved;
  check_bit_identical(gen::solve(s, rest), whole);
}

// The spec solved with 1 and with 2 threads: identical to the bit.
inline void check_thread_count_independent(const gen::ProblemSpec& s) {
  gen::SolveOptions one, two;
  one.threads = 1;
  two.threads = 2;
  check_bit_identical(gen::solve(s, one), gen::solve(s, two));
}

}  // namespace tern::test
