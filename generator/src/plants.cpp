// The plants tern knows: the models of tern/plants/dynamics.hpp (parameters,
// dynamics written once as a template over float/double, goal set), each with one
// registry entry.
#include <cmath>
#include <string>
#include <vector>

#include "tern/gen/fastmath.hpp"
#include "tern/plants/dynamics.hpp"
#include "tern/gen/plant_model.hpp"

namespace tern::gen {
namespace {

constexpr double kDeg = M_PI / 180.0;

// The generator's elementary functions: the fast float sincos for the solver's float
// lanes (tern/gen/fastmath.hpp), libm for double.
struct GenMath {
  template <class T>
  static T sin(T x) { return sin_t(x); }
  template <class T>
  static T cos(T x) { return cos_t(x); }
  template <class T>
  static void sincos(T x, T& s, T& c) { sincos_t(x, s, c); }
  template <class T>
  static T fabs(T x) { return std::fabs(x); }
  template <class T>
  static T floor(T x) { return std::floor(x); }
  template <class T>
  static T fnma(T a, T b, T c) { return c - a * b; }
};

// The equations of motion live in tern/plants/dynamics.hpp, shared with the
// firmware image's plant model.
template <int Dims>
using Pendulum = plants::Pendulum<Dims, GenMath>;
using Acrobot = plants::Acrobot<GenMath>;
template <int Dims>
using Integrator = plants::Integrator<Dims, GenMath>;

template <class M>
std::unique_ptr<Plant> wrap(const M& m, const ProblemSpec& s) {
  return std::make_unique<PlantModel<M>>(m, s);
}

// The models' fields from a spec, in their declaration order (shared by the solver's
// model and the firmware image's).
std::vector<double> pendulum_fields(const ProblemSpec& s) {
  return {s.param("m"), s.param("l"), s.param("g"), s.goal_param("angle_tolerance") * kDeg,
          s.goal_param("velocity_tolerance") * kDeg};
}
std::vector<double> acrobot_fields(const ProblemSpec& s) {
  return {s.param("m1"), s.param("l1"), s.param("lc1"), s.param("m2"),
          s.param("l2"), s.param("lc2"), s.param("g"),  s.goal_param("height"),
          s.goal_param("velocity_tolerance") * kDeg};
}

std::vector<PlantInfo> build_registry() {
  std::vector<PlantInfo> r;
  r.push_back(PlantInfo{
      "pendulum",
      "inverted pendulum swing-up (seed report Eq. 1); theta from hanging down, goal upright",
      {{"m", 1.0, "mass [kg]"}, {"l", 1.0, "length [m]"}, {"g", 10.0, "gravity [m/s^2]"}},
      {{"angle_tolerance", 5.0, "goal: |theta - 180 deg| <= this [deg]"},
       {"velocity_tolerance", 5.0, "goal: |theta_dot| <= this [deg/s]"}},
      {2, 4},
      {{true, false}, {true, true, false, false}},
      [](const ProblemSpec& s) -> std::unique_ptr<Plant> {
        const std::vector<double> f = pendulum_fields(s);
        if (s.axes.size() == 4) return wrap(Pendulum<4>{f[0], f[1], f[2], f[3], f[4]}, s);
        return wrap(Pendulum<2>{f[0], f[1], f[2], f[3], f[4]}, s);
      },
      10.0,
      [](const ProblemSpec& s, double* lo, double* hi) {
        // At rest but for theta_dot ~ U[-pi, pi) rad/s (the seed report's protocol):
        // theta_dot is axis 1 of (theta, theta_dot), axis 2 of (theta, x2, theta_dot, x4).
        const size_t vel = s.axes.size() / 2;
        for (size_t d = 0; d < s.axes.size(); ++d) lo[d] = hi[d] = 0.0;
        lo[vel] = -M_PI, hi[vel] = M_PI;
      },
      true,
      [](const ProblemSpec& s) {
        return ModelLiteral{"Pendulum<" + std::to_string(s.axes.size()) + ">", pendulum_fields(s),
                            "m, l, g, angle_tol, vel_tol"};
      }});
  r.push_back(PlantInfo{
      "acrobot",
      "acrobot height task (seed report Eq. 3); torque at the elbow, goal tip height with near-zero velocity",
      {{"m1", 1.0, "link 1 mass [kg]"}, {"l1", 1.0, "link 1 length [m]"}, {"lc1", 0.5, "link 1 centre of mass [m]"},
       {"m2", 1.0, "link 2 mass [kg]"}, {"l2", 2.0, "link 2 length [m]"}, {"lc2", 1.0, "link 2 centre of mass [m]"},
       {"g", 9.8, "gravity [m/s^2]"}},
      {{"height", 2.0, "goal: tip height above the base >= this [m]"},
       {"velocity_tolerance", 10.0, "goal: |theta1_dot|, |theta2_dot| <= this [deg/s]"}},
      {4},
      {{true, true, false, false}},
      [](const ProblemSpec& s) -> std::unique_ptr<Plant> {
        const std::vector<double> f = acrobot_fields(s);
        return wrap(Acrobot{f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]}, s);
      },
      20.0,
      [](const ProblemSpec& s, double* lo, double* hi) {  // at rest (the seed report's protocol)
        for (size_t d = 0; d < s.axes.size(); ++d) lo[d] = hi[d] = 0.0;
      },
      false,
      [](const ProblemSpec& s) {
        return ModelLiteral{"Acrobot", acrobot_fields(s), "m1, l1, lc1, m2, l2, lc2, g, height, vel_tol"};
      }});
  r.push_back(PlantInfo{
      "integrator",
      "test plant: x_dot = u (1-D) or x_ddot = u (2-D, state x, v); goal |x| (and |v|) <= tolerance",
      {},
      {{"tolerance", 0.05, "goal: |x| (and |v|) <= this"}},
      {1, 2},
      {{false}, {false, false}},
      [](const ProblemSpec& s) -> std::unique_ptr<Plant> {
        const double tol = s.goal_param("tolerance");
        if (s.axes.size() == 1) return wrap(Integrator<1>{tol}, s);
        return wrap(Integrator<2>{tol}, s);
      },
      10.0,
      nullptr,  // starts anywhere on the grid
      false,
      nullptr});  // no firmware image model
  return r;
}

}  // namespace

const std::vector<PlantInfo>& plant_registry() {
  static const std::vector<PlantInfo> r = build_registry();
  return r;
}

const PlantInfo* find_plant(const std::string& name) {
  for (const auto& p : plant_registry())
    if (p.name == name) return &p;
  return nullptr;
}

std::unique_ptr<Plant> make_plant(const ProblemSpec& spec) {
  const PlantInfo* info = find_plant(spec.plant);
  if (!info) throw SpecError("unknown plant '" + spec.plant + "'");
  return info->make(spec);
}

}  // namespace tern::gen
