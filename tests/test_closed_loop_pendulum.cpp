// Closed loop on the pendulum preset (solved here, well under a second): the
// firmware controller over the packed table swings the pendulum up from seeded
// random starts; deliberately wrong policies fail under the same protocol, so the
// success assertions can fail; results are reproducible and thread-independent.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "tern/sim/sim.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

using namespace tern;

namespace {

// The preset as shipped, and (for the faster control rates) the same grid with every
// hold integrated finely: a policy solved with coarse sub-steps is still right at its
// own 5 Hz but can be wrong near the goal for rates it was not solved for.
struct Fixture {
  gen::ProblemSpec spec;
  std::vector<int8_t> policy;
  explicit Fixture(double max_substep_angle) : spec(gen::preset("pendulum")) {
    if (max_substep_angle > 0) spec.max_substep_angle = max_substep_angle;
    gen::validate(spec);
    gen::SolveOptions opt;
    opt.threads = 1;
    const gen::SolveResult r = gen::solve(spec, opt);
    REQUIRE(r.converged);
    policy = r.policy;
  }
};

const Fixture& fixture() {  // the preset
  static const Fixture f(0);
  return f;
}

const Fixture& fine_fixture() {  // holds integrated with sub-steps of at most 0.05 rad
  static const Fixture f(0.05);
  return f;
}

sim::SimSettings protocol(uint32_t trials, double hz, LookupMode mode = LookupMode::nearest) {
  sim::SimSettings s = sim::default_settings(fixture().spec);
  s.trials = trials;
  s.seed = 2024;
  s.rate_hz = hz;
  s.lookup = mode;
  s.threads = 2;
  return s;
}

sim::Summary run(const std::vector<int8_t>& policy, const sim::SimSettings& s, const Fixture& f = fixture()) {
  const sim::PolicyImage image = sim::make_policy_image(f.spec, policy);
  const sim::Simulator sim(f.spec);
  const sim::RunResult r = sim.run(image.view(), s);
  MESSAGE(s.trials << " trials, " << std::string(sim::lookup_name(s.lookup)) << " " << s.rate_hz << " Hz, noise "
                   << s.noise_angle << " rad / " << s.noise_velocity << " rad/s, delay " << s.delay_ticks
                   << " ticks + " << s.delay << " s, predict " << s.predict << " s"
                   << ": success " << r.summary.successes << ", hold " << r.summary.hold << ", t_goal median "
                   << r.summary.t_goal_median << " s, p90 " << r.summary.t_goal_p90 << " s");
  return r.summary;
}

}  // namespace

TEST_CASE("the seed report's protocol draws theta ~ U[0, 2pi), theta_dot ~ U[-pi, pi] for 10 s") {
  const sim::SimSettings s = sim::default_settings(fixture().spec);
  CHECK(s.trials == 400u);
  CHECK(s.duration == 10.0);
  CHECK(s.rate_hz == doctest::Approx(5.0));
  CHECK(s.init_lo[0] == 0.0);
  CHECK(s.init_hi[0] == doctest::Approx(2 * M_PI));
  CHECK(s.init_lo[1] == doctest::Approx(-M_PI));
  CHECK(s.init_hi[1] == doctest::Approx(M_PI));
  const sim::Simulator sim(fixture().spec);
  const sim::PolicyImage image = sim::make_policy_image(fixture().spec, fixture().policy);
  double lo0 = 1e9, hi0 = -1e9, lo1 = 1e9, hi1 = -1e9;
  for (uint32_t i = 0; i < 200; ++i) {
    sim::SimSettings one = s;
    one.duration = 0.001;
    const sim::TrialResult t = sim.trial(image.view(), one, i);
    lo0 = std::min(lo0, t.x0[0]), hi0 = std::max(hi0, t.x0[0]);
    lo1 = std::min(lo1, t.x0[1]), hi1 = std::max(hi1, t.x0[1]);
  }
  CHECK(lo0 >= 0.0);
  CHECK(lo0 < 0.2);
  CHECK(hi0 < 2 * M_PI);
  CHECK(hi0 > 2 * M_PI - 0.2);
  CHECK(lo1 >= -M_PI);
  CHECK(lo1 < -M_PI + 0.2);
  CHECK(hi1 <= M_PI);
  CHECK(hi1 > M_PI - 0.2);
}

