// The plants' equations of motion, written once for every place that integrates them:
// the generator (float lanes of the vectorised RK4 hold, and double; plants.cpp), the
// host simulator behind `tern sim` (double, through gen::Plant), and the firmware
// image's plant model on the microcontroller (double; embedded/include/tern/emb/plants.hpp).
//
// Freestanding C++17: no <cmath>, no heap. The elementary functions come from a Math
// type, so each side brings its own libm (glibc or the generator's fast float sincos
// on the host, newlib on the target):
//
//   struct Math {
//     template <class T> static T sin(T), cos(T), fabs(T), floor(T);
//     template <class T> static void sincos(T x, T& s, T& c);
//     template <class T> static T fnma(T a, T b, T c);  // c - a * b
//   };
//
// fnma() marks the one product-and-difference whose rounding the host compiler changes
// by contracting it into a fused multiply-add (-march=native with FMA): the host says
// `c - a * b` and lets the compiler do what it does; the image can reproduce the fused
// rounding in software (docs/embedded.md, "QEMU against the host").
#pragma once

#include <stdint.h>

#include "tern/plants/declare.hpp"

namespace tern::plants {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;

template <class Math, class T>
T wrap_pi(T a) {  // to (-pi, pi]
  const T two_pi = static_cast<T>(kTwoPi);
  a = a - two_pi * Math::floor(a / two_pi);  // [0, 2pi)
  return a > static_cast<T>(kPi) ? a - two_pi : a;
}

// To [0, 2pi), exactly: a sensor's angle as the simulator and the image model it.
template <class Math>
double wrap_two_pi(double a) {
  double r = a - kTwoPi * Math::floor(a / kTwoPi);
  if (r >= kTwoPi) r -= kTwoPi;
  if (r < 0) r += kTwoPi;
  return r;
}

// (-pi, pi] through wrap_two_pi: the simulator's hold test.
template <class Math>
double wrap_pi_sensor(double a) {
  const double r = wrap_two_pi<Math>(a);
  return r > kPi ? r - kTwoPi : r;
}

// Joint friction: viscous b * w plus Coulomb cf * sign(w), the sign regularised as
// w / (|w| + kCoulombWidth) so the dynamics stay smooth for RK4 (below ~0.01 rad/s
// the Coulomb part acts as a stiff viscous one instead of sticking).
inline constexpr double kCoulombWidth = 0.01;  // [rad/s]
// The models subtract it unconditionally (it is exactly 0 when b = cf = 0): a branch on
// the parameters inside the generator's lane loop is control flow that keeps GCC from
// vectorising the RK4 stages (tern/gen/plant_model.hpp), several times slower.
template <class Math, class T>
T joint_friction(T w, double b, double cf) {
  return static_cast<T>(b) * w + static_cast<T>(cf) * w / (Math::fabs(w) + static_cast<T>(kCoulombWidth));
}

// Pendulum, the seed report's Eq. 1 (docs/SEED_REPORT.md): theta measured from hanging down, goal upright (theta = pi).
// With Dims = 4 the state is (theta, x2, theta_dot, x4) as in the seed report's Table 1:
// x2 and x4 are passive coordinates that never change.
template <int Dims, class Math>
struct Pendulum {
  static constexpr int kDims = Dims;
  static constexpr int kVel = Dims / 2;  // index of theta_dot
  double m, l, g, b, cf, angle_tol, vel_tol;

