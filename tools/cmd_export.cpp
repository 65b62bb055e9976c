// `tern export ARTIFACT --policy-npy FILE`: the policy over the full circle, for
// plotting. The mirror axis (stored over [0, pi] only) is unfolded to [0, 2pi): its
// stored nodes and their reflections 2pi - theta; the action at every such node is
// what the runtime's lookup() returns there, from the same packed bytes a generated
// header carries. Writes int8 .npy (C order, axes as in the spec, -1/0/+1) and a
// JSON sidecar naming the axes and their node values.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "tern/sim/sim.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/text.hpp"
#include "tern/policy.hpp"

namespace tern::cli {
namespace {

constexpr double kDegPerRad = 57.29577951308232;
constexpr double kTwoPiD = 6.283185307179586;

struct ExportArgs {
  std::string artifact, npy, sidecar, lookup = "nearest";
};

std::string sidecar_path(const std::string& npy) {
  const std::string ext = ".npy";
  if (npy.size() > ext.size() && npy.compare(npy.size() - ext.size(), ext.size(), ext) == 0)
    return npy.substr(0, npy.size() - ext.size()) + ".json";
  return npy + ".json";
}

void write(const std::string& path, const std::vector<uint8_t>& bytes) {
  try {
    gen::write_file_atomic(path, bytes.data(), bytes.size());
  } catch (const std::exception& e) {
    throw CommandError{kIoError, e.what()};
  }
}

std::vector<uint8_t> npy_int8(const std::vector<int8_t>& data, const std::vector<size_t>& shape) {
  std::string dims;
  for (size_t d : shape) dims += std::to_string(d) + ", ";
  if (shape.size() == 1) dims.pop_back();
  else if (shape.size() > 1) dims.resize(dims.size() - 2);
  std::string header = "{'descr': '|i1', 'fortran_order': False, 'shape': (" + dims + "), }";
  size_t total = 10 + header.size() + 1;
  total = (total + 63) / 64 * 64;
  header.append(total - 10 - header.size() - 1, ' ');
  header.push_back('\n');
  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  out.push_back(static_cast<uint8_t>(header.size() & 0xff));
  out.push_back(static_cast<uint8_t>(header.size() >> 8));
  out.insert(out.end(), header.begin(), header.end());
  for (int8_t v : data) out.push_back(static_cast<uint8_t>(v));
  return out;
}

void run(const ExportArgs& args) {
  const gen::Artifact a = load_artifact(args.artifact);
  const sim::PolicyImage image = load_policy_image(a, args.artifact);
  const PolicyView view = image.view();
  const GridSpec& g = image.grid;
  const LookupMode mode = args.lookup == "vote" ? LookupMode::vote : LookupMode::nearest;

  // Node values per axis (radians or rad/s), the mirror axis unfolded.
  std::vector<std::vector<double>> values(g.dims);
  for (uint32_t d = 0; d < g.dims; ++d) {
    const gen::AxisSpec& ax = a.spec.axes[d];
    const uint32_t n = ax.count();
    for (uint32_t i = 0; i < n; ++i) values[d].push_back(ax.min_rad() + ax.step_rad() * i);
    if (ax.kind == AxisKind::mirror) {
      std::vector<double> full = values[d];
      for (double v : values[d]) {
        double r = kTwoPiD - v;
        if (r >= kTwoPiD - 1e-9) r = 0.0;
        full.push_back(r);
      }
      std::sort(full.begin(), full.end());
      std::vector<double> uniq;
      for (double v : full)
        if (uniq.empty() || v - uniq.back() > 1e-6 * ax.step_rad()) uniq.push_back(v);
      values[d] = uniq;
    }
  }
  std::vector<size_t> shape;
  size_t total = 1;
  for (const auto& v : values) shape.push_back(v.size()), total *= v.size();
  if (total > (size_t{1} << 32)) throw CommandError{kBadInput, "the unfolded grid is too large to export"};
  std::vector<int8_t> out(total);
  uint64_t clamped = 0, invalid = 0;
  size_t idx[kMaxAxes] = {0, 0, 0, 0};
  for (size_t k = 0; k < total; ++k) {
    size_t rest = k;
    for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) {
      idx[d] = rest % shape[static_cast<size_t>(d)];
      rest /= shape[static_cast<size_t>(d)];
    }
    float x[kMaxAxes] = {0, 0, 0, 0};
    for (uint32_t d = 0; d < g.dims; ++d) x[d] = static_cast<float>(values[d][idx[d]]);
    const Action act = lookup(view, x, mode);
    if (act.status == Status::clamped) ++clamped;
    if (act.status == Status::invalid) ++invalid;
    out[k] = act.sign;
  }
  const std::string sidecar = args.sidecar.empty() ? sidecar_path(args.npy) : args.sidecar;
  write(args.npy, npy_int8(out, shape));

