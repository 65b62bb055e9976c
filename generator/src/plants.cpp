// The plant registry: the built-in models of tern/plants/ (dynamics.hpp, cartpole.hpp,
// furuta.hpp), read through their declarations exactly as a plant library's are
// (describe<P>()), plus whatever plant libraries were loaded. One entry per plant
// name; a plant with several state layouts (the pendulum's 2-D and 4-D) has one
// variant per layout.
#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "tern/gen/plant_library.hpp"
#include "tern/gen/plant_model.hpp"
#include "tern/plants/cartpole.hpp"
#include "tern/plants/dynamics.hpp"
#include "tern/plants/furuta.hpp"

namespace tern::gen {
namespace {

constexpr const char* kBuiltinHeader = "tern/plants/dynamics.hpp";

std::vector<PlantInfo> builtin_plants() {
  return {describe<plants::Pendulum2>("tern::plants::Pendulum2", kBuiltinHeader),
          describe<plants::Pendulum4>("tern::plants::Pendulum4", kBuiltinHeader),
          describe<plants::Acrobot>("tern::plants::Acrobot", kBuiltinHeader),
          describe<plants::Integrator1>("tern::plants::Integrator1", kBuiltinHeader),
          describe<plants::Integrator2>("tern::plants::Integrator2", kBuiltinHeader),
          describe<plants::CartPole>("tern::plants::CartPole", "tern/plants/cartpole.hpp"),
          describe<plants::Furuta>("tern::plants::Furuta", "tern/plants/furuta.hpp")};
}

bool same_params(const std::vector<ParamInfo>& a, const std::vector<ParamInfo>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].name != b[i].name || a[i].unit != b[i].unit || a[i].default_value != b[i].default_value) return false;
  return true;
}

// Checks a declaration beyond what describe() can see, and merges variants of one
// name. Throws PlantError.
void add_plant(std::vector<PlantInfo>& registry, PlantInfo p) {
  const std::string who = "plant '" + p.name + "'" + (p.origin.empty() ? "" : " (" + p.origin + ")");
  for (const std::vector<ParamInfo>* list : {&p.params, &p.goal_params})
    for (size_t i = 0; i < list->size(); ++i)
      for (size_t j = 0; j < i; ++j)
        if ((*list)[i].name == (*list)[j].name)
          throw PlantError(who + ": parameter '" + (*list)[i].name + "' is declared twice");
  for (const ParamInfo& a : p.params)
    for (const ParamInfo& b : p.goal_params)
      if (a.name == b.name) throw PlantError(who + ": '" + a.name + "' is both a parameter and a goal parameter");
  for (const PlantVariant& v : p.variants)
    for (size_t d = 0; d < v.axes.size(); ++d) {
      const AxisInfo& a = v.axes[d];
      if (a.name.empty()) throw PlantError(who + ": axis " + std::to_string(d) + " has no name");
      if (!(a.step > 0) || !(a.max >= a.min) || !std::isfinite(a.min) || !std::isfinite(a.max))
        throw PlantError(who + ": axis '" + a.name + "' has no usable default range (min " + std::to_string(a.min) +
                         ", max " + std::to_string(a.max) + ", step " + std::to_string(a.step) + ")");
    }
  if (!(p.hold_default > 0) || !(p.trial_seconds > 0) || !(p.action_default > 0))
    throw PlantError(who + ": hold(), trial_seconds() and action() must be > 0");
  for (const PlantVariant& v : p.variants) {
    if (p.hold_axis >= 0 &&
        (p.hold_axis >= static_cast<int>(v.dims) || v.axes[static_cast<size_t>(p.hold_axis)].type != plants::AxisType::angle))
      throw PlantError(who + ": hold_upright(" + std::to_string(p.hold_axis) + ") names no angle axis");
  }
  for (PlantInfo& q : registry) {
    if (q.name != p.name) continue;
    const std::string where = q.origin == p.origin ? "" : " (already registered from " + q.origin + ")";
    if (!same_params(q.params, p.params) || !same_params(q.goal_params, p.goal_params) || q.origin != p.origin)
      throw PlantError(who + ": the name is taken" + where);
    for (PlantVariant& v : p.variants) {
      if (q.variant(v.dims))
        throw PlantError(who + ": the name is taken: a model with " + std::to_string(v.dims) +
                         " axes is already registered" + (where.empty() ? " (" + q.origin + ")" : where));
      q.variants.push_back(std::move(v));
    }
    std::sort(q.variants.begin(), q.variants.end(),
              [](const PlantVariant& a, const PlantVariant& b) { return a.dims < b.dims; });
    return;
  }
  registry.push_back(std::move(p));
}

