// Host side of the software-in-the-loop simulation: plant, sensors, actuator and
// the Monte Carlo loop around the firmware's fw::Controller and fw::FixedRateScheduler.
#include "tern/sim/sim.hpp"
#include "tern/fixed.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <stdexcept>

#include "tern/fw/model_bank.hpp"
#include "tern/fw/predictor.hpp"
#include "tern/fw/rng.hpp"
#include "tern/gen/care.hpp"
#include "tern/gen/encode.hpp"
#include "tern/plants/dynamics.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace tern::sim {
namespace {

constexpr size_t kMaxBankPolicies = 64;
constexpr uint64_t kBankStepNs = 10000000;  // the longest step of a bank model's prediction: 10 ms
constexpr double kPiD = 3.14159265358979323846;
constexpr double kTwoPiD = 2.0 * kPiD;

// libm for fw::Rng::normal().
struct HostMath {
  static double sqrt(double x) { return std::sqrt(x); }
  static double log(double x) { return std::log(x); }
  static double cos(double x) { return std::cos(x); }
  static double floor(double x) { return std::floor(x); }
};

// The sensor model's angle wraps, shared with the firmware image (tern/plants/dynamics.hpp).
double wrap_two_pi(double a) { return plants::wrap_two_pi<HostMath>(a); }
double wrap_pi(double a) { return plants::wrap_pi_sensor<HostMath>(a); }  // (-pi, pi]

// Host clock for the scheduler's execution-time measurement: steady_clock, ns.
struct HostClock {
  uint64_t operator()() const noexcept {
    return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                     std::chrono::steady_clock::now().time_since_epoch())
                                     .count());
  }
};

// e1: external torque on joint 1 (0 without a disturbance there). The RK4 step is
// the firmware image's (tern/plants/dynamics.hpp).
void rk4(const gen::Plant& p, uint32_t n, double* x, double u, double h, double e1 = 0.0) {
  plants::rk4([&](const double* s, double* k) { e1 == 0.0 ? p.deriv(s, u, k) : p.deriv_disturbed(s, u, e1, k); }, n, x,
           h);
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  if (i + 1 >= v.size()) return v.back();
  const double f = pos - static_cast<double>(i);
  return v[i] + f * (v[i + 1] - v[i]);
}


}  // namespace

const char* lookup_name(LookupMode m) { return m == LookupMode::vote ? "vote" : "nearest"; }

SimSettings default_settings(const gen::ProblemSpec& spec) {
  SimSettings s;
  s.rate_hz = spec.dt > 0 ? 1.0 / spec.dt : 5.0;
  s.predict = spec.robust.delay;  // a policy made for a delay predicts over it
  gen::start_box(spec, s.init_lo, s.init_hi);
  const gen::PlantInfo* p = gen::find_plant(spec.plant);
  const gen::PlantVariant* v = p ? p->variant(spec.axes.size()) : nullptr;
  if (p) s.duration = p->trial_seconds;
  if (v) {
    // A discrete plant is stepped as the solver stepped it: at most one hold per step.
    if (v->discrete) s.plant_step = spec.dt;
  }
  return s;
}

