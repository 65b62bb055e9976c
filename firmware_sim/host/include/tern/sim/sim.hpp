// tern firmware_sim, host side: the plant, its sensors and actuator, and the Monte
// Carlo protocol of the seed report (docs/SEED_REPORT.md), around the firmware's fw::Controller and scheduler.
//
// One trial: the true state is integrated by RK4 in double through Plant::deriv with
// a fixed step of at most `plant_step` (chosen to divide the control period), the
// torque held between control ticks. At each release of the fw::FixedRateScheduler the
// sensors are read (angles wrapped to [0, 2pi), Gaussian noise added, angles then
// quantised by an encoder of N counts per turn: reading floor(angle / res) * res),
// the fw::Controller looks the action up (at the state predicted over `predict` when
// set), and the command enters an actuation delay of `delay_ticks` ticks plus `delay`
// seconds (0 before the first command arrives).
//
// Metrics, all on the TRUE state, tested at t = 0 and after every plant step up to
// `duration`:
//   success      Plant::in_goal (the goal set of the seed report's Tables 1 and 2), at any step;
//                t_goal is the first such time.
//   height_only  (plants with a "height" goal parameter: the acrobot) tip height >= h
//                at any step, velocities ignored; t_height the first such time.
//   hold         (the pendulum) reach and hold: success, and from t_goal to the end
//                of the trial |wrap(theta - pi)| <= hold_angle (10 deg) at every step.
//   time to goal: median and 90th percentile over the successful trials (linear
//                interpolation between order statistics, as numpy's default).
// Reproducible: trial i draws its start from a generator seeded by (seed, i, 0) and
// its sensor noise from (seed, i, 1), so results depend neither on the thread count
// nor on the noise settings' effect on the other stream.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tern/fw/controller.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/spec.hpp"

