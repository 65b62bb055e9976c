// Plant models behind one small interface, and the registry of the plants tern knows.
//
// A plant is one header (tern/plants/declare.hpp): a model templated over a Math
// policy that declares its parameters, axes, action, start box and symmetry, and
// gives either its continuous dynamics or its own discrete step. describe<P>()
// (tern/gen/plant_model.hpp) turns it into a PlantInfo; the built-in plants are
// registered that way in plants.cpp, a user's plants the same way from a plant
// library that `tern --plants FILE` loads (docs/PLANTS.md). Everything tern knows of a
// plant by name is in its PlantInfo: nothing else switches on a plant's name.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "tern/gen/spec.hpp"
#include "tern/plants/declare.hpp"

namespace tern::gen {

inline constexpr int kLanes = 16;  // states integrated together by the SIMD kernel

// SoA batch of up to kLanes states. x[d][lane].
struct Batch {
  float x[kMaxAxes][kLanes];
};

// What happened to each lane over one hold. bad: the state became NaN or infinite
// (the model's derivative or step is not finite there).
enum class HoldEnd : uint8_t { inside = 0, goal = 1, out = 2, bad = 3 };

// A plant that cannot be used: the message names the plant and the piece.
class PlantError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Plant {
 public:
  virtual ~Plant() = default;
  virtual uint32_t dims() const = 0;

  // Integrates one hold of dt with constant torque u for n lanes, in place.
  // A lane ends as goal as soon as any sub-step (a discrete plant: its step) lands in
  // the goal set, and as out as soon as an exit axis leaves the grid's range; both stop
  // that lane. Saturating axes are clipped to the range instead. Returns the sub-step
  // count used (1 for a discrete plant).
  virtual uint32_t hold(Batch& b, int n, float u, HoldEnd* end) const = 0;

  // A discrete plant defines one step over h itself (step()); a continuous one its
  // derivative (deriv(), which tern integrates).
  virtual bool discrete() const = 0;
  // Double-precision dynamics for the simulator. Continuous plants only.
  virtual void deriv(const double* x, double u, double* dx) const = 0;
  // The same with an external torque e1 on the first joint (the acrobot's unactuated
  // shoulder; the pendulum's only joint). A disturbance on the actuated joint adds to u.
  // A model without that input ignores e1 (has_joint1_input() is false).
  virtual void deriv_disturbed(const double* x, double u, double e1, double* dx) const = 0;
  virtual bool has_joint1_input() const = 0;
  // Discrete plants only: advances x by one step of h with the action u held.
  virtual void step(double* x, double u, double h) const = 0;
  virtual bool in_goal(const double* x) const = 0;
  // Total mechanical energy (tests: conserved with zero torque); NaN if the model has none.
  virtual double energy(const double* x) const = 0;
  // Height of the tip above the base [m] (acrobot "height only" metric); NaN if none.
  virtual double tip_height(const double* x) const = 0;
};

struct ParamInfo {
  std::string name;
  double default_value;
  std::string doc;
  std::string unit;  // "deg" and "deg/s": degrees in the spec, radians in the model
  plants::Range range{-plants::kInf, plants::kInf, true, true};
  // Written to a spec only when it differs from default_value (d.optional_param()).
  bool optional = false;
};

struct AxisInfo {
  std::string name;
  std::string unit;  // "rad", "rad/s": angular (specs in deg by default); else as written
  plants::AxisType type = plants::AxisType::bounded;
  double min = 0, max = 0, step = 0;  // default grid, in the spec's default unit
  bool angular() const;
};

// One state layout of a plant (the pendulum has a 2-D and a 4-D one): a model type.
struct PlantVariant {
  uint32_t dims = 0;
  std::vector<AxisInfo> axes;
  bool symmetric = false;  // f(-x, -u) = -f(x, u), goal(-x) = goal(x): checked when made
  bool discrete = false;
  // `tern sim`'s start box per axis [lo, hi) in the model's units (radians); axes
  // without one start at 0 (bounded) or anywhere on the circle (angles). No box at
  // all: every axis starts anywhere on its range.
  std::vector<bool> has_start;
  std::vector<double> start_lo, start_hi;
  // Physical limits per axis [lo, hi] in model units (a track's ends): `tern sim` ends a
  // trial whose true state leaves them, as a failure unless it reached the goal before.
  std::vector<bool> has_limit;
  std::vector<double> limit_lo, limit_hi;
  std::string image_type;  // the model's C++ template, e.g. "tern::plants::Pendulum4"
  std::function<std::unique_ptr<Plant>(const ProblemSpec&)> make;
};

struct PlantInfo {
  std::string name;
  std::string doc;
  std::vector<ParamInfo> params;
  std::vector<ParamInfo> goal_params;
  std::string action_name = "torque", action_unit = "N m";
  double action_default = 5.0;
  double hold_default = 0.2;
  // `tern sim`'s seconds per trial.
  double trial_seconds = 10.0;
  // The simulator also reports "reach and hold" (this angle axis stays within a band
  // around pi after reaching the goal); -1: not reported.
  int hold_axis = -1;
  std::string header;  // the models' header, as firmware includes it
  std::string origin;  // "built in", or the plant library it came from
  std::vector<PlantVariant> variants;

  const PlantVariant* variant(size_t dims) const;  // nullptr if none has that many axes
  std::string dims_text() const;                   // e.g. "2 or 4"
};

const std::vector<PlantInfo>& plant_registry();
const PlantInfo* find_plant(const std::string& name);  // nullptr if unknown

// Adds plants to the registry (a plant library's). Throws PlantError when a plant's
// declaration is incomplete or its name is taken.
void register_plants(std::vector<PlantInfo> plants);
// Loads a plant library (a shared object built by tern_add_plant()) and registers its
// plants. Throws PlantError naming the file and what is wrong with it.
void load_plant_library(const std::string& path);

// Builds the plant of a validated spec. Throws PlantError when the plant declares a
// symmetry the model does not have, or a mirror axis is used without one.
std::unique_ptr<Plant> make_plant(const ProblemSpec& spec);

// The values a model is configured from (plants::configure()): the named plant
// parameters (the first plant_count of `declared`), then the named goal parameters.
// An optional parameter the spec lacks takes its default (specs written before it
// existed stay valid); any other missing name throws PlantError.
inline std::vector<double> model_values(const ProblemSpec& spec, const std::vector<ParamInfo>& declared,
                                        size_t plant_count) {
  std::vector<double> v;
  for (size_t i = 0; i < declared.size(); ++i) {
    const NamedValues& from = i < plant_count ? spec.plant_params : spec.goal_params;
    const std::string& name = declared[i].name;
    const auto it = std::find_if(from.begin(), from.end(), [&](const auto& kv) { return kv.first == name; });
    if (it != from.end()) {
      v.push_back(it->second);
    } else if (declared[i].optional) {
      v.push_back(declared[i].default_value);
    } else {
      throw PlantError("plant '" + spec.plant + "': the spec has no " + (i < plant_count ? "parameter '" : "goal parameter '") +
                       name + "' (call fill_defaults() on specs built in code)");
    }
  }
  return v;
}
// The same for the spec's registered plant (throws SpecError for an unknown plant).
std::vector<double> model_values(const ProblemSpec& spec);

}  // namespace tern::gen
