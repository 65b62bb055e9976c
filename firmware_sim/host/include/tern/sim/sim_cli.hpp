// Command-line options of the simulation, shared by `tern sim` and the simulators
// built against a generated header (tern_add_firmware_sim), so that both read the
// same options with the same defaults and give the same trials.
#pragma once

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tern/sim/sim.hpp"

namespace tern::sim {

struct SimCliOptions {
  std::optional<uint32_t> trials;
  uint64_t seed = 1;
  std::optional<double> duration;  // default: the plant's protocol
  std::optional<double> rate;      // default: 1 / the policy's hold time
  std::string lookup = "nearest";
  double noise_angle_deg = 0, noise_velocity_degps = 0;
  uint32_t encoder_counts = 0, delay_ticks = 0;
  std::optional<uint32_t> fixed_point;  // rate fraction bits of the fixed-point lookup
  int threads = 0;
  std::optional<double> plant_step_ms;  // default: 1 ms; a discrete plant: one hold
  double budget_us = 100.0;
  double disturbance_rate = 0, disturbance_torque = 0, disturbance_ms = 50;
  double param_error_pct = 0;
  std::vector<std::string> param_scale;  // NAME=FACTOR
  std::vector<std::string> param_value;  // NAME=VALUE
  double delay_ms = 0;
  std::optional<double> predict_ms;  // default: the spec's [robust] delay
  double bank_memory_s = 3.0;
  double bank_hysteresis = 0.2;
};

// "NAME=NUMBER" -> (NAME, NUMBER); throws std::invalid_argument naming the option for
// another shape (what: "FACTOR" or "VALUE").
inline std::pair<std::string, double> parse_named_number(const std::string& text, const char* option,
                                                         const char* what, const char* example) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::invalid_argument(std::string(option) + " takes NAME=" + what + ", e.g. " + example + " (got '" + text +
                                "')");
  char* end = nullptr;
  const double f = std::strtod(text.c_str() + eq + 1, &end);
  if (end == text.c_str() + eq + 1 || *end != '\0')
    throw std::invalid_argument(std::string(option) + ": '" + text.substr(eq + 1) + "' is not a number (NAME=" +
                                what + ")");
  return {text.substr(0, eq), f};
}
inline std::pair<std::string, double> parse_param_scale(const std::string& text) {
  return parse_named_number(text, "--param-scale", "FACTOR", "m1=1.1");
}