TEST_CASE("the solved pendulum policy swings up from seeded random starts") {
  SUBCASE("5 Hz (the policy's hold time), nearest node") {
    const sim::Summary m = run(fixture().policy, protocol(100, 5.0));
    CHECK(m.successes >= 95u);
    CHECK(m.start_in_goal == 0u);
    CHECK(m.t_goal_median > 0.5);
    CHECK(m.t_goal_median < 4.0);
    CHECK(m.t_goal_p90 < 7.0);
    CHECK(m.missed_releases == 0u);
    CHECK(m.ticks == 100u * 50u);
  }
  SUBCASE("5 Hz, vote of the surrounding nodes") {
    const sim::Summary m = run(fixture().policy, protocol(100, 5.0, LookupMode::vote));
    CHECK(m.successes >= 95u);
  }
  SUBCASE("50 Hz (finely integrated holds): reaches and holds within 10 degrees of upright") {
    const sim::Summary m = run(fine_fixture().policy, protocol(100, 50.0), fine_fixture());
    CHECK(m.successes >= 95u);
    CHECK(m.hold >= 95u);
    CHECK(m.ticks == 100u * 500u);
  }
  SUBCASE("5 Hz with sensor noise (0.5 deg, 2 deg/s) and a 4096-count encoder") {
    sim::SimSettings s = protocol(100, 5.0);
    s.noise_angle = 0.5 * M_PI / 180;
    s.noise_velocity = 2.0 * M_PI / 180;
    s.encoder_counts = 4096;
    const sim::Summary m = run(fixture().policy, s);
    CHECK(m.successes >= 95u);
  }
  SUBCASE("50 Hz (finely integrated holds) with noise, a 4096-count encoder and one tick of delay") {
    sim::SimSettings s = protocol(100, 50.0);
    s.noise_angle = 0.5 * M_PI / 180;
    s.noise_velocity = 2.0 * M_PI / 180;
    s.encoder_counts = 4096;
    s.delay_ticks = 1;
    const sim::Summary m = run(fine_fixture().policy, s, fine_fixture());
    CHECK(m.successes >= 95u);
  }
}

TEST_CASE("deliberately wrong policies fail under the same protocol") {
  SUBCASE("all zeros: the pendulum just swings") {
    const std::vector<int8_t> zeros(fixture().policy.size(), 0);
    const sim::Summary m = run(zeros, protocol(100, 5.0));
    CHECK(m.successes <= 5u);
  }
  SUBCASE("seeded random actions") {
    std::vector<int8_t> random(fixture().policy.size());
    uint64_t s = 99;
    for (auto& a : random) {
      s = s * 6364136223846793005ull + 1442695040888963407ull;
      a = static_cast<int8_t>(static_cast<int>((s >> 33) % 3) - 1);
    }
    const sim::Summary m = run(random, protocol(100, 5.0));
    CHECK(m.successes <= 30u);
  }
  SUBCASE("the right policy with its sign flipped") {
    std::vector<int8_t> flipped = fixture().policy;
    for (auto& a : flipped) a = static_cast<int8_t>(-a);
    const sim::Summary m = run(flipped, protocol(100, 5.0));
    CHECK(m.successes <= 30u);
  }
}

