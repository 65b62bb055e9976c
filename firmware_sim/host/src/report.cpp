// Text outputs of the simulation: per-trial CSV, trajectory CSV, JSON metrics and
// the terminal table. Deterministic fields only in the CSVs, so equal runs give
// byte-identical files; wall-clock timing goes to the JSON and the table.
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <string>

#include "tern/gen/text.hpp"
#include "tern/sim/sim.hpp"

namespace tern::sim {
namespace {

constexpr double kDegPerRad = 57.29577951308232;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string num9(double v) { return std::isfinite(v) ? fmt("%.9g", v) : "null"; }
std::string time_or_empty(double t) { return t >= 0 ? fmt("%.9g", t) : ""; }
std::string time_or_null(double t) { return t >= 0 ? fmt("%.9g", t) : "null"; }

std::string settings_json(const gen::ProblemSpec& spec, const RunResult& r) {
  const SimSettings& s = r.settings;
  const double plant_step = r.plant_step_used;
  std::string j = "{";
  j += "\"trials\": " + std::to_string(s.trials);
  j += ", \"seed\": " + std::to_string(s.seed);
  j += ", \"duration_s\": " + num9(s.duration);
  j += ", \"rate_hz\": " + num9(s.rate_hz);
  j += ", \"period_s\": " + num9(static_cast<double>(fw::period_ns_from_hz(s.rate_hz)) * 1e-9);
  j += ", \"plant_step_s\": " + num9(plant_step);
  j += ", \"integrator\": \"RK4, double, torque held between ticks\"";
  j += std::string(", \"lookup\": \"") + lookup_name(s.lookup) + "\"";
  j += ", \"noise_angle_deg\": " + num9(s.noise_angle * kDegPerRad);
  j += ", \"noise_velocity_degps\": " + num9(s.noise_velocity * kDegPerRad);
  j += ", \"encoder_counts\": " + std::to_string(s.encoder_counts);
  j += ", \"delay_ticks\": " + std::to_string(s.delay_ticks);
  if (s.delay > 0) j += ", \"delay_s\": " + num9(s.delay);
  if (s.predict > 0) j += ", \"predict_s\": " + num9(s.predict);
  if (r.bank_policies > 1) {  // a bank of policies (tern sim --bank): only then, so other runs keep their text
    uint64_t switches = 0;
    for (const TrialResult& t : r.trials) switches += t.bank_switches;
    j += ", \"bank\": {\"policies\": " + std::to_string(r.bank_policies) + ", \"memory_s\": " + num9(s.bank_memory) +
         ", \"hysteresis\": " + num9(s.bank_hysteresis) + ", \"switches_per_trial\": " +
         num9(r.trials.empty() ? 0.0 : static_cast<double>(switches) / static_cast<double>(r.trials.size())) + "}";
  }
  j += ", \"budget_us\": " + num9(s.budget * 1e6);
  j += ", \"disturbance_rate_hz\": " + num9(s.disturbance_rate);
  j += ", \"disturbance_torque_nm\": " + num9(s.disturbance_torque);
  j += ", \"disturbance_duration_s\": " + num9(s.disturbance_duration);
  j += ", \"param_error\": " + num9(s.param_error);
  j += ", \"hold_angle_deg\": " + num9(s.hold_angle * kDegPerRad);
  j += ", \"threads\": " + std::to_string(s.threads);
  j += ", \"initial_state\": [";
  for (size_t d = 0; d < spec.axes.size() && d < static_cast<size_t>(kMaxAxes); ++d) {
    j += d ? ", " : "";
    j += "{\"axis\": " + gen::json_quote(spec.axes[d].name) + ", \"min\": " + num9(s.init_lo[d]) +
         ", \"max\": " + num9(s.init_hi[d]) + "}";
  }
  j += "]}";
  return j;
}

// The metrics of one run as "key": value pairs (no braces).
std::string metrics_json(const Summary& m, const std::string& indent) {
  auto rate = [&](uint32_t k) { return m.trials ? static_cast<double>(k) / m.trials : 0.0; };
  std::string j;
  auto kv = [&](const char* k, const std::string& v) { j += indent + "\"" + k + "\": " + v + ",\n"; };
  kv("success_rate", num9(m.success_rate()));
  kv("successes", std::to_string(m.successes));
  kv("trials", std::to_string(m.trials));
  kv("start_in_goal", std::to_string(m.start_in_goal));
  if (m.has_limits) kv("left_limits", std::to_string(m.left_limits));
  kv("t_goal_median_s", time_or_null(m.t_goal_median));
  kv("t_goal_p90_s", time_or_null(m.t_goal_p90));
  kv("height_only_rate", m.has_height ? num9(rate(m.height_only)) : "null");
  kv("height_only", m.has_height ? std::to_string(m.height_only) : "null");
  kv("t_height_median_s", m.has_height ? time_or_null(m.t_height_median) : "null");
  kv("t_height_p90_s", m.has_height ? time_or_null(m.t_height_p90) : "null");
  kv("hold_rate", m.has_hold ? num9(rate(m.hold)) : "null");
  kv("hold", m.has_hold ? std::to_string(m.hold) : "null");
  kv("control_steps", std::to_string(m.ticks));
  kv("missed_deadlines", std::to_string(m.missed_releases + m.overruns));
  kv("missed_releases", std::to_string(m.missed_releases));
  kv("overruns", std::to_string(m.overruns));
  kv("step_time_max_us", num9(m.max_step_s * 1e6));
  kv("step_time_mean_us", num9(m.mean_step_s * 1e6));
  kv("clamped_lookups", std::to_string(m.clamped));
  kv("invalid_lookups", std::to_string(m.invalid));
  j += indent + "\"reserved_code_lookups\": " + std::to_string(m.reserved);
  return j;
}

std::string pct(uint32_t k, uint32_t n) {
  char b[64];
  std::snprintf(b, sizeof b, "%u/%u (%5.1f%%)", k, n, n ? 100.0 * k / n : 0.0);
  return b;
}

std::string pad(std::string s, size_t w) {
  if (s.size() < w) s.append(w - s.size(), ' ');
  return s;
}

}  // namespace

std::string trials_csv(const gen::ProblemSpec& spec, const std::vector<const RunResult*>& runs) {
  const size_t n = spec.axes.size();
  std::string out = "trial,lookup,rate_hz";
  for (size_t d = 0; d < n; ++d) out += ",x0_" + spec.axes[d].name;
  out += ",success,t_goal,height_only,t_height,hold,start_in_goal,control_steps,clamped_lookups";
  for (size_t d = 0; d < n; ++d) out += ",end_" + spec.axes[d].name;
  // With a bank of policies: the policy each trial ended on and its switches (only then:
  // other runs keep their columns).
  bool bank = false;
  for (const RunResult* r : runs) bank = bank || r->bank_policies > 1;
  if (bank) out += ",bank_final,bank_switches";
  // A perturbed plant: its parameters per trial (true_m1, ...), so failures can be traced
  // to the models they ran on.
  gen::ProblemSpec named = spec;
  gen::fill_defaults(named);
  size_t params = 0;
  for (const RunResult* r : runs)
    for (const TrialResult& t : r->trials) params = std::max(params, t.true_params.size());
  params = std::min(params, named.plant_params.size());
  for (size_t i = 0; i < params; ++i) out += ",true_" + named.plant_params[i].first;
  out += '\n';
  for (const RunResult* r : runs) {
    const bool hh = r->summary.has_height, hd = r->summary.has_hold;
    const std::string prefix = std::string(",") + lookup_name(r->settings.lookup) + "," + fmt("%.9g", r->settings.rate_hz);
    for (const TrialResult& t : r->trials) {
      out += std::to_string(t.trial) + prefix;
      for (size_t d = 0; d < n; ++d) out += "," + fmt("%.17g", t.x0[d]);
      out += t.success ? ",1," : ",0,";
      out += time_or_empty(t.t_goal);
      out += hh ? (t.height_only ? ",1," : ",0,") : ",,";
      out += hh ? time_or_empty(t.t_height) : "";
      out += hd ? (t.hold ? ",1" : ",0") : ",";
      out += t.start_in_goal ? ",1" : ",0";
      out += "," + std::to_string(t.ticks) + "," + std::to_string(t.clamped);
      for (size_t d = 0; d < n; ++d) out += "," + fmt("%.17g", t.x_end[d]);
      if (bank) out += "," + std::to_string(t.bank_final) + "," + std::to_string(t.bank_switches);
      for (size_t i = 0; i < params; ++i)
        out += i < t.true_params.size() ? "," + fmt("%.17g", t.true_params[i]) : std::string(",");
      out += '\n';
    }
  }
  return out;
}

std::string trajectory_csv(const gen::ProblemSpec& spec, const std::vector<TrajectorySample>& samples) {
  const size_t n = spec.axes.size();
  std::string out = "t";
  for (size_t d = 0; d < n; ++d) out += "," + spec.axes[d].name;
  for (size_t d = 0; d < n; ++d) out += ",measured_" + spec.axes[d].name;
  out += ",torque,in_goal,tip_height\n";
  for (const TrajectorySample& s : samples) {
    out += fmt("%.9g", s.t);
    for (size_t d = 0; d < n; ++d) out += "," + fmt("%.12g", s.x[d]);
    for (size_t d = 0; d < n; ++d) out += "," + fmt("%.9g", static_cast<double>(s.measured[d]));
    out += "," + fmt("%.9g", static_cast<double>(s.torque));
    out += s.in_goal ? ",1," : ",0,";
    out += fmt("%.9g", s.tip_height) + "\n";
  }
  return out;
}

std::string summary_json(const gen::ProblemSpec& spec, const std::string& source,
                         const std::vector<const RunResult*>& runs) {
  std::string j = "{\n";
  j += "  \"source\": " + gen::json_quote(source) + ",\n";
  j += "  \"spec\": {\"name\": " + gen::json_quote(spec.name) + ", \"plant\": " + gen::json_quote(spec.plant) + ", \"hash\": \"" +
       gen::hex64(gen::spec_hash(spec)) + "\", \"torque\": " + num9(spec.torque) + ", \"dt\": " + num9(spec.dt) +
       ", \"nodes\": " + std::to_string(gen::node_count(spec)) + "},\n";
  j += "  \"definitions\": {\"success\": \"Plant::in_goal on the true state at t = 0 or after any plant step\", "
       "\"height_only\": \"tip height >= h at any plant step, velocities ignored\", "
       "\"hold\": \"success, and |wrap(theta - pi)| <= hold_angle at every plant step from t_goal to the end\", "
       "\"t_goal\": \"median and 90th percentile over successful trials (linear interpolation)\", "
       "\"missed_deadlines\": \"control steps over the wall-time budget plus releases skipped\"},\n";
  if (!runs.empty()) {
    j += "  \"settings\": " + settings_json(spec, *runs[0]) + ",\n";
    j += metrics_json(runs[0]->summary, "  ") + ",\n";
  }
  j += "  \"runs\": [";
  for (size_t i = 0; i < runs.size(); ++i) {
    j += i ? ",\n    {\n" : "\n    {\n";
    j += "      \"settings\": " + settings_json(spec, *runs[i]) + ",\n";
    j += metrics_json(runs[i]->summary, "      ") + "\n    }";
  }
  j += runs.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return j;
}

std::string settings_line(const gen::ProblemSpec& spec, const SimSettings& s, double plant_step) {
  std::string out = spec.name + " (plant " + spec.plant + "): " + std::to_string(s.trials) + " trials, seed " +
                    std::to_string(s.seed) + ", " + fmt("%g", s.duration) + " s each; plant RK4 at " +
                    fmt("%g", plant_step * 1e3) + " ms, torque held between ticks\n  start:";
  for (size_t d = 0; d < spec.axes.size() && d < static_cast<size_t>(kMaxAxes); ++d) {
    const bool angle = spec.axes[d].kind != AxisKind::bounded;
    out += " " + spec.axes[d].name;
    if (s.init_lo[d] == s.init_hi[d])
      out += " = " + fmt("%g", s.init_lo[d]);
    else
      out += " ~ U[" + fmt("%.4g", s.init_lo[d]) + ", " + fmt("%.4g", s.init_hi[d]) + (angle ? ")" : "]");
    out += d + 1 < spec.axes.size() ? "," : "";
  }
  out += " (rad, rad/s)\n  sensors: ";
  if (s.noise_angle > 0 || s.noise_velocity > 0)
    out += "noise " + fmt("%g", s.noise_angle * kDegPerRad) + " deg, " + fmt("%g", s.noise_velocity * kDegPerRad) +
           " deg/s (1 sigma)";
  else
    out += "no noise";
  out += s.encoder_counts ? ", encoder " + std::to_string(s.encoder_counts) + " counts/rev" : ", ideal angles";
  if (s.rate_frac_bits >= 0) out += ", fixed-point lookup (rates Q" + std::to_string(s.rate_frac_bits) + ")";
  out += "; actuation delay " + std::to_string(s.delay_ticks) + " tick(s)";
  if (s.delay > 0) out += " + " + fmt("%g", s.delay * 1e3) + " ms";
  if (s.predict > 0) out += ", predicted over " + fmt("%g", s.predict * 1e3) + " ms";
  out += "; step budget " + fmt("%g", s.budget * 1e6) + " us\n";
  if (s.disturbance_rate > 0 && s.disturbance_torque != 0)
    out += "  disturbance: " + fmt("%g", s.disturbance_rate) + " pulses/s of +-" + fmt("%g", s.disturbance_torque) +
           " N m for " + fmt("%g", s.disturbance_duration * 1e3) + " ms on a random joint\n";
  if (s.param_error > 0) out += "  model error: masses and lengths within +-" + fmt("%g", s.param_error * 100) + "%\n";
  for (const auto& [name, value] : s.param_value) out += "  true plant: " + name + " = " + fmt("%g", value) + "\n";
  for (const auto& [name, factor] : s.param_scale) out += "  true plant: " + name + " x " + fmt("%g", factor) + "\n";
  return out;
}

std::string summary_table(const gen::ProblemSpec& spec, const std::vector<const RunResult*>& runs) {
  if (runs.empty()) return "";
  const bool hh = runs[0]->summary.has_height, hd = runs[0]->summary.has_hold;
  std::string out = pad("lookup", 9) + pad("rate", 9) + pad("success", 20);
  if (hh) out += pad("height only", 20);
  if (hd) out += pad("reach and hold", 20);
  const bool hl = runs[0]->summary.has_limits;
  if (hl) out += pad("left the limits", 20);
  out += pad("t_goal median/p90", 20) + pad("missed deadlines", 18) + "step max/mean\n";
  for (const RunResult* r : runs) {
    const Summary& m = r->summary;
    out += pad(lookup_name(r->settings.lookup), 9) + pad(fmt("%g Hz", r->settings.rate_hz), 9) +
           pad(pct(m.successes, m.trials), 20);
    if (hh) out += pad(pct(m.height_only, m.trials), 20);
    if (hd) out += pad(pct(m.hold, m.trials), 20);
    if (hl) out += pad(pct(m.left_limits, m.trials), 20);
    const std::string t = m.successes ? fmt("%.2f", m.t_goal_median) + " / " + fmt("%.2f s", m.t_goal_p90) : "-";
    out += pad(t, 20);
    out += pad(std::to_string(m.missed_releases + m.overruns) + " of " + std::to_string(m.ticks), 18);
    out += fmt("%.2f", m.max_step_s * 1e6) + " / " + fmt("%.3f us", m.mean_step_s * 1e6) + "\n";
  }
  (void)spec;
  return out;
}

}  // namespace tern::sim