inline void add_sim_options(CLI::App* c, SimCliOptions& o) {
  c->add_option("--trials", o.trials, "Trials (default 400, the seed report's protocol)")->check(CLI::PositiveNumber);
  c->add_option("--seed", o.seed, "Seed; trial i's start and noise derive from (seed, i)")->capture_default_str();
  c->add_option("--duration", o.duration, "Seconds per trial (default: pendulum 10, acrobot 20)");
  c->add_option("--rate", o.rate, "Control rate [Hz] (default: the policy's hold time, 1/dt = 5 Hz)");
  c->add_option("--lookup", o.lookup, "Policy lookup: nearest node, or vote of the surrounding nodes")
      ->check(CLI::IsMember({"nearest", "vote"}))
      ->capture_default_str();
  c->add_option("--noise-angle", o.noise_angle_deg, "Angle measurement noise, 1 sigma [deg]")->capture_default_str();
  c->add_option("--noise-velocity", o.noise_velocity_degps, "Velocity measurement noise, 1 sigma [deg/s]")
      ->capture_default_str();
  c->add_option("--encoder-counts", o.encoder_counts, "Angle encoder counts per revolution (0: ideal)")
      ->capture_default_str();
  c->add_option("--fixed-point", o.fixed_point,
                 "Look up through the integer path (tern/fixed.hpp): angles as --encoder-counts counts, rates in "
                 "Q-format with this many fraction bits (0..24)");
  c->add_option("--delay-ticks", o.delay_ticks, "Actuation delay in control ticks (0..64)")->capture_default_str();
  c->add_option("--delay-ms", o.delay_ms,
                "More actuation delay [ms], any length (added to --delay-ticks; resolved to the plant step)")
      ->capture_default_str();
  c->add_option("--predict-ms", o.predict_ms,
                "Delay compensation: look the action up at the state predicted this far ahead by the nominal model "
                "and the commands in flight [ms] (default: the spec's [robust] delay; 0: off)");
  c->add_option("--bank-memory", o.bank_memory_s,
                "With a bank of policies (tern sim --bank): how long the model selector remembers prediction errors [s]")
      ->capture_default_str();
  c->add_option("--bank-hysteresis", o.bank_hysteresis,
                "With --bank: another model takes over only when its score is below this share of the current one's "
                "(0..1]; 1: always the best")
      ->capture_default_str();
  c->add_option("--threads", o.threads, "Threads (default: all cores); results do not depend on it");
  c->add_option("--plant-step-ms", o.plant_step_ms,
                 "Largest RK4 step of the plant [ms] (<= 1; default 1); a discrete plant: its step (default one hold)");
  c->add_option("--disturbance-rate", o.disturbance_rate,
                 "Random torque pulses per second (Poisson), each on a random joint (0: none)")
      ->capture_default_str();
  c->add_option("--disturbance-torque", o.disturbance_torque, "Magnitude of each pulse [N m] (random sign)")
      ->capture_default_str();
  c->add_option("--disturbance-ms", o.disturbance_ms, "Duration of each pulse [ms]")->capture_default_str();
  c->add_option("--param-error", o.param_error_pct,
                "Masses and lengths of the true plant off by up to this many percent (drawn per trial)")
      ->capture_default_str();
  c->add_option("--param-scale", o.param_scale,
                 "The true plant's parameter NAME scaled by FACTOR (NAME=FACTOR, repeatable), e.g. m1=1.1");
  c->add_option("--param", o.param_value,
                 "The true plant's parameter NAME set to VALUE (NAME=VALUE, repeatable), e.g. b1=0.05 (friction)");
  c->add_option("--budget-us", o.budget_us, "Wall-time budget of one control step [us]: longer steps are overruns")
      ->capture_default_str();
}

// The settings of the options for a spec (the plant's protocol where not given).
inline SimSettings resolve_sim_options(const SimCliOptions& o, const gen::ProblemSpec& spec) {
  constexpr double kRad = 3.14159265358979323846 / 180.0;
  SimSettings s = default_settings(spec);
  if (o.trials) s.trials = *o.trials;
  s.seed = o.seed;
  if (o.duration) s.duration = *o.duration;
  if (o.rate) s.rate_hz = *o.rate;
  s.lookup = o.lookup == "vote" ? LookupMode::vote : LookupMode::nearest;
  s.noise_angle = o.noise_angle_deg * kRad;
  s.noise_velocity = o.noise_velocity_degps * kRad;
  s.encoder_counts = o.encoder_counts;
  s.rate_frac_bits = o.fixed_point ? static_cast<int32_t>(*o.fixed_point) : -1;
  s.delay_ticks = o.delay_ticks;
  s.threads = o.threads;
  if (o.plant_step_ms) s.plant_step = *o.plant_step_ms * 1e-3;
  s.budget = o.budget_us * 1e-6;
  s.disturbance_rate = o.disturbance_rate;
  s.disturbance_torque = o.disturbance_torque;
  s.disturbance_duration = o.disturbance_ms * 1e-3;
  s.param_error = o.param_error_pct * 1e-2;
  for (const std::string& t : o.param_scale) s.param_scale.push_back(parse_param_scale(t));
  for (const std::string& t : o.param_value) s.param_value.push_back(parse_named_number(t, "--param", "VALUE", "b1=0.05"));
  s.delay = o.delay_ms * 1e-3;
  if (o.predict_ms) s.predict = *o.predict_ms * 1e-3;
  s.bank_memory = o.bank_memory_s;
  s.bank_hysteresis = o.bank_hysteresis;
  return s;
}

}  // namespace tern::sim
