// The care region ([care], tern/gen/care.hpp): the nodes the nominal closed loop looks
// up from the plant's start box. Checked against the simulator's own closed loop from
// the same starts (firmware controller, scheduler: other code), for any thread count;
// outside the region every action is admissible and inside the solver's sets stay; a
// blocks table made from it swings the pendulum up from other (seeded random) starts,
// and one made from a region of a single run does not, so the closed-loop check can fail.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "tern/gen/care.hpp"
#include "tern/gen/encode.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/sim/sim.hpp"

using namespace tern;

namespace {

gen::ProblemSpec pendulum_with_care(uint32_t trials, std::vector<double> rates, uint32_t dilation) {
  gen::ProblemSpec s = gen::preset("pendulum");
  s.care.trials = trials;
  s.care.rates = std::move(rates);
  s.care.dilation = dilation;
  gen::validate(s);
  return s;
}

gen::SolveResult solve1(const gen::ProblemSpec& s, int threads = 1) {
  gen::SolveOptions opt;
  opt.threads = threads;
  gen::SolveResult r = gen::solve(s, opt);
  REQUIRE(r.converged);
  return r;
}

std::string parse_error(const std::string& toml) {
  try {
    gen::parse_spec(toml, "care.toml");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

sim::Summary run(const gen::ProblemSpec& spec, const std::vector<uint8_t>& table, Encoding e, double hz) {
  const GridSpec g = gen::grid_of(spec);
  const PolicyView view{&g, static_cast<float>(spec.torque), e, table.data(), static_cast<uint32_t>(table.size())};
  sim::SimSettings s = sim::default_settings(spec);
  s.seed = 77;  // random starts: not the care region's Halton set
  s.rate_hz = hz;
  s.threads = 2;
  const sim::Simulator sim(spec);
  const sim::Summary r = sim.run(view, s).summary;
  MESSAGE(hz << " Hz: " << r.successes << "/" << r.trials << ", t_goal median " << r.t_goal_median << " s, p90 "
              << r.t_goal_p90 << " s, " << table.size() << " bytes");
  return r;
}

}  // namespace

TEST_CASE("a spec without [care] keeps its text and hash; [care] round-trips") {
  const gen::ProblemSpec plain = gen::preset("pendulum");
  CHECK(gen::to_toml(plain).find("[care]") == std::string::npos);
  const gen::ProblemSpec s = pendulum_with_care(64, {5, 50}, 2);
  const std::string text = gen::to_toml(s);
  CHECK(text.find("[care]") != std::string::npos);
  const gen::ProblemSpec back = gen::parse_spec(text, "care.toml");
  CHECK(back.care.trials == 64u);
  CHECK(back.care.rates == std::vector<double>{5, 50});
  CHECK(back.care.dilation == 2u);
  CHECK(gen::spec_hash(back) == gen::spec_hash(s));
  CHECK(gen::spec_hash(s) != gen::spec_hash(plain));
}

TEST_CASE("bad [care] input names the key and what is wrong") {
  const std::string base = gen::to_toml(gen::preset("pendulum"));
  CHECK(parse_error(base + "\n[care]\ntrials = 0\nrates = [5]\n").find("care.trials") != std::string::npos);
  CHECK(parse_error(base + "\n[care]\ntrials = 16\n").find("care.rates") != std::string::npos);
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = [5, -1]\n").find("care.rates") != std::string::npos);
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = \"5\"\n").find("care.rates") != std::string::npos);
  // Slower than one lookup in a run's 10 s (a period of 1e300 s overflowed the run's step count).
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = [1e-300]\n").find("care.rates") != std::string::npos);
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = [0.05]\n").find("at least one lookup") != std::string::npos);
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = [0.1]\n") == "");
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = [5]\ndilation = 9\n").find("care.dilation") !=
        std::string::npos);
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = [5]\nradius = 1\n").find("radius") != std::string::npos);
  CHECK(parse_error(base + "\n[care]\nrates = [5]\n").find("care.trials") != std::string::npos);
  CHECK(parse_error(base + "\n[care]\ntrials = 16\nrates = [5]\n") == "");
}