void check_settings(const SimSettings& s, const gen::ProblemSpec& spec) {
  auto bad = [](const std::string& m) { throw std::invalid_argument(m); };
  if (spec.axes.empty() || spec.axes.size() > static_cast<size_t>(kMaxAxes)) bad("the spec has no usable axes");
  if (s.trials == 0) bad("--trials must be at least 1");
  if (!(s.duration > 0) || !std::isfinite(s.duration) || s.duration > 1e5) bad("--duration must be in (0, 1e5] s");
  if (!(s.rate_hz > 0) || !std::isfinite(s.rate_hz) || s.rate_hz > 1e6) bad("--rate must be in (0, 1e6] Hz");
  const gen::PlantInfo* p = gen::find_plant(spec.plant);
  const gen::PlantVariant* v = p ? p->variant(spec.axes.size()) : nullptr;
  if (v && v->discrete) {
    if (!(s.plant_step > 0) || s.plant_step > spec.dt * (1 + 1e-12))
      bad("the plant step must be in (0, dt]: a discrete plant steps at most one hold at a time");
  } else if (!(s.plant_step > 0) || s.plant_step > 1e-3 + 1e-15) {
    bad("the plant step must be in (0, 1 ms]: the plant is integrated at 1 ms or finer");
  }
  if (s.duration / std::min(s.plant_step, 1.0 / s.rate_hz) > 1e9) bad("--duration is too long for the plant step");
  if (!(s.noise_angle >= 0) || !(s.noise_velocity >= 0) || !std::isfinite(s.noise_angle) ||
      !std::isfinite(s.noise_velocity))
    bad("noise levels must be finite and >= 0");
  if (s.rate_frac_bits >= 0) {
    if (s.rate_frac_bits > static_cast<int32_t>(fixed::kMaxFracBits)) bad("--fixed-point takes 0..24 fraction bits");
    if (s.encoder_counts < fixed::kMinCounts || s.encoder_counts > fixed::kMaxCounts)
      bad("--fixed-point needs --encoder-counts in 4..4194304 (angles are counts)");
    if (s.lookup != LookupMode::nearest) bad("--fixed-point is a nearest-node lookup: use --lookup nearest");
    if (s.predict > 0) bad("--fixed-point looks the reading's counts up: it does not combine with --predict-ms");
  }
  if (s.delay_ticks > kMaxDelayTicks) bad("--delay-ticks must be at most " + std::to_string(kMaxDelayTicks));
  if (!(s.delay >= 0) || s.delay > 10) bad("--delay-ms must be in [0, 10000] ms");
  if (!(s.predict >= 0) || s.predict > 10) bad("--predict-ms must be in [0, 10000] ms");
  if (s.predict * s.rate_hz > kMaxDelayTicks)
    bad("--predict-ms: at most " + std::to_string(kMaxDelayTicks) + " control periods of commands in flight");
  if (s.predict > 0 && v && v->discrete)
    bad("--predict-ms: prediction integrates the model's deriv(); plant '" + spec.plant + "' is discrete");
  if (!(s.bank_memory > 0) || !std::isfinite(s.bank_memory)) bad("--bank-memory must be finite and > 0 s");
  if (!(s.bank_hysteresis > 0) || s.bank_hysteresis > 1) bad("--bank-hysteresis must be in (0, 1]");
  if (!(s.budget > 0)) bad("the step budget must be > 0");
  if (!(s.disturbance_rate >= 0) || !std::isfinite(s.disturbance_rate) || s.disturbance_rate > 1e3)
    bad("--disturbance-rate must be in [0, 1000] pulses/s");
  if (!std::isfinite(s.disturbance_torque) || std::fabs(s.disturbance_torque) > 1e3)
    bad("--disturbance-torque must be finite, |torque| <= 1000 N m");
  if (!(s.disturbance_duration > 0) || s.disturbance_duration > 10) bad("--disturbance-duration must be in (0, 10] s");
  if (!(s.param_error >= 0 && s.param_error < 0.5)) bad("--param-error must be in [0, 0.5)");
  const gen::PlantInfo* info = gen::find_plant(spec.plant);
  auto declared = [&](const std::string& name, const char* option) {
    const gen::ParamInfo* param = nullptr;
    if (info)
      for (const gen::ParamInfo& q : info->params) param = q.name == name ? &q : param;
    if (!param) bad(std::string(option) + ": plant '" + spec.plant + "' has no parameter '" + name + "'");
    return param;
  };
  for (const auto& [name, value] : s.param_value) {
    const gen::ParamInfo* param = declared(name, "--param/--sweep-values");
    if (!std::isfinite(value) || !param->range.contains(value))
      bad("--param/--sweep-values: " + name + " = " + std::to_string(value) + " is outside its valid range (" +
          param->doc + ")");
  }
  for (const auto& [name, factor] : s.param_scale) {
    const gen::ParamInfo* param = declared(name, "--param-scale/--sweep");
    if (!(factor > 0) || !std::isfinite(factor)) bad("--param-scale/--sweep: the factor of '" + name + "' must be > 0");
    double nominal = spec.param(name);
    for (const auto& [n2, v2] : s.param_value) nominal = n2 == name ? v2 : nominal;
    const double scaled = nominal * factor;
    if (!param->range.contains(scaled))
      bad("--param-scale/--sweep: " + name + " x " + std::to_string(factor) + " = " + std::to_string(scaled) +
          " is outside its valid range (" + param->doc + ")");
  }
}

