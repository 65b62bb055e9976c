// Rotary (Furuta) pendulum swing-up: a horizontal arm turned by a DC motor about a
// vertical axis, and a pendulum hinged at the arm's tip swinging in the plane normal to
// the arm. Freestanding C++17 like the other models (tern/plants/dynamics.hpp,
// tern/plants/declare.hpp): the Math policy brings sin/cos/fabs/floor.
//
// Parameters: the Quanser QUBE-Servo 2 with its rotary pendulum module, as given (from
// memory, not re-checked against the documents) in the QUBE-Servo 2 user manual and
// Quanser's rotary pendulum courseware:
//   rotary arm    mr = 0.095 kg, Lr = 0.085 m (pivot to the pendulum's hinge)
//   pendulum      mp = 0.024 kg, Lp = 0.129 m (hinge to tip)
//   motor         Rm = 8.4 ohm, kt = 0.042 N m/A, km = 0.042 V s/rad
//   rotor + hub   Jm = 4.0e-6 kg m^2 (motor rotor) + Jh = 0.6e-6 kg m^2 (hub): 4.6e-6
//   damping       Dr = 5e-4 N m s/rad (arm): UNSURE, the courseware's value as recalled
//                 (it may be 1.5e-3); Dp = 1e-5 N m s/rad (pendulum): NOT from Quanser,
//                 chosen so that the free pendulum rings for tens of seconds, as the real
//                 one does (a recalled 5e-4 would stop it within a second).
//   g = 9.81 m/s^2
// Both links are uniform rods hinged at one end: arm inertia about the motor axis
// mr Lr^2 / 3, pendulum inertia about its hinge Jp = mp Lp^2 / 3, its centre at Lp / 2.
// (Quanser's workbook writes Jr = mr Lr^2 / 12, the inertia about the arm's centre.)
//
// Equations of motion (Lagrange; the uniform-rod case of B. S. Cazzolato and Z. Prime,
// "On the dynamics of the Furuta pendulum", J. Control Sci. Eng. 2011, with the
// pendulum's inertia about its own axis zero). alpha: arm angle, theta: pendulum angle
// from hanging down (theta = pi upright), positive when the pendulum swings towards the
// arm's positive direction of travel. With J0 = Jm + mr Lr^2 / 3 + mp Lr^2,
// h = mp Lr Lp / 2, s = sin(theta), c = cos(theta):
//   (J0 + Jp s^2) alpha'' + h c theta'' = tau - Dr alpha' - 2 Jp s c alpha' theta' + h s theta'^2
//   h c alpha''         + Jp theta''    = -Dp theta' + Jp s c alpha'^2 - mp g (Lp / 2) s
// with the motor's torque tau = kt (V - km alpha') / Rm (the winding's inductance,
// a 0.1 ms electrical time constant, is neglected).
//
// Input: the motor voltage, +-V. The default 10 V is, as far as recalled, the largest
// command Quanser's QUBE-Servo 2 courseware applies (check the unit's manual before
// running a policy on hardware: this is not a checked rating). Minimum-time swing-ups
// from hanging at rest take about 0.5 s at 10 V and 0.95 s at 5 V (tern's policies on
// the default grid; stall torque 0.05 N m at 10 V against the pendulum's 0.015 N m of
// gravity torque).
//
// State (alpha, theta, alpha_dot, theta_dot). The arm angle does not enter the dynamics
// or the goal: the arm turns freely (the model has no cable stop; a real unit may).
// Symmetric under full negation of state and voltage.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "tern/plants/declare.hpp"
#include "tern/plants/dynamics.hpp"

namespace tern::plants {

template <class Math>
struct Furuta {
  static constexpr int kDims = 4;
  double mr, lr, mp, lp, jm, rm, kt, km, dr, dp, g;  // plant
  double angle_tol, vel_tol, arm_vel_tol;           // goal [rad, rad/s, rad/s]