// Runs the simulator (firmware controller and scheduler: not the region's code) from
// each of the region's Halton starts at each of its rates and counts the readings taken
// before the goal, and those whose nearest node is not in the region's core.
void check_core_holds_simulator_readings(const gen::ProblemSpec& spec, const std::vector<int8_t>& policy,
                                         const std::vector<uint8_t>& mask) {
  const GridSpec g = gen::grid_of(spec);
  const sim::PolicyImage image = sim::make_policy_image(spec, policy);
  const sim::Simulator sim(spec);
  double lo[kMaxAxes] = {0, 0, 0, 0}, hi[kMaxAxes] = {0, 0, 0, 0};
  gen::start_box(spec, lo, hi);
  const sim::SimSettings box = sim::default_settings(spec);
  for (uint32_t d = 0; d < g.dims; ++d) CHECK((box.init_lo[d] == lo[d] && box.init_hi[d] == hi[d]));
  size_t looked_up = 0, outside = 0;
  for (const double hz : spec.care.rates)
    for (uint32_t i = 0; i < spec.care.trials; ++i) {
      sim::SimSettings s = box;
      s.rate_hz = hz;
      static const uint32_t primes[kMaxAxes] = {2, 3, 5, 7};
      for (uint32_t d = 0, k = 0; d < g.dims; ++d)  // the region's Halton start: the axes with a spread, in order
        if (lo[d] != hi[d]) s.init_lo[d] = s.init_hi[d] = lo[d] + (hi[d] - lo[d]) * gen::radical_inverse(i + 1, primes[k++]);
      std::vector<sim::TrajectorySample> traj;
      const sim::TrialResult t = sim.trial(image.view(), s, 0, &traj);
      const double end = t.success ? t.t_goal : s.duration;
      for (const sim::TrajectorySample& x : traj) {
        if (x.t >= end - 1e-9) break;  // the region stops at the goal
        const NodeRef n = nearest_node(g, x.measured);
        ++looked_up;
        if (mask[n.index] != gen::kCareCore) ++outside;
      }
    }
  MESSAGE(spec.name << ": " << looked_up << " plant steps' readings, "
                    << std::count(mask.begin(), mask.end(), gen::kCareCore) << " of " << mask.size()
                    << " nodes in the region");
  CHECK(looked_up > 1000);
  CHECK(outside == 0);
}

TEST_CASE("the dilation box's nodes are nearest_node's of every state in the box") {
  // Seam grids too (the mirror axis on 0 and pi), states on cell edges and beyond the
  // velocity range; every radius the spec allows.
  std::vector<GridSpec> grids;
  for (const char* name : {"pendulum", "acrobot", "cartpole", "furuta"}) grids.push_back(gen::grid_of(gen::preset(name)));
  gen::ProblemSpec seam = gen::preset("pendulum-4d");
  seam.axes[0].min = 0.0, seam.axes[0].max = 180.0;
  gen::validate(seam);
  grids.push_back(gen::grid_of(seam));
  uint64_t state = 20261224;
  auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<float>(static_cast<double>(state >> 11) * 0x1p-53);
  };
  std::vector<uint32_t> got, want;
  for (const GridSpec& g : grids)
    for (uint32_t radius = 0; radius <= gen::kMaxCareDilation; ++radius)
      for (int trial = 0; trial < 300; ++trial) {
        float y[kMaxAxes] = {0, 0, 0, 0};
        for (uint32_t d = 0; d < g.dims; ++d) {
          const Axis& a = g.axis[d];
          const float span = a.step * static_cast<float>(a.count + 4);
          y[d] = a.min - 2 * a.step + span * uniform();
          if (trial % 3 == 1) y[d] = a.min + a.step * (std::floor(y[d] / a.step) + 0.5f);  // on a cell edge
          if (a.kind != AxisKind::bounded) y[d] = std::fabs(y[d]);
        }
        gen::dilation_nodes(g, y, radius, got);
        want.clear();
        const uint32_t side = 2 * radius + 1;
        uint32_t box = 1;
        for (uint32_t d = 0; d < g.dims; ++d) box *= side;
        for (uint32_t o = 0; o < box; ++o) {
          float z[kMaxAxes] = {0, 0, 0, 0};
          for (uint32_t d = 0, rest = o; d < g.dims; ++d, rest /= side)
            z[d] = std::fma(static_cast<float>(static_cast<int>(rest % side) - static_cast<int>(radius)), g.axis[d].step, y[d]);
          const NodeRef r = nearest_node(g, z);
          if (r.status != Status::invalid) want.push_back(r.index);
        }
        std::sort(got.begin(), got.end());
        std::sort(want.begin(), want.end());
        CAPTURE(radius);
        CAPTURE(trial);
        REQUIRE(got == want);
      }
}