namespace {
// N settings, `base` with NAME set to N evenly spaced points from lo to hi (both ends),
// into the list `member` names: factors (param_scale) or values (param_value).
std::vector<SimSettings> evenly(const SimSettings& base, const std::string& name, double lo, double hi, uint32_t steps,
                                std::vector<std::pair<std::string, double>> SimSettings::*member) {
  std::vector<SimSettings> out;
  for (uint32_t k = 0; k < steps; ++k) {
    SimSettings s = base;
    const double x = steps == 1 ? lo : lo + (hi - lo) * static_cast<double>(k) / static_cast<double>(steps - 1);
    (s.*member).emplace_back(name, x);
    out.push_back(s);
  }
  return out;
}
}  // namespace

std::vector<SimSettings> sweep_settings(const SimSettings& base, const std::string& name, double lo, double hi,
                                        uint32_t steps) {
  if (steps < 1) throw std::invalid_argument("--sweep needs at least 1 step");
  if (!(lo > 0) || !(hi >= lo) || !std::isfinite(hi))
    throw std::invalid_argument("--sweep factors must be finite, > 0, and LO <= HI");
  return evenly(base, name, lo, hi, steps, &SimSettings::param_scale);
}

std::vector<SimSettings> sweep_value_settings(const SimSettings& base, const std::string& name, double lo, double hi,
                                              uint32_t steps) {
  if (steps < 1) throw std::invalid_argument("--sweep-values needs at least 1 step");
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi >= lo))
    throw std::invalid_argument("--sweep-values: the values must be finite, LO <= HI");
  return evenly(base, name, lo, hi, steps, &SimSettings::param_value);
}

bool same_outcome(const TrialResult& a, const TrialResult& b) {
  for (int d = 0; d < kMaxAxes; ++d)
    if (a.x0[d] != b.x0[d] || a.x_end[d] != b.x_end[d]) return false;
  return a.trial == b.trial && a.start_in_goal == b.start_in_goal && a.success == b.success &&
         a.t_goal == b.t_goal && a.height_only == b.height_only && a.t_height == b.t_height && a.hold == b.hold &&
         a.ticks == b.ticks && a.invalid == b.invalid && a.clamped == b.clamped && a.reserved == b.reserved &&
         a.left_limits == b.left_limits;
}

Simulator::Simulator(const gen::ProblemSpec& spec) : spec_(spec), plant_(gen::make_plant(spec)) {
  has_height_ = spec.has_goal_param("height");
  if (has_height_) height_ = spec.goal_param("height");
  const gen::PlantInfo* info = gen::find_plant(spec.plant);
  has_hold_ = info && info->hold_axis >= 0;
  hold_axis_ = has_hold_ ? static_cast<uint32_t>(info->hold_axis) : 0;
  for (size_t d = 0; d < spec.axes.size() && d < static_cast<size_t>(kMaxAxes); ++d) {
    const gen::AxisSpec& a = spec.axes[d];
    saturate_[d] = a.kind == AxisKind::bounded && a.saturate;
    clip_lo_[d] = a.min_rad(), clip_hi_[d] = a.max_rad();
  }
  if (const gen::PlantVariant* v = info ? info->variant(spec.axes.size()) : nullptr)
    for (size_t d = 0; d < v->has_limit.size() && d < static_cast<size_t>(kMaxAxes); ++d)
      if (v->has_limit[d]) {
        has_limits_ = limited_[d] = true;
        limit_lo_[d] = v->limit_lo[d], limit_hi_[d] = v->limit_hi[d];
      }
  // --param-error scales the masses and lengths: the parameters in kg and m.
  if (info)
    for (const gen::ParamInfo& p : info->params) scaled_.push_back(p.unit == "kg" || p.unit == "m");
}

