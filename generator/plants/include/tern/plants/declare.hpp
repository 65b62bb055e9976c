// How a plant describes itself to tern: one header per plant, freestanding C++17.
//
// A plant is a class template over a Math policy (see tern/plants/dynamics.hpp for
// the Math contract: sin, cos, sincos, fabs, floor, fnma), so the same source runs
// in the solver's float lanes, in the simulator's double and on a microcontroller:
//
//   template <class Math>
//   struct CartPole {
//     static constexpr int kDims = 4;            // state dimension, 1 to 4
//     double mc, mp, l, g, angle_tol;            // filled in from the spec
//
//     template <class D> static void declare(D& d) {
//       d.plant("cartpole", "cart-pole swing-up");
//       d.param("mc", &CartPole::mc, 1.0, "kg", tern::plants::positive(), "cart mass");
//       d.goal("angle_tolerance", &CartPole::angle_tol, 12.0, "deg", tern::plants::positive(), "...");
//       d.axis("x", "m", tern::plants::AxisType::bounded, -2.4, 2.4, 0.2);
//       d.axis("theta", "rad", tern::plants::AxisType::angle, 0, 360, 5);   // spec units: deg
//       ...
//       d.action("force", "N", 10.0);
//       d.hold(0.1);                     // default hold time [s]
//       d.start(1, -0.1, 0.1);           // tern sim's start box on axis 1 [rad]
//       d.symmetric();                   // f(-x, -u) = -f(x, u) and goal(-x) = goal(x)
//       d.limit(0, -2.4, 2.4);           // a physical limit [model units]: tern sim fails a
//                                        // trial whose true state leaves it (the track's end)
//     }
//     // Either continuous dynamics, integrated by tern's sub-stepped RK4 (the goal is
//     // tested after every sub-step) ...
//     template <class T> void deriv(const T* x, T u, T* dx) const;
//     // ... or a discrete step over one hold of h seconds, used as it is (the goal is
//     // tested after it):
//     // template <class T> void step(T* x, T u, T h) const;
//     template <class T> bool in_goal(const T* x) const;
//   };
//
// Units. A parameter whose unit is "deg" or "deg/s" is written in degrees in specs
// and reaches the member in radians (value * pi / 180); every other unit reaches the
// member as written. An axis whose unit is "rad" or "rad/s" is angular: specs give it
// in degrees by default (unit = "deg") or in radians; any other unit ("m", "m/s") is
// used as it is. Axis defaults (min, max, step) are in the spec's default unit.
//
// A parameter declared with d.optional_param() instead of d.param() (same arguments)
// is written to a spec only when it differs from its default: a plant can gain one
// (e.g. joint friction, default 0) without changing existing specs and their hashes.
//
// Optional members, found when present:
//   template <class T> void deriv(const T* x, T u, T* dx, T e1) const;  // external torque on joint 1
//   double energy(const double* x) const;       // tests
//   double tip_height(const double* x) const;   // with a "height" goal parameter: tern sim's height metric
//   template <class T> bool maybe_in_goal(const T* x) const;  // true wherever in_goal is, and
//       // cheaper (e.g. in_goal's velocity half, without its trigonometry): where it is false on
//       // every state the solver is about to test, in_goal is not evaluated. Write it with the
//       // same comparisons in_goal makes, so that in_goal(x) implies it exactly.
//
// Nothing here allocates or needs a library: the firmware image calls declare() with
// configure() below to build its plant model from the spec's values.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace tern::plants {

enum class AxisType : uint8_t {
  angle = 0,    // wraps: a periodic or mirror axis of the grid
  bounded = 1,  // a range: leaving it ends the hold (exit) or clips (saturate), per the spec
};

// A parameter's valid values: [lo, hi], each end open or closed.
struct Range {
  double lo, hi;
  bool lo_open, hi_open;
  constexpr bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
};
inline constexpr double kInf = __builtin_huge_val();
constexpr Range any() { return Range{-kInf, kInf, true, true}; }
constexpr Range positive() { return Range{0.0, kInf, true, true}; }
constexpr Range non_negative() { return Range{0.0, kInf, false, true}; }
constexpr Range closed(double lo, double hi) { return Range{lo, hi, false, false}; }

inline constexpr double kRadPerDeg = 3.14159265358979323846 / 180.0;

// "deg" and "deg/s": degrees in the spec, radians in the member.
constexpr bool is_degrees(const char* unit) {
  return unit && unit[0] == 'd' && unit[1] == 'e' && unit[2] == 'g' && (unit[3] == 0 || unit[3] == '/');
}

// Every declaration call, ignored: a visitor derives from it and declares the calls
// it reads (hiding these).
struct IgnoreDeclaration {
  void plant(const char*, const char*) {}
  template <class Member>
  void param(const char*, Member, double, const char*, Range, const char*) {}
  template <class Member>
  void optional_param(const char*, Member, double, const char*, Range, const char*) {}
  template <class Member>
  void goal(const char*, Member, double, const char*, Range, const char*) {}
  void axis(const char*, const char*, AxisType, double, double, double) {}
  void action(const char*, const char*, double) {}
  void hold(double) {}
  void start(int, double, double) {}
  void limit(int, double, double) {}
  void trial_seconds(double) {}
  void symmetric() {}
  void hold_upright(int) {}
};

