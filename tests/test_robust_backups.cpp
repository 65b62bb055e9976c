// Robust backups ([robust]): the parameter sets, the mean and worst-case backups
// against a brute-force Bellman iteration over per-set transitions, the stochastic
// rows against the per-set rows, determinism, and the spec's checks.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/huge_buffer.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

#include "brute_force_2d.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

// The pendulum with its mass and length uncertain by +-20%, one sample per cell.
ProblemSpec robust_pendulum(uint32_t sets, RobustBackup backup) {
  ProblemSpec s = preset("pendulum");
  s.name = "pendulum-robust-test";
  s.samples_per_cell = 1;
  s.robust.sets = sets;
  s.robust.backup = backup;
  s.robust.params = {{"m", 0.8, 1.2}, {"l", 0.8, 1.2}};
  validate(s);
  return s;
}

double param_of(const NamedValues& v, const char* name) {
  for (const auto& kv : v)
    if (kv.first == name) return kv.second;
  return NAN;
}

using test::End;
using test::ends_of;


// Brute-force value iteration in double: Q of each set from its own transitions,
// combined by the mean or the minimum, then the max over actions.
std::vector<double> brute_force(const ProblemSpec& s, uint32_t sweeps) {
  const GridSpec g = grid_of(s);
  const uint32_t n = grid_size(g);
  const std::vector<NamedValues> sets = robust_param_sets(s);
  std::vector<std::vector<End>> ends;
  for (const NamedValues& p : sets) {
    ProblemSpec one = s;
    one.plant_params = p;
    ends.push_back(ends_of(s, *make_plant(one)));
  }
  std::vector<double> v(n, 0.0), w(n);
  for (uint32_t k = 0; k < sweeps; ++k) {
    for (uint32_t i = 0; i < n; ++i) {
      double best = -1e300;
      for (int a = 0; a < 3; ++a) {
        double q = s.robust.backup == RobustBackup::worst ? 1e300 : 0.0;
        for (const std::vector<End>& e : ends) {
          const End& t = e[i * 3 + static_cast<uint32_t>(a)];
          const double qp = t.kind == 1 ? s.reward_goal : t.kind == 2 ? s.reward_out : s.gamma * test::interpolate_2d(g, v, t.x);
          q = s.robust.backup == RobustBackup::worst ? std::min(q, qp) : q + qp / static_cast<double>(ends.size());
        }
        best = std::max(best, q);
      }
      w[i] = best;
    }
    v.swap(w);
  }
  return v;
}

}  // namespace

TEST_CASE("robust parameter sets: the nominal model first, then every level of every range once") {
  const ProblemSpec s = robust_pendulum(9, RobustBackup::mean);
  const std::vector<NamedValues> sets = robust_param_sets(s);
  REQUIRE(sets.size() == 9);
  CHECK(sets[0] == s.plant_params);
  for (const char* name : {"m", "l"}) {
    std::multiset<double> levels;
    for (size_t k = 1; k < sets.size(); ++k) levels.insert(param_of(sets[k], name));
    std::multiset<double> expected;
    for (int j = 0; j < 8; ++j) expected.insert(0.8 + (1.2 - 0.8) * (static_cast<double>(j) / 7.0));
    CHECK(levels == expected);  // lo and hi included, each level once
  }
  // The two parameters are shuffled independently: they do not move together.
  bool together = true;
  for (size_t k = 1; k < sets.size(); ++k) together = together && param_of(sets[k], "m") == param_of(sets[k], "l");
  CHECK_FALSE(together);
  for (size_t k = 1; k < sets.size(); ++k) CHECK(param_of(sets[k], "g") == s.param("g"));  // no range: as in the spec
  CHECK(robust_param_sets(s) == sets);  // reproducible
  ProblemSpec nominal = preset("pendulum");
  CHECK(robust_param_sets(nominal).size() == 1);
}

namespace {
// max |V_tern - V_bruteforce| after 30 sweeps of a 5-set robust pendulum, and that solve.
double off_brute_force(RobustBackup backup, SolveResult* solved, std::vector<double>* brute) {
  ProblemSpec s = robust_pendulum(5, backup);
  s.max_sweeps = 30;
  s.epsilon = 1e-9;
  *solved = solve(s);
  *brute = brute_force(s, s.max_sweeps);
  double worst = 0;
  for (size_t i = 0; i < brute->size(); ++i) worst = std::max(worst, std::fabs((*brute)[i] - solved->values[i]));
  MESSAGE(robust_backup_name(backup) << " of 5 sets: max |V_tern - V_bruteforce| after 30 sweeps: " << worst);
  return worst;
}
}  // namespace

