// A bank of policies, one per model of the plant (tern/fw/model_bank.hpp, tern sim
// --bank): the selector keeps each model's faded squared prediction error and picks
// the smallest; in closed loop on a pendulum 50% heavier than the nominal model, a
// bank that holds a policy solved for the heavy model identifies it and reaches the
// goal sooner than the nominal policy, while a bank whose other model is wrong (a
// light pendulum) keeps the nominal policy and its trials exactly (the simulator's
// defaults: 3 s memory, hysteresis 0.2). Under an actuation delay the models replay the
// commands in flight, and the model in use predicts over the delay.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "tern/fw/model_bank.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/sim/sim.hpp"

using namespace tern;

TEST_CASE("ModelSelector: the smallest faded error wins, ties and the start go to model 0") {
  fw::ModelSelector<4> s(3, 0.5f);
  CHECK(s.best() == 0);
  const float equal[3] = {1.0f, 1.0f, 1.0f};
  CHECK(s.update(equal) == 0);  // ties: the nominal model
  const float second[3] = {4.0f, 0.5f, 3.0f};
  CHECK(s.update(second) == 1);  // scores 4.5, 1.0, 3.5
  CHECK(s.score(1) == doctest::Approx(1.0f));
  // The past fades: model 2 predicts best from now on and overtakes model 1.
  const float third[3] = {4.0f, 3.0f, 0.0f};
  CHECK(s.update(third) == 2);  // 6.25, 3.5, 1.75
  CHECK(s.best() == 2);
  // A NaN or negative error is the worst there is, never a win.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float bad[3] = {0.0f, nan, -1.0f};
  CHECK(s.update(bad) == 0);
  CHECK(s.score(1) > 1e37f);
  CHECK(s.score(2) > 1e37f);
  CHECK(s.score(3) > 1e37f);  // a slot past `models` reads as the worst
  s.reset();
  CHECK(s.best() == 0);
  CHECK(s.updates() == 0);
  // models is clamped to the capacity and to at least one; a decay outside [0, 1] is 0.
  fw::ModelSelector<2> wide(9, 7.0f);
  CHECK(wide.models() == 2);
  const float e[2] = {1.0f, 2.0f};
  wide.update(e);
  wide.update(e);
  CHECK(wide.score(0) == 1.0f);  // no memory
  CHECK(fw::ModelSelector<2>(0, 0.5f).models() == 1);
}

TEST_CASE("ModelSelector: with hysteresis another model takes over only when clearly better") {
  fw::ModelSelector<2> s(2, 1.0f, 0.5f);  // no fading: the scores are sums
  const float first[2] = {2.0f, 1.5f};
  CHECK(s.update(first) == 0);  // 1.5 is not below half of 2
  const float second[2] = {2.0f, 0.0f};
  CHECK(s.update(second) == 1);  // 1.5 < 0.5 * 4
  const float third[2] = {0.0f, 3.0f};
  CHECK(s.update(third) == 1);  // 4 against 4.5: model 0 is now the smaller, but not by half
  const float fourth[2] = {0.0f, 6.0f};
  CHECK(s.update(fourth) == 0);  // 4 < 0.5 * 10.5
  CHECK(fw::ModelSelector<2>(2, 1.0f, 0.0f).update(first) == 1);  // a hysteresis outside (0, 1] is 1
}

namespace {

gen::ProblemSpec pendulum_with_mass(double m) {
  gen::ProblemSpec s = gen::preset("pendulum");
  gen::fill_defaults(s);
  for (auto& kv : s.plant_params)
    if (kv.first == "m") kv.second = m;
  s.name = "pendulum-m" + std::to_string(m);
  gen::validate(s);
  return s;
}

struct Solved {
  gen::ProblemSpec spec;
  sim::PolicyImage image;
  explicit Solved(double m) : spec(pendulum_with_mass(m)) {
    gen::SolveOptions opt;
    opt.threads = 2;
    const gen::SolveResult r = gen::solve(spec, opt);
    REQUIRE(r.converged);
    image = sim::make_policy_image(spec, r.policy);
  }
};

sim::SimSettings heavy_truth(const gen::ProblemSpec& nominal) {
  sim::SimSettings s = sim::default_settings(nominal);
  s.trials = 200;
  s.seed = 11;
  s.threads = 2;
  s.param_scale = {{"m", 1.5}};  // the true pendulum is 50% heavier than the nominal model
  return s;
}

uint32_t finals(const sim::RunResult& r, uint32_t policy) {
  uint32_t n = 0;
  for (const sim::TrialResult& t : r.trials) n += t.bank_final == policy;
  return n;
}

}  // namespace

