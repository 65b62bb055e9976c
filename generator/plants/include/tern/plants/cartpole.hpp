// Cart-pole swing-up: a uniform pole hinged on a cart that a horizontal force pushes
// along a track. Freestanding C++17 like the other models (tern/plants/dynamics.hpp,
// tern/plants/declare.hpp): the Math policy brings sin/cos/fabs/floor.
//
// Parameters: the classic benchmark (Barto, Sutton & Anderson 1983; the same numbers
// as the common "CartPole" environments): cart 1.0 kg, pole 0.1 kg, pole half-length
// 0.5 m (the pole is 1 m long), g = 9.8 m/s^2, force +-10 N, track +-2.4 m. The 1983
// task is balancing from near upright; here the pole starts hanging and must be swung
// up and stopped near upright.
//
// Equations of motion: frictionless, uniform pole (inertia about its centre
// mp (2l)^2 / 12 = mp l^2 / 3), as in R. V. Florian, "Correct equations for the
// dynamics of the cart-pole system" (2007), there with theta measured from
// upright. Here theta is measured from hanging down (theta = pi is upright) with the
// pole's centre at (x + l sin theta, -l cos theta): the Lagrangian
//   T = 1/2 (mc + mp) x'^2 + mp l cos(theta) x' theta' + 1/2 (4/3) mp l^2 theta'^2,
//   V = -mp g l cos(theta)
// gives the two rows solved in deriv():
//   (mc + mp) x''     + mp l cos(theta) theta''  = F + mp l sin(theta) theta'^2
//   mp l cos(theta) x'' + (4/3) mp l^2 theta''     = -mp g l sin(theta) + e1
// With theta = pi - phi these are Florian's frictionless equations (mu_c = mu_p = 0):
// his phi is measured from upright and grows clockwise (the pole leaning towards +x),
// this theta grows counterclockwise.
//
// State (x, theta, x_dot, theta_dot). Symmetric under full negation: (x, theta, x_dot,
// theta_dot, F) -> -(...) maps solutions onto solutions (the mirror image of the cart
// about the track's centre), and the goal set is symmetric, so one half of the theta
// axis can be stored (a mirror axis).
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "tern/plants/declare.hpp"
#include "tern/plants/dynamics.hpp"

namespace tern::plants {

template <class Math>
struct CartPole {
  static constexpr int kDims = 4;
  double mc, mp, l, g;                             // plant: cart mass, pole mass, pole half-length, gravity
  double angle_tol, vel_tol, cart_vel_tol;          // goal [rad, rad/s, m/s]

  template <class D>
  static void declare(D& d) {
    d.plant("cartpole",
            "cart-pole swing-up (Barto, Sutton & Anderson 1983 parameters; Florian's frictionless equations): "
            "theta from hanging down, force on the cart, goal upright and nearly still");
    d.param("mc", &CartPole::mc, 1.0, "kg", positive(), "cart mass [kg]");
    d.param("mp", &CartPole::mp, 0.1, "kg", positive(), "pole mass [kg]");
    d.param("l", &CartPole::l, 0.5, "m", positive(), "pole half-length: pivot to the pole's centre [m]");
    d.param("g", &CartPole::g, 9.8, "m/s^2", non_negative(), "gravity [m/s^2]");
    d.goal("angle_tolerance", &CartPole::angle_tol, 12.0, "deg", positive(), "goal: |theta - 180 deg| <= this [deg]");
    d.goal("velocity_tolerance", &CartPole::vel_tol, 60.0, "deg/s", positive(), "goal: |theta_dot| <= this [deg/s]");
    d.goal("cart_velocity_tolerance", &CartPole::cart_vel_tol, 0.5, "m/s", positive(),
           "goal: |x_dot| <= this [m/s]");
    // The grid: the track is the x axis (leaving it fails the hold in the solver); theta
    // over half a turn (mirror). Velocity ranges from simulated swing-ups: the fastest
    // bang-bang ones on the track (about 1.5-1.6 s) reach |x_dot| 3.3 m/s and |theta_dot|
    // 400 deg/s; a grid that stops x_dot at 2.5 m/s costs about 0.8 s. The default grid
    // (437,784 nodes) with dt = 0.05 s and gamma = 0.975 reaches the goal in 400/400
    // trials at 20 and 200 Hz, median 1.55 and 1.52 s (models branch study).
    d.axis("x", "m", AxisType::bounded, -2.4, 2.4, 0.3);
    d.axis("theta", "rad", AxisType::angle, 3.75, 176.25, 7.5);
    d.axis("x_dot", "m/s", AxisType::bounded, -3.5, 3.5, 0.25);
    d.axis("theta_dot", "rad/s", AxisType::bounded, -450, 450, 25);
    d.action("force", "N", 10.0);
    d.hold(0.05);
    d.trial_seconds(10.0);
    // Hanging at rest near the centre of the track.
    d.start(0, -0.2, 0.2);
    d.start(1, -0.1, 0.1);
    d.start(2, 0.0, 0.0);
    d.start(3, 0.0, 0.0);
    d.limit(0, -2.4, 2.4);  // the track: tern sim fails a trial that leaves it
    d.symmetric();
    d.hold_upright(1);
  }

  // e1: an external torque on the pole's hinge (the only joint; a disturbance force on
  // the cart just adds to u).
  template <class T>
  void deriv(const T* x, T u, T* dx, T e1 = T(0)) const {
    T s, c;
    Math::sincos(x[1], s, c);
    const T w = x[3];
    const T a11 = static_cast<T>(mc + mp), mpl = static_cast<T>(mp * l);
    const T a12 = mpl * c, a22 = static_cast<T>(4.0 / 3.0 * mp * l * l);
    const T f1 = u + mpl * s * w * w;
    const T f2 = e1 - static_cast<T>(mp * g * l) * s;
    const T det = a11 * a22 - a12 * a12;  // mp l^2 (4/3 (mc + mp) - mp cos^2) > 0
    dx[0] = x[2];
    dx[1] = w;
    dx[2] = (a22 * f1 - a12 * f2) / det;
    dx[3] = (a11 * f2 - a12 * f1) / det;
  }

  template <class T>
  bool in_goal(const T* x) const {
    const T e = wrap_pi<Math>(x[1] - static_cast<T>(kPi));
    // Bitwise & rather than && keeps the test branch-free so it vectorises.
    return (Math::fabs(e) <= static_cast<T>(angle_tol)) & (Math::fabs(x[3]) <= static_cast<T>(vel_tol)) &
           (Math::fabs(x[2]) <= static_cast<T>(cart_vel_tol));
  }

  double energy(const double* x) const {
    const double c = Math::cos(x[1]);
    const double kinetic = 0.5 * (mc + mp) * x[2] * x[2] + mp * l * c * x[2] * x[3] +
                           0.5 * (4.0 / 3.0) * mp * l * l * x[3] * x[3];
    return kinetic - mp * g * l * c;
  }
  // Height of the pole's tip above the pivot [m]: 2l upright, -2l hanging.
  double tip_height(const double* x) const { return -2.0 * l * Math::cos(x[1]); }
};

}  // namespace tern::plants
