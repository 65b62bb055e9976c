// `tern inspect FILE`: what an artifact holds, as text or JSON, and optionally
// the value function as a .npy file for plotting.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/text.hpp"

namespace tern::cli {
namespace {

struct InspectOptions {
  std::string file;
  std::string values_npy;
  bool json = false;
};

constexpr double kDegPerRad = 57.29577951308232;

// Everything the summary shows, computed once for both output formats.
struct Summary {
  uint64_t nodes = 0;
  uint64_t neg = 0, zero = 0, pos = 0;
  double vmin = 0, vmax = 0, vmean = 0;
  // Steps mode (spec.value): V = -(holds to the goal), -horizon for nodes that do not
  // reach it within the horizon. Over the nodes that do:
  bool steps = false;
  uint64_t reach = 0;
  double hmin = 0, hmax = 0, hmean = 0;  // holds
};

Summary summarize(const gen::Artifact& a) {
  Summary s;
  s.nodes = a.values.size();
  for (int8_t p : a.policy) (p < 0 ? s.neg : p > 0 ? s.pos : s.zero)++;
  if (!a.values.empty()) {
    s.vmin = s.vmax = a.values[0];
    double sum = 0;
    for (float v : a.values) {
      s.vmin = std::min<double>(s.vmin, v);
      s.vmax = std::max<double>(s.vmax, v);
      sum += v;
    }
    s.vmean = sum / static_cast<double>(a.values.size());
  }
  s.steps = a.spec.value == gen::ValueKind::steps;
  if (s.steps) {
    const float lost = -static_cast<float>(a.spec.horizon);
    double sum = 0;
    for (float v : a.values) {
      if (!(v > lost)) continue;
      const double h = -static_cast<double>(v);
      s.hmin = s.reach ? std::min(s.hmin, h) : h;
      s.hmax = s.reach ? std::max(s.hmax, h) : h;
      sum += h;
      ++s.reach;
    }
    if (s.reach) s.hmean = sum / static_cast<double>(s.reach);
  }
  return s;
}

double percent(uint64_t k, uint64_t n) { return n ? 100.0 * static_cast<double>(k) / n : 0.0; }

// JSON has no NaN/Inf; artifacts never hold them in values, but log deltas may.
std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

void print_text(const gen::Artifact& a, const InspectOptions& o, const Summary& s) {
  const gen::ProblemSpec& sp = a.spec;
  std::printf("file               %s\n", o.file.c_str());
  std::printf("format version     %u\n", gen::kArtifactVersion);
  std::printf("generator version  %s\n", a.generator_version.c_str());
  std::printf("spec               %s (plant %s, hash %s)\n", sp.name.c_str(), sp.plant.c_str(),
              gen::hex64(a.spec_hash).c_str());
  std::printf("grid               %zu axes, %llu nodes\n", sp.axes.size(),
              static_cast<unsigned long long>(s.nodes));
  for (const gen::AxisSpec& ax : sp.axes) {
    const bool angle = ax.kind != AxisKind::bounded;
    const char* unit = angle ? "deg" : "deg/s";
    std::printf("  %-12s %-8s  min %9.3f  max %9.3f  step %7.3f %-5s  count %u\n",
                ax.name.c_str(), axis_kind_name(ax.kind), ax.min_rad() * kDegPerRad, ax.max_rad() * kDegPerRad,
                ax.step_rad() * kDegPerRad, unit, ax.count());
  }
  std::printf("sweeps             %u (%s)\n", a.sweeps,
              a.converged ? "converged" : "not converged");
  std::printf("actions            -τ %llu (%.1f%%)  0 %llu (%.1f%%)  +τ %llu (%.1f%%)  [τ = %g]\n",
              static_cast<unsigned long long>(s.neg), percent(s.neg, s.nodes),
              static_cast<unsigned long long>(s.zero), percent(s.zero, s.nodes),
              static_cast<unsigned long long>(s.pos), percent(s.pos, s.nodes), sp.torque);
  std::printf("values             min %g  max %g  mean %g\n", s.vmin, s.vmax, s.vmean);
  if (s.steps) {
    std::printf("value              steps: V = -(holds to the goal), -%u beyond the horizon\n", sp.horizon);
    if (s.reach)
      std::printf("time to goal       min %g  max %g  mean %.4g holds (%g to %g s); %llu of %llu nodes within %u holds\n",
                  s.hmin, s.hmax, s.hmean, s.hmin * sp.dt, s.hmax * sp.dt, static_cast<unsigned long long>(s.reach),
                  static_cast<unsigned long long>(s.nodes), sp.horizon);
    else
      std::printf("time to goal       no node reaches the goal within %u holds\n", sp.horizon);
  }
  if (a.log.empty())
    std::printf("log                0 records\n");
  else
    std::printf("log                %zu records, last max_delta %g\n", a.log.size(),
                static_cast<double>(a.log.back().max_delta));
  std::printf("admissible sets    %s\n", a.admissible.empty() ? "absent" : "present");
  if (!a.spec.care.empty()) {
    const gen::CareSpec& c = a.spec.care;
    std::string rates, shell;
    for (const double hz : c.rates) rates += (rates.empty() ? "" : ", ") + gen::general_float(hz, 6);
    if (c.shell_holds) shell = ", shell " + gen::general_float(*c.shell_holds, 6) + " holds";
    std::printf("care region        %u runs at %s Hz from the start box, dilation %u%s: any action admissible elsewhere\n",
                c.trials, rates.c_str(), c.dilation, shell.c_str());
  }
  if (!o.values_npy.empty()) std::printf("values written to  %s\n", o.values_npy.c_str());
}

void print_json(const gen::Artifact& a, const InspectOptions& o, const Summary& s) {
  const gen::ProblemSpec& sp = a.spec;
  std::string j = "{\n";
  j += "  \"file\": " + gen::json_quote(o.file) + ",\n";
  j += "  \"format_version\": " + std::to_string(gen::kArtifactVersion) + ",\n";
  j += "  \"generator_version\": " + gen::json_quote(a.generator_version) + ",\n";
  j += "  \"spec\": {\"name\": " + gen::json_quote(sp.name) + ", \"plant\": " + gen::json_quote(sp.plant) +
       ", \"hash\": \"" + gen::hex64(a.spec_hash) + "\", \"torque\": " + json_number(sp.torque) + "},\n";
  j += "  \"axes\": [";
  for (size_t i = 0; i < sp.axes.size(); ++i) {
    const gen::AxisSpec& ax = sp.axes[i];
    const bool angle = ax.kind != AxisKind::bounded;
    j += i ? ",\n    " : "\n    ";
    j += "{\"name\": " + gen::json_quote(ax.name) + ", \"kind\": \"" + axis_kind_name(ax.kind) +
         "\", \"unit\": \"" + (angle ? "deg" : "deg/s") +
         "\", \"min\": " + json_number(ax.min_rad() * kDegPerRad) +
         ", \"max\": " + json_number(ax.max_rad() * kDegPerRad) +
         ", \"step\": " + json_number(ax.step_rad() * kDegPerRad) +
         ", \"count\": " + std::to_string(ax.count()) + "}";
  }
  j += sp.axes.empty() ? "],\n" : "\n  ],\n";
  j += "  \"nodes\": " + std::to_string(s.nodes) + ",\n";
  j += "  \"sweeps\": " + std::to_string(a.sweeps) + ",\n";
  j += std::string("  \"converged\": ") + (a.converged ? "true" : "false") + ",\n";
  j += "  \"actions\": {";
  const std::pair<const char*, uint64_t> acts[] = {{"neg", s.neg}, {"zero", s.zero}, {"pos", s.pos}};
  for (size_t i = 0; i < 3; ++i) {
    j += std::string(i ? ", " : "") + "\"" + acts[i].first + "\": {\"count\": " +
         std::to_string(acts[i].second) +
         ", \"percent\": " + json_number(percent(acts[i].second, s.nodes)) + "}";
  }
  j += "},\n";
  j += "  \"values\": {\"min\": " + json_number(s.vmin) + ", \"max\": " + json_number(s.vmax) +
       ", \"mean\": " + json_number(s.vmean) + "},\n";
  if (s.steps) {  // only in steps mode: discounted artifacts keep their JSON
    auto holds = [&](double h) { return s.reach ? json_number(h) : std::string("null"); };
    j += "  \"value\": \"steps\",\n  \"horizon\": " + std::to_string(sp.horizon) + ",\n";
    j += "  \"time_to_goal\": {\"nodes\": " + std::to_string(s.reach) + ", \"min_holds\": " + holds(s.hmin) +
         ", \"max_holds\": " + holds(s.hmax) + ", \"mean_holds\": " + holds(s.hmean) +
         ", \"min_seconds\": " + holds(s.hmin * sp.dt) + ", \"max_seconds\": " + holds(s.hmax * sp.dt) + "},\n";
  }
  j += "  \"log\": {\"records\": " + std::to_string(a.log.size()) + ", \"last_max_delta\": " +
       (a.log.empty() ? std::string("null") : json_number(a.log.back().max_delta)) + "},\n";
  j += std::string("  \"admissible\": ") + (a.admissible.empty() ? "false" : "true");
  if (!o.values_npy.empty()) j += ",\n  \"values_npy\": " + gen::json_quote(o.values_npy);
  j += "\n}\n";
  std::fputs(j.c_str(), stdout);
}

void run_inspect(const InspectOptions& o) {
  const gen::Artifact a = load_artifact(o.file);
  if (!o.values_npy.empty()) {
    // The grid descriptor's counts: read_artifact checked that they multiply to
    // the number of stored values.
    const GridSpec g = gen::grid_of(a.spec);
    std::vector<uint32_t> shape;
    for (uint32_t d = 0; d < g.dims; ++d) shape.push_back(g.axis[d].count);
    try {
      gen::write_npy(o.values_npy, a.values, shape);
    } catch (const std::runtime_error& e) {
      throw CommandError{kIoError, e.what()};
    }
  }
  const Summary s = summarize(a);
  if (o.json)
    print_json(a, o, s);
  else
    print_text(a, o, s);
}

}  // namespace

void add_inspect(CLI::App& app) {
  auto opts = std::make_shared<InspectOptions>();
  CLI::App* sub = app.add_subcommand(
      "inspect", "Show what a .tern artifact holds: spec, grid, convergence, action histogram");
  sub->add_option("FILE", opts->file, "the .tern artifact to inspect")->required();
  sub->add_option("--values-npy", opts->values_npy,
                  "also write the value function as a float32 .npy file, shaped like the grid");
  sub->add_flag("--json", opts->json, "print the summary as JSON instead of text");
  sub->callback([opts] { run_inspect(*opts); });
}

}  // namespace tern::cli