TEST_CASE("the mean backup equals the average of the per-set backups (brute force, tiny grid)") {
  SolveResult r;
  std::vector<double> v;
  CHECK(off_brute_force(RobustBackup::mean, &r, &v) < 0.05);  // float values and 16-bit fractions against double
  // A wrong combination is far off: the nominal model alone.
  ProblemSpec one = robust_pendulum(5, RobustBackup::mean);
  one.max_sweeps = 30;
  one.epsilon = 1e-9;
  one.robust = RobustSpec{};
  const SolveResult r1 = solve(one);
  double off = 0;
  for (size_t i = 0; i < v.size(); ++i) off = std::max(off, std::fabs(v[i] - r1.values[i]));
  CHECK(off > 1.0);
}

TEST_CASE("the worst-case backup equals the minimum over the per-set backups (brute force, tiny grid)") {
  SolveResult r;
  std::vector<double> v;
  CHECK(off_brute_force(RobustBackup::worst, &r, &v) < 0.05);
  const SolveResult mean = solve(robust_pendulum(5, RobustBackup::mean));
  uint32_t lower = 0;
  for (size_t i = 0; i < v.size(); ++i) lower += r.values[i] < mean.values[i] - 1e-3f;
  CHECK(lower > 0);  // the worst case is below the mean somewhere
}

TEST_CASE("stochastic rows over parameter sets are the mean of each set's rows") {
  ProblemSpec s = robust_pendulum(4, RobustBackup::mean);
  s.samples_per_cell = 4;
  validate(s);
  const auto plants = make_set_plants(s);
  std::vector<const Plant*> ptrs;
  for (const auto& p : plants) ptrs.push_back(p.get());
  const SparseTransitions all = compute_sparse_transitions(s, ptrs, SolveOptions{});
  std::vector<SparseTransitions> each;
  for (const Plant* p : ptrs) each.push_back(compute_sparse_transitions(s, *p, SolveOptions{}));
  const GridSpec g = grid_of(s);
  const ExtendedLayout e = extended_layout(g);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1000.0f, 1000.0f);
  std::vector<float> v(e.size);
  for (float& x : v) x = u(rng);
  auto value = [&](const SparseTransitions::Row& row) {
    double acc = row.terminal;
    row.for_each([&](uint32_t corner, uint32_t weight) {
      acc += static_cast<double>(weight) * SparseTransitions::kWeightUnit * v[corner];
    });
    return acc;
  };
  // Each stored weight is within one unit (1/65535) of the exact one, so a row's value
  // is within (entries x 1000 / 65535) of the exact one for |v| <= 1000.
  auto entries = [](const SparseTransitions::Row& row) {
    double count = 0;
    row.for_each([&](uint32_t, uint32_t) { ++count; });
    return count;
  };
  double largest = 0, ratio = 0;
  int over = 0;
  for (uint32_t i = 0; i < grid_size(g); ++i)
    for (int a = 0; a < 3; ++a) {
      double mean = 0, bound = entries(all.row(i, a));
      for (const SparseTransitions& t : each) {
        mean += value(t.row(i, a)) / static_cast<double>(each.size());
        bound += entries(t.row(i, a)) / static_cast<double>(each.size());
      }
      bound *= 1000.0 / 65535.0;
      const double diff = std::fabs(mean - value(all.row(i, a)));
      largest = std::max(largest, diff);
      if (bound > 0) ratio = std::max(ratio, diff / bound);
      over += diff > bound + 1e-2;  // float weights summed in another order
    }
  MESSAGE("max |row value - mean of per-set row values|: " << largest << ", at most " << ratio
                                                             << " of its rounding bound");
  CHECK(over == 0);
  CHECK(all.stats.transitions == 4 * each[0].stats.transitions);
}

TEST_CASE("robust solves are bit-identical whatever the thread count") {
  for (const RobustBackup b : {RobustBackup::mean, RobustBackup::worst}) {
    const ProblemSpec s = robust_pendulum(6, b);
    SolveOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const SolveResult r1 = solve(s, one), r2 = solve(s, two);
    CHECK(r1.values == r2.values);
    CHECK(r1.policy == r2.policy);
    CHECK(r1.admissible == r2.admissible);
  }
}

