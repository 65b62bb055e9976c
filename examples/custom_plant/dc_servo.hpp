// A geared DC motor turning a load to a target angle: the position servo of every
// valve, gimbal and robot joint, driven here by a full-bridge at -V, 0 or +V.
// State: theta, the shaft angle from the target [rad] (it wraps: either way round
// is allowed), and omega, its speed [rad/s]. Armature inductance is neglected:
//   J omega' = K i - b omega,   i = (u - K omega) / R.
// With u = 0 the bridge shorts the winding: back-EMF braking. Written only against
// the installed tern (tern/plants/declare.hpp); examples/custom_plant/README.md.
#pragma once

#include "tern/plants/declare.hpp"

namespace servo {

template <class Math>
struct DcServo {
  static constexpr int kDims = 2;
  double K, R, J, b, angle_tol, speed_tol;

  template <class D>
  static void declare(D& d) {
    using namespace tern::plants;
    d.plant("dc-servo", "geared DC motor position servo: reach the target angle and stop there");
    d.param("K", &DcServo::K, 0.5, "N m/A", positive(), "torque constant = back-EMF constant, at the output shaft");
    d.param("R", &DcServo::R, 2.0, "ohm", positive(), "winding resistance");
    d.param("J", &DcServo::J, 0.02, "kg m^2", positive(), "inertia of rotor and load, at the output shaft");
    d.param("b", &DcServo::b, 0.01, "N m s/rad", non_negative(), "viscous friction");
    d.goal("angle_tolerance", &DcServo::angle_tol, 3.0, "deg", positive(), "goal: |theta| <= this");
    d.goal("speed_tolerance", &DcServo::speed_tol, 30.0, "deg/s", positive(), "goal: |omega| <= this");
    d.axis("theta", "rad", AxisType::angle, 1, 179, 2);         // spec: deg; mirror: [0, 180] stored
    d.axis("omega", "rad/s", AxisType::bounded, -700, 700, 10);  // spec: deg/s
    d.action("voltage", "V", 6.0);
    d.hold(0.02);           // 50 Hz control
    d.trial_seconds(3.0);
    d.start(1, 0.0, 0.0);   // tern sim: at rest, anywhere on the circle
    d.symmetric();          // f(-x, -u) = -f(x, u): half the table
  }
  template <class T>
  void deriv(const T* x, T u, T* dx) const {
    const T k = static_cast<T>(K), r = static_cast<T>(R);
    dx[0] = x[1];
    dx[1] = (k * (u - k * x[1]) / r - static_cast<T>(b) * x[1]) / static_cast<T>(J);
  }
  template <class T>
  bool in_goal(const T* x) const {
    const T two_pi = static_cast<T>(2.0 * 3.14159265358979323846);
    T e = x[0] - two_pi * Math::floor(x[0] / two_pi);  // [0, 2 pi)
    e = e > static_cast<T>(3.14159265358979323846) ? e - two_pi : e;
    const bool there = Math::fabs(e) <= static_cast<T>(angle_tol), still = Math::fabs(x[1]) <= static_cast<T>(speed_tol);
    return there & still;  // & rather than &&: branch-free, so the solver's lanes vectorise
  }
};

}  // namespace servo
