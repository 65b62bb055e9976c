// The plants tern knows. Each is a struct (parameters, dynamics written once as a
// template over float/double, goal set) plus one registry entry.
#include <cmath>

#include "tern/gen/fastmath.hpp"
#include "tern/gen/plant_model.hpp"

namespace tern::gen {
namespace {

constexpr double kDeg = M_PI / 180.0;

template <class T>
T wrap_pi(T a) {  // to (-pi, pi]
  const T two_pi = static_cast<T>(2.0 * M_PI);
  a = a - two_pi * std::floor(a / two_pi);  // [0, 2pi)
  return a > static_cast<T>(M_PI) ? a - two_pi : a;
}

// Pendulum, report Eq. 1: theta measured from hanging down, goal upright (theta = pi).
// With dims = 4 the state is (theta, x2, theta_dot, x4) as in the report's Table 1:
// x2 and x4 are passive coordinates that never change.
template <int Dims>
struct Pendulum {
  static constexpr int kDims = Dims;
  static constexpr int kVel = Dims / 2;  // index of theta_dot
  double m, l, g, angle_tol, vel_tol;

  // e1: an external torque on the (only) joint, added to the motor's.
  template <class T>
  void deriv(const T* x, T u, T* dx, T e1 = T(0)) const {
    const T ml2 = static_cast<T>(m * l * l), mgl = static_cast<T>(m * g * l);
    for (int d = 0; d < Dims; ++d) dx[d] = T(0);
    dx[0] = x[kVel];
    dx[kVel] = (u + e1 - mgl * sin_t(x[0])) / ml2;
  }
  template <class T>
  bool in_goal(const T* x) const {
    const T e = wrap_pi(x[0] - static_cast<T>(M_PI));
    return (std::fabs(e) <= static_cast<T>(angle_tol)) & (std::fabs(x[kVel]) <= static_cast<T>(vel_tol));
  }
  double energy(const double* x) const {
    return 0.5 * m * l * l * x[kVel] * x[kVel] - m * g * l * std::cos(x[0]);
  }
  double tip_height(const double* x) const { return -l * std::cos(x[0]); }
};

// Acrobot, report Eq. 3 with its typo fixed (the Coriolis term uses theta1_dot^2).
// theta1 from hanging down, theta2 relative to link 1; torque at the elbow.
struct Acrobot {
  static constexpr int kDims = 4;
  double m1, l1, lc1, m2, l2, lc2, g, height, vel_tol;

  // e1: an external torque on the shoulder (unactuated) joint; the elbow's external
  // torque just adds to u. Eq. 3 is the e1 = 0 case of solving
  //   d1 q1'' + d2 q2'' + phi1 = e1,   d2 q1'' + d22 q2'' + h2 + phi2 = u.
  template <class T>
  void deriv(const T* x, T u, T* dx, T e1 = T(0)) const {
    const T I1 = static_cast<T>(m1 * l1 * l1 / 12.0), I2 = static_cast<T>(m2 * l2 * l2 / 12.0);
    const T a = static_cast<T>(m2 * l1 * lc2);
    T s2, c2, s1, c1, s12, c12;
    sincos_t(x[1], s2, c2);
    sincos_t(x[0], s1, c1);
    sincos_t(x[0] + x[1], s12, c12);
    (void)c1;
    (void)c12;
    const T d1 = static_cast<T>(m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2) ) + T(2) * a * c2 + I1 + I2;
    const T d2 = static_cast<T>(m2 * lc2 * lc2) + a * c2 + I2;
    const T phi2 = static_cast<T>(m2 * lc2 * g) * s12;
    const T phi1 = -a * x[3] * x[3] * s2 - T(2) * a * x[3] * x[2] * s2 +
                   static_cast<T>((m1 * lc1 + m2 * l1) * g) * s1 + phi2;
    const T den = static_cast<T>(m2 * lc2 * lc2) + I2 - d2 * d2 / d1;
    const T dd2 = (u - d2 / d1 * e1 + d2 / d1 * phi1 - a * x[2] * x[2] * s2 - phi2) / den;
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (e1 - d2 * dd2 - phi1) / d1;
    dx[3] = dd2;
  }
  template <class T>
  bool in_goal(const T* x) const {
    const T tip = -static_cast<T>(l1) * cos_t(x[0]) - static_cast<T>(l2) * cos_t(x[0] + x[1]);
    // Bitwise & rather than && keeps the test branch-free so it vectorises.
    return (tip >= static_cast<T>(height)) & (std::fabs(x[2]) <= static_cast<T>(vel_tol)) &
           (std::fabs(x[3]) <= static_cast<T>(vel_tol));
  }
  double energy(const double* x) const {
    const double I1 = m1 * l1 * l1 / 12.0, I2 = m2 * l2 * l2 / 12.0, a = m2 * l1 * lc2;
    const double c2 = std::cos(x[1]);
    const double d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2) + 2 * a * c2 + I1 + I2;
    const double d12 = m2 * lc2 * lc2 + a * c2 + I2, d22 = m2 * lc2 * lc2 + I2;
    const double kinetic = 0.5 * d11 * x[2] * x[2] + d12 * x[2] * x[3] + 0.5 * d22 * x[3] * x[3];
    const double potential = -(m1 * lc1 + m2 * l1) * g * std::cos(x[0]) - m2 * lc2 * g * std::cos(x[0] + x[1]);
    return kinetic + potential;
  }
  double tip_height(const double* x) const { return -l1 * std::cos(x[0]) - l2 * std::cos(x[0] + x[1]); }
};

