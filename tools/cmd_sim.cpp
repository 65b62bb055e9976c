// `tern sim ARTIFACT`: the software-in-the-loop simulation. The firmware's
// Controller and FixedRateScheduler (firmware_sim/firmware/include/tern/fw/controller.hpp)
// run over the same packed bytes a generated header carries, viewed in memory,
// against the plant integrated by RK4 at 1 ms; Monte Carlo by the seed report's protocol.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "tern/sim/sim.hpp"
#include "tern/sim/sim_cli.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/encode.hpp"

namespace tern::cli {
namespace {

struct SimArgs {
  std::string artifact, json, csv, trajectory_csv;
  std::optional<uint32_t> trajectory;
  sim::SimCliOptions sim;
  std::string format;  // --format: run over this encoding of the policy (tern compile --format)
  bool lossless = false;
  bool compare = false;
  bool quiet = false;
  std::optional<double> require_success;
  std::string sweep, sweep_values, sweep_csv;  // --sweep / --sweep-values NAME=LO:HI:N
  std::vector<std::string> bank;  // --bank: policies solved for other models of the plant
};

// One point of a sweep: the factor on the nominal value (--sweep) or the value set
// (--sweep-values; its factor is empty when the nominal value is 0).
struct SweepPoint {
  std::string factor;
  double value;
};
SweepPoint sweep_point(const sim::RunResult& r, bool values, double nominal) {
  char f[32];
  if (!values) {
    const double k = r.settings.param_scale.back().second;
    std::snprintf(f, sizeof f, "%.17g", k);
    return {f, nominal * k};
  }
  const double v = r.settings.param_value.back().second;
  if (nominal == 0) return {"", v};
  std::snprintf(f, sizeof f, "%.17g", v / nominal);
  return {f, v};
}

// The sweep's table: one row per point, every run's success and time to goal.
std::string sweep_csv(const std::string& name, bool values, double nominal, const std::vector<sim::RunResult>& runs) {
  std::string out = "parameter,factor,value,trials,successes,success_rate,t_goal_median_s,t_goal_p90_s\n";
  for (const sim::RunResult& r : runs) {
    const SweepPoint pt = sweep_point(r, values, nominal);
    const sim::Summary& m = r.summary;
    char row[256];
    std::snprintf(row, sizeof row, "%s,%s,%.17g,%u,%u,%.6f,%.9g,%.9g\n", name.c_str(), pt.factor.c_str(), pt.value,
                  m.trials, m.successes, m.success_rate(), m.t_goal_median, m.t_goal_p90);
    out += row;
  }
  return out;
}

void write_text(const std::string& path, const std::string& text) {
  try {
    gen::write_file_atomic(path, text.data(), text.size());
  } catch (const std::exception& e) {
    throw CommandError{kIoError, e.what()};
  }
}

// The view a run looks up: the artifact's packed2 image, or with --format the bytes
// `tern compile --format F` would write (kept in *encoded), viewed in memory.
PolicyView table_view(const gen::Artifact& a, const sim::PolicyImage& image, const SimArgs& args,
                      const std::string& path, gen::EncodedTable* encoded) {
  if (args.format.empty()) return image.view();
  const std::optional<gen::TableFormat> f = gen::parse_table_format(args.format);
  if (!f) throw CommandError{kUsage, "--format must be packed2, base3, blocks, blocks-flat, runs or auto"};
  try {
    *encoded = gen::encode_table(image.grid, a.policy, gen::action_masks(a.policy, a.admissible, args.lossless), *f);
  } catch (const std::exception& e) {
    throw CommandError{kBadInput, path + ": " + e.what()};
  }
  return PolicyView{&image.grid, image.torque, encoded->encoding, encoded->bytes.data(),
                    static_cast<uint32_t>(encoded->bytes.size())};
}

void run(const SimArgs& args) {
  if (args.trajectory.has_value() != !args.trajectory_csv.empty())
    throw CommandError{kUsage, "--trajectory TRIAL and --trajectory-csv FILE go together"};
  const gen::Artifact a = load_artifact(args.artifact);
  const sim::PolicyImage image = load_policy_image(a, args.artifact);
  gen::EncodedTable encoded;
  const PolicyView view = table_view(a, image, args, args.artifact, &encoded);
  if (!args.format.empty()) {
    if (!args.quiet)
      std::printf("table: %s, %zu bytes%s\n", encoded.layout.c_str(), encoded.bytes.size(),
                  encoded.exact ? "" : " (determinised: admissible actions)");
  }
  if (check_view(view) != Status::ok)
    throw CommandError{kBadInput, args.artifact + ": the runtime cannot use this policy's grid (check_view)"};

  sim::SimSettings base;
  try {
    base = sim::resolve_sim_options(args.sim, a.spec);
    sim::check_settings(base, a.spec);
  } catch (const std::invalid_argument& e) {
    throw CommandError{kUsage, e.what()};
  }
  std::vector<sim::SimSettings> configs;
  std::string sweep_name;
  const bool by_values = !args.sweep_values.empty();
  if (!args.sweep.empty() || by_values) {
    const char* option = by_values ? "--sweep-values" : "--sweep";
    const std::string& text = by_values ? args.sweep_values : args.sweep;
    if (!args.sweep.empty() && by_values) throw CommandError{kUsage, "--sweep and --sweep-values do not go together"};
    if (args.compare) throw CommandError{kUsage, std::string(option) + " and --compare do not go together"};
    const size_t eq = text.find('=');
    double lo = 0, hi = 0;
    unsigned n = 0;
    char tail = 0;
    if (eq == std::string::npos || eq == 0 ||
        std::sscanf(text.c_str() + eq + 1, "%lf:%lf:%u%c", &lo, &hi, &n, &tail) != 3)
      throw CommandError{kUsage, std::string(option) + " takes NAME=LO:HI:N, e.g. " +
                                     (by_values ? "b1=0:0.1:11" : "m1=0.75:1.25:21") + " (got '" + text + "')"};
    sweep_name = text.substr(0, eq);
    try {
      configs = by_values ? sim::sweep_value_settings(base, sweep_name, lo, hi, n)
                          : sim::sweep_settings(base, sweep_name, lo, hi, n);
      for (const sim::SimSettings& s : configs) sim::check_settings(s, a.spec);
    } catch (const std::invalid_argument& e) {
      throw CommandError{kUsage, e.what()};
    }
  } else if (args.compare) {
    std::vector<double> rates = {base.rate_hz};
    if (base.rate_hz != 50.0) rates.push_back(50.0);
    for (LookupMode m : {LookupMode::nearest, LookupMode::vote})
      for (double hz : rates) {
        sim::SimSettings s = base;
        s.lookup = m;
        s.rate_hz = hz;
        configs.push_back(s);
      }
  } else {
    configs.push_back(base);
  }

  sim::Simulator sim(a.spec);
  // --bank: each artifact's policy (in the same --format) and its spec's model; the
  // artifact itself (values, admissible sets) is dropped once its table is made.
  std::vector<std::unique_ptr<sim::PolicyImage>> bank_images;
  std::vector<std::unique_ptr<gen::EncodedTable>> bank_tables;
  for (const std::string& path : args.bank) {
    const gen::Artifact b = load_artifact(path);
    bank_images.push_back(std::make_unique<sim::PolicyImage>(load_policy_image(b, path)));
    bank_tables.push_back(std::make_unique<gen::EncodedTable>());
    const PolicyView bv = table_view(b, *bank_images.back(), args, path, bank_tables.back().get());
    try {
      sim.add_bank_policy(bv, b.spec);
    } catch (const std::invalid_argument& e) {
      throw CommandError{kBadInput, path + ": " + e.what()};
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<sim::RunResult> results;
  try {
    for (const sim::SimSettings& s : configs) results.push_back(sim.run(view, s));
  } catch (const std::invalid_argument& e) {
    throw CommandError{kUsage, e.what()};
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<const sim::RunResult*> runs;
  for (const auto& r : results) runs.push_back(&r);

  std::printf("tern sim %s\n%s\n", args.artifact.c_str(),
              sim::settings_line(a.spec, base, results[0].plant_step_used).c_str());
  if (!args.bank.empty()) {
    uint64_t switches = 0, trials = 0;
    std::vector<uint32_t> finals(sim.bank_size(), 0);
    for (const sim::RunResult& r : results)
      for (const sim::TrialResult& t : r.trials) switches += t.bank_switches, ++trials, ++finals[t.bank_final];
    std::printf("  bank: %zu policies (the artifact's, then --bank in order), each tick the one whose model best "
                "predicted the last tick (memory %g s, hysteresis %g); %.1f switches per trial; policy in use at "
                "the end:",
                sim.bank_size(), base.bank_memory, base.bank_hysteresis, trials ? static_cast<double>(switches) / static_cast<double>(trials) : 0.0);
    for (size_t i = 0; i < finals.size(); ++i) std::printf(" %zu:%u", i, finals[i]);
    std::printf("\n");
  }
  if (sweep_name.empty()) {
    std::printf("%s", sim::summary_table(a.spec, runs).c_str());
  } else {
    const double nominal = a.spec.param(sweep_name);
    const std::string table = sweep_csv(sweep_name, by_values, nominal, results);
    std::printf("%-10s %-8s %-12s %-20s %s\n", "parameter", "factor", "value", "success", "t_goal median/p90");
    for (const sim::RunResult& r : results) {
      const SweepPoint pt = sweep_point(r, by_values, nominal);
      const sim::Summary& m = r.summary;
      char ok[48], t[48];
      std::snprintf(ok, sizeof ok, "%u/%u (%.1f%%)", m.successes, m.trials, 100.0 * m.success_rate());
      if (m.successes) std::snprintf(t, sizeof t, "%.2f / %.2f s", m.t_goal_median, m.t_goal_p90);
      else std::snprintf(t, sizeof t, "-");
      char factor[24] = "-";  // no factor on a nominal value of 0
      if (!pt.factor.empty()) std::snprintf(factor, sizeof factor, "%.4g", std::stod(pt.factor));
      std::printf("%-10s %-8s %-12.6g %-20s %s\n", sweep_name.c_str(), factor, pt.value, ok, t);
    }
    double mean = 0, worst = 1;
    for (const sim::RunResult& r : results) mean += r.summary.success_rate(), worst = std::min(worst, r.summary.success_rate());
    std::printf("mean success %.1f%%, lowest %.1f%%\n", 100.0 * mean / static_cast<double>(results.size()), 100.0 * worst);
    if (!args.sweep_csv.empty()) write_text(args.sweep_csv, table);
  }
  if (!args.quiet)
    std::printf("(%zu run(s) x %u trials in %.2f s; success = the goal set reached at any plant step, true state)\n",
                runs.size(), base.trials, seconds);
  if (!args.json.empty()) write_text(args.json, sim::summary_json(a.spec, args.artifact, runs));
  if (!args.csv.empty()) write_text(args.csv, sim::trials_csv(a.spec, runs));
  if (args.trajectory) {
    std::vector<sim::TrajectorySample> samples;
    const sim::TrialResult t = sim.trial(view, configs[0], *args.trajectory, &samples);
    write_text(args.trajectory_csv, sim::trajectory_csv(a.spec, samples));
    if (!args.quiet) {
      std::printf("trajectory of trial %u (%s, %g Hz): %s", t.trial, sim::lookup_name(configs[0].lookup),
                  configs[0].rate_hz, t.success ? "reached the goal" : "did not reach the goal");
      if (t.success) std::printf(" at %.3f s", t.t_goal);
      std::printf(", %zu samples -> %s\n", samples.size(), args.trajectory_csv.c_str());
    }
  }
  if (base.rate_frac_bits >= 0) {  // the fixed-point path against the float one, every control step
    uint64_t steps = 0, bad = 0;
    for (const sim::RunResult& r : results)
      for (const sim::TrialResult& t : r.trials) steps += t.ticks, bad += t.fixed_mismatches;
    std::printf("fixed-point lookup (tern/fixed.hpp, %u counts/rev, Q%d rates): %llu steps, %llu differ from the float "
                "lookup of the state's float twin\n",
                base.encoder_counts, base.rate_frac_bits, static_cast<unsigned long long>(steps),
                static_cast<unsigned long long>(bad));
    if (bad != 0) throw CommandError{kFailure, "the fixed-point lookup differs from the float lookup"};
  }
  if (args.require_success && results[0].summary.success_rate() < *args.require_success) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "success rate %.4f is below the required %.4f", results[0].summary.success_rate(),
                  *args.require_success);
    throw CommandError{kFailure, msg};
  }
}

}  // namespace

void add_sim(CLI::App& app) {
  auto args = std::make_shared<SimArgs>();
  CLI::App* c = app.add_subcommand(
      "sim",
      "Simulate the firmware controller in closed loop with the plant (the seed report's Monte Carlo protocol)");
  c->add_option("ARTIFACT", args->artifact, "The .tern artifact (from `tern solve`)")->required();
  sim::add_sim_options(c, args->sim);
  c->add_option("--json", args->json, "Write the metrics as JSON (success_rate, successes, trials, times, settings)");
  c->add_option("--csv", args->csv, "Write one row per trial (initial state, success, t_goal, height_only, ...)");
  c->add_option("--format", args->format,
                "Run over the table encoded as `tern compile --format F` would (packed2, base3, blocks, blocks-flat, runs, auto)");
  c->add_flag("--lossless", args->lossless, "With --format: the artifact's own actions, no admissible freedom");
  c->add_flag("--compare", args->compare, "Run nearest/vote x {policy rate, 50 Hz} and print one table");
  c->add_option("--sweep", args->sweep,
                "Robustness sweep NAME=LO:HI:N: the true plant's parameter NAME scaled by N factors from LO to HI, "
                "one run each (e.g. m1=0.75:1.25:21); prints success per factor");
  c->add_option("--sweep-values", args->sweep_values,
                "Robustness sweep NAME=LO:HI:N over values: the true plant's parameter NAME set to N values from LO "
                "to HI (for parameters whose nominal value is 0, e.g. friction b1=0:0.1:11)");
  c->add_option("--bank", args->bank,
                "A bank of policies: also carry this artifact's policy (solved for another model of the plant; "
                "repeat for more) and use, each tick, the policy of the model that best predicted the last tick "
                "(under the commands it knows were in flight: with --predict-ms, that model also predicts over the delay)");
  c->add_option("--sweep-csv", args->sweep_csv, "With --sweep: write the table as CSV (plot: tools/plot.py sweep)");
  c->add_option("--trajectory", args->trajectory, "Also dump this trial's time series (with --trajectory-csv)");
  c->add_option("--trajectory-csv", args->trajectory_csv, "Where to write the trajectory (t, state, torque, in_goal)");
  c->add_option("--require-success", args->require_success,
                "Exit with code 1 when the (first) success rate is below this fraction")
      ->check(CLI::Range(0.0, 1.0));
  c->add_flag("-q,--quiet", args->quiet, "Only the table");
  c->footer(
      "Metrics, on the true state at t = 0 and after every plant step (RK4, double, <= 1 ms):\n"
      "  success         the goal set of the spec (Plant::in_goal): pendulum |theta - 180 deg| <= 5 deg and\n"
      "                  |theta_dot| <= 5 deg/s; acrobot tip >= h and |theta1_dot|, |theta2_dot| <= 10 deg/s\n"
      "  height only     (acrobot) tip height >= h at some step, velocities ignored\n"
      "  reach and hold  (pendulum) success, and from then to the end of the trial |theta - 180 deg| <= 10 deg\n"
      "  t_goal          first time in the goal set; median and 90th percentile over successful trials\n"
      "  missed deadlines  control steps whose wall time exceeded --budget-us, plus releases skipped\n"
      "Trial i's start and noise come from (seed, i) alone: results do not depend on --threads.\n"
      "Exit codes: 0 ok, 1 success rate below --require-success, 2 usage, 3 bad artifact, 4 I/O error.");
  c->callback([args] { run(*args); });
}

}  // namespace tern::cli
