// Problem specs: TOML parsing, validation, canonical printing and the presets.
//
// Every error is one line: "<origin>:<line>:<col>: <key path>: <what> (got <value>); <hint>".
// Parsing records where each key sits in the file, and the validation rules (shared
// with specs built in code, which have no file) look the offending key up there, so a
// rule is written once and its message points at the right line either way.
#include "tern/gen/spec.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>

#include <toml++/toml.h>

#include "tern/gen/plant.hpp"

namespace tern::gen {
namespace {

constexpr double kRadPerDeg = M_PI / 180.0;
constexpr uint64_t kMaxNodes = uint64_t{1} << 31;
constexpr uint32_t kMaxSubsteps = 100000;
constexpr uint32_t kMaxSamplesPerCell = 4096;
// Up to this K, per-sample rows (12 bytes a sample) are smaller than merged ones on the
// acrobot's grids (K = 16: 105 distinct corners of 4 bytes per row against 16 samples
// of 12) and their transitions faster (no merge); the merged rows grow slower beyond.
constexpr uint32_t kMaxSamplesPerRow = 16;
constexpr uint32_t kMaxEvaluationSweeps = 1000;
constexpr uint32_t kMaxHorizon = 1000000;
constexpr double kMaxAdmissibleHolds = 1000;  // beyond it gamma^m underflows float: every action would pass
constexpr double kMaxValueMagnitude = 1e30;  // a discounted value's bound, well inside float's 3.4e38
// The defaults that steps mode leaves unused (and discounted mode the horizon): a spec
// that changes them in the wrong mode is refused, so that to_toml, which does not
// write them there, still round-trips.
constexpr uint32_t kDefaultHorizon = 1000;
constexpr double kDefaultRewardGoal = 1000.0, kDefaultRewardOut = -1000.0;
// Grid arithmetic is written by hand in decimal degrees (or radians); accept what is
// exact up to this relative rounding.
constexpr double kRelTol = 1e-9;

// ---------------------------------------------------------------------------
// Text helpers

// Shortest decimal text that reads back as the same double (C locale).
std::string shortest(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  if (x == 0) return "0";  // -0 too: it compares equal, and one spelling keeps the text canonical
  char buf[40];
  for (int prec = 15; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

// A TOML float: as shortest(), but always with a '.' or exponent so it stays a float.
std::string toml_float(double x) {
  std::string s = shortest(x);
  if (s.find_first_of(".eni") == std::string::npos) s += ".0";
  return s;
}

// A TOML basic string.
std::string quote(std::string_view s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\t': out += "\\t"; break;
      case '\n': out += "\\n"; break;
      case '\f': out += "\\f"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04X", c);
          out += buf;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out + "\"";
}

std::string join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// "did you mean 'x'?" for a close candidate, else the list of what is allowed.
std::string suggest(std::string_view got, const std::vector<std::string>& known, const char* what) {
  const std::string* best = nullptr;
  size_t best_d = 3;
  for (const std::string& k : known) {
    const size_t d = edit_distance(got, k);
    // A distance equal to the length means nothing in common ("x" vs "m"): no hint.
    if (d < best_d && d < std::max(got.size(), k.size())) best = &k, best_d = d;
  }
  if (best) return "did you mean '" + *best + "'?";
  if (known.empty()) return std::string("there are no ") + what;
  return std::string("known ") + what + ": " + join(known);
}

std::vector<std::string> names_of(const std::vector<ParamInfo>& ps) {
  std::vector<std::string> v;
  for (const ParamInfo& p : ps) v.push_back(p.name);
  return v;
}

std::vector<std::string> plant_names() {
  std::vector<std::string> v;
  for (const PlantInfo& p : plant_registry()) v.push_back(p.name);
  return v;
}

std::string unknown_plant(const std::string& name) {
  return "unknown plant (got " + quote(name) + "); " + suggest(name, plant_names(), "plants") +
         " (a plant of your own: load its library with tern --plants FILE, docs/PLANTS.md)";
}

std::string axis_path(size_t i) { return "axis[" + std::to_string(i) + "]"; }

// ---------------------------------------------------------------------------
// Error reporting

// Where each key path ("solver.gamma", "axis[1].step") sits in the source.
using Positions = std::map<std::string, toml::source_position>;

struct Reporter {
  std::string origin;
  const Positions* pos = nullptr;  // null for specs built in code

  // A key missing from the file is reported at its enclosing table.
  const toml::source_position* locate(std::string path) const {
    for (;;) {
      if (auto it = pos->find(path); it != pos->end()) return &it->second;
      if (path.empty()) return nullptr;
      const size_t cut = path.find_last_of(".[");
      path = cut == std::string::npos ? std::string() : path.substr(0, cut);
    }
  }

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    std::string where = origin;
    if (pos)
      if (const toml::source_position* p = locate(path))
        where += ":" + std::to_string(p->line) + ":" + std::to_string(p->column);
    throw SpecError(where + ": " + (path.empty() ? "" : path + ": ") + what);
  }
};

// ---------------------------------------------------------------------------
// Validation

// A node total: exact while a double holds it exactly, else three digits.
std::string node_figure(double n) {
  char buf[48];
  if (n < 9007199254740992.0) std::snprintf(buf, sizeof buf, "%.0f", n);
  else std::snprintf(buf, sizeof buf, "about %.3g", n);
  return buf;
}

bool approx_eq(double a, double b, double scale) { return std::fabs(a - b) <= kRelTol * scale; }

void require_finite(const Reporter& r, const std::string& path, double v) {
  if (!std::isfinite(v)) r.fail(path, "must be a finite number (got " + shortest(v) + ")");
}

void require_positive(const Reporter& r, const std::string& path, double v, const char* hint) {
  require_finite(r, path, v);
  if (!(v > 0)) r.fail(path, "must be > 0 (got " + shortest(v) + "); " + hint);
}

std::string unknown_param(const std::string& plant, const std::string& table, const std::string& key,
                          const std::vector<std::string>& known) {
  const std::string what = table == "goal" ? "goal parameter" : "parameter";
  return "plant '" + plant + "' has no " + what + " '" + key + "'; " +
         (known.empty() ? "it takes none, remove the key" : suggest(key, known, (what + "s").c_str()));
}

// "> 0", "in [0, 1]", ...: a parameter's valid range as an error message says it.
std::string range_text(const plants::Range& r) {
  const bool lo = std::isfinite(r.lo), hi = std::isfinite(r.hi);
  if (lo && !hi) return std::string(r.lo_open ? "> " : ">= ") + shortest(r.lo);
  if (!lo && hi) return std::string(r.hi_open ? "< " : "<= ") + shortest(r.hi);
  if (!lo && !hi) return "finite";
  return std::string("in ") + (r.lo_open ? "(" : "[") + shortest(r.lo) + ", " + shortest(r.hi) + (r.hi_open ? ")" : "]");
}

// Every parameter the plant declares (optional ones may be absent), present once, finite,
// in its range; nothing else.
void check_named(const Reporter& r, const NamedValues& values, const std::vector<ParamInfo>& declared,
                 const std::string& table, const std::string& plant) {
  const std::vector<std::string> known = names_of(declared);
  for (size_t i = 0; i < values.size(); ++i) {
    const std::string& key = values[i].first;
    const std::string path = table + "." + key;
    if (std::find(known.begin(), known.end(), key) == known.end())
      r.fail(path, unknown_param(plant, table, key, known));
    for (size_t j = 0; j < i; ++j)
      if (values[j].first == key) r.fail(path, "given twice; keep one");
    require_finite(r, path, values[i].second);
    for (const ParamInfo& p : declared)
      if (p.name == key && !p.range.contains(values[i].second))
        r.fail(path, "must be " + range_text(p.range) + " (got " + shortest(values[i].second) + "); " + p.doc);
  }
  for (const ParamInfo& p : declared) {
    const std::string& k = p.name;
    bool found = false;
    for (const auto& kv : values) found = found || kv.first == k;
    if (!found && !p.optional)
      r.fail(table + "." + k, "missing (plant '" + plant + "' needs it); set it or call fill_defaults()");
  }
}

void check_robust(const ProblemSpec& s, const PlantInfo& plant, const Reporter& r) {
  const RobustSpec& rb = s.robust;
  if (rb.sets < 1 || rb.sets > kMaxRobustSets)
    r.fail("robust.sets", "must be between 1 and " + std::to_string(kMaxRobustSets) + " (got " +
                              std::to_string(rb.sets) + "); each set costs one transition table of memory");
  for (size_t i = 0; i < rb.params.size(); ++i) {
    const ParamRange& pr = rb.params[i];
    const std::string path = "robust.params." + pr.name;
    const ParamInfo* info = nullptr;
    for (const ParamInfo& p : plant.params) info = p.name == pr.name ? &p : info;
    if (!info) r.fail(path, unknown_param(plant.name, "robust.params", pr.name, names_of(plant.params)));
    for (size_t j = 0; j < i; ++j)
      if (rb.params[j].name == pr.name) r.fail(path, "given twice; keep one");
    require_finite(r, path, pr.lo);
    require_finite(r, path, pr.hi);
    if (!(pr.lo <= pr.hi))
      r.fail(path, "low must not exceed high (got [" + shortest(pr.lo) + ", " + shortest(pr.hi) + "])");
    for (const double v : {pr.lo, pr.hi})
      if (!info->range.contains(v))
        r.fail(path, "must be " + range_text(info->range) + " at both ends (got " + shortest(v) + "); " + info->doc);
  }
  if (!rb.params.empty() && rb.sets < 2)
    r.fail("robust.sets", "parameter ranges need at least 2 sets (the nominal model and one more; e.g. sets = 8)");
  if (rb.params.empty() && rb.sets > 1)
    r.fail("robust.sets", "is " + std::to_string(rb.sets) + " but robust.params gives no ranges: every set would be "
                          "the nominal model; add [robust.params] or set sets = 1");
  if (rb.backup == RobustBackup::worst && s.samples_per_cell > 1)
    r.fail("robust.backup", "\"worst\" works with samples_per_cell = 1 only (got " +
                                std::to_string(s.samples_per_cell) + "); use \"mean\", or one sample per cell");
  require_finite(r, "robust.delay", rb.delay);
  if (!(rb.delay >= 0) || rb.delay > s.dt * (1 + 1e-12))
    r.fail("robust.delay", "must be in [0, dt = " + shortest(s.dt) + " s] (got " + shortest(rb.delay) +
                               "); the controller predicts over at most one hold");
}

void check_care(const ProblemSpec& s, const Reporter& r) {
  const CareSpec& c = s.care;
  if (c.empty()) {
    if (!c.rates.empty() || c.dilation != 1 || c.shell_holds)
      r.fail("care.trials", "is missing: care.rates, dilation and shell_holds need closed-loop runs (e.g. trials = 4096)");
    return;
  }
  if (c.trials > kMaxCareTrials)
    r.fail("care.trials", "must be between 1 and " + std::to_string(kMaxCareTrials) + " (got " +
                              std::to_string(c.trials) + ")");
  if (c.rates.empty()) r.fail("care.rates", "is missing; list the control rates the firmware runs at, e.g. [5, 50]");
  // A run lasts the plant's trial time, so a slower rate would not look the policy up even
  // once per run (and a period of years would overflow the run's step count).
  const PlantInfo* plant = find_plant(s.plant);
  const double trial = plant ? plant->trial_seconds : 10.0;
  for (const double hz : c.rates) {
    require_finite(r, "care.rates", hz);
    if (!(hz * trial >= 1.0 - 1e-12) || hz > 1e4)
      r.fail("care.rates", "every rate must be in [" + shortest(1.0 / trial) + ", 10000] Hz, at least one lookup in the " +
                               shortest(trial) + " s of a run (got " + shortest(hz) + ")");
  }
  if (c.dilation > kMaxCareDilation)
    r.fail("care.dilation", "must be between 0 and " + std::to_string(kMaxCareDilation) + " cells (got " +
                                std::to_string(c.dilation) + ")");
  if (c.shell_holds) {
    require_finite(r, "care.shell_holds", *c.shell_holds);
    if (!(*c.shell_holds >= 0))
      r.fail("care.shell_holds", "must be >= 0 holds (got " + shortest(*c.shell_holds) + ")");
    if (c.dilation == 0)
      r.fail("care.shell_holds", "needs a shell: with dilation = 0 there are no widened cells to give a margin to");
  }
}

void check_spec(const ProblemSpec& s, const Reporter& r) {
  const PlantInfo* plant = find_plant(s.plant);
  if (!plant) r.fail("plant", unknown_plant(s.plant));
  check_care(s, r);
  check_named(r, s.plant_params, plant->params, "plant_params", plant->name);
  check_named(r, s.goal_params, plant->goal_params, "goal", plant->name);

  // The number of axes fixes the plant's state layout.
  const PlantVariant* variant = plant->variant(s.axes.size());
  if (!variant || s.axes.size() > static_cast<size_t>(kMaxAxes))
    r.fail("axis", "plant '" + plant->name + "' takes " + plant->dims_text() +
                       " axes, one [[axis]] per state dimension in its state order (got " +
                       std::to_string(s.axes.size()) + ")");
  std::vector<bool> angle;
  for (const AxisInfo& a : variant->axes) angle.push_back(a.type == plants::AxisType::angle);

  int mirror = -1;
  for (size_t i = 0; i < s.axes.size(); ++i) {
    const AxisSpec& a = s.axes[i];
    const std::string p = axis_path(i);
    const std::string unit = a.degrees ? " deg" : " rad";
    const double turn = a.degrees ? 360.0 : 2 * M_PI;
    const double half = turn / 2;

    if (angle[i] && a.kind == AxisKind::bounded)
      r.fail(p + ".kind", "axis " + std::to_string(i) + " of plant '" + plant->name +
                              "' is an angle, so its kind must be mirror or periodic (got \"bounded\"); "
                              "use periodic for a full turn, or mirror to store only [0, 180 deg]");
    if (!angle[i] && a.kind != AxisKind::bounded)
      r.fail(p + ".kind", "axis " + std::to_string(i) + " of plant '" + plant->name +
                              "' is not an angle, so its kind must be bounded (got \"" + axis_kind_name(a.kind) + "\")");
    if (a.saturate && a.kind != AxisKind::bounded)
      r.fail(p + ".bounds", "only a bounded axis can saturate; an angle wraps (got bounds = \"saturate\" on a " +
                                std::string(axis_kind_name(a.kind)) + " axis)");
    if (a.degrees && !variant->axes[i].angular())
      r.fail(p + ".unit", "axis " + std::to_string(i) + " of plant '" + plant->name + "' is in " +
                              variant->axes[i].unit + ", not an angle: write unit = " + quote(variant->axes[i].unit) +
                              " or leave unit out");
    if (a.kind == AxisKind::mirror && !variant->symmetric)
      r.fail(p + ".kind", "plant '" + plant->name + "' declares no symmetry (x -> -x, u -> -u), so no axis can be "
                          "mirror (the runtime would reflect the state onto half the grid); make it periodic");
    if (a.kind == AxisKind::mirror) {
      if (mirror >= 0)
        r.fail(p + ".kind", "at most one axis can be mirror, and " + axis_path(mirror) +
                                " already is (got \"mirror\"); make this one periodic");
      mirror = static_cast<int>(i);
    }
    require_finite(r, p + ".min", a.min);
    require_finite(r, p + ".max", a.max);
    require_positive(r, p + ".step", a.step, "it is the spacing between grid nodes");
    if (a.max < a.min)
      r.fail(p + ".max", "must not be less than min (got max = " + shortest(a.max) + ", min = " + shortest(a.min) + ")");

    if (a.kind == AxisKind::mirror) {
      // The mirror fold reflects theta > 180 deg onto [0, 180 deg]; the nodes must sit
      // symmetrically about both ends of that half so the reflection maps nodes onto nodes.
      const std::string why = "a mirror axis stores theta over [0, " + shortest(half) + unit +
                              "] only (the other half is its reflection), so ";
      if (!approx_eq(a.min, 0, half) && !approx_eq(a.min, a.step / 2, half))
        r.fail(p + ".min", why + "min must be 0 or step/2 = " + shortest(a.step / 2) + " (got " + shortest(a.min) +
                               "); e.g. min = step/2, max = " + shortest(half) + " - step/2");
      if (!approx_eq(a.max, half, half) && !approx_eq(a.max, half - a.step / 2, half))
        r.fail(p + ".max", why + "max must be " + shortest(half) + " or " + shortest(half) + " - step/2 = " +
                               shortest(half - a.step / 2) + " (got " + shortest(a.max) + ")");
    }

    const double span = (a.max - a.min) / a.step;
    const double whole = std::round(span);
    if (!approx_eq(span, whole, std::max(1.0, span))) {
      const double lo = a.min + std::floor(span) * a.step, hi = a.min + std::ceil(span) * a.step;
      const std::string min_text = a.min < 0 ? "(" + shortest(a.min) + ")" : shortest(a.min);
      r.fail(p + ".step", "(max - min) / step must be a whole number (got (" + shortest(a.max) + " - " +
                              min_text + ") / " + shortest(a.step) + " = " + shortest(span) +
                              "); set max to " + shortest(lo) + " or " + shortest(hi) + ", or pick a step that divides " +
                              shortest(a.max - a.min));
    }
    if (a.kind == AxisKind::bounded && whole < 1)
      r.fail(p + ".max", "a bounded axis needs at least 2 nodes (got min = max = " + shortest(a.min) +
                             "); make max greater than min");
    if (a.kind == AxisKind::periodic && !approx_eq((whole + 1) * a.step, turn, turn))
      r.fail(p + ".max", "a periodic axis must span exactly one turn, count * step = " + shortest(turn) + unit +
                             " (got " + shortest(whole + 1) + " * " + shortest(a.step) + " = " +
                             shortest((whole + 1) * a.step) + "); with min = " + shortest(a.min) +
                             " and step = " + shortest(a.step) + " set max = " + shortest(a.min + turn - a.step));
  }

  if (mirror >= 0) {
    // The mirror maps x -> -x on every coordinate, and the runtime maps node i of
    // each other axis to node count-1-i: the grid must be symmetric under negation.
    const std::string why = "with a mirror axis (" + axis_path(mirror) +
                            ") every other axis must be symmetric under negation, so ";
    for (size_t i = 0; i < s.axes.size(); ++i) {
      const AxisSpec& a = s.axes[i];
      const std::string p = axis_path(i);
      if (a.kind == AxisKind::bounded && !approx_eq(a.min, -a.max, std::max(std::fabs(a.min), std::fabs(a.max))))
        r.fail(p + ".min", why + "min must equal -max (got min = " + shortest(a.min) + ", max = " + shortest(a.max) +
                               "); e.g. min = " + shortest(-a.max));
      if (a.kind == AxisKind::periodic) {
        const double turn = a.degrees ? 360.0 : 2 * M_PI;
        const double count = std::round((a.max - a.min) / a.step) + 1;
        const double v = 2 * a.min + (count - 1) * a.step;
        const double rem = v - turn * std::floor(v / turn);
        if (!approx_eq(rem, 0, turn) && !approx_eq(rem, turn, turn))
          r.fail(p + ".min", why + "node i must reflect onto node count-1-i: 2*min + (count-1)*step must be a multiple of " +
                                 shortest(turn) + " (got 2*" + shortest(a.min) + " + " + shortest(count - 1) + "*" +
                                 shortest(a.step) + " = " + shortest(v) + "); use min = step/2 = " + shortest(a.step / 2) +
                                 " and max = " + shortest(turn - a.step / 2));
      }
    }
  }

  // Node total, in double: an axis count may not even fit in 32 bits here.
  double total = 1;
  std::vector<std::string> factors;
  for (const AxisSpec& a : s.axes) {
    const double count = std::round((a.max - a.min) / a.step) + 1;
    total *= count;
    factors.push_back(shortest(count));
  }
  if (total > static_cast<double>(kMaxNodes))
    r.fail("axis", "the grid has " + node_figure(total) + " nodes (" + join(factors, " x ") +
                       "), more than the limit of 2^31 = 2147483648; use coarser steps or narrower velocity ranges");

  require_positive(r, "actions.torque", s.torque, "actions are -torque, 0, +torque");
  require_positive(r, "dynamics.dt", s.dt, "it is the hold time of one action [s]");
  if (s.substeps_min < 1)
    r.fail("dynamics.substeps_min", "must be at least 1 (got " + std::to_string(s.substeps_min) + ")");
  if (s.substeps_max > kMaxSubsteps)
    r.fail("dynamics.substeps_max", "must be at most " + std::to_string(kMaxSubsteps) + " (got " +
                                        std::to_string(s.substeps_max) + "); a smaller dt is cheaper");
  if (s.substeps_max < s.substeps_min)
    r.fail("dynamics.substeps_max", "must be at least substeps_min (got " + std::to_string(s.substeps_max) + " < " +
                                        std::to_string(s.substeps_min) + ")");
  require_positive(r, "dynamics.max_substep_angle", s.max_substep_angle,
                   "it is the angle [rad] the fastest joint may travel in one sub-step");
  const bool steps = s.value == ValueKind::steps;
  if (s.value != ValueKind::discounted && !steps)
    r.fail("solver.value", "unknown value representation; use \"discounted\" or \"steps\"");
  require_finite(r, "solver.gamma", s.gamma);
  if (steps) {
    if (s.gamma != 1)
      r.fail("solver.gamma", "must be 1 when solver.value = \"steps\" (got " + shortest(s.gamma) +
                                 "); steps mode counts holds undiscounted: remove gamma, or set gamma = 1.0");
    if (s.horizon < 1 || s.horizon > kMaxHorizon)
      r.fail("solver.horizon", "must be between 1 and " + std::to_string(kMaxHorizon) + " (got " +
                                   std::to_string(s.horizon) +
                                   "); a node that needs more holds than this counts as lost, like leaving the grid");
  } else {
    if (!(s.gamma > 0 && s.gamma < 1))
      r.fail("solver.gamma", "must lie strictly between 0 and 1 (got " + shortest(s.gamma) +
                                 "); value iteration converges only for a discount below 1");
    if (s.horizon != kDefaultHorizon)
      r.fail("solver.horizon", "is used only when solver.value = \"steps\" (got " + std::to_string(s.horizon) +
                                   "); remove it, or set value = \"steps\"");
  }
  require_positive(r, "solver.epsilon", s.epsilon, "value iteration stops when max |V_{k+1} - V_k| < epsilon");
  if (s.max_sweeps < 1) r.fail("solver.max_sweeps", "must be at least 1 (got " + std::to_string(s.max_sweeps) + ")");
  if (s.evaluation_sweeps > kMaxEvaluationSweeps)
    r.fail("solver.evaluation_sweeps", "must be between 0 and " + std::to_string(kMaxEvaluationSweeps) + " (got " +
                                           std::to_string(s.evaluation_sweeps) +
                                           "); each full sweep is followed by this many with the actions held");
  if (s.stochastic_rows != StochasticRows::automatic && s.samples_per_cell <= 1)
    r.fail("solver.stochastic_rows", std::string("is about samples_per_cell > 1 (got ") +
                                         quote(stochastic_rows_name(s.stochastic_rows)) +
                                         " with one sample per cell); remove it, or raise samples_per_cell");
  if (s.samples_per_cell < 1 || s.samples_per_cell > kMaxSamplesPerCell)
    r.fail("solver.samples_per_cell", "must be between 1 and " + std::to_string(kMaxSamplesPerCell) + " (got " +
                                          std::to_string(s.samples_per_cell) + ")");
  require_finite(r, "solver.admissible_delta", s.admissible_delta);
  if (!(s.admissible_delta >= 0))
    r.fail("solver.admissible_delta", "must be >= 0 (got " + shortest(s.admissible_delta) +
                                          "); actions whose Q is within this of the best are admissible");
  if (s.admissible_holds) {
    const double m = *s.admissible_holds;
    if (!std::isfinite(m) || m < 0 || m > kMaxAdmissibleHolds)
      r.fail("solver.admissible_holds", "must be between 0 and " + shortest(kMaxAdmissibleHolds) + " (got " +
                                            shortest(m) +
                                            "); actions at most this many holds slower than the best are admissible");
    if (s.admissible_delta != ProblemSpec{}.admissible_delta)
      r.fail("solver.admissible_holds", "is set together with admissible_delta = " + shortest(s.admissible_delta) +
                                            "; they are two ways of saying the same margin: keep one");
  }
  if (steps) {
    // Unused: the goal is worth 0 holds and leaving the grid -horizon.
    if (s.reward_goal != kDefaultRewardGoal)
      r.fail("rewards.goal", "is not used when solver.value = \"steps\" (got " + shortest(s.reward_goal) +
                                 "); the goal ends the count of holds and leaving the grid is worth -horizon: "
                                 "leave it at its default " + shortest(kDefaultRewardGoal));
    if (s.reward_out != kDefaultRewardOut)
      r.fail("rewards.out", "is not used when solver.value = \"steps\" (got " + shortest(s.reward_out) +
                                "); leaving the grid is worth -horizon (solver.horizon): leave it at its default " +
                                shortest(kDefaultRewardOut));
    return;
  }
  require_finite(r, "rewards.goal", s.reward_goal);
  require_finite(r, "rewards.out", s.reward_out);
  // The values (single precision) reach |reward| / (1 - gamma); past float's range a solve
  // would run to the end and then fail to write its infinite values.
  const double bound = kMaxValueMagnitude * (1.0 - s.gamma);
  char bound_text[32];
  std::snprintf(bound_text, sizeof bound_text, "%.3g", bound);
  for (const auto& [key, v] : {std::pair<const char*, double>{"rewards.goal", s.reward_goal}, {"rewards.out", s.reward_out}})
    if (std::isfinite(v) && std::fabs(v) > bound && s.gamma > 0 && s.gamma < 1)
      r.fail(key, "must be within +-" + std::string(bound_text) + " (got " + shortest(v) +
                      "): the values reach |reward| / (1 - gamma), which must stay under " +
                      shortest(kMaxValueMagnitude) + " in single precision");
  if (!(s.reward_goal > s.reward_out))
    r.fail("rewards.goal", "must be greater than rewards.out (got goal = " + shortest(s.reward_goal) +
                               ", out = " + shortest(s.reward_out) + "); reaching the goal must pay more than leaving the grid");
  check_robust(s, *plant, r);
}

// ---------------------------------------------------------------------------
// Parsing

std::string describe(const toml::node& n) {
  if (auto v = n.as_string()) return "string " + quote(v->get());
  if (auto v = n.as_integer()) return "integer " + std::to_string(v->get());
  if (auto v = n.as_floating_point()) return "float " + shortest(v->get());
  if (auto v = n.as_boolean()) return std::string("boolean ") + (v->get() ? "true" : "false");
  if (n.is_array()) return "an array";
  if (n.is_table()) return "a table";
  return "a date/time";
}

class Parser {
 public:
  explicit Parser(std::string origin) { r_.origin = std::move(origin); r_.pos = &pos_; pos_[""] = {1, 1}; }

  const Reporter& reporter() const { return r_; }

  // Rejects keys outside `known` and records where every key sits.
  void check_keys(const toml::table& t, const std::string& path, const std::vector<std::string>& known,
                  const char* what) {
    for (auto&& [k, v] : t) {
      const std::string key(k.str());
      const std::string p = path.empty() ? key : path + "." + key;
      pos_[p] = v.source().begin;
      if (std::find(known.begin(), known.end(), key) == known.end()) {
        pos_[p] = k.source().begin;
        r_.fail(p, std::string(v.is_table() ? "unknown table" : "unknown key") + "; " + suggest(key, known, what));
      }
    }
  }

  const toml::table* table(const toml::table& parent, const char* key, const std::string& path) {
    const toml::node* n = parent.get(key);
    if (!n) return nullptr;
    if (!n->is_table())
      r_.fail(path, "expected a table (got " + describe(*n) + "); write it as [" + path + "] followed by its keys");
    return n->as_table();
  }

  // Leaves `out` alone (the default) when the key is absent.
  void number(const toml::table& t, const char* key, const std::string& path, double& out) {
    const toml::node* n = t.get(key);
    if (!n) return;
    if (auto v = n->as_integer()) out = static_cast<double>(v->get());
    else if (auto f = n->as_floating_point()) out = f->get();
    else r_.fail(path, "expected a number (got " + describe(*n) + ")" + (n->is_string() ? "; remove the quotes" : ""));
  }

  void count(const toml::table& t, const char* key, const std::string& path, uint32_t& out) {
    const toml::node* n = t.get(key);
    if (!n) return;
    auto v = n->as_integer();
    if (!v) r_.fail(path, "expected a whole number (got " + describe(*n) + "); write it without a decimal point or quotes");
    if (v->get() < 0 || v->get() > std::numeric_limits<uint32_t>::max())
      r_.fail(path, "must be a non-negative 32-bit whole number (got " + std::to_string(v->get()) + ")");
    out = static_cast<uint32_t>(v->get());
  }

  std::string string(const toml::table& t, const char* key, const std::string& path, bool required,
                     const char* missing_hint) {
    const toml::node* n = t.get(key);
    if (!n) {
      if (required) r_.fail(path, std::string("missing; ") + missing_hint);
      return {};
    }
    auto v = n->as_string();
    if (!v) r_.fail(path, "expected a string (got " + describe(*n) + "); put it in double quotes");
    return v->get();
  }

  // Parameters of a [plant_params] or [goal] table, in the plant's declared order.
  NamedValues named(const toml::table* t, const std::string& table, const std::vector<ParamInfo>& declared,
                    const std::string& plant) {
    NamedValues out;
    for (const ParamInfo& p : declared) out.emplace_back(p.name, p.default_value);
    if (!t) return out;
    const std::vector<std::string> known = names_of(declared);
    for (auto&& [k, v] : *t) {
      const std::string key(k.str());
      const std::string p = table + "." + key;
      pos_[p] = k.source().begin;
      if (std::find(known.begin(), known.end(), key) == known.end())
        r_.fail(p, unknown_param(plant, table, key, known));
      pos_[p] = v.source().begin;
    }
    for (auto& [name, value] : out) number(*t, name.c_str(), table + "." + name, value);
    return out;
  }

  // decl: the plant's declaration of this axis (null when the axis count fits no
  // layout of the plant; check_spec reports that).
  AxisSpec axis(const toml::table& t, const std::string& path, const AxisInfo* decl) {
    check_keys(t, path, {"name", "kind", "unit", "bounds", "min", "max", "step"}, "axis keys");
    AxisSpec a;
    a.name = string(t, "name", path + ".name", true, "give each axis a name, e.g. name = \"theta1\"");
    const std::string kind = string(t, "kind", path + ".kind", true, "kind = \"mirror\", \"periodic\" or \"bounded\"");
    if (kind == "mirror") a.kind = AxisKind::mirror;
    else if (kind == "periodic") a.kind = AxisKind::periodic;
    else if (kind == "bounded") a.kind = AxisKind::bounded;
    else r_.fail(path + ".kind", "unknown kind (got " + quote(kind) + "); " +
                                     suggest(kind, {"mirror", "periodic", "bounded"}, "kinds"));
    if (decl && !decl->angular()) {  // a linear axis: in the plant's own unit
      a.degrees = false;
      if (t.get("unit")) {
        const std::string unit = string(t, "unit", path + ".unit", false, "");
        if (unit != decl->unit)
          r_.fail(path + ".unit", "axis '" + decl->name + "' of this plant is in " + quote(decl->unit) + " (got " +
                                      quote(unit) + "); write unit = " + quote(decl->unit) + " or leave unit out");
      }
    } else if (t.get("unit")) {  // optional: degrees by default
      const std::string unit = string(t, "unit", path + ".unit", false, "");
      if (unit == "deg") a.degrees = true;
      else if (unit == "rad") a.degrees = false;
      else r_.fail(path + ".unit", "unknown unit (got " + quote(unit) +
                                       "); use \"deg\" (degrees, deg/s for velocities) or \"rad\" (rad, rad/s)");
    }
    if (t.get("bounds")) {  // optional: exit by default
      const std::string b = string(t, "bounds", path + ".bounds", false, "");
      if (b == "saturate") a.saturate = true;
      else if (b != "exit")
        r_.fail(path + ".bounds", "unknown bounds (got " + quote(b) + "); " + suggest(b, {"exit", "saturate"}, "bounds") +
                                      " (exit: leaving the range ends the hold; saturate: the state is clipped to it)");
    }
    for (const char* k : {"min", "max", "step"})
      if (!t.get(k)) r_.fail(path + "." + k, "missing; every axis needs min, max and step");
    number(t, "min", path + ".min", a.min);
    number(t, "max", path + ".max", a.max);
    number(t, "step", path + ".step", a.step);
    return a;
  }

  ProblemSpec spec(const toml::table& root) {
    check_keys(root, "",
               {"name", "plant", "plant_params", "goal", "axis", "actions", "dynamics", "solver", "rewards", "robust",
                "care"},
               "top-level keys and tables");
    ProblemSpec s;
    s.name = string(root, "name", "name", true, "add name = \"...\" at the top of the file, before any [table]");
    s.plant = string(root, "plant", "plant", true,
                     ("add plant = \"...\" at the top of the file; known plants: " + join(plant_names())).c_str());
    // The plant decides which parameter keys exist: check it before reading them.
    const PlantInfo* plant = find_plant(s.plant);
    if (!plant) r_.fail("plant", unknown_plant(s.plant));
    s.plant_params = named(table(root, "plant_params", "plant_params"), "plant_params", plant->params, plant->name);
    s.goal_params = named(table(root, "goal", "goal"), "goal", plant->goal_params, plant->name);

    const toml::node* axes = root.get("axis");
    if (!axes) r_.fail("axis", "missing; add one [[axis]] table per state dimension");
    const toml::array* arr = axes->as_array();
    if (!arr) r_.fail("axis", "expected an array of tables (got " + describe(*axes) + "); write each axis as [[axis]]");
    const PlantVariant* variant = plant->variant(arr->size());
    for (size_t i = 0; i < arr->size(); ++i) {
      const toml::node& n = *arr->get(i);
      const std::string p = axis_path(i);
      pos_[p] = n.source().begin;
      if (!n.is_table()) r_.fail(p, "expected a table (got " + describe(n) + "); write each axis as [[axis]]");
      s.axes.push_back(axis(*n.as_table(), p, variant ? &variant->axes[i] : nullptr));
    }

    if (const toml::table* t = table(root, "actions", "actions")) {
      check_keys(*t, "actions", {"torque"}, "keys");
      number(*t, "torque", "actions.torque", s.torque);
    }
    if (const toml::table* t = table(root, "dynamics", "dynamics")) {
      check_keys(*t, "dynamics", {"dt", "substeps_min", "substeps_max", "max_substep_angle", "integrator"}, "keys");
      number(*t, "dt", "dynamics.dt", s.dt);
      count(*t, "substeps_min", "dynamics.substeps_min", s.substeps_min);
      count(*t, "substeps_max", "dynamics.substeps_max", s.substeps_max);
      number(*t, "max_substep_angle", "dynamics.max_substep_angle", s.max_substep_angle);
      if (t->get("integrator")) {
        const std::string v = string(*t, "integrator", "dynamics.integrator", false, "");
        if (v == "rk4") s.integrator = Integrator::rk4;
        else if (v == "rk8") s.integrator = Integrator::rk8;
        else r_.fail("dynamics.integrator", "unknown integrator (got " + quote(v) + "); " +
                                                suggest(v, {"rk4", "rk8"}, "integrators") +
                                                " (\"rk4\": classical RK4, \"rk8\": Cooper-Verner 8th order)");
      }
    }
    if (const toml::table* t = table(root, "solver", "solver")) {
      check_keys(*t, "solver",
                 {"value", "horizon", "gamma", "epsilon", "max_sweeps", "evaluation_sweeps", "sweep_order",
                  "samples_per_cell", "stochastic_rows", "admissible_delta", "admissible_holds"},
                 "keys");
      if (t->get("value")) {
        const std::string v = string(*t, "value", "solver.value", false, "");
        if (v == "discounted") s.value = ValueKind::discounted;
        else if (v == "steps") s.value = ValueKind::steps;
        else r_.fail("solver.value", "unknown value representation (got " + quote(v) + "); " +
                                         suggest(v, {"discounted", "steps"}, "representations") +
                                         " (\"discounted\": reward * gamma^holds, \"steps\": -holds to the goal)");
      }
      if (s.value == ValueKind::steps) {
        s.gamma = 1.0;  // undiscounted unless the file says otherwise (validation refuses anything but 1)
      } else if (t->get("horizon")) {
        r_.fail("solver.horizon", "is used only when solver.value = \"steps\"; remove it, or add value = \"steps\"");
      }
      count(*t, "horizon", "solver.horizon", s.horizon);
      number(*t, "gamma", "solver.gamma", s.gamma);
      number(*t, "epsilon", "solver.epsilon", s.epsilon);
      count(*t, "max_sweeps", "solver.max_sweeps", s.max_sweeps);
      count(*t, "evaluation_sweeps", "solver.evaluation_sweeps", s.evaluation_sweeps);
      if (t->get("sweep_order")) {
        const std::string v = string(*t, "sweep_order", "solver.sweep_order", false, "");
        if (v == "jacobi") s.sweep_order = SweepOrder::jacobi;
        else if (v == "slabs") s.sweep_order = SweepOrder::slabs;
        else r_.fail("solver.sweep_order", "unknown sweep order (got " + quote(v) + "); " +
                                               suggest(v, {"jacobi", "slabs"}, "sweep orders") +
                                               " (\"jacobi\": from the last sweep's values, \"slabs\": Gauss-Seidel "
                                               "over the first axis's slabs)");
      }
      count(*t, "samples_per_cell", "solver.samples_per_cell", s.samples_per_cell);
      if (t->get("stochastic_rows")) {
        const std::string v = string(*t, "stochastic_rows", "solver.stochastic_rows", false, "");
        if (v == "automatic") s.stochastic_rows = StochasticRows::automatic;
        else if (v == "merged") s.stochastic_rows = StochasticRows::merged;
        else if (v == "samples") s.stochastic_rows = StochasticRows::samples;
        else r_.fail("solver.stochastic_rows", "unknown layout (got " + quote(v) + "); " +
                                                   suggest(v, {"automatic", "merged", "samples"}, "layouts") +
                                                   " (\"merged\": one row of distinct corners, \"samples\": each "
                                                   "sample's successor, \"automatic\": samples for K <= 16)");
      }
      number(*t, "admissible_delta", "solver.admissible_delta", s.admissible_delta);
      if (t->get("admissible_holds")) {
        if (t->get("admissible_delta"))
          r_.fail("solver.admissible_holds", "is given together with admissible_delta; they are two ways of saying "
                                             "the same margin (Q-value or holds): keep one");
        double m = 0;
        number(*t, "admissible_holds", "solver.admissible_holds", m);
        s.admissible_holds = m;
      }
    }
    if (const toml::table* t = table(root, "rewards", "rewards")) {
      check_keys(*t, "rewards", {"goal", "out"}, "keys");
      if (s.value == ValueKind::steps)
        for (const char* k : {"goal", "out"})
          if (t->get(k))
            r_.fail(std::string("rewards.") + k,
                    "is not used when solver.value = \"steps\" (values are -holds to the goal; leaving the grid "
                    "is worth -horizon); remove it, or set the cost of failure with solver.horizon");
      number(*t, "goal", "rewards.goal", s.reward_goal);
      number(*t, "out", "rewards.out", s.reward_out);
    }
    if (const toml::table* t = table(root, "robust", "robust")) {
      check_keys(*t, "robust", {"sets", "backup", "delay", "params"}, "keys");
      count(*t, "sets", "robust.sets", s.robust.sets);
      if (t->get("backup")) {
        const std::string b = string(*t, "backup", "robust.backup", false, "");
        if (b == "mean") s.robust.backup = RobustBackup::mean;
        else if (b == "worst") s.robust.backup = RobustBackup::worst;
        else r_.fail("robust.backup", "unknown backup (got " + quote(b) + "); " + suggest(b, {"mean", "worst"}, "backups") +
                                          " (\"mean\": expected time over the sets, \"worst\": the slowest set)");
      }
      number(*t, "delay", "robust.delay", s.robust.delay);
      if (const toml::table* pt = table(*t, "params", "robust.params")) {
        const std::vector<std::string> known = names_of(plant->params);
        for (auto&& [k, v] : *pt) {
          const std::string key(k.str());
          const std::string path = "robust.params." + key;
          pos_[path] = k.source().begin;
          if (std::find(known.begin(), known.end(), key) == known.end())
            r_.fail(path, unknown_param(plant->name, "robust.params", key, known));
          pos_[path] = v.source().begin;
          const toml::array* a = v.as_array();
          double lo = 0, hi = 0;
          auto num = [&](const toml::node* n, double& out) {
            if (auto i = n ? n->as_integer() : nullptr) out = static_cast<double>(i->get());
            else if (auto f = n ? n->as_floating_point() : nullptr) out = f->get();
            else return false;
            return true;
          };
          if (!a || a->size() != 2 || !num(a->get(0), lo) || !num(a->get(1), hi))
            r_.fail(path, "expected [low, high], two numbers in the parameter's unit (got " + describe(v) + ")");
          s.robust.params.push_back(ParamRange{key, lo, hi});
        }
        // Declared order: the text, the hash and the parameter sets do not depend on the file's order.
        std::vector<ParamRange> ordered;
        for (const std::string& name : known)
          for (const ParamRange& r : s.robust.params)
            if (r.name == name) ordered.push_back(r);
        s.robust.params = std::move(ordered);
      }
    }
    if (const toml::table* t = table(root, "care", "care")) {
      check_keys(*t, "care", {"trials", "rates", "dilation", "shell_holds"}, "keys");
      count(*t, "trials", "care.trials", s.care.trials);
      if (s.care.trials == 0 && t->get("trials"))
        r_.fail("care.trials", "must be at least 1 (remove the [care] section to keep the policy on every node)");
      count(*t, "dilation", "care.dilation", s.care.dilation);
      if (t->get("shell_holds")) {
        double m = 0;
        number(*t, "shell_holds", "care.shell_holds", m);
        s.care.shell_holds = m;
      }
      if (const toml::node* n = t->get("rates")) {
        const toml::array* a = n->as_array();
        if (!a || a->empty())
          r_.fail("care.rates", "expected a list of rates in Hz, e.g. [5, 50] (got " + describe(*n) + ")");
        for (const toml::node& e : *a) {
          if (auto i = e.as_integer()) s.care.rates.push_back(static_cast<double>(i->get()));
          else if (auto f = e.as_floating_point()) s.care.rates.push_back(f->get());
          else r_.fail("care.rates", "expected numbers in Hz (got " + describe(e) + ")");
        }
      }
    }
    return s;
  }

 private:
  Positions pos_;
  Reporter r_;
};

// ---------------------------------------------------------------------------
// Presets

AxisSpec deg_axis(const char* name, AxisKind kind, double min, double max, double step) {
  AxisSpec a;
  a.name = name;
  a.kind = kind;
  a.degrees = true;
  a.min = min;
  a.max = max;
  a.step = step;
  return a;
}

// A linear (non-angle) bounded axis, in the plant's own unit (m, m/s).
AxisSpec linear_axis(const char* name, double min, double max, double step) {
  AxisSpec a = deg_axis(name, AxisKind::bounded, min, max, step);
  a.degrees = false;
  return a;
}

ProblemSpec make_preset(std::string_view name) {
  ProblemSpec s;
  s.name = std::string(name);
  // The struct's defaults already are the seed report's: torque 5, dt 0.2, gamma 0.9,
  // epsilon 0.001, rewards +-1000; max_sweeps 1000 is tern's own cap (the seed report's code stopped after 100).
  if (name == "pendulum") {
    s.plant = "pendulum";
    s.axes = {deg_axis("theta", AxisKind::mirror, 5, 175, 10),
              deg_axis("theta_dot", AxisKind::bounded, -355, 355, 10)};
    s.goal_params = {{"angle_tolerance", 5.0}, {"velocity_tolerance", 5.0}};
    // 16 samples per cell: the goal box (5 deg, 5 deg/s) is smaller than a cell; both
    // K = 1 and 16 reach 400/400 at 5 and 50 Hz, but K = 16 stays near upright far more
    // often (reach and hold at 5 Hz: 136/400 against 1/400). The solve is well under 0.1 s.
    s.samples_per_cell = 16;
    // Chosen by time to goal (tools/tradeoff.py, docs/COMPRESSION.md): the smallest blocks
    // table (211 B) whose median and p90 stay within 5% of packed2's at 5 and 50 Hz;
    // delta 20 (156 B) was 6% slower at 50 Hz.
    s.admissible_delta = 10.0;
  } else if (name == "pendulum-4d") {  // seed report Table 1; x2 and x4 are passive
    s.plant = "pendulum";
    s.axes = {deg_axis("theta", AxisKind::mirror, 5, 175, 10), deg_axis("x2", AxisKind::periodic, 5, 355, 10),
              deg_axis("theta_dot", AxisKind::bounded, -355, 355, 10),
              deg_axis("x4", AxisKind::bounded, -355, 355, 10)};
    s.goal_params = {{"angle_tolerance", 5.0}, {"velocity_tolerance", 5.0}};
  } else if (name == "acrobot") {  // seed report Table 2
    s.plant = "acrobot";
    s.axes = {deg_axis("theta1", AxisKind::mirror, 5, 175, 10), deg_axis("theta2", AxisKind::periodic, 5, 355, 10),
              deg_axis("theta1_dot", AxisKind::bounded, -715, 715, 10),
              deg_axis("theta2_dot", AxisKind::bounded, -1615, 1615, 10)};
    s.goal_params = {{"height", 2.0}, {"velocity_tolerance", 10.0}};
    // Compressed tables hold the policy where its closed loop goes from the start box
    // (the seed report's protocol) at 5 and 50 Hz: the nodes looked up keep the policy's
    // own actions (ties aside), the cells around them actions at most one hold slower,
    // and the rest of the grid any action. Blocks fit in 135 KB with times to goal within
    // 5% of packed2's (docs/COMPRESSION.md, "The care region"); without a care region,
    // admissible_delta = 100 gave 144 KB but 63% slower at 5 Hz.
    s.admissible_holds = 0.0;
    s.care.trials = 4096;
    s.care.rates = {5.0, 50.0};
    s.care.dilation = 1;
    s.care.shell_holds = 1.0;
    // Modified policy iteration: 21 full sweeps + 80 held instead of 90 full, sweeps
    // 28 s instead of 44 s; 350 of 30.2 M actions differ from value iteration's, all
    // near-ties (docs/SOLVER.md).
    s.evaluation_sweeps = 4;
  } else if (name == "acrobot-small") {  // 20 deg grid, 16x fewer nodes, stochastic backups
    s.plant = "acrobot";
    s.axes = {deg_axis("theta1", AxisKind::mirror, 10, 170, 20), deg_axis("theta2", AxisKind::periodic, 10, 350, 20),
              deg_axis("theta1_dot", AxisKind::bounded, -710, 710, 20),
              deg_axis("theta2_dot", AxisKind::bounded, -1610, 1610, 20)};
    s.goal_params = {{"height", 2.0}, {"velocity_tolerance", 10.0}};
    // The smallest grid of the study (tools/study.py, README) that keeps 400/400 at 5 and
    // 50 Hz under noise, delay, pulses and model error. K = 16 scores the same as K = 1
    // there; its smoother policy is the one the compression study measured.
    s.samples_per_cell = 16;
    // Chosen by time to goal (tools/tradeoff.py, docs/COMPRESSION.md): the smallest blocks
    // table measured (64,379 B) whose median and p90 stay within 5% of packed2's at 5 and
    // 50 Hz; delta 10 (32,083 B) was 9% / 23% slower at 5 Hz.
    s.admissible_holds = 0.1;
    s.evaluation_sweeps = 4;  // as the acrobot preset (docs/SOLVER.md)
  } else if (name == "acrobot-robust") {
    // acrobot-small's grid planned for a model known to +-10%: every mass, length and
    // centre of mass ranges over +-10% of the nominal, 16 parameter sets (the nominal
    // one and 15 of a Latin hypercube), backups averaged over them, one sample per cell
    // (K = 16 with parameter sets blurred the pendulum's policy near the goal and lost
    // it at 50 Hz: README, "Robustness to model error").
    s = make_preset("acrobot-small");
    s.name = std::string(name);
    s.samples_per_cell = 1;
    s.robust.sets = 16;
    s.robust.backup = RobustBackup::mean;
    s.robust.params = {{"m1", 0.9, 1.1}, {"l1", 0.9, 1.1}, {"lc1", 0.45, 0.55},
                       {"m2", 0.9, 1.1}, {"l2", 1.8, 2.2}, {"lc2", 0.9, 1.1}};
  } else if (name == "acrobot-robust-report") {
    // The report grid (acrobot's, care region included) planned for a model known to
    // +-15%: 16 parameter sets over every mass, length and centre of mass, backups
    // averaged. On that grid, unlike acrobot-small's, averaging pays: +-10% at 50 Hz
    // 398/400 against the nominal policy's 386/400 (README, "Robustness to model
    // error"); planned for +-10% it gave 395/400. 10.9 GB and about 8 minutes to solve.
    s = make_preset("acrobot");
    s.name = std::string(name);
    s.robust.sets = 16;
    s.robust.backup = RobustBackup::mean;
    s.robust.params = {{"m1", 0.85, 1.15}, {"l1", 0.85, 1.15}, {"lc1", 0.425, 0.575},
                       {"m2", 0.85, 1.15}, {"l2", 1.7, 2.3},   {"lc2", 0.85, 1.15}};
  } else if (name == "cartpole") {
    // Cart-pole swing-up, the classic benchmark's numbers (Barto, Sutton & Anderson 1983:
    // cart 1 kg, pole 0.1 kg, half-length 0.5 m, g 9.8, +-10 N, track +-2.4 m; the
    // plant's defaults, tern/plants/cartpole.hpp). Goal 12 deg, 60 deg/s, 0.5 m/s.
    // From the study (README, "Cart-pole and Furuta pendulum"): a 0.05 s hold (gamma 0.975, the seed report's
    // discount per second) and 7.5 deg of theta reach 400/400 at 20 and 200 Hz, median
    // about 1.55 s; velocity ranges from the fastest simulated swing-ups.
    s.plant = "cartpole";
    s.axes = {linear_axis("x", -2.4, 2.4, 0.3), deg_axis("theta", AxisKind::mirror, 3.75, 176.25, 7.5),
              linear_axis("x_dot", -3.5, 3.5, 0.25), deg_axis("theta_dot", AxisKind::bounded, -450, 450, 25)};
    s.torque = 10.0;  // the force [N]
    s.dt = 0.05;
    s.gamma = 0.975;
  } else if (name == "furuta") {
    // Rotary (Furuta) pendulum, Quanser QUBE-Servo 2 parameters as recalled from its
    // user manual and courseware (tern/plants/furuta.hpp: arm 0.095 kg, 0.085 m;
    // pendulum 0.024 kg, 0.129 m; motor 8.4 ohm, 0.042 N m/A, 0.042 V s/rad), +-10 V.
    // Goal 5 deg, 50 deg/s, arm 180 deg/s. The arm angle enters neither the dynamics
    // nor the goal: one node. From the study (README): a 0.02 s hold (gamma 0.95)
    // reaches 400/400 at 50 and 500 Hz, median about 0.5 s.
    s.plant = "furuta";
    s.axes = {deg_axis("alpha", AxisKind::periodic, 0, 0, 360), deg_axis("theta", AxisKind::mirror, 2.5, 177.5, 5),
              deg_axis("alpha_dot", AxisKind::bounded, -1200, 1200, 50),
              deg_axis("theta_dot", AxisKind::bounded, -1300, 1300, 25)};
    s.torque = 10.0;  // the motor voltage [V]
    s.dt = 0.02;
    s.gamma = 0.95;
  } else {
    throw SpecError("unknown preset '" + std::string(name) + "'; " + suggest(name, preset_names(), "presets"));
  }
  fill_defaults(s);
  return s;
}

// One "key = value    # comment" line, comments aligned as in the documented layout.
void line(std::string& out, const std::string& text, const char* comment = nullptr) {
  out += text;
  if (comment) {
    out += std::string(text.size() < 29 ? 29 - text.size() : 2, ' ');
    out += "# ";
    out += comment;
  }
  out += '\n';
}

void named_lines(std::string& out, const NamedValues& values, const std::vector<ParamInfo>* declared) {
  // Declared order first, so that the text (and hash) does not depend on the order a
  // spec built in code listed its parameters in.
  std::vector<bool> done(values.size(), false);
  if (declared)
    for (const ParamInfo& p : *declared)
      for (size_t i = 0; i < values.size(); ++i)
        if (!done[i] && values[i].first == p.name) {
          if (!p.optional || values[i].second != p.default_value)
            line(out, values[i].first + " = " + toml_float(values[i].second));
          done[i] = true;
          break;
        }
  for (size_t i = 0; i < values.size(); ++i)
    if (!done[i]) line(out, values[i].first + " = " + toml_float(values[i].second));
}

}  // namespace

// ---------------------------------------------------------------------------
// Public API

uint32_t AxisSpec::count() const {
  const double span = (max - min) / step;
  if (!(span > -0.5)) return 0;  // NaN, or max below min
  if (span >= static_cast<double>(std::numeric_limits<uint32_t>::max()) - 1) return std::numeric_limits<uint32_t>::max();
  return static_cast<uint32_t>(std::llround(span) + 1);
}


double ProblemSpec::param(std::string_view key) const {
  for (const auto& [k, v] : plant_params)
    if (k == key) return v;
  if (const PlantInfo* info = find_plant(plant))  // an optional parameter left out takes its default
    for (const ParamInfo& p : info->params)
      if (p.optional && p.name == key) return p.default_value;
  throw SpecError("spec '" + name + "' has no plant parameter '" + std::string(key) + "' (plant '" + plant + "')");
}

double ProblemSpec::goal_param(std::string_view key) const {
  for (const auto& [k, v] : goal_params)
    if (k == key) return v;
  throw SpecError("spec '" + name + "' has no goal parameter '" + std::string(key) + "' (plant '" + plant + "')");
}

bool ProblemSpec::has_goal_param(std::string_view key) const {
  for (const auto& kv : goal_params)
    if (kv.first == key) return true;
  return false;
}

void fill_defaults(ProblemSpec& spec) {
  const PlantInfo* plant = find_plant(spec.plant);
  if (!plant) return;
  auto fill = [](NamedValues& values, const std::vector<ParamInfo>& declared) {
    NamedValues out;
    for (const ParamInfo& p : declared) {
      double v = p.default_value;
      for (const auto& kv : values)
        if (kv.first == p.name) v = kv.second;
      out.emplace_back(p.name, v);
    }
    for (const auto& kv : values)  // unknown names stay, for validate() to report
      if (std::none_of(declared.begin(), declared.end(), [&](const ParamInfo& p) { return p.name == kv.first; }))
        out.push_back(kv);
    values = std::move(out);
  };
  fill(spec.plant_params, plant->params);
  fill(spec.goal_params, plant->goal_params);
}

const char* value_kind_name(ValueKind k) { return k == ValueKind::steps ? "steps" : "discounted"; }
const char* robust_backup_name(RobustBackup b) { return b == RobustBackup::worst ? "worst" : "mean"; }
const char* integrator_name(Integrator i) { return i == Integrator::rk8 ? "rk8" : "rk4"; }
const char* sweep_order_name(SweepOrder o) { return o == SweepOrder::slabs ? "slabs" : "jacobi"; }
uint32_t integrator_stages(Integrator i) { return i == Integrator::rk8 ? 11 : 4; }

const char* stochastic_rows_name(StochasticRows r) {
  return r == StochasticRows::merged ? "merged" : r == StochasticRows::samples ? "samples" : "automatic";
}

bool per_sample_rows(const ProblemSpec& spec) {
  if (spec.samples_per_cell <= 1) return false;
  if (spec.stochastic_rows == StochasticRows::automatic) return spec.samples_per_cell <= kMaxSamplesPerRow;
  return spec.stochastic_rows == StochasticRows::samples;
}

void validate(const ProblemSpec& spec) { check_spec(spec, Reporter{"<spec>", nullptr}); }

ProblemSpec parse_spec(std::string_view toml_text, std::string_view origin) {
  toml::table root;
  try {
    root = toml::parse(toml_text, std::string(origin));
  } catch (const toml::parse_error& e) {
    const toml::source_position& b = e.source().begin;
    throw SpecError(std::string(origin) + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                    ": TOML syntax error: " + std::string(e.description()));
  }
  Parser p{std::string(origin)};
  ProblemSpec s = p.spec(root);
  check_spec(s, p.reporter());
  return s;
}

ProblemSpec load_spec_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot read " + path + ": " + std::strerror(errno));
  std::string text;
  char buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  const int err = errno;  // e.g. EISDIR for a directory
  std::fclose(f);
  if (failed) throw std::runtime_error("cannot read " + path + ": " + std::strerror(err));
  return parse_spec(text, path);
}

ProblemSpec default_spec(const std::string& plant_name, size_t dims) {
  const PlantInfo* plant = find_plant(plant_name);
  if (!plant) throw SpecError("unknown plant '" + plant_name + "'; " + suggest(plant_name, plant_names(), "plants"));
  const PlantVariant* v = plant->variant(dims);
  if (!v) throw SpecError("plant '" + plant_name + "' takes " + plant->dims_text() + " axes (got " + std::to_string(dims) + ")");
  ProblemSpec s;
  s.name = plant_name;
  s.plant = plant_name;
  for (const AxisInfo& d : v->axes) {
    AxisSpec a;
    a.name = d.name;
    a.degrees = d.angular();
    a.min = d.min, a.max = d.max, a.step = d.step;
    if (d.type == plants::AxisType::bounded) {
      a.kind = AxisKind::bounded;
    } else {
      // A full turn is periodic; half a turn (the plant symmetric) is the mirror fold.
      const double turn = a.degrees ? 360.0 : 2 * M_PI;
      a.kind = approx_eq(d.max - d.min + d.step, turn, turn) ? AxisKind::periodic : AxisKind::mirror;
    }
    s.axes.push_back(a);
  }
  s.torque = plant->action_default;
  s.dt = plant->hold_default;
  fill_defaults(s);
  validate(s);
  return s;
}

std::vector<std::string> preset_names() {
  return {"pendulum",       "pendulum-4d",           "acrobot",  "acrobot-small",
          "acrobot-robust", "acrobot-robust-report", "cartpole", "furuta"};
}

ProblemSpec preset(std::string_view name) {
  ProblemSpec s = make_preset(name);
  validate(s);
  return s;
}

std::string to_toml(const ProblemSpec& s) {
  const PlantInfo* plant = find_plant(s.plant);
  std::string out;
  line(out, "# tern problem spec");
  line(out, "name = " + quote(s.name));
  line(out, "plant = " + quote(s.plant), "a registered plant");
  out += '\n';
  line(out, "[plant_params]", "optional; every key must be a parameter of the plant; missing ones take defaults");
  named_lines(out, s.plant_params, plant ? &plant->params : nullptr);
  out += '\n';
  line(out, "[goal]", "optional; keys = the plant's goal_params; missing ones take defaults");
  named_lines(out, s.goal_params, plant ? &plant->goal_params : nullptr);
  for (const AxisSpec& a : s.axes) {
    out += '\n';
    line(out, "[[axis]]", "one per state dimension, in the plant's state order, 1 to 4 of them");
    line(out, "name = " + quote(a.name));
    line(out, std::string("kind = \"") + axis_kind_name(a.kind) + "\"", "mirror | periodic | bounded");
    const PlantVariant* variant = plant ? plant->variant(s.axes.size()) : nullptr;
    const AxisInfo* decl = variant ? &variant->axes[static_cast<size_t>(&a - s.axes.data())] : nullptr;
    if (decl && !decl->angular())
      line(out, "unit = " + quote(decl->unit), "the plant's unit for this axis");
    else
      line(out, std::string("unit = \"") + (a.degrees ? "deg" : "rad") + "\"", "deg (deg or deg/s) | rad ; default deg");
    if (a.saturate) line(out, "bounds = \"saturate\"", "exit | saturate ; default exit");
    line(out, "min = " + toml_float(a.min));
    line(out, "max = " + toml_float(a.max));
    line(out, "step = " + toml_float(a.step));
  }
  out += '\n';
  line(out, "[actions]");
  const std::string action_comment =
      plant ? "actions are -torque, 0, +torque: the " + plant->action_name + " [" + plant->action_unit + "]"
            : std::string("actions are -torque, 0, +torque");
  line(out, "torque = " + toml_float(s.torque),
       plant && plant->action_name == "torque" && plant->action_unit == "N m" ? "actions are -torque, 0, +torque [N m]"
                                                                             : action_comment.c_str());
  out += '\n';
  line(out, "[dynamics]");
  line(out, "dt = " + toml_float(s.dt), "hold time [s]");
  line(out, "substeps_min = " + std::to_string(s.substeps_min));
  line(out, "substeps_max = " + std::to_string(s.substeps_max));
  line(out, "max_substep_angle = " + toml_float(s.max_substep_angle), "[rad]");
  if (s.integrator != Integrator::rk4)  // only when set: every spec without it keeps its text and hash
    line(out, std::string("integrator = ") + quote(integrator_name(s.integrator)),
         "rk4 | rk8 (Cooper-Verner, sub-steps sized by speed and acceleration)");
  out += '\n';
  line(out, "[solver]");
  const bool steps = s.value == ValueKind::steps;
  if (steps) {  // only then: every discounted spec keeps its text and hash
    line(out, std::string("value = ") + quote(value_kind_name(s.value)), "discounted | steps (V = -holds to the goal)");
    line(out, "horizon = " + std::to_string(s.horizon), "[holds] more than this counts as leaving the grid");
  }
  line(out, "gamma = " + toml_float(s.gamma));
  line(out, "epsilon = " + toml_float(s.epsilon));
  line(out, "max_sweeps = " + std::to_string(s.max_sweeps));
  if (s.evaluation_sweeps > 0)  // only when set: every spec without it keeps its text and hash
    line(out, "evaluation_sweeps = " + std::to_string(s.evaluation_sweeps),
         "after each full sweep, this many with the best actions held");
  if (s.sweep_order != SweepOrder::jacobi)  // only when set: every spec without it keeps its text and hash
    line(out, std::string("sweep_order = ") + quote(sweep_order_name(s.sweep_order)),
         "jacobi | slabs (Gauss-Seidel over the first axis, fewer sweeps)");
  line(out, "samples_per_cell = " + std::to_string(s.samples_per_cell));
  if (s.stochastic_rows != StochasticRows::automatic)  // only when set: every spec without it keeps its text and hash
    line(out, std::string("stochastic_rows = ") + quote(stochastic_rows_name(s.stochastic_rows)),
         "merged (distinct corners, 4 B each) | samples (each sample's successor, 12 B)");
  if (s.admissible_holds)  // only when set: every spec without it keeps its text and hash
    line(out, "admissible_holds = " + toml_float(*s.admissible_holds),
         "[holds] at most this much slower than the best: admissible");
  else
    line(out, "admissible_delta = " + toml_float(s.admissible_delta),
         steps ? "[holds] Q within this of the best: admissible" : "Q within this of the best: admissible");
  if (!steps) {  // no rewards in steps mode: the goal is worth 0 holds, leaving the grid -horizon
    out += '\n';
    line(out, "[rewards]");
    line(out, "goal = " + toml_float(s.reward_goal));
    line(out, "out = " + toml_float(s.reward_out));
  }
  if (!s.robust.empty()) {  // only then: every nominal spec keeps its text and hash
    out += '\n';
    line(out, "[robust]", "model uncertainty the solve plans for");
    line(out, "sets = " + std::to_string(s.robust.sets), "parameter sets per backup: set 0 nominal, then a Latin hypercube");
    line(out, std::string("backup = ") + quote(robust_backup_name(s.robust.backup)), "mean | worst over the sets");
    line(out, "delay = " + toml_float(s.robust.delay), "[s] actuation delay the controller predicts over");
    if (!s.robust.params.empty()) {
      line(out, "[robust.params]", "[low, high] in the parameter's unit");
      for (const ParamRange& r : s.robust.params)
        line(out, r.name + " = [" + toml_float(r.lo) + ", " + toml_float(r.hi) + "]");
    }
  }
  if (!s.care.empty()) {  // only when set: every spec without it keeps its text and hash
    out += '\n';
    line(out, "[care]", "compressed tables hold the policy only where the closed loop goes");
    line(out, "trials = " + std::to_string(s.care.trials), "closed-loop runs per rate from the plant's start box");
    std::string rates;
    for (const double hz : s.care.rates) rates += (rates.empty() ? "" : ", ") + toml_float(hz);
    line(out, "rates = [" + rates + "]", "[Hz] control rates of the runs");
    line(out, "dilation = " + std::to_string(s.care.dilation), "[cells] kept around every node a run looked up");
    if (s.care.shell_holds)
      line(out, "shell_holds = " + toml_float(*s.care.shell_holds), "[holds] the margin on those cells");
  }
  return out;
}

std::vector<NamedValues> robust_param_sets(const ProblemSpec& spec) {
  ProblemSpec filled = spec;  // optional parameters left out appear with their defaults
  fill_defaults(filled);
  std::vector<NamedValues> sets(std::max<uint32_t>(1, spec.robust.sets), filled.plant_params);
  const uint32_t m = static_cast<uint32_t>(sets.size()) - 1;  // sets beyond the nominal one
  for (size_t j = 0; j < spec.robust.params.size() && m > 0; ++j) {
    // A Latin hypercube: parameter j takes each of m evenly spaced levels from lo to hi
    // (both ends included) once, in an order shuffled by a fixed generator per parameter,
    // so no two parameters move together and every set is reproducible.
    std::vector<uint32_t> level(m);
    for (uint32_t k = 0; k < m; ++k) level[k] = k;
    uint64_t state = 0x9E3779B97F4A7C15ull * (j + 1);
    auto next = [&state] {  // splitmix64
      uint64_t z = (state += 0x9E3779B97F4A7C15ull);
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      return z ^ (z >> 31);
    };
    for (uint32_t k = m; k > 1; --k) std::swap(level[k - 1], level[next() % k]);
    const ParamRange& r = spec.robust.params[j];
    for (uint32_t k = 0; k < m; ++k) {
      const double u = m == 1 ? 0.5 : static_cast<double>(level[k]) / static_cast<double>(m - 1);
      for (auto& kv : sets[k + 1])
        if (kv.first == r.name) kv.second = r.lo + (r.hi - r.lo) * u;
    }
  }
  return sets;
}

GridSpec grid_of(const ProblemSpec& spec) {
  GridSpec g{};
  g.dims = static_cast<uint32_t>(std::min(spec.axes.size(), static_cast<size_t>(kMaxAxes)));
  for (uint32_t d = 0; d < g.dims; ++d) {
    const AxisSpec& a = spec.axes[d];
    g.axis[d] = Axis{static_cast<float>(a.min_rad()), static_cast<float>(a.step_rad()), a.count(), a.kind};
  }
  return g;
}

uint64_t node_count(const ProblemSpec& spec) {
  if (spec.axes.empty()) return 0;
  uint64_t n = 1;
  for (const AxisSpec& a : spec.axes) {
    const uint64_t c = a.count();
    if (c == 0) return 0;
    if (n > std::numeric_limits<uint64_t>::max() / c) return std::numeric_limits<uint64_t>::max();
    n *= c;
  }
  return n;
}

uint64_t spec_hash(const ProblemSpec& spec) {
  uint64_t h = 14695981039346656037ull;  // FNV-1a 64 offset basis
  for (unsigned char c : to_toml(spec)) {
    h ^= c;
    h *= 1099511628211ull;  // FNV prime
  }
  return h;
}

bool same_problem(const ProblemSpec& a, const ProblemSpec& b) {
  ProblemSpec how = a;  // a, solved as b is
  how.name = b.name;
  how.integrator = b.integrator;
  how.substeps_min = b.substeps_min;
  how.substeps_max = b.substeps_max;
  how.max_substep_angle = b.max_substep_angle;
  how.sweep_order = b.sweep_order;
  how.evaluation_sweeps = b.evaluation_sweeps;
  how.stochastic_rows = b.stochastic_rows;
  return to_toml(how) == to_toml(b);
}

}  // namespace tern::gen