TEST_CASE("the care region holds every node the simulator's closed loop looks up from the same starts") {
  const gen::ProblemSpec spec = pendulum_with_care(24, {5, 50}, 0);
  const gen::SolveResult r = solve1(spec);
  const std::vector<uint8_t> mask = gen::care_mask(spec, r.policy, 1);
  CHECK(gen::care_mask(spec, r.policy, 2) == mask);  // the same for any thread count
  CHECK(std::count(mask.begin(), mask.end(), gen::kCareShell) == 0);  // no dilation: no shell
  check_core_holds_simulator_readings(spec, r.policy, mask);
  // Dilation widens it, and a region of more starts holds this one.
  const gen::ProblemSpec wide = pendulum_with_care(24, {5, 50}, 1);
  const std::vector<uint8_t> wide_mask = gen::care_mask(wide, r.policy, 1);
  size_t in = 0, in_wide = 0, lost = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    in += mask[i] != gen::kCareOutside, in_wide += wide_mask[i] != gen::kCareOutside;
    lost += mask[i] && wide_mask[i] != gen::kCareCore;  // the same lookups: the same core
  }
  CHECK(lost == 0);
  CHECK(in_wide > in);
}

TEST_CASE("the care region of a plant with track limits, 4 axes and a start box in all of them") {
  gen::ProblemSpec spec = gen::coarsen(gen::preset("cartpole"), 2);
  spec.care.trials = 13;  // runs are stepped 8 at a time: a group of 5 as well
  spec.care.rates = {20, 200};
  spec.care.dilation = 0;
  gen::validate(spec);
  const gen::SolveResult r = solve1(spec, 2);
  const std::vector<uint8_t> mask = gen::care_mask(spec, r.policy, 2);
  CHECK(gen::care_mask(spec, r.policy, 1) == mask);
  check_core_holds_simulator_readings(spec, r.policy, mask);
}

TEST_CASE("outside the care region every action is admissible; inside, the solver's own sets stay") {
  const gen::ProblemSpec care = pendulum_with_care(256, {5, 50}, 1);
  gen::ProblemSpec plain = care;
  plain.care = gen::CareSpec{};
  const gen::SolveResult a = solve1(care, 1), b = solve1(plain, 1), c = solve1(care, 2);
  CHECK(a.values == b.values);  // the region shapes the admissible sets only
  CHECK(a.policy == b.policy);
  CHECK(a.admissible == c.admissible);  // and is the same for any thread count
  const std::vector<uint8_t> mask = gen::care_mask(care, a.policy, 1);
  size_t in = 0, freed = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] != gen::kCareOutside) {
      ++in;
      CHECK(a.admissible[i] == b.admissible[i]);
    } else {
      CHECK(a.admissible[i] == (gen::kAdmitNeg | gen::kAdmitZero | gen::kAdmitPos));
      freed += b.admissible[i] != a.admissible[i];
    }
  }
  CHECK(a.care.nodes == in);
  CHECK(b.care.nodes == mask.size());
  CHECK(a.care.runs == 512u);
  CHECK(freed > 0);
}