Simulator::~Simulator() = default;

void Simulator::check_bank(const SimSettings& s) const {
  if (!bank_.empty() && s.rate_frac_bits >= 0)
    throw std::invalid_argument("a bank of policies predicts each tick with every model in floating point: it does "
                                "not combine with --fixed-point");
}

void Simulator::add_bank_policy(const PolicyView& policy, const gen::ProblemSpec& model) {
  if (model.plant != spec_.plant || model.axes.size() != spec_.axes.size())
    throw std::invalid_argument("bank policy '" + model.name + "': plant '" + model.plant + "' with " +
                                std::to_string(model.axes.size()) + " axes, but the simulated policy's is '" +
                                spec_.plant + "' with " + std::to_string(spec_.axes.size()) +
                                "; a bank holds policies for models of one plant");
  if (check_view(policy) != Status::ok)
    throw std::invalid_argument("bank policy '" + model.name + "': the runtime cannot use its grid (check_view)");
  const gen::PlantInfo* info = gen::find_plant(spec_.plant);
  const gen::PlantVariant* v = info ? info->variant(spec_.axes.size()) : nullptr;
  if (v && v->discrete)
    throw std::invalid_argument("a bank of policies predicts with each model's deriv(); plant '" + spec_.plant +
                                "' is discrete");
  if (bank_.size() + 1 >= kMaxBankPolicies)
    throw std::invalid_argument("a bank holds at most " + std::to_string(kMaxBankPolicies) + " policies");
  bank_.push_back(BankPolicy{policy, std::shared_ptr<const gen::Plant>(gen::make_plant(model))});
}

double Simulator::plant_step_for(const SimSettings& s) const {
  const double period = static_cast<double>(fw::period_ns_from_hz(s.rate_hz)) * 1e-9;
  const double n = std::ceil(period / s.plant_step - 1e-9);
  return period / std::max(1.0, n);
}

