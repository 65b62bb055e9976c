// Plant models behind one small interface.
//
// A plant is a struct with its parameters, a goal predicate and a derivative written
// once as a template over the scalar type (tern/plants/dynamics.hpp): float for the
// vectorised transition precompute, double for the simulator and the firmware image.
// Adding a plant is one such struct plus one registry entry in plants.cpp, which holds
// everything else tern knows of it by name (parameters, goal, simulation defaults).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tern/gen/spec.hpp"

namespace tern::gen {

inline constexpr int kLanes = 16;  // states integrated together by the SIMD kernel

// SoA batch of up to kLanes states. x[d][lane].
struct Batch {
  float x[kMaxAxes][kLanes];
};

// What happened to each lane over one hold.
enum class HoldEnd : uint8_t { inside = 0, goal = 1, out = 2 };

class Plant {
 public:
  virtual ~Plant() = default;
  virtual uint32_t dims() const = 0;

  // Integrates one hold of dt with constant torque u for n lanes, in place.
  // A lane ends as goal as soon as any sub-step lands in the goal set, and as out as
  // soon as a velocity leaves the grid's range; both stop that lane's integration.
  // Returns the sub-step count used.
  virtual uint32_t hold(Batch& b, int n, float u, HoldEnd* end) const = 0;

  // Double-precision dynamics for the simulator.
  virtual void deriv(const double* x, double u, double* dx) const = 0;
  // The same with an external torque e1 on the first joint (the acrobot's unactuated
  // shoulder; the pendulum's only joint). A disturbance on the actuated joint adds to u.
  virtual void deriv_disturbed(const double* x, double u, double e1, double* dx) const = 0;
  virtual bool in_goal(const double* x) const = 0;
  // Total mechanical energy (tests: conserved with zero torque).
  virtual double energy(const double* x) const = 0;
  // Height of the tip above the base [m] (acrobot "height only" metric; pendulum tip).
  virtual double tip_height(const double* x) const = 0;
};

struct ParamInfo {
  std::string name;
  double default_value;
  std::string doc;
};

// A plant model as C++ source: its type in the firmware image's namespace (tern::emb,
// embedded/include/tern/emb/plants.hpp) and its aggregate initialiser, in field order.
struct ModelLiteral {
  std::string type;            // e.g. "Pendulum<4>"
  std::vector<double> fields;  // the values, exact
  std::string field_names;     // e.g. "m, l, g, angle_tol, vel_tol" (a comment)
};

struct PlantInfo {
  std::string name;
  std::string doc;
  std::vector<ParamInfo> params;
  std::vector<ParamInfo> goal_params;
  std::vector<uint32_t> allowed_dims;       // e.g. {2, 4} for the pendulum
  std::vector<std::vector<bool>> angle_axes;  // per allowed dim: which axes are angles
  std::function<std::unique_ptr<Plant>(const ProblemSpec&)> make;
  // `tern sim`'s defaults for this plant: seconds per trial, and the start box of the
  // trials over the bounded axes (velocities) as [lo, hi) per axis; the angles start
  // anywhere on the circle. Null start_box: the velocities start anywhere on their range.
  double trial_seconds = 10.0;
  std::function<void(const ProblemSpec&, double* lo, double* hi)> start_box;
  // The simulator also reports "reach and hold" (stays upright after reaching the goal).
  bool reach_and_hold = false;
  // The firmware image's model of this plant (tern embedded config); null: none.
  std::function<ModelLiteral(const ProblemSpec&)> image_model;
};

const std::vector<PlantInfo>& plant_registry();
const PlantInfo* find_plant(const std::string& name);  // nullptr if unknown

// Builds the plant of a validated spec.
std::unique_ptr<Plant> make_plant(const ProblemSpec& spec);

}  // namespace tern::gen