  template <class D>
  static void declare(D& d) {
    d.plant("pendulum", "inverted pendulum swing-up (seed report Eq. 1); theta from hanging down, goal upright");
    d.param("m", &Pendulum::m, 1.0, "kg", positive(), "mass [kg]");
    d.param("l", &Pendulum::l, 1.0, "m", positive(), "length [m]");
    d.param("g", &Pendulum::g, 10.0, "m/s^2", non_negative(), "gravity [m/s^2]");
    d.optional_param("b", &Pendulum::b, 0.0, "N m s/rad", non_negative(), "viscous friction at the joint [N m s/rad]");
    d.optional_param("cf", &Pendulum::cf, 0.0, "N m", non_negative(), "Coulomb friction at the joint [N m]");
    d.goal("angle_tolerance", &Pendulum::angle_tol, 5.0, "deg", positive(), "goal: |theta - 180 deg| <= this [deg]");
    d.goal("velocity_tolerance", &Pendulum::vel_tol, 5.0, "deg/s", positive(), "goal: |theta_dot| <= this [deg/s]");
    d.axis("theta", "rad", AxisType::angle, 5, 175, 10);
    if constexpr (Dims == 4) d.axis("x2", "rad", AxisType::angle, 5, 355, 10);
    d.axis("theta_dot", "rad/s", AxisType::bounded, -355, 355, 10);
    if constexpr (Dims == 4) d.axis("x4", "rad/s", AxisType::bounded, -355, 355, 10);
    d.action("torque", "N m", 5.0);
    d.hold(0.2);
    d.trial_seconds(10.0);
    // At rest but for theta_dot ~ U[-pi, pi) rad/s (the seed report's protocol); the
    // angles anywhere on the circle.
    d.start(kVel, -kPi, kPi);
    d.symmetric();
    d.hold_upright(0);
  }

  // e1: an external torque on the (only) joint, added to the motor's.
  template <class T>
  void deriv(const T* x, T u, T* dx, T e1 = T(0)) const {
    const T ml2 = static_cast<T>(m * l * l), mgl = static_cast<T>(m * g * l);
    for (int d = 0; d < Dims; ++d) dx[d] = T(0);
    dx[0] = x[kVel];
    T tau = u + e1;
    tau = tau - joint_friction<Math>(x[kVel], b, cf);
    dx[kVel] = Math::fnma(mgl, Math::sin(x[0]), tau) / ml2;
  }
  template <class T>
  bool in_goal(const T* x) const {
    const T e = wrap_pi<Math>(x[0] - static_cast<T>(kPi));
    return (Math::fabs(e) <= static_cast<T>(angle_tol)) & (Math::fabs(x[kVel]) <= static_cast<T>(vel_tol));
  }
  double energy(const double* x) const {
    return 0.5 * m * l * l * x[kVel] * x[kVel] - m * g * l * Math::cos(x[0]);
  }
  double tip_height(const double* x) const { return -l * Math::cos(x[0]); }
};

// Acrobot, the seed report's Eq. 3 with its typo fixed (the Coriolis term uses theta1_dot^2).
// theta1 from hanging down, theta2 relative to link 1; torque at the elbow.
template <class Math>
struct Acrobot {
  static constexpr int kDims = 4;
  double m1, l1, lc1, m2, l2, lc2, g, b1, b2, cf1, cf2, height, vel_tol;

  template <class D>
  static void declare(D& d) {
    d.plant("acrobot",
            "acrobot height task (seed report Eq. 3); torque at the elbow, goal tip height with near-zero velocity");
    d.param("m1", &Acrobot::m1, 1.0, "kg", positive(), "link 1 mass [kg]");
    d.param("l1", &Acrobot::l1, 1.0, "m", positive(), "link 1 length [m]");
    d.param("lc1", &Acrobot::lc1, 0.5, "m", non_negative(), "link 1 centre of mass [m]");
    d.param("m2", &Acrobot::m2, 1.0, "kg", positive(), "link 2 mass [kg]");
    d.param("l2", &Acrobot::l2, 2.0, "m", positive(), "link 2 length [m]");
    d.param("lc2", &Acrobot::lc2, 1.0, "m", non_negative(), "link 2 centre of mass [m]");
    d.param("g", &Acrobot::g, 9.8, "m/s^2", non_negative(), "gravity [m/s^2]");
    d.optional_param("b1", &Acrobot::b1, 0.0, "N m s/rad", non_negative(), "viscous friction at the shoulder [N m s/rad]");
    d.optional_param("b2", &Acrobot::b2, 0.0, "N m s/rad", non_negative(), "viscous friction at the elbow [N m s/rad]");
    d.optional_param("cf1", &Acrobot::cf1, 0.0, "N m", non_negative(), "Coulomb friction at the shoulder [N m]");
    d.optional_param("cf2", &Acrobot::cf2, 0.0, "N m", non_negative(), "Coulomb friction at the elbow [N m]");
    d.goal("height", &Acrobot::height, 2.0, "m", any(), "goal: tip height above the base >= this [m]");
    d.goal("velocity_tolerance", &Acrobot::vel_tol, 10.0, "deg/s", positive(),
           "goal: |theta1_dot|, |theta2_dot| <= this [deg/s]");
    d.axis("theta1", "rad", AxisType::angle, 5, 175, 10);
    d.axis("theta2", "rad", AxisType::angle, 5, 355, 10);
    d.axis("theta1_dot", "rad/s", AxisType::bounded, -715, 715, 10);
    d.axis("theta2_dot", "rad/s", AxisType::bounded, -1615, 1615, 10);
    d.action("torque", "N m", 5.0);
    d.hold(0.2);
    d.trial_seconds(20.0);
    d.start(2, 0.0, 0.0);  // at rest, the angles anywhere (the seed report's protocol)
    d.start(3, 0.0, 0.0);
    d.symmetric();
  }