TEST_CASE("results are reproducible and do not depend on the thread count") {
  const sim::PolicyImage image = sim::make_policy_image(fixture().spec, fixture().policy);
  const sim::Simulator sim(fixture().spec);
  sim::SimSettings s = protocol(40, 5.0);
  s.noise_angle = 0.01, s.noise_velocity = 0.03;
  s.threads = 1;
  const sim::RunResult a = sim.run(image.view(), s);
  s.threads = 2;
  const sim::RunResult b = sim.run(image.view(), s);
  const sim::RunResult c = sim.run(image.view(), s);
  REQUIRE(a.trials.size() == 40u);
  for (size_t i = 0; i < a.trials.size(); ++i) {
    CAPTURE(i);
    CHECK(sim::same_outcome(a.trials[i], b.trials[i]));
    CHECK(sim::same_outcome(b.trials[i], c.trials[i]));
    // One trial alone gives the same result as inside the batch.
    CHECK(sim::same_outcome(a.trials[i], sim.trial(image.view(), s, static_cast<uint32_t>(i))));
  }
  CHECK(sim::trials_csv(fixture().spec, {&a}) == sim::trials_csv(fixture().spec, {&b}));
  // Another seed gives other starts; noise settings do not move the starts.
  sim::SimSettings other = s;
  other.seed = s.seed + 1;
  CHECK(sim.trial(image.view(), other, 0).x0[0] != a.trials[0].x0[0]);
  sim::SimSettings quiet = s;
  quiet.noise_angle = quiet.noise_velocity = 0;
  CHECK(sim.trial(image.view(), quiet, 3).x0[1] == a.trials[3].x0[1]);
}

TEST_CASE("the metrics follow their definitions on recorded trajectories") {
  const sim::PolicyImage image = sim::make_policy_image(fixture().spec, fixture().policy);
  const sim::Simulator sim(fixture().spec);
  for (double hz : {5.0, 50.0}) {
    sim::SimSettings s = protocol(1, hz);
    for (uint32_t i = 0; i < 10; ++i) {
      CAPTURE(hz);
      CAPTURE(i);
      std::vector<sim::TrajectorySample> traj;
      const sim::TrialResult r = sim.trial(image.view(), s, i, &traj);
      double first = -1;
      for (const auto& p : traj)
        if (p.in_goal) {
          first = p.t;
          break;
        }
      CHECK(r.success == (first >= 0));
      CHECK(r.t_goal == doctest::Approx(first));
      bool held = r.success;
      for (const auto& p : traj)
        if (r.success && p.t >= r.t_goal) {
          const double e = std::remainder(p.x[0] - M_PI, 2 * M_PI);
          if (std::fabs(e) > s.hold_angle) held = false;
        }
      CHECK(r.hold == held);
      CHECK_FALSE(r.height_only);  // the pendulum has no height goal
    }
  }
}

TEST_CASE("disturbances and model error are seeded, and strong ones defeat the controller") {
  const gen::ProblemSpec& spec = fixture().spec;
  const sim::PolicyImage image = sim::make_policy_image(spec, fixture().policy);
  sim::Simulator sim(spec);
  sim::SimSettings s = sim::default_settings(spec);
  s.trials = 60;
  s.seed = 11;
  const double clean = sim.run(image.view(), s).summary.success_rate();
  s.param_error = 0.05;
  s.disturbance_rate = 0.5;
  s.disturbance_torque = 1.0;
  const sim::RunResult mild = sim.run(image.view(), s), again = sim.run(image.view(), s);
  for (size_t i = 0; i < mild.trials.size(); ++i) CHECK(sim::same_outcome(mild.trials[i], again.trials[i]));
  MESSAGE("pendulum, 60 trials: clean " << clean << ", 5% model error + 1 N m pulses " << mild.summary.success_rate());
  CHECK(mild.summary.success_rate() >= 0.9);
  s.disturbance_rate = 20;  // a 20 N m pulse train: four times the motor's torque
  s.disturbance_torque = 20;
  CHECK(sim.run(image.view(), s).summary.success_rate() < 0.5);
}

