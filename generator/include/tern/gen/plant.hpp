// Plant models behind one small interface.
//
// A plant is a struct with its parameters, a goal predicate and a derivative written
// once as a template over the scalar type: float for the vectorised transition
// precompute, double for the simulator. Adding a plant is one such struct plus one
// registry entry (see plants.cpp: the pendulum is ~40 lines).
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

struct PlantInfo {
  std::string name;
  std::string doc;
  std::vector<ParamInfo> params;
  std::vector<ParamInfo> goal_params;
  std::vector<uint32_t> allowed_dims;       // e.g. {2, 4} for the pendulum
  std::vector<std::vector<bool>> angle_axes;  // per allowed dim: which axes are angles
  std::function<std::unique_ptr<Plant>(const ProblemSpec&)> make;
};

const std::vector<PlantInfo>& plant_registry();
const PlantInfo* find_plant(const std::string& name);  // nullptr if unknown

// Builds the plant of a validated spec.
std::unique_ptr<Plant> make_plant(const ProblemSpec& spec);

}  // namespace tern::gen