TrialResult Simulator::trial(const PolicyView& policy, const SimSettings& s, uint32_t index,
                             std::vector<TrajectorySample>* traj) const {
  const uint32_t dims = static_cast<uint32_t>(spec_.axes.size());
  bool angle[kMaxAxes] = {false, false, false, false};
  for (uint32_t d = 0; d < dims; ++d) angle[d] = spec_.axes[d].kind != AxisKind::bounded;

  TrialResult r;
  r.trial = index;
  fw::Rng init(s.seed, index, 0), noise(s.seed, index, 1), model(s.seed, index, 2), pulses(s.seed, index, 3);
  // The true plant: the nominal one, or with every mass and length off by a factor.
  std::unique_ptr<gen::Plant> perturbed;
  if (s.param_error > 0 || !s.param_scale.empty() || !s.param_value.empty()) {
    gen::ProblemSpec truth = spec_;
    gen::fill_defaults(truth);  // declared order, optional parameters present: --param b=... finds b
    for (const auto& [name, value] : s.param_value)
      for (auto& kv : truth.plant_params)
        if (kv.first == name) kv.second = value;
    for (const auto& [name, factor] : s.param_scale)
      for (auto& kv : truth.plant_params)
        if (kv.first == name) kv.second *= factor;
    for (size_t i = 0; i < truth.plant_params.size(); ++i)
      if (s.param_error > 0 && i < scaled_.size() && scaled_[i])
        truth.plant_params[i].second *= 1.0 + s.param_error * (2.0 * model.uniform() - 1.0);
    perturbed = gen::make_plant(truth);
    for (const auto& kv : truth.plant_params) r.true_params.push_back(kv.second);
  }
  const gen::Plant& plant = perturbed ? *perturbed : *plant_;
  // Disturbance pulses: (start, end, joint 1 or 2, signed torque), Poisson arrivals.
  struct Pulse { double t0, t1; bool shoulder; double torque; };
  std::vector<Pulse> schedule;
  if (s.disturbance_rate > 0 && s.disturbance_torque != 0) {
    for (double t = 0;;) {
      t += -std::log(1.0 - pulses.uniform()) / s.disturbance_rate;
      if (t >= s.duration) break;
      const bool shoulder = dims == 4 ? pulses.uniform() < 0.5 : true;
      const double sign = pulses.uniform() < 0.5 ? -1.0 : 1.0;
      schedule.push_back(Pulse{t, t + s.disturbance_duration, shoulder, sign * s.disturbance_torque});
    }
  }
  size_t next_pulse = 0;
  double x[kMaxAxes] = {0, 0, 0, 0};
  for (uint32_t d = 0; d < dims; ++d) {
    const double lo = s.init_lo[d], hi = s.init_hi[d];
    x[d] = lo == hi ? lo : lo + (hi - lo) * init.uniform();
    r.x0[d] = x[d];
  }

  const uint64_t period_ns = fw::period_ns_from_hz(s.rate_hz);
  const double period = static_cast<double>(period_ns) * 1e-9;
  const uint64_t per_tick = static_cast<uint64_t>(std::max(1.0, std::ceil(period / s.plant_step - 1e-9)));
  const double h = period / static_cast<double>(per_tick);
  // Steps to cover the duration (within 1 us: the period is rounded to whole ns).
  const uint64_t steps = static_cast<uint64_t>(std::llround(std::max(1.0, std::ceil((s.duration - 1e-6) / h))));
  const double res = s.encoder_counts ? kTwoPiD / static_cast<double>(s.encoder_counts) : 0.0;

  fw::Controller controller(policy, s.lookup);
  // The fixed-point path's tables (a few hundred thresholds: built per trial).
  const bool fixed_path = s.rate_frac_bits >= 0;
  fixed::FixedGrid fixed_grid{};
  std::vector<uint32_t> fixed_storage;
  if (fixed_path) {
    const fixed::Units units{s.encoder_counts, static_cast<uint32_t>(s.rate_frac_bits)};
    uint32_t need = 0;
    for (uint32_t d = 0; d < dims; ++d) need += fixed::axis_capacity(policy.grid->axis[d]);
    fixed_storage.resize(need);
    if (!fixed::build_fixed_grid(*policy.grid, units, &fixed_grid, fixed_storage.data(), need))
      throw std::invalid_argument("--fixed-point: Q" + std::to_string(s.rate_frac_bits) +
                                  " rates cannot hold this grid's velocity range and a step beyond it; use fewer bits");
  }
  int32_t counts[kMaxAxes] = {0, 0, 0, 0};
  fw::FixedRateScheduler<HostClock> scheduler(controller, period_ns,
                                          static_cast<uint64_t>(std::llround(s.budget * 1e9)), HostClock{});
  // Commands in flight: (time the actuator takes it [ns], command), in issue order.
  const uint64_t delay_ns = s.delay_ticks * period_ns + static_cast<uint64_t>(std::llround(s.delay * 1e9));
  std::deque<std::pair<uint64_t, float>> in_flight;
  float u = 0.0f;  // torque the actuator applies now
  auto take_arrived = [&](uint64_t now) {
    while (!in_flight.empty() && in_flight.front().first <= now) {
      u = in_flight.front().second;
      in_flight.pop_front();
    }
  };
  // The controller's side of a known delay: what it sent, and when it lands (fw::DelayPredictor).
  const uint64_t predict_ns = static_cast<uint64_t>(std::llround(s.predict * 1e9));
  fw::DelayPredictor<kMaxDelayTicks + 1> predictor(predict_ns, static_cast<uint64_t>(std::llround(h * 1e9)));
  float y[kMaxAxes] = {0, 0, 0, 0};
  // A bank of policies: each model predicts this tick's reading from the last one under
  // the torques the controller knows acted in between (the predictor's timeline: with a
  // delay, the commands in flight land inside the tick); the selector picks the best
  // predictor's policy, and with --predict-ms that model also predicts over the delay.
  const size_t models = bank_.size() + 1;
  check_bank(s);
  fw::ModelSelector<kMaxBankPolicies> selector(static_cast<uint32_t>(models),
                                               static_cast<float>(std::exp(-period / s.bank_memory)),
                                               static_cast<float>(s.bank_hysteresis));
  const bool timeline = predict_ns > 0 || models > 1;  // the predictor keeps the commands sent
  float y_last[kMaxAxes] = {0, 0, 0, 0};
  uint64_t t_last = 0;
  bool have_last = false;
  uint32_t in_use = 0;
  auto model_of = [&](uint32_t i) -> const gen::Plant& { return i == 0 ? *plant_ : *bank_[i - 1].model; };
  auto select_policy = [&](uint64_t now_ns) {
    if (models == 1) return;
    if (have_last) {
      // The models predict with RK4 steps of at most 10 ms (a firmware's budget, not the
      // plant's 1 ms): each tick costs a bank of N models N times a few steps.
      float errors[kMaxBankPolicies];
      for (size_t i = 0; i < models; ++i) {
        const gen::Plant& m = model_of(static_cast<uint32_t>(i));
        double xp[kMaxAxes] = {0, 0, 0, 0};
        for (uint32_t d = 0; d < dims; ++d) xp[d] = y_last[d];
        predictor.advance(t_last, now_ns, kBankStepNs, xp,
                          [&](double* state, double torque, double step_s) { rk4(m, dims, state, torque, step_s); });
        double e = 0;
        for (uint32_t d = 0; d < dims; ++d) {
          const double diff = angle[d] ? wrap_pi(xp[d] - y[d]) : xp[d] - y[d];
          const double cells = diff / policy.grid->axis[d].step;
          e += cells * cells;
        }
        errors[i] = static_cast<float>(e);
      }
      const uint32_t pick = selector.update(errors);
      if (pick != in_use) ++r.bank_switches;
      in_use = pick;
    }
    controller.use_policy(in_use == 0 ? policy : bank_[in_use - 1].view);
  };

  auto note = [&](double t, const double* xs) {
    const bool in = plant.in_goal(xs);
    if (in && !r.success) r.success = true, r.t_goal = t, r.hold = has_hold_;
    if (has_height_ && !r.height_only && plant.tip_height(xs) >= height_) r.height_only = true, r.t_height = t;
    if (has_hold_ && r.success && std::fabs(wrap_pi(xs[hold_axis_] - kPiD)) > s.hold_angle) r.hold = false;
    return in;
  };
  r.start_in_goal = note(0.0, x);  // hold: set when the goal is reached, cleared on leaving the band

  for (uint64_t step = 0; step < steps; ++step) {
    const uint64_t k = step / per_tick, j = step % per_tick;
    const uint64_t now_ns = k * period_ns + j * period_ns / per_tick;
    take_arrived(now_ns);
    if (scheduler.due(now_ns)) {
      for (uint32_t d = 0; d < dims; ++d) {
        double v = x[d];
        if (angle[d]) {
          v = wrap_two_pi(v);
          if (s.noise_angle > 0) v = wrap_two_pi(v + s.noise_angle * noise.normal<HostMath>());
          if (fixed_path) counts[d] = static_cast<int32_t>(std::min(std::floor(v / res), static_cast<double>(s.encoder_counts - 1)));
          if (res > 0) v = wrap_two_pi(std::floor(v / res) * res);
        } else if (s.noise_velocity > 0) {
          v += s.noise_velocity * noise.normal<HostMath>();
        }
        y[d] = static_cast<float>(v);
        if (fixed_path) {  // the integers a firmware reads, and their float twin
          if (angle[d]) {  // the count of the reading above (v in [0, 2 pi): count in [0, counts))
            y[d] = fixed::angle_of_counts(counts[d], s.encoder_counts);
          } else {
            const double q = std::round(v * std::ldexp(1.0, s.rate_frac_bits));
            counts[d] = static_cast<int32_t>(std::max(-2147483648.0, std::min(2147483647.0, q)));  // NaN: no noise is NaN
            y[d] = fixed::rate_of_q(counts[d], static_cast<uint32_t>(s.rate_frac_bits));
          }
        }
      }
      float command = 0.0f;
      select_policy(now_ns);
      if (predict_ns > 0) {  // the model in use (the nominal one without a bank) from the reading, over the delay
        const gen::Plant& m = model_of(in_use);
        double xp[kMaxAxes] = {0, 0, 0, 0};
        for (uint32_t d = 0; d < dims; ++d) xp[d] = y[d];
        predictor.predict(now_ns, xp, [&](double* state, double torque, double step_s) {
          rk4(m, dims, state, torque, step_s);
        });
        float yp[kMaxAxes] = {0, 0, 0, 0};
        for (uint32_t d = 0; d < dims; ++d) yp[d] = static_cast<float>(angle[d] ? wrap_two_pi(xp[d]) : xp[d]);
        scheduler.poll(now_ns, yp, &command);
      } else {
        scheduler.poll(now_ns, y, &command);
      }
      for (uint32_t d = 0; d < dims; ++d) y_last[d] = y[d];
      t_last = now_ns;
      have_last = true;
      if (fixed_path) {  // check_settings refuses --fixed-point with --predict-ms
        const Action a = fixed::lookup(policy, fixed_grid, counts), b = controller.last_action();
        uint32_t ab = 0, bb = 0;
        std::memcpy(&ab, &a.torque, 4);
        std::memcpy(&bb, &b.torque, 4);
        if (a.sign != b.sign || ab != bb || a.status != b.status) ++r.fixed_mismatches;
        command = a.torque;
      }
      if (timeline) predictor.issued(now_ns, command);
      in_flight.emplace_back(now_ns + delay_ns, command);
      take_arrived(now_ns);
    }
    if (traj) {
      TrajectorySample ts{static_cast<double>(step) * h, {0, 0, 0, 0}, {0, 0, 0, 0}, u, false, 0};
      for (uint32_t d = 0; d < dims; ++d) ts.x[d] = x[d], ts.measured[d] = y[d];
      ts.in_goal = plant.in_goal(x);
      ts.tip_height = plant.tip_height(x);
      traj->push_back(ts);
    }
    // Pulses active at the start of this plant step act over the whole step.
    double e1 = 0.0, e2 = 0.0;
    const double t_now = static_cast<double>(step) * h;
    while (next_pulse < schedule.size() && schedule[next_pulse].t1 <= t_now) ++next_pulse;
    for (size_t p = next_pulse; p < schedule.size() && schedule[p].t0 <= t_now; ++p)
      if (t_now < schedule[p].t1) (schedule[p].shoulder ? e1 : e2) += schedule[p].torque;
    if (!plant.has_joint1_input()) e2 += e1, e1 = 0.0;  // the pulse acts on the input
    if (plant.discrete()) plant.step(x, static_cast<double>(u) + e2, h);
    else rk4(plant, dims, x, static_cast<double>(u) + e2, h, e1);
    for (uint32_t d = 0; d < dims; ++d)
      if (saturate_[d]) x[d] = std::min(clip_hi_[d], std::max(clip_lo_[d], x[d]));
    note(static_cast<double>(step + 1) * h, x);
    bool inside = true;
    for (uint32_t d = 0; d < dims; ++d) inside = inside && !(limited_[d] && !(x[d] >= limit_lo_[d] && x[d] <= limit_hi_[d]));
    if (!inside) {  // off the track: the trial ends here
      r.left_limits = true;
      break;
    }
  }
  if (traj) {
    TrajectorySample ts{static_cast<double>(steps) * h, {0, 0, 0, 0}, {0, 0, 0, 0}, u, false, 0};
    for (uint32_t d = 0; d < dims; ++d) ts.x[d] = x[d], ts.measured[d] = y[d];
    ts.in_goal = plant.in_goal(x);
    ts.tip_height = plant.tip_height(x);
    traj->push_back(ts);
  }
  for (uint32_t d = 0; d < dims; ++d) r.x_end[d] = x[d];
  r.bank_final = in_use;
  r.ticks = controller.steps();
  r.invalid = controller.invalid_inputs();
  r.clamped = controller.clamped_inputs();
  r.reserved = controller.reserved_codes();
  const fw::SchedulerStats& st = scheduler.stats();
  r.missed_releases = st.missed_releases;
  r.overruns = st.overruns;
  r.max_step_s = static_cast<double>(st.max_step) * 1e-9;
  r.total_step_s = static_cast<double>(st.total_step) * 1e-9;
  return r;
}