namespace tern::sim {

struct SimSettings {
  uint32_t trials = 400;
  uint64_t seed = 1;
  double duration = 10.0;  // [s]
  double rate_hz = 5.0;    // control rate
  LookupMode lookup = LookupMode::nearest;
  double plant_step = 1.0e-3;     // largest RK4 step [s]; the step used divides the period
  double noise_angle = 0.0;       // measurement noise, standard deviation [rad]
  double noise_velocity = 0.0;    // [rad/s]
  uint32_t encoder_counts = 0;    // angle quantisation, counts per revolution (0: ideal)
  // >= 0: the firmware's integer path, tern/fixed.hpp: angles as encoder counts
  // (encoder_counts), rates as rad/s * 2^rate_frac_bits; the command is the fixed-point
  // lookup's, and the float lookup of the state's float twin is compared with it every step.
  int32_t rate_frac_bits = -1;
  uint32_t delay_ticks = 0;       // actuation delay [control ticks]
  // More actuation delay [s], on top of delay_ticks: a command reaches the actuator at
  // the first plant step at or after its tick time plus the whole delay (so a delay
  // that is not whole ticks is resolved to the plant step, 1 ms by default).
  double delay = 0.0;
  // Delay compensation: the controller predicts the measured state this far ahead [s]
  // with the nominal model and the commands in flight, then looks the action up at the
  // predicted state. Defaults to the spec's [robust] delay (0: none).
  double predict = 0.0;
  // With a bank of policies (Simulator::add_bank_policy): how long the model selector
  // remembers prediction errors [s] (errors fade by exp(-period / bank_memory) per tick).
  double bank_memory = 3.0;
  // and by how much a model must predict better to take over: its score below this share
  // of the current model's (fw::ModelSelector's hysteresis; 1: always the best).
  double bank_hysteresis = 0.2;
  double budget = 100.0e-6;       // deadline for one control step's wall time [s]
  double hold_angle = 0.17453292519943295;  // reach-and-hold band around upright [rad] (10 deg)
  // Disturbance: torque pulses of +-disturbance_torque [N m] lasting disturbance_duration [s],
  // arriving as a Poisson process of disturbance_rate [1/s], each on a joint drawn at
  // random (the acrobot's shoulder or elbow; the pendulum's joint). 0 rate: none.
  double disturbance_rate = 0.0;
  double disturbance_torque = 0.0;
  double disturbance_duration = 0.05;
  // Model error: every mass and length of the true plant is scaled by a factor drawn
  // per trial from U[1 - param_error, 1 + param_error]: the plant parameters whose unit is
  // kg or m (gravity is not). 0: exact model.
  double param_error = 0.0;
  // The true plant's parameters scaled by these factors (name, factor), before the
  // --param-error draw: one point of a robustness sweep (`tern sim --sweep`).
  std::vector<std::pair<std::string, double>> param_scale;
  // The true plant's parameters set to these values (name, value; e.g. friction, whose
  // nominal value is 0), before the scales and the draw (`tern sim --param`, --sweep-values).
  std::vector<std::pair<std::string, double>> param_value;
  int threads = 0;                // 0: OpenMP's default
  // Initial state: axis d uniform in [init_lo[d], init_hi[d]) (constant when equal).
  double init_lo[kMaxAxes] = {0, 0, 0, 0};
  double init_hi[kMaxAxes] = {0, 0, 0, 0};
};

inline constexpr uint32_t kMaxDelayTicks = 64;

// The seed report's protocol for the spec's plant, at the policy's own rate (1 / dt):
//   pendulum: 400 trials, theta ~ U[0, 2pi), theta_dot ~ U[-pi, pi] rad/s, 10 s
//             (pendulum-4d: x2 ~ U[0, 2pi), x4 = 0);
//   acrobot:  400 trials, theta1, theta2 ~ U[0, 2pi), zero velocities, 20 s;
//   others:   400 trials, uniform over the grid's range, 10 s.
SimSettings default_settings(const gen::ProblemSpec& spec);

// The settings of a one-parameter sweep: `steps` points from lo to hi (factors on the
// true plant's parameter `name`), each base with that scale added. Throws
// std::invalid_argument for steps < 1 or a range that is not finite and positive.
std::vector<SimSettings> sweep_settings(const SimSettings& base, const std::string& name, double lo, double hi,
                                        uint32_t steps);
// The same with the parameter set to `steps` values from lo to hi (param_value), for
// parameters whose nominal value may be 0 (friction). Throws for a range not finite.
std::vector<SimSettings> sweep_value_settings(const SimSettings& base, const std::string& name, double lo, double hi,
                                              uint32_t steps);

// Throws std::invalid_argument naming the bad setting.
void check_settings(const SimSettings& s, const gen::ProblemSpec& spec);

struct TrialResult {
  uint32_t trial = 0;
  double x0[kMaxAxes] = {0, 0, 0, 0};
  double x_end[kMaxAxes] = {0, 0, 0, 0};
  bool start_in_goal = false;
  bool success = false;
  double t_goal = -1;  // first time in the goal set [s]; -1 when never
  bool height_only = false;
  double t_height = -1;
  bool hold = false;
  // The true state left the plant's physical limits (docs/PLANTS.md, limit()): the
  // trial ended there.
  bool left_limits = false;
  // fw::Controller counters (deterministic).
  uint32_t ticks = 0, invalid = 0, clamped = 0, reserved = 0;
  // With rate_frac_bits >= 0: steps where the fixed-point lookup's Action differed from the
  // float lookup's of the twin (0 by construction: tern/fixed.hpp).
  uint32_t fixed_mismatches = 0;
  // With a bank of policies: ticks on which the selector changed policy, and the policy
  // in use at the end (0: the artifact's own).
  uint32_t bank_switches = 0, bank_final = 0;
  // The true plant's parameters when they differ from the spec's (--param-error,
  // --param, --param-scale, sweeps), in the order of fill_defaults(); empty otherwise.
  std::vector<double> true_params;
  // Scheduler timing (wall clock: varies from run to run).
  uint32_t missed_releases = 0, overruns = 0;
  double max_step_s = 0, total_step_s = 0;
};

// Deterministic fields equal (initial and final state bit for bit, outcomes, times).
bool same_outcome(const TrialResult& a, const TrialResult& b);

struct TrajectorySample {
  double t;
  double x[kMaxAxes];
  float measured[kMaxAxes];  // the last reading the controller got
  float torque;              // applied from t until the next sample
  bool in_goal;
  double tip_height;
};

struct Summary {
  uint32_t trials = 0, successes = 0, start_in_goal = 0;
  bool has_height = false, has_hold = false, has_limits = false;
  uint32_t height_only = 0, hold = 0, left_limits = 0;
  double t_goal_median = -1, t_goal_p90 = -1;      // over successes; -1 when none
  double t_height_median = -1, t_height_p90 = -1;
  uint64_t ticks = 0, invalid = 0, clamped = 0, reserved = 0;
  uint64_t missed_releases = 0, overruns = 0;
  double max_step_s = 0, mean_step_s = 0;
  double success_rate() const { return trials ? static_cast<double>(successes) / trials : 0.0; }
};

struct RunResult {
  SimSettings settings;
  double plant_step_used = 0;  // [s]
  uint32_t bank_policies = 1;  // with a bank (Simulator::add_bank_policy): the artifact's and the bank's
  std::vector<TrialResult> trials;
  Summary summary;
};

// The plant and what the metrics need of the spec, made once per spec.
class Simulator {
 public:
  explicit Simulator(const gen::ProblemSpec& spec);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  const gen::ProblemSpec& spec() const { return spec_; }
  const gen::Plant& plant() const { return *plant_; }
  bool has_height() const { return has_height_; }
  bool has_limits() const { return has_limits_; }
  bool has_hold() const { return has_hold_; }

