// `tern spec list | show PRESET | check FILE`: the built-in problems, their canonical
// TOML (a starting point for editing), and checking a spec file before a long solve.

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "commands.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/spec.hpp"
#include "tern/gen/text.hpp"

namespace tern::cli {
namespace {

void run_list() {
  std::printf("%-14s %-10s %-22s %s\n", "preset", "plant", "grid", "nodes");
  for (const std::string& name : gen::preset_names()) {
    const gen::ProblemSpec s = gen::preset(name);
    std::string grid;
    for (const gen::AxisSpec& a : s.axes) grid += (grid.empty() ? "" : " x ") + std::to_string(a.count());
    std::printf("%-14s %-10s %-22s %llu\n", name.c_str(), s.plant.c_str(), grid.c_str(),
                static_cast<unsigned long long>(gen::node_count(s)));
  }
}

// The plants tern knows (built in, and from loaded plant libraries).
void run_plants() {
  std::printf("%-12s %-8s %-10s %-9s %s\n", "plant", "axes", "dynamics", "symmetry", "from");
  for (const gen::PlantInfo& p : gen::plant_registry()) {
    bool sym = true, disc = false;
    for (const gen::PlantVariant& v : p.variants) sym = sym && v.symmetric, disc = disc || v.discrete;
    std::printf("%-12s %-8s %-10s %-9s %s\n", p.name.c_str(), p.dims_text().c_str(), disc ? "discrete" : "continuous",
                sym ? "x -> -x" : "none", p.origin.c_str());
    std::printf("  %s\n", p.doc.c_str());
  }
}

std::string range_text(const plants::Range& r) {
  auto num = [](double v) { return std::isinf(v) ? std::string(v > 0 ? "inf" : "-inf") : gen::general_float(v); };
  return std::string(r.lo_open ? "(" : "[") + num(r.lo) + ", " + num(r.hi) + (r.hi_open ? ")" : "]");
}

// One plant's contract: what a spec can set, in which units and ranges.
void run_plant(const std::string& name) {
  const gen::PlantInfo* p = gen::find_plant(name);
  if (!p) {
    std::string known;
    for (const gen::PlantInfo& q : gen::plant_registry()) known += (known.empty() ? "" : ", ") + q.name;
    throw CommandError{kUsage, "unknown plant '" + name + "'; known plants: " + known};
  }
  std::printf("plant %s: %s\n  from %s (%s)\n", p->name.c_str(), p->doc.c_str(), p->origin.c_str(), p->header.c_str());
  auto params = [&](const char* table, const std::vector<gen::ParamInfo>& list) {
    std::printf("[%s]%s\n", table, list.empty() ? " none" : "");
    for (const gen::ParamInfo& q : list)
      std::printf("  %-20s = %-10s %-8s valid %-16s %s\n", q.name.c_str(), gen::general_float(q.default_value).c_str(),
                  q.unit.c_str(), range_text(q.range).c_str(), q.doc.c_str());
  };
  params("plant_params", p->params);
  params("goal", p->goal_params);
  std::printf("[actions] torque = %s: the %s [%s]; [dynamics] dt = %s s; tern sim: %s s per trial\n",
              gen::general_float(p->action_default).c_str(), p->action_name.c_str(), p->action_unit.c_str(),
              gen::general_float(p->hold_default).c_str(), gen::general_float(p->trial_seconds).c_str());
  for (const gen::PlantVariant& v : p->variants) {
    std::printf("%u axes (%s, %s; model %s):\n", v.dims, v.discrete ? "discrete step" : "continuous, RK4",
                v.symmetric ? "symmetric under x -> -x, u -> -u" : "no symmetry", v.image_type.c_str());
    for (size_t d = 0; d < v.axes.size(); ++d) {
      const gen::AxisInfo& a = v.axes[d];
      const bool angular = a.angular();
      std::string start = "anywhere";
      if (v.has_start[d])
        start = "[" + gen::general_float(v.start_lo[d]) + ", " + gen::general_float(v.start_hi[d]) + ") " + a.unit;
      std::printf("  [[axis]] %-12s %-8s %-7s default %s..%s step %s %s; start %s\n", a.name.c_str(),
                  a.type == plants::AxisType::angle ? "angle" : "bounded", a.unit.c_str(),
                  gen::general_float(a.min).c_str(), gen::general_float(a.max).c_str(),
                  gen::general_float(a.step).c_str(), angular ? (a.unit == "rad" ? "deg" : "deg/s") : a.unit.c_str(),
                  start.c_str());
    }
  }
}

// A starting spec for a plant: its declared axes, action and hold time.
void run_new(const std::string& name, int dims) {
  const gen::PlantInfo* p = gen::find_plant(name);
  if (!p) throw CommandError{kUsage, "unknown plant '" + name + "' (see `tern spec plants`)"};
  const size_t n = dims > 0 ? static_cast<size_t>(dims) : p->variants.back().dims;
  std::fputs(gen::to_toml(gen::default_spec(name, n)).c_str(), stdout);
}

void run_show(const std::string& name) {
  const std::string text = gen::to_toml(gen::preset(name));  // unknown name: SpecError, exit 3
  std::fputs(text.c_str(), stdout);
}

void run_check(const std::string& path) {
  gen::ProblemSpec s;
  try {
    s = gen::load_spec_file(path);
  } catch (const gen::SpecError&) {
    throw;  // bad spec: tern.cpp prints it and exits with kBadInput
  } catch (const std::runtime_error& e) {
    throw CommandError{kIoError, e.what()};  // "cannot read <path>: <reason>"
  }
  std::printf("%s: ok, %s, %llu nodes, hash %s\n", path.c_str(), s.plant.c_str(),
              static_cast<unsigned long long>(gen::node_count(s)), gen::hex64(gen::spec_hash(s)).c_str());
}

// The spec hash alone, for build systems that cache artifacts by it (tern_add_policy).
void run_hash(const std::string& path, const std::string& preset_name) {
  if (path.empty() == preset_name.empty()) throw CommandError{kUsage, "give a spec FILE or --preset NAME"};
  gen::ProblemSpec s;
  if (!preset_name.empty()) {
    s = gen::preset(preset_name);
  } else {
    try {
      s = gen::load_spec_file(path);
    } catch (const gen::SpecError&) {
      throw;
    } catch (const std::runtime_error& e) {
      throw CommandError{kIoError, e.what()};
    }
  }
  std::printf("%s\n", gen::hex64(gen::spec_hash(s)).c_str());
}

}  // namespace

void add_spec(CLI::App& app) {
  CLI::App* spec = app.add_subcommand("spec", "Problem specs: list the presets, print one as TOML, check a file");
  spec->require_subcommand(1);

  CLI::App* list = spec->add_subcommand("list", "List the built-in presets with their plant and grid size");
  list->callback(run_list);

  CLI::App* plants = spec->add_subcommand("plants", "List the plants: built in, and from plant libraries (--plants)");
  plants->callback(run_plants);

  auto plant_name = std::make_shared<std::string>();
  CLI::App* plant = spec->add_subcommand(
      "plant", "Print a plant's contract: parameters (units, valid ranges), goal, axes, action, symmetry");
  plant->add_option("PLANT", *plant_name, "Plant name (see `tern spec plants`)")->required();
  plant->callback([plant_name] { run_plant(*plant_name); });

  auto new_name = std::make_shared<std::string>();
  auto new_dims = std::make_shared<int>(0);
  CLI::App* fresh = spec->add_subcommand(
      "new", "Print a starting spec for a plant (its declared axes, action and hold time) as canonical TOML");
  fresh->add_option("PLANT", *new_name, "Plant name (see `tern spec plants`)")->required();
  fresh->add_option("--dims", *new_dims, "State layout, for plants with several (default: the largest)");
  fresh->callback([new_name, new_dims] { run_new(*new_name, *new_dims); });

  auto preset = std::make_shared<std::string>();
  CLI::App* show = spec->add_subcommand(
      "show", "Print a preset as canonical TOML; save it, edit it, and pass it to `tern solve --spec`");
  show->add_option("PRESET", *preset, "Preset name (see `tern spec list`)")->required();
  show->callback([preset] { run_show(*preset); });

  auto file = std::make_shared<std::string>();
  CLI::App* check = spec->add_subcommand("check", "Parse and validate a spec file without solving it");
  check->add_option("FILE", *file, "Spec file (TOML)")->required();
  check->callback([file] { run_check(*file); });

  auto hash_file = std::make_shared<std::string>();
  auto hash_preset = std::make_shared<std::string>();
  CLI::App* hash = spec->add_subcommand("hash", "Print the spec hash (hex) of a spec file or a preset");
  hash->add_option("FILE", *hash_file, "Spec file (TOML)");
  hash->add_option("--preset", *hash_preset, "Preset name");
  hash->callback([hash_file, hash_preset] { run_hash(*hash_file, *hash_preset); });
}

}  // namespace tern::cli