TEST_CASE("[robust] is written only when set, round-trips, and its mistakes name file:line:key") {
  const ProblemSpec nominal = preset("acrobot");
  CHECK(to_toml(nominal).find("[robust]") == std::string::npos);
  CHECK(to_toml(nominal).find("b1") == std::string::npos);  // friction at its default 0: not written
  ProblemSpec s = nominal;
  s.robust.sets = 8;
  s.robust.params = {{"m1", 0.9, 1.1}, {"l2", 1.8, 2.2}};
  s.robust.delay = 0.1;
  validate(s);
  const std::string text = to_toml(s);
  const ProblemSpec back = parse_spec(text, "robust.toml");
  CHECK(to_toml(back) == text);
  CHECK(spec_hash(back) != spec_hash(nominal));
  REQUIRE(back.robust.params.size() == 2);
  CHECK(back.robust.params[1].hi == 2.2);
  CHECK(back.robust.delay == 0.1);

  auto fails = [&](const std::string& robust, const char* needle) {
    const std::string t = to_toml(nominal) + "\n" + robust;
    CAPTURE(robust);
    CHECK_THROWS_WITH_AS(parse_spec(t, "r.toml"), doctest::Contains(needle), SpecError);
  };
  fails("[robust]\nsets = 4\n[robust.params]\nm9 = [1, 2]\n", "robust.params.m9");
  fails("[robust]\nsets = 4\n[robust.params]\nm1 = [1.2, 0.8]\n", "low must not exceed high");
  fails("[robust]\nsets = 4\n[robust.params]\nm1 = [-1, 1]\n", "must be > 0 at both ends");
  fails("[robust]\nsets = 4\n[robust.params]\nm1 = 1.1\n", "expected [low, high]");
  fails("[robust]\nsets = 4\n", "gives no ranges");
  fails("[robust]\n[robust.params]\nm1 = [0.9, 1.1]\n", "need at least 2 sets");
  fails("[robust]\nsets = 65\n[robust.params]\nm1 = [0.9, 1.1]\n", "between 1 and 64");
  fails("[robust]\ndelay = 0.5\n", "robust.delay");
  fails("[robust]\nbackup = \"median\"\n", "unknown backup");
  fails("[robust]\nspread = 1\n", "robust.spread");
  ProblemSpec k16 = preset("acrobot-small");
  const std::string worst16 =
      to_toml(k16) + "\n[robust]\nsets = 2\nbackup = \"worst\"\n[robust.params]\nm1 = [0.9, 1.1]\n";
  CHECK_THROWS_WITH_AS(parse_spec(worst16, "w.toml"), doctest::Contains("samples_per_cell = 1 only"), SpecError);
  // The line of the mistake is named.
  const std::string bad = to_toml(nominal) + "\n[robust]\nsets = 4\n[robust.params]\nm1 = [0.9, 1.1]\nl1 = [2, 1]\n";
  const size_t lines = static_cast<size_t>(std::count(bad.begin(), bad.end(), '\n'));
  const std::string where = "r.toml:" + std::to_string(lines);
  CHECK_THROWS_WITH_AS(parse_spec(bad, "r.toml"), doctest::Contains(where.c_str()), SpecError);
}

TEST_CASE("the memory estimate counts one transition table per parameter set") {
  const ProblemSpec one = preset("acrobot");
  ProblemSpec four = one;
  four.robust.sets = 4;
  four.robust.params = {{"m2", 0.9, 1.1}};
  // Per set: a table of the swept nodes' rows, a wave of holds and the held sweeps'
  // rows (one per swept node); the sets' swept nodes are the union of each set's (each
  // with its node number and extended index).
  const uint64_t s1 = estimated_swept_nodes(one), s4 = estimated_swept_nodes(four), row = 3 * sizeof(Successor);
  CHECK(s4 >= s1);
  CHECK(s4 <= node_count(one));
  const uint64_t held_row = one.evaluation_sweeps > 0 ? sizeof(Successor) : 0;
  const uint64_t table = uint64_t{node_count(one)} * row;  // a table's allocation: every node's rows
  auto resident = [&](uint64_t bytes) { return HugeBuffer<char>::resident(bytes, table, HugeBuffer<char>::Access::streamed); };
  CHECK(solve_memory_bytes(four) - solve_memory_bytes(one) ==
        4 * resident(s4 * row) - resident(s1 * row) + (s4 - s1) * 8 + (4 * s4 - s1) * held_row +
            3 * (uint64_t{1} << 16) * row);
}

TEST_CASE("a policy made for an actuation delay states it in its header; others do not change") {
  ProblemSpec s = preset("pendulum");
  CompileOptions o;
  o.name = "p";
  const std::string plain = compile_policy(make_artifact(s, solve(s)), o).header;
  CHECK(plain.find("kActuationDelayNs") == std::string::npos);
  s.robust.delay = 0.05;
  const std::string delayed = compile_policy(make_artifact(s, solve(s)), o).header;
  CHECK(delayed.find("inline constexpr uint64_t kActuationDelayNs = 50000000u;") != std::string::npos);
}