  std::string j = "{\n  \"artifact\": " + gen::json_quote(args.artifact) + ",\n";
  j += "  \"npy\": " + gen::json_quote(args.npy) + ",\n";
  j += "  \"name\": " + gen::json_quote(a.spec.name) + ",\n  \"plant\": " + gen::json_quote(a.spec.plant) + ",\n";
  j += "  \"torque\": " + gen::general_float(a.spec.torque) + ",\n  \"dt\": " + gen::general_float(a.spec.dt) + ",\n";
  j += "  \"lookup\": " + gen::json_quote(args.lookup) + ",\n";
  j += "  \"dtype\": \"int8\",\n  \"values\": \"-1: -torque, 0: no torque, +1: +torque\",\n";
  if (a.spec.has_goal_param("height")) {
    j += "  \"height\": " + gen::general_float(a.spec.goal_param("height")) + ",\n";
  }
  j += "  \"axes\": [";
  for (uint32_t d = 0; d < g.dims; ++d) {
    const gen::AxisSpec& ax = a.spec.axes[d];
    const bool angle = ax.kind != AxisKind::bounded;
    j += d ? ",\n    " : "\n    ";
    j += "{\"name\": " + gen::json_quote(ax.name) + ", \"kind\": \"" +
         (ax.kind == AxisKind::mirror ? "mirror (unfolded to [0, 360))"
                                      : (angle ? "periodic" : "bounded")) +
         "\", \"unit\": \"" + (angle ? "deg" : "deg/s") + "\", \"count\": " + std::to_string(values[d].size()) +
         ", \"values\": [";
    for (size_t i = 0; i < values[d].size(); ++i) j += (i ? ", " : "") + gen::general_float(values[d][i] * kDegPerRad);
    j += "]}";
  }
  j += "\n  ]\n}\n";
  write(sidecar, std::vector<uint8_t>(j.begin(), j.end()));
  std::string shape_text;
  for (size_t i = 0; i < shape.size(); ++i) shape_text += (i ? " x " : "") + std::to_string(shape[i]);
  std::fprintf(stderr, "%s: policy %s (%s lookup), int8 %s; axes in %s%s\n", args.npy.c_str(), a.spec.name.c_str(),
               args.lookup.c_str(), shape_text.c_str(), sidecar.c_str(),
               invalid ? " (some lookups invalid!)" : "");
  (void)clamped;
}

}  // namespace

void add_export(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* c = app.add_subcommand("export", "Export an artifact's policy over the full circle for plotting (.npy)");
  c->add_option("ARTIFACT", args->artifact, "The .tern artifact")->required();
  c->add_option("--policy-npy", args->npy,
                "int8 .npy of the runtime's action at every node, the mirror axis unfolded to [0, 2pi)")
      ->required();
  c->add_option("--sidecar", args->sidecar, "JSON naming the axes and node values (default: FILE with .json)");
  c->add_option("--lookup", args->lookup, "Lookup mode used at the nodes")
      ->check(CLI::IsMember({"nearest", "vote"}))
      ->capture_default_str();
  c->callback([args] { run(*args); });
}

}  // namespace tern::cli