// Sets a model's members from values in declaration order (plant parameters first,
// then goal parameters), converting degrees to radians. The firmware image's model
// of a plant: `configure<P>(values, count)`; every declaration call but param() and
// goal() is ignored. Returns false when count differs from the declared parameters.
template <class P>
struct Configurer : IgnoreDeclaration {
  P* model;
  const double* values;
  size_t count;
  size_t next = 0;
  bool ok = true;
  void set(double P::*member, const char* unit) {
    if (next >= count) {
      ok = false;
      return;
    }
    const double v = values[next++];
    model->*member = is_degrees(unit) ? v * kRadPerDeg : v;
  }
  void param(const char*, double P::*member, double, const char* unit, Range, const char*) { set(member, unit); }
  void optional_param(const char* n, double P::*m, double d, const char* u, Range r, const char* doc) {
    param(n, m, d, u, r, doc);
  }
  void goal(const char*, double P::*member, double, const char* unit, Range, const char*) { set(member, unit); }
};

// Plant parameters and goal parameters are configured in two passes so that their
// order in `values` is: every param() in declaration order, then every goal().
template <class P>
struct ParamsFirst : Configurer<P> {
  bool goals = false;
  void param(const char* n, double P::*m, double d, const char* u, Range r, const char* doc) {
    if (!goals) Configurer<P>::param(n, m, d, u, r, doc);
  }
  void optional_param(const char* n, double P::*m, double d, const char* u, Range r, const char* doc) {
    param(n, m, d, u, r, doc);
  }
  void goal(const char* n, double P::*m, double d, const char* u, Range r, const char* doc) {
    if (goals) Configurer<P>::goal(n, m, d, u, r, doc);
  }
};

template <class P>
bool configure(P& model, const double* values, size_t count) {
  ParamsFirst<P> c{};
  c.model = &model;
  c.values = values;
  c.count = count;
  P::declare(c);
  c.goals = true;
  P::declare(c);
  return c.ok && c.next == count;
}

// What a model provides, detected at compile time (no <type_traits>: freestanding).
namespace detail {
template <class...>
using void_t = void;
template <class T>
T&& val();
template <class P, class = void>
struct has_deriv { static constexpr bool value = false; };
template <class P>
struct has_deriv<P, void_t<decltype(val<const P&>().deriv(val<const double*>(), 0.0, val<double*>()))>> {
  static constexpr bool value = true;
};
template <class P, class = void>
struct has_deriv_e1 { static constexpr bool value = false; };
template <class P>
struct has_deriv_e1<P, void_t<decltype(val<const P&>().deriv(val<const double*>(), 0.0, val<double*>(), 0.0))>> {
  static constexpr bool value = true;
};
template <class P, class = void>
struct has_step { static constexpr bool value = false; };
template <class P>
struct has_step<P, void_t<decltype(val<const P&>().step(val<double*>(), 0.0, 0.0))>> {
  static constexpr bool value = true;
};
template <class P, class = void>
struct has_in_goal { static constexpr bool value = false; };
template <class P>
struct has_in_goal<P, void_t<decltype(bool(val<const P&>().in_goal(val<const double*>())))>> {
  static constexpr bool value = true;
};
template <class P, class = void>
struct has_maybe_in_goal { static constexpr bool value = false; };
template <class P>
struct has_maybe_in_goal<P, void_t<decltype(bool(val<const P&>().maybe_in_goal(val<const double*>())))>> {
  static constexpr bool value = true;
};
template <class P, class = void>
struct has_energy { static constexpr bool value = false; };
template <class P>
struct has_energy<P, void_t<decltype(double(val<const P&>().energy(val<const double*>())))>> {
  static constexpr bool value = true;
};
template <class P, class = void>
struct has_tip_height { static constexpr bool value = false; };
template <class P>
struct has_tip_height<P, void_t<decltype(double(val<const P&>().tip_height(val<const double*>())))>> {
  static constexpr bool value = true;
};
}  // namespace detail

template <class P>
inline constexpr bool is_discrete = detail::has_step<P>::value;
template <class P>
inline constexpr bool has_joint1_input = detail::has_deriv_e1<P>::value;
template <class P>
inline constexpr bool has_maybe_in_goal = detail::has_maybe_in_goal<P>::value;
template <class P>
inline constexpr bool has_energy = detail::has_energy<P>::value;
template <class P>
inline constexpr bool has_tip_height = detail::has_tip_height<P>::value;

// The contract, checked where a model is used, with the missing piece named.
template <class P>
constexpr bool check_model() {
  static_assert(P::kDims >= 1 && P::kDims <= 4, "a tern plant has 1 to 4 state dimensions (static constexpr int kDims)");
  static_assert(detail::has_in_goal<P>::value,
                "a tern plant needs its goal set: template <class T> bool in_goal(const T* x) const");
  static_assert(detail::has_deriv<P>::value || detail::has_step<P>::value,
                "a tern plant needs its dynamics: template <class T> void deriv(const T* x, T u, T* dx) const "
                "(continuous) or template <class T> void step(T* x, T u, T h) const (discrete)");
  static_assert(!(detail::has_deriv<P>::value && detail::has_step<P>::value),
                "a tern plant gives deriv() or step(), not both: tern could not know which to use");
  return true;
}

}  // namespace tern::plants