struct Registry {
  std::mutex lock;
  std::vector<PlantInfo> plants;
  std::vector<void*> libraries;  // kept open: their code backs the registered plants
};

Registry& registry() {
  static Registry* r = [] {
    auto* reg = new Registry;  // never destroyed: plant libraries must outlive every plant
    for (PlantInfo& p : builtin_plants()) {
      p.origin = "built in";
      add_plant(reg->plants, std::move(p));
    }
    return reg;
  }();
  return *r;
}

}  // namespace

bool AxisInfo::angular() const { return unit == "rad" || unit == "rad/s"; }

const PlantVariant* PlantInfo::variant(size_t dims) const {
  for (const PlantVariant& v : variants)
    if (v.dims == dims) return &v;
  return nullptr;
}

std::string PlantInfo::dims_text() const {
  std::string t;
  for (size_t i = 0; i < variants.size(); ++i)
    t += (i == 0 ? "" : i + 1 == variants.size() ? " or " : ", ") + std::to_string(variants[i].dims);
  return t;
}

const std::vector<PlantInfo>& plant_registry() { return registry().plants; }

const PlantInfo* find_plant(const std::string& name) {
  for (const auto& p : plant_registry())
    if (p.name == name) return &p;
  return nullptr;
}

void register_plants(std::vector<PlantInfo> plants) {
  Registry& r = registry();
  std::lock_guard<std::mutex> g(r.lock);
  std::vector<PlantInfo> next = r.plants;
  for (PlantInfo& p : plants) add_plant(next, std::move(p));
  r.plants = std::move(next);  // all or nothing
}

void load_plant_library(const std::string& path) {
  void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) throw PlantError("cannot load plant library " + path + ": " + dlerror());
  auto* abi = reinterpret_cast<const char* (*)()>(dlsym(h, "tern_plant_library_abi"));
  auto* entry = reinterpret_cast<void (*)(std::vector<PlantInfo>*)>(dlsym(h, "tern_plant_library_plants"));
  if (!abi || !entry) {
    dlclose(h);
    throw PlantError(path + " is not a tern plant library (no tern_plant_library_abi/plants symbols): build it with "
                            "tern_add_plant() or TERN_PLANT_LIBRARY(...)");
  }
  const std::string theirs = abi();
  if (theirs != kPlantLibraryAbi) {
    dlclose(h);
    throw PlantError(path + " was built for another tern or compiler (its ABI \"" + theirs + "\", this tern's \"" +
                     kPlantLibraryAbi + "\"): rebuild it against this installation");
  }
  std::vector<PlantInfo> plants;
  try {
    entry(&plants);
  } catch (const std::exception& e) {
    throw PlantError(path + ": " + e.what());
  }
  if (plants.empty()) throw PlantError(path + " registers no plants");
  for (PlantInfo& p : plants) p.origin = path;
  std::vector<std::pair<std::string, uint32_t>> layouts;
  for (const PlantInfo& p : plants)
    for (const PlantVariant& v : p.variants) layouts.emplace_back(p.name, v.dims);
  register_plants(std::move(plants));
  // Each model made once on its own default grid: a declared symmetry the model does not
  // have, or a declaration its default spec breaks, is refused now rather than at a solve.
  for (const auto& [name, dims] : layouts) {
    try {
      make_plant(default_spec(name, dims));
    } catch (const std::exception& e) {
      throw PlantError(path + ": " + e.what());
    }
  }
  Registry& r = registry();
  std::lock_guard<std::mutex> g(r.lock);
  r.libraries.push_back(h);
}