RunResult Simulator::run(const PolicyView& policy, const SimSettings& s) const {
  check_settings(s, spec_);
  check_bank(s);  // here, not inside the trials' parallel loop
  if (s.rate_frac_bits >= 0) {  // refused here, before the parallel loop (trial() would throw in it)
    std::vector<uint32_t> storage(4u * 1024u * 1024u);
    fixed::FixedGrid fg{};
    if (!fixed::build_fixed_grid(*policy.grid, fixed::Units{s.encoder_counts, static_cast<uint32_t>(s.rate_frac_bits)}, &fg,
                                 storage.data(), static_cast<uint32_t>(storage.size())))
      throw std::invalid_argument("--fixed-point: Q" + std::to_string(s.rate_frac_bits) +
                                  " rates cannot hold this grid's velocity range and a step beyond it; use fewer bits");
  }
  RunResult out;
  out.settings = s;
  out.plant_step_used = plant_step_for(s);
  out.bank_policies = static_cast<uint32_t>(bank_size());
  out.trials.resize(s.trials);
  const int64_t n = s.trials;
#ifdef _OPENMP
  const int threads = s.threads > 0 ? s.threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
#endif
  for (int64_t i = 0; i < n; ++i)
    out.trials[static_cast<size_t>(i)] = trial(policy, s, static_cast<uint32_t>(i));
  out.summary = summarize(out.trials, has_height_, has_hold_, has_limits_);
  return out;
}