TEST_CASE("a delay of whole ticks given in seconds runs exactly as --delay-ticks does") {
  const sim::PolicyImage image = sim::make_policy_image(fixture().spec, fixture().policy);
  const sim::Simulator sim(fixture().spec);
  for (double hz : {5.0, 50.0}) {
    sim::SimSettings ticks = protocol(40, hz), seconds = protocol(40, hz);
    ticks.delay_ticks = 1;
    seconds.delay = 1.0 / hz;
    const sim::RunResult a = sim.run(image.view(), ticks), b = sim.run(image.view(), seconds);
    REQUIRE(a.trials.size() == b.trials.size());
    for (size_t i = 0; i < a.trials.size(); ++i) CHECK(sim::same_outcome(a.trials[i], b.trials[i]));
  }
}

TEST_CASE("a controller that predicts the state over a known delay beats the one that does not") {
  // 200 ms of actuation delay at the policy's own 5 Hz: the nominal controller acts on
  // a state one hold old and mostly fails; predicting it forward with the nominal model
  // over the commands in flight recovers the swing-up.
  sim::SimSettings s = protocol(100, 5);
  s.delay = 0.2;
  const sim::Summary late = run(fixture().policy, s);
  s.predict = 0.2;
  const sim::Summary predicted = run(fixture().policy, s);
  CHECK(late.success_rate() < 0.6);
  CHECK(predicted.success_rate() >= 0.95);
  // Half a hold, not a whole tick: the prediction still helps, and a wrong policy fails.
  s.delay = s.predict = 0.1;
  CHECK(run(fixture().policy, s).success_rate() >= 0.95);
  std::vector<int8_t> zero(fixture().policy.size(), 0);
  CHECK(run(zero, s).success_rate() < 0.1);
}

TEST_CASE("the trials CSV names the true plant each trial ran on under model error") {
  const gen::ProblemSpec& spec = fixture().spec;
  const sim::PolicyImage image = sim::make_policy_image(spec, fixture().policy);
  sim::Simulator sim(spec);
  sim::SimSettings s = sim::default_settings(spec);
  s.trials = 20;
  s.seed = 3;
  const sim::RunResult clean = sim.run(image.view(), s);
  CHECK(sim::trials_csv(spec, {&clean}).find("true_") == std::string::npos);  // a nominal plant: no columns
  s.param_error = 0.1;
  const sim::RunResult off = sim.run(image.view(), s);
  // The CSV's lines, split at commas.
  std::vector<std::vector<std::string>> lines;
  std::istringstream in(sim::trials_csv(spec, {&off}));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream cs(line);
    for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    lines.push_back(cells);
  }
  REQUIRE(lines.size() == off.trials.size() + 1);
  gen::ProblemSpec named = spec;
  gen::fill_defaults(named);
  const std::vector<std::string>& header = lines[0];
  // The last columns: true_<parameter>, every parameter in declared order.
  REQUIRE(header.size() > named.plant_params.size());
  const size_t first = header.size() - named.plant_params.size();
  for (size_t p = 0; p < named.plant_params.size(); ++p)
    CHECK(header[first + p] == "true_" + named.plant_params[p].first);
  // Each row's values: the masses and lengths within 10% and not all alike, g as declared.
  std::vector<double> masses;
  for (size_t row = 0; row < off.trials.size(); ++row) {
    const sim::TrialResult& t = off.trials[row];
    const std::vector<std::string>& cells = lines[row + 1];
    REQUIRE(cells.size() == header.size());
    REQUIRE(t.true_params.size() == named.plant_params.size());
    for (size_t p = 0; p < named.plant_params.size(); ++p) {
      const double v = std::stod(cells[first + p]), nominal = named.plant_params[p].second;
      CHECK(v == t.true_params[p]);
      if (named.plant_params[p].first == "m" || named.plant_params[p].first == "l")
        CHECK(std::fabs(v / nominal - 1.0) <= 0.1 + 1e-12);
      if (named.plant_params[p].first == "g") CHECK(v == nominal);
      if (named.plant_params[p].first == "m") masses.push_back(v);
    }
  }
  REQUIRE(masses.size() == off.trials.size());
  CHECK(*std::max_element(masses.begin(), masses.end()) > *std::min_element(masses.begin(), masses.end()));
}