  template <class D>
  static void declare(D& d) {
    d.plant("furuta",
            "rotary (Furuta) pendulum swing-up, Quanser QUBE-Servo 2 parameters: motor voltage on the arm, "
            "theta from hanging down, goal upright and nearly still");
    d.param("mr", &Furuta::mr, 0.095, "kg", positive(), "rotary arm mass [kg]");
    d.param("lr", &Furuta::lr, 0.085, "m", positive(), "rotary arm length, motor axis to the pendulum's hinge [m]");
    d.param("mp", &Furuta::mp, 0.024, "kg", positive(), "pendulum mass [kg]");
    d.param("lp", &Furuta::lp, 0.129, "m", positive(), "pendulum length, hinge to tip [m]");
    d.param("jm", &Furuta::jm, 4.6e-6, "kg m^2", non_negative(), "motor rotor and hub inertia [kg m^2]");
    d.param("rm", &Furuta::rm, 8.4, "ohm", positive(), "motor terminal resistance [ohm]");
    d.param("kt", &Furuta::kt, 0.042, "N m/A", non_negative(), "motor torque constant [N m/A]");
    d.param("km", &Furuta::km, 0.042, "V s/rad", non_negative(), "motor back-EMF constant [V s/rad]");
    d.param("dr", &Furuta::dr, 5e-4, "N m s/rad", non_negative(), "arm viscous damping [N m s/rad]");
    d.param("dp", &Furuta::dp, 1e-5, "N m s/rad", non_negative(), "pendulum viscous damping [N m s/rad]");
    d.param("g", &Furuta::g, 9.81, "m/s^2", non_negative(), "gravity [m/s^2]");
    // Tight enough that a balance controller can take over (the minimum-time policy
    // enters the goal set at its edge): 10 deg, 100 deg/s, 360 deg/s are reached about
    // 0.04 s sooner.
    d.goal("angle_tolerance", &Furuta::angle_tol, 5.0, "deg", positive(), "goal: |theta - 180 deg| <= this [deg]");
    d.goal("velocity_tolerance", &Furuta::vel_tol, 50.0, "deg/s", positive(), "goal: |theta_dot| <= this [deg/s]");
    d.goal("arm_velocity_tolerance", &Furuta::arm_vel_tol, 180.0, "deg/s", positive(),
           "goal: |alpha_dot| <= this [deg/s]");
    // The arm angle is free and enters neither the dynamics nor the goal: one node
    // (a periodic axis of one 360-degree cell) is enough. theta over half a turn (mirror).
    // Velocity ranges from simulated swing-ups at 10 V: the fastest (about 0.45-0.5 s)
    // reach |alpha_dot| 800-1130 deg/s and |theta_dot| 1000-1370 deg/s (the pendulum
    // passes the bottom at 1230 deg/s with the energy of upright); stopping alpha_dot at
    // 800 deg/s costs about 0.05 s. The default grid (185,220 nodes) with dt = 0.02 s and
    // gamma = 0.95 reaches the goal in 400/400 trials at 50 and 500 Hz, median 0.49 and
    // 0.48 s (models branch study).
    d.axis("alpha", "rad", AxisType::angle, 0, 0, 360);
    d.axis("theta", "rad", AxisType::angle, 2.5, 177.5, 5);
    d.axis("alpha_dot", "rad/s", AxisType::bounded, -1200, 1200, 50);
    d.axis("theta_dot", "rad/s", AxisType::bounded, -1300, 1300, 25);
    d.action("voltage", "V", 10.0);
    d.hold(0.02);
    d.trial_seconds(10.0);
    // Hanging at rest, the arm anywhere.
    d.start(1, -0.1, 0.1);
    d.start(2, 0.0, 0.0);
    d.start(3, 0.0, 0.0);
    d.symmetric();
    d.hold_upright(1);
  }

  // e1: an external torque on the first joint (the arm's, i.e. on the motor shaft); a
  // disturbance on the actuated joint in volts would just add to u.
  template <class T>
  void deriv(const T* x, T u, T* dx, T e1 = T(0)) const {
    T s, c;
    Math::sincos(x[1], s, c);
    const T ad = x[2], td = x[3];
    const T jp = static_cast<T>(mp * lp * lp / 3.0);
    const T h = static_cast<T>(mp * lr * lp * 0.5);
    const T j0 = static_cast<T>(jm + mr * lr * lr / 3.0 + mp * lr * lr);
    const T m11 = j0 + jp * s * s, m12 = h * c;
    const T tau = static_cast<T>(kt / rm) * (u - static_cast<T>(km) * ad);
    const T jsc = jp * s * c;
    const T r1 = tau + e1 - static_cast<T>(dr) * ad - T(2) * jsc * ad * td + h * s * td * td;
    const T r2 = jsc * ad * ad - static_cast<T>(dp) * td - static_cast<T>(mp * g * lp * 0.5) * s;
    const T det = m11 * jp - m12 * m12;  // > 0: Jp (J0 - h^2 / Jp) > 0 as J0 >= mp Lr^2 > h^2 / Jp
    dx[0] = ad;
    dx[1] = td;
    dx[2] = (jp * r1 - m12 * r2) / det;
    dx[3] = (m11 * r2 - m12 * r1) / det;
  }

  template <class T>
  bool in_goal(const T* x) const {
    const T e = wrap_pi<Math>(x[1] - static_cast<T>(kPi));
    // Bitwise & rather than && keeps the test branch-free so it vectorises.
    return (Math::fabs(e) <= static_cast<T>(angle_tol)) & (Math::fabs(x[3]) <= static_cast<T>(vel_tol)) &
           (Math::fabs(x[2]) <= static_cast<T>(arm_vel_tol));
  }

  // Kinetic plus potential energy of the links (the motor's electrical side excluded).
  double energy(const double* x) const {
    const double s = Math::sin(x[1]), c = Math::cos(x[1]);
    const double jp = mp * lp * lp / 3.0, h = mp * lr * lp * 0.5, j0 = jm + mr * lr * lr / 3.0 + mp * lr * lr;
    const double kinetic = 0.5 * (j0 + jp * s * s) * x[2] * x[2] + h * c * x[2] * x[3] + 0.5 * jp * x[3] * x[3];
    return kinetic - mp * g * lp * 0.5 * c;
  }
  // Height of the pendulum's tip above its hinge [m].
  double tip_height(const double* x) const { return -lp * Math::cos(x[1]); }
};

}  // namespace tern::plants