// Test ladder: x_dot = u (1-D) and x_ddot = u (2-D), goal |x| <= tol (and |v| <= tol).
template <int Dims>
struct Integrator {
  static constexpr int kDims = Dims;
  double tol;
  template <class T>
  void deriv(const T* x, T u, T* dx, T e1 = T(0)) const {
    if constexpr (Dims == 1) {
      (void)x;
      dx[0] = u + e1;
    } else {
      dx[0] = x[1];
      dx[1] = u + e1;
    }
  }
  template <class T>
  bool in_goal(const T* x) const {
    bool in = std::fabs(x[0]) <= static_cast<T>(tol);
    if constexpr (Dims == 2) in = in & (std::fabs(x[1]) <= static_cast<T>(tol));
    return in;
  }
  double energy(const double* x) const { return Dims == 2 ? 0.5 * x[1] * x[1] : 0.0; }
  double tip_height(const double* x) const { return x[0]; }
};

template <class M>
std::unique_ptr<Plant> wrap(const M& m, const ProblemSpec& s) {
  return std::make_unique<PlantModel<M>>(m, s);
}

std::vector<PlantInfo> build_registry() {
  std::vector<PlantInfo> r;
  r.push_back(PlantInfo{
      "pendulum",
      "inverted pendulum swing-up (report Eq. 1); theta from hanging down, goal upright",
      {{"m", 1.0, "mass [kg]"}, {"l", 1.0, "length [m]"}, {"g", 10.0, "gravity [m/s^2]"}},
      {{"angle_tolerance", 5.0, "goal: |theta - 180 deg| <= this [deg]"},
       {"velocity_tolerance", 5.0, "goal: |theta_dot| <= this [deg/s]"}},
      {2, 4},
      {{true, false}, {true, true, false, false}},
      [](const ProblemSpec& s) -> std::unique_ptr<Plant> {
        const double m = s.param("m"), l = s.param("l"), g = s.param("g");
        const double at = s.goal_param("angle_tolerance") * kDeg, vt = s.goal_param("velocity_tolerance") * kDeg;
        if (s.axes.size() == 4) return wrap(Pendulum<4>{m, l, g, at, vt}, s);
        return wrap(Pendulum<2>{m, l, g, at, vt}, s);
      }});
  r.push_back(PlantInfo{
      "acrobot",
      "acrobot height task (report Eq. 3); torque at the elbow, goal tip height with near-zero velocity",
      {{"m1", 1.0, "link 1 mass [kg]"}, {"l1", 1.0, "link 1 length [m]"}, {"lc1", 0.5, "link 1 centre of mass [m]"},
       {"m2", 1.0, "link 2 mass [kg]"}, {"l2", 2.0, "link 2 length [m]"}, {"lc2", 1.0, "link 2 centre of mass [m]"},
       {"g", 9.8, "gravity [m/s^2]"}},
      {{"height", 2.0, "goal: tip height above the base >= this [m]"},
       {"velocity_tolerance", 10.0, "goal: |theta1_dot|, |theta2_dot| <= this [deg/s]"}},
      {4},
      {{true, true, false, false}},
      [](const ProblemSpec& s) -> std::unique_ptr<Plant> {
        return wrap(Acrobot{s.param("m1"), s.param("l1"), s.param("lc1"), s.param("m2"), s.param("l2"),
                            s.param("lc2"), s.param("g"), s.goal_param("height"),
                            s.goal_param("velocity_tolerance") * kDeg},
                    s);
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
      }});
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