TEST_CASE("the shell takes the sets of its own margin, the looked-up core keeps the solver's") {
  gen::ProblemSpec care = pendulum_with_care(256, {5, 50}, 2);
  care.admissible_delta = 1.0;  // strict in the core
  care.care.shell_holds = 2.0;
  gen::validate(care);
  gen::ProblemSpec strict = care, loose = care;
  strict.care = loose.care = gen::CareSpec{};
  loose.admissible_holds = 2.0;
  const gen::SolveResult a = solve1(care), s = solve1(strict), l = solve1(loose);
  const std::vector<uint8_t> mask = gen::care_mask(care, a.policy, 1);
  size_t core = 0, shell = 0, differ = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] == gen::kCareCore) {
      ++core;
      CHECK(a.admissible[i] == s.admissible[i]);
    } else if (mask[i] == gen::kCareShell) {
      ++shell;
      CHECK(a.admissible[i] == l.admissible[i]);
      differ += s.admissible[i] != l.admissible[i];
    } else {
      CHECK(a.admissible[i] == 7);
    }
  }
  MESSAGE(core << " core nodes, " << shell << " shell nodes (" << differ << " where the margins differ)");
  CHECK(a.care.core_nodes == core);
  CHECK(a.care.nodes == core + shell);
  CHECK(shell > 0);
  CHECK(differ > 0);
  // Bad input: a shell margin without a shell, or a negative one.
  gen::ProblemSpec bad = care;
  bad.care.dilation = 0;
  CHECK_THROWS_WITH_AS(gen::validate(bad), doctest::Contains("care.shell_holds"), std::exception);
  bad = care;
  bad.care.shell_holds = -1.0;
  CHECK_THROWS_WITH_AS(gen::validate(bad), doctest::Contains("care.shell_holds"), std::exception);
}

TEST_CASE("a blocks table held to the care region swings up from other starts; one held to a single run does not") {
  const gen::ProblemSpec plain = gen::preset("pendulum");
  const gen::SolveResult exact = solve1(plain);
  const GridSpec g = gen::grid_of(plain);
  const std::vector<uint8_t> packed = gen::encode_packed2(exact.policy);
  auto blocks_of = [&](const gen::ProblemSpec& spec) {
    const gen::SolveResult r = solve1(spec);
    REQUIRE(r.policy == exact.policy);
    return gen::encode_table(g, r.policy, gen::action_masks(r.policy, r.admissible, false), gen::TableFormat::blocks)
        .bytes;
  };
  const std::vector<uint8_t> whole = blocks_of(plain);
  const std::vector<uint8_t> cared = blocks_of(pendulum_with_care(1024, {5, 50}, 1));
  CHECK(cared.size() < whole.size());
  for (const double hz : {5.0, 50.0}) {
    const sim::Summary ref = run(plain, packed, Encoding::packed2, hz);
    const sim::Summary got = run(plain, cared, Encoding::blocks, hz);
    CHECK(ref.successes == ref.trials);
    CHECK(got.successes == got.trials);
    CHECK(got.t_goal_median <= ref.t_goal_median * 1.05);
    CHECK(got.t_goal_p90 <= ref.t_goal_p90 * 1.05);
  }
  // A region of one run at 5 Hz, not widened: the table is free almost everywhere,
  // and the closed loop from other starts fails.
  const std::vector<uint8_t> one = blocks_of(pendulum_with_care(1, {5}, 0));
  CHECK(one.size() < cared.size());
  const sim::Summary bad = run(plain, one, Encoding::blocks, 5.0);
  CHECK(bad.successes < bad.trials * 3 / 4);
}