  // e1: an external torque on the shoulder (unactuated) joint; the elbow's external
  // torque just adds to u. Eq. 3 is the e1 = 0 case of solving
  //   d1 q1'' + d2 q2'' + phi1 = e1,   d2 q1'' + d22 q2'' + h2 + phi2 = u.
  template <class T>
  void deriv(const T* x, T u, T* dx, T e1 = T(0)) const {
    e1 = e1 - joint_friction<Math>(x[2], b1, cf1);
    u = u - joint_friction<Math>(x[3], b2, cf2);
    const T I1 = static_cast<T>(m1 * l1 * l1 / 12.0), I2 = static_cast<T>(m2 * l2 * l2 / 12.0);
    const T a = static_cast<T>(m2 * l1 * lc2);
    T s2, c2, s1, c1, s12, c12;
    Math::sincos(x[1], s2, c2);
    Math::sincos(x[0], s1, c1);
    Math::sincos(x[0] + x[1], s12, c12);
    (void)c1;
    (void)c12;
    const T d1 = static_cast<T>(m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2)) + T(2) * a * c2 + I1 + I2;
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
    const T tip = -static_cast<T>(l1) * Math::cos(x[0]) - static_cast<T>(l2) * Math::cos(x[0] + x[1]);
    // Bitwise & rather than && keeps the test branch-free so it vectorises.
    return (tip >= static_cast<T>(height)) & (Math::fabs(x[2]) <= static_cast<T>(vel_tol)) &
           (Math::fabs(x[3]) <= static_cast<T>(vel_tol));
  }
  // in_goal's velocity half, the same comparisons: nearly every state tested fails it,
  // and it needs no cosine.
  template <class T>
  bool maybe_in_goal(const T* x) const {
    return (Math::fabs(x[2]) <= static_cast<T>(vel_tol)) & (Math::fabs(x[3]) <= static_cast<T>(vel_tol));
  }
  double energy(const double* x) const {
    const double I1 = m1 * l1 * l1 / 12.0, I2 = m2 * l2 * l2 / 12.0, a = m2 * l1 * lc2;
    const double c2 = Math::cos(x[1]);
    const double d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2) + 2 * a * c2 + I1 + I2;
    const double d12 = m2 * lc2 * lc2 + a * c2 + I2, d22 = m2 * lc2 * lc2 + I2;
    const double kinetic = 0.5 * d11 * x[2] * x[2] + d12 * x[2] * x[3] + 0.5 * d22 * x[3] * x[3];
    const double potential = -(m1 * lc1 + m2 * l1) * g * Math::cos(x[0]) - m2 * lc2 * g * Math::cos(x[0] + x[1]);
    return kinetic + potential;
  }
  double tip_height(const double* x) const { return -l1 * Math::cos(x[0]) - l2 * Math::cos(x[0] + x[1]); }
};

// Test ladder: x_dot = u (1-D) and x_ddot = u (2-D), goal |x| <= tol (and |v| <= tol).
template <int Dims, class Math>
struct Integrator {
  static constexpr int kDims = Dims;
  double tol;