namespace {

// x -> Mx: every coordinate negated (angles included: sin and cos see -theta).
void negate(const double* x, double* y, uint32_t n) {
  for (uint32_t d = 0; d < n; ++d) y[d] = -x[d];
}

bool close(double a, double b) { return std::fabs(a - b) <= 1e-9 * (1.0 + std::fabs(a) + std::fabs(b)); }

// A declared symmetry, tested on random states of the spec's grid: f(Mx, -u) = M f(x, u)
// (a discrete plant: step(Mx, -u) = M step(x, u)) and goal(Mx) = goal(x).
void check_symmetry(const ProblemSpec& spec, const Plant& p) {
  const uint32_t n = p.dims();
  std::mt19937_64 rng(0x7465726eu);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double u_max = spec.torque;
  for (int trial = 0; trial < 256; ++trial) {
    double x[kMaxAxes] = {0, 0, 0, 0}, mx[kMaxAxes], a[kMaxAxes], b[kMaxAxes];
    for (uint32_t d = 0; d < n; ++d) {
      const AxisSpec& ax = spec.axes[d];
      x[d] = ax.kind == AxisKind::bounded ? ax.min_rad() + (ax.max_rad() - ax.min_rad()) * unit(rng)
                                          : 2.0 * M_PI * unit(rng);
    }
    const double u = (trial % 3 - 1) * u_max;
    negate(x, mx, n);
    if (p.discrete()) {
      for (uint32_t d = 0; d < n; ++d) a[d] = x[d], b[d] = mx[d];
      p.step(a, u, spec.dt);
      p.step(b, -u, spec.dt);
    } else {
      p.deriv(x, u, a);
      p.deriv(mx, -u, b);
    }
    bool finite = true;  // a non-finite model is the solver's error to report, at the node
    for (uint32_t d = 0; d < n; ++d) finite = finite && std::isfinite(a[d]) && std::isfinite(b[d]);
    for (uint32_t d = 0; d < n && finite; ++d)
      if (!close(b[d], -a[d])) {
        char buf[256];
        std::snprintf(buf, sizeof buf, "component %u at x = (%g, %g, %g, %g), u = %g: %.17g against %.17g", d, x[0],
                      x[1], x[2], x[3], u, b[d], -a[d]);
        throw PlantError("plant '" + spec.plant + "' declares the symmetry x -> -x, u -> -u, but the model does not " +
                         "have it: " + (p.discrete() ? "step(-x, -u) != -step(x, u)" : "f(-x, -u) != -f(x, u)") +
                         ", " + buf + "; remove d.symmetric() from its declare(), or fix the model");
      }
    if (p.in_goal(x) != p.in_goal(mx)) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "x = (%g, %g, %g, %g)", x[0], x[1], x[2], x[3]);
      throw PlantError("plant '" + spec.plant + "' declares the symmetry x -> -x, but its goal set does not have it: " +
                       "in_goal(x) != in_goal(-x) at " + buf + "; remove d.symmetric(), or fix in_goal()");
    }
  }
}

}  // namespace

std::vector<double> model_values(const ProblemSpec& spec) {
  const PlantInfo* info = find_plant(spec.plant);
  if (!info) throw SpecError("unknown plant '" + spec.plant + "'");
  std::vector<ParamInfo> declared = info->params;
  declared.insert(declared.end(), info->goal_params.begin(), info->goal_params.end());
  return model_values(spec, declared, info->params.size());
}

std::unique_ptr<Plant> make_plant(const ProblemSpec& spec) {
  const PlantInfo* info = find_plant(spec.plant);
  if (!info) throw SpecError("unknown plant '" + spec.plant + "'");
  const PlantVariant* v = info->variant(spec.axes.size());
  if (!v)
    throw SpecError("plant '" + spec.plant + "' takes " + info->dims_text() + " axes (got " +
                    std::to_string(spec.axes.size()) + ")");
  std::unique_ptr<Plant> p = v->make(spec);
  if (v->symmetric) check_symmetry(spec, *p);
  return p;
}

}  // namespace tern::gen