  // Plant step actually used for the settings: period / ceil(period / plant_step).
  double plant_step_for(const SimSettings& s) const;

  // One trial; when `trajectory` is given, every plant step is recorded in it.
  TrialResult trial(const PolicyView& policy, const SimSettings& s, uint32_t index,
                    std::vector<TrajectorySample>* trajectory = nullptr) const;
  // All trials (OpenMP over trials; results in trial order whatever the threads).
  RunResult run(const PolicyView& policy, const SimSettings& s) const;

  // A bank of policies (tern/fw/model_bank.hpp): besides the policy passed to trial()
  // and run() (model 0, this simulator's spec), `policy`, solved for `model` (the same
  // plant with other parameters). Each tick the controller predicts the last tick's
  // motion with every model and uses the policy of the one that predicted best.
  // `policy` must outlive the simulator. Throws std::invalid_argument for another plant
  // or state dimension.
  void add_bank_policy(const PolicyView& policy, const gen::ProblemSpec& model);
  size_t bank_size() const { return bank_.size() + 1; }

 private:
  gen::ProblemSpec spec_;
  std::unique_ptr<gen::Plant> plant_;
  bool has_height_ = false, has_hold_ = false;
  uint32_t hold_axis_ = 0;
  bool has_limits_ = false;
  bool limited_[kMaxAxes] = {false, false, false, false};
  double limit_lo_[kMaxAxes] = {0, 0, 0, 0}, limit_hi_[kMaxAxes] = {0, 0, 0, 0};
  double height_ = 0;
  bool saturate_[kMaxAxes] = {false, false, false, false};
  double clip_lo_[kMaxAxes] = {0, 0, 0, 0}, clip_hi_[kMaxAxes] = {0, 0, 0, 0};
  std::vector<bool> scaled_;  // per plant parameter: drawn off by --param-error
  struct BankPolicy {
    PolicyView view;
    std::shared_ptr<const gen::Plant> model;
  };
  std::vector<BankPolicy> bank_;  // models 1..; model 0 is (the trial's policy, plant_)
  void check_bank(const SimSettings& s) const;  // std::invalid_argument for what a bank cannot do yet
};

Summary summarize(const std::vector<TrialResult>& trials, bool has_height, bool has_hold, bool has_limits = false);

// A policy held in memory: the same packed bytes a generated header carries
// (gen::encode_packed2), viewed by the runtime. view() points into this object.
struct PolicyImage {
  GridSpec grid{};
  float torque = 0;
  std::vector<uint8_t> table;
  PolicyView view() const;
};
PolicyImage make_policy_image(const gen::ProblemSpec& spec, const std::vector<int8_t>& policy);

// Text outputs. Axis names come from the spec. Numbers are printed with enough
// digits to round-trip, so equal results give byte-identical text.
std::string trials_csv(const gen::ProblemSpec& spec, const std::vector<const RunResult*>& runs);
std::string trajectory_csv(const gen::ProblemSpec& spec, const std::vector<TrajectorySample>& samples);
std::string summary_json(const gen::ProblemSpec& spec, const std::string& source,
                         const std::vector<const RunResult*>& runs);
std::string summary_table(const gen::ProblemSpec& spec, const std::vector<const RunResult*>& runs);
std::string settings_line(const gen::ProblemSpec& spec, const SimSettings& s, double plant_step_used);

const char* lookup_name(LookupMode m);

}  // namespace tern::sim