  template <class D>
  static void declare(D& d) {
    d.plant("integrator", "test plant: x_dot = u (1-D) or x_ddot = u (2-D, state x, v); goal |x| (and |v|) <= tolerance");
    d.goal("tolerance", &Integrator::tol, 0.05, "", positive(), "goal: |x| (and |v|) <= this");
    d.axis("x", "rad", AxisType::bounded, -1, 1, 0.1);
    if constexpr (Dims == 2) d.axis("v", "rad/s", AxisType::bounded, -1, 1, 0.1);
    d.action("torque", "N m", 1.0);
    d.hold(0.2);
    d.trial_seconds(10.0);  // starts anywhere on the grid
    d.symmetric();
  }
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
    bool in = Math::fabs(x[0]) <= static_cast<T>(tol);
    if constexpr (Dims == 2) in = in & (Math::fabs(x[1]) <= static_cast<T>(tol));
    return in;
  }
  double energy(const double* x) const { return Dims == 2 ? 0.5 * x[1] * x[1] : 0.0; }
  double tip_height(const double* x) const { return x[0]; }
};

// The registered models: one template over the Math policy each (tern/plants/declare.hpp).
template <class Math>
using Pendulum2 = Pendulum<2, Math>;
template <class Math>
using Pendulum4 = Pendulum<4, Math>;
template <class Math>
using Integrator1 = Integrator<1, Math>;
template <class Math>
using Integrator2 = Integrator<2, Math>;

// One classical RK4 step of h for the n-dimensional state x (n <= 4), the input held:
// f(s, k) writes the derivative at s into k. The simulator's plant step and the
// firmware image's, in one place (same operations, same order); T is the scalar (double
// there, float for a firmware's prediction on a single-precision FPU).
template <class T, class F>
void rk4(F&& f, uint32_t n, T* x, T h) {
  T k1[4], k2[4], k3[4], k4[4], y[4] = {T(0), T(0), T(0), T(0)};  // y past n: defined, unused
  f(x, k1);
  for (uint32_t d = 0; d < n; ++d) y[d] = x[d] + T(0.5) * h * k1[d];
  f(y, k2);
  for (uint32_t d = 0; d < n; ++d) y[d] = x[d] + T(0.5) * h * k2[d];
  f(y, k3);
  for (uint32_t d = 0; d < n; ++d) y[d] = x[d] + h * k3[d];
  f(y, k4);
  for (uint32_t d = 0; d < n; ++d) x[d] += h / T(6) * (k1[d] + T(2) * k2[d] + T(2) * k3[d] + k4[d]);
}

// rk4 of the states x[live[0 .. count)] (count <= N), stage by stage across them: each
// state's operations are rk4's, in its order, so its bits are too; f(i, s, k) is state i's
// derivative. The states' chains are independent, so a core overlaps one state's
// derivative (the libm calls that wait on their latency) with another's: the generator's
// care region steps its closed-loop runs this way (tern/gen/care.hpp).
template <uint32_t N, class T, class F>
void rk4_each(F&& f, uint32_t n, const uint32_t* live, uint32_t count, T (*x)[4], T h) {
  T k1[N][4], k2[N][4], k3[N][4], k4[N][4], y[N][4] = {};  // y past n: defined, unused
  for (uint32_t i = 0; i < count; ++i) f(live[i], x[live[i]], k1[i]);
  for (uint32_t i = 0; i < count; ++i)
    for (uint32_t d = 0; d < n; ++d) y[i][d] = x[live[i]][d] + T(0.5) * h * k1[i][d];
  for (uint32_t i = 0; i < count; ++i) f(live[i], y[i], k2[i]);
  for (uint32_t i = 0; i < count; ++i)
    for (uint32_t d = 0; d < n; ++d) y[i][d] = x[live[i]][d] + T(0.5) * h * k2[i][d];
  for (uint32_t i = 0; i < count; ++i) f(live[i], y[i], k3[i]);
  for (uint32_t i = 0; i < count; ++i)
    for (uint32_t d = 0; d < n; ++d) y[i][d] = x[live[i]][d] + h * k3[i][d];
  for (uint32_t i = 0; i < count; ++i) f(live[i], y[i], k4[i]);
  for (uint32_t i = 0; i < count; ++i)
    for (uint32_t d = 0; d < n; ++d)
      x[live[i]][d] += h / T(6) * (k1[i][d] + T(2) * k2[i][d] + T(2) * k3[i][d] + k4[i][d]);
}

}  // namespace tern::plants