Summary summarize(const std::vector<TrialResult>& trials, bool has_height, bool has_hold, bool has_limits) {
  Summary s;
  s.has_height = has_height;
  s.has_hold = has_hold;
  s.has_limits = has_limits;
  s.trials = static_cast<uint32_t>(trials.size());
  std::vector<double> tg, th;
  double total_step = 0;
  for (const TrialResult& t : trials) {
    if (t.success) ++s.successes, tg.push_back(t.t_goal);
    if (t.start_in_goal) ++s.start_in_goal;
    if (has_height && t.height_only) ++s.height_only, th.push_back(t.t_height);
    if (has_hold && t.hold) ++s.hold;
    if (t.left_limits) ++s.left_limits;
    s.ticks += t.ticks;
    s.invalid += t.invalid;
    s.clamped += t.clamped;
    s.reserved += t.reserved;
    s.missed_releases += t.missed_releases;
    s.overruns += t.overruns;
    s.max_step_s = std::max(s.max_step_s, t.max_step_s);
    total_step += t.total_step_s;
  }
  s.mean_step_s = s.ticks ? total_step / static_cast<double>(s.ticks) : 0.0;
  s.t_goal_median = quantile(tg, 0.5);
  s.t_goal_p90 = quantile(tg, 0.9);
  s.t_height_median = quantile(th, 0.5);
  s.t_height_p90 = quantile(th, 0.9);
  return s;
}

PolicyView PolicyImage::view() const {
  return PolicyView{&grid, torque, Encoding::packed2, table.data(), static_cast<uint32_t>(table.size())};
}

PolicyImage make_policy_image(const gen::ProblemSpec& spec, const std::vector<int8_t>& policy) {
  PolicyImage p;
  p.grid = gen::grid_of(spec);
  if (policy.size() != grid_size(p.grid))
    throw std::invalid_argument("the policy has " + std::to_string(policy.size()) + " actions for a grid of " +
                                std::to_string(grid_size(p.grid)) + " nodes");
  p.torque = static_cast<float>(spec.torque);
  p.table = gen::encode_packed2(policy);
  return p;
}

}  // namespace tern::sim