TEST_CASE("a bank identifies a heavier pendulum and uses the policy solved for it") {
  const Solved nominal(1.0), heavy(1.5), light(0.6);
  const sim::SimSettings s = heavy_truth(nominal.spec);

  const sim::Simulator alone(nominal.spec);
  const sim::RunResult base = alone.run(nominal.image.view(), s);

  sim::Simulator right(nominal.spec);
  right.add_bank_policy(heavy.image.view(), heavy.spec);
  CHECK(right.bank_size() == 2);
  const sim::RunResult banked = right.run(nominal.image.view(), s);

  sim::Simulator wrong(nominal.spec);
  wrong.add_bank_policy(light.image.view(), light.spec);
  const sim::RunResult misled = wrong.run(nominal.image.view(), s);

  MESSAGE("nominal policy on the heavy pendulum: " << base.summary.successes << "/" << s.trials << ", median "
                                                   << base.summary.t_goal_median << " s; bank with the heavy model: "
                                                   << banked.summary.successes << ", median "
                                                   << banked.summary.t_goal_median << " s, " << finals(banked, 1)
                                                   << " trials end on its policy; bank with a light model: "
                                                   << misled.summary.successes << ", " << finals(misled, 1)
                                                   << " end on the light policy");
  // The right model predicts best: nearly every trial ends on its policy, which reaches
  // the goal sooner than the nominal one on this plant.
  CHECK(finals(banked, 1) >= s.trials * 9 / 10);
  CHECK(banked.summary.successes >= base.summary.successes - 2);
  CHECK(banked.summary.t_goal_median < 0.95 * base.summary.t_goal_median);
  // A wrong model never predicts better than the nominal one here: the bank stays on
  // the nominal policy and every trial is the nominal policy's.
  CHECK(finals(misled, 0) == s.trials);
  for (size_t i = 0; i < base.trials.size(); ++i) {
    CAPTURE(i);
    CHECK(sim::same_outcome(base.trials[i], misled.trials[i]));
  }
}

// Under an actuation delay of one hold, the torque acting during a tick is the command
// sent a tick earlier: the models must replay what was in flight (DelayPredictor::advance)
// to predict the reading, and the chosen model predicts over the delay before the lookup.
TEST_CASE("a bank under an actuation delay identifies the heavier pendulum and predicts over the delay with it") {
  const Solved nominal(1.0), heavy(1.5), light(0.6);
  sim::SimSettings s = heavy_truth(nominal.spec);
  s.delay_ticks = 1;
  s.predict = nominal.spec.dt;  // the controller knows its delay: one hold

  const sim::Simulator alone(nominal.spec);
  const sim::RunResult base = alone.run(nominal.image.view(), s);
  sim::Simulator right(nominal.spec);
  right.add_bank_policy(heavy.image.view(), heavy.spec);
  right.add_bank_policy(light.image.view(), light.spec);
  const sim::RunResult banked = right.run(nominal.image.view(), s);
  MESSAGE("one hold of delay, predicted: nominal policy on the heavy pendulum " << base.summary.successes << "/"
                                                                              << s.trials << ", median "
                                                                              << base.summary.t_goal_median
                                                                              << " s; bank " << banked.summary.successes
                                                                              << ", median " << banked.summary.t_goal_median
                                                                              << " s, " << finals(banked, 1)
                                                                              << " trials end on the heavy policy");
  CHECK(finals(banked, 1) >= s.trials * 9 / 10);
  CHECK(finals(banked, 2) == 0);
  CHECK(banked.summary.successes >= base.summary.successes - 2);
  CHECK(banked.summary.t_goal_median < 0.95 * base.summary.t_goal_median);

  // On the nominal plant the bank keeps the nominal policy: the same trials as prediction alone.
  sim::SimSettings at_nominal = s;
  at_nominal.param_scale.clear();
  const sim::RunResult one = alone.run(nominal.image.view(), at_nominal);
  const sim::RunResult kept = right.run(nominal.image.view(), at_nominal);
  CHECK(finals(kept, 0) == s.trials);
  for (size_t i = 0; i < one.trials.size(); ++i) {
    CAPTURE(i);
    CHECK(sim::same_outcome(one.trials[i], kept.trials[i]));
  }
}

TEST_CASE("a bank on the nominal plant keeps the nominal policy; bad banks are refused") {
  const Solved nominal(1.0), heavy(1.5);
  sim::SimSettings s = sim::default_settings(nominal.spec);
  s.trials = 100;
  s.seed = 3;
  s.threads = 2;
  sim::Simulator bank(nominal.spec);
  bank.add_bank_policy(heavy.image.view(), heavy.spec);
  const sim::RunResult r = bank.run(nominal.image.view(), s);
  CHECK(finals(r, 0) == s.trials);
  CHECK(r.summary.successes == s.trials);

  // The fixed-point path looks the encoder counts up with one table: no bank.
  sim::SimSettings fixed = s;
  fixed.rate_frac_bits = 10;
  fixed.encoder_counts = 4096;
  CHECK_THROWS_WITH_AS(bank.run(nominal.image.view(), fixed), doctest::Contains("does not combine with --fixed-point"),
                       std::invalid_argument);
  // A policy for another plant cannot join.
  gen::ProblemSpec acro = gen::preset("acrobot-small");
  sim::Simulator other(nominal.spec);
  CHECK_THROWS_WITH_AS(other.add_bank_policy(heavy.image.view(), acro), doctest::Contains("models of one plant"),
                       std::invalid_argument);
}
