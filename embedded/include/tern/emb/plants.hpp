// tern embedded: the plant models of the firmware image, in double, as the host
// simulator integrates them.
//
// Copies of the double instantiations of generator/src/plants.cpp (Pendulum<Dims>,
// Acrobot; private to that file) with the same expressions in the same order, so
// that the firmware image integrates the same dynamics as `tern sim`. Bit-identical
// results are not promised: the host's libm (glibc) and the image's (newlib) may
// round sin/cos differently in the last bit, and the host build may contract a*b+c
// into fused multiply-adds (-march=native); see docs/embedded.md.
//
// TODO(generator): a freestanding tern/gen/plant_dynamics.hpp holding these templates
// (parameterised by a Math policy for sin/cos/floor) could serve plants.cpp and this
// image alike.
//
// Needs <math.h> (newlib's libm in the image). The runtime itself needs no libm.
#pragma once

#include <math.h>
#include <stdint.h>

namespace tern::emb {

inline constexpr double kPi = 3.14159265358979323846;

// a * b + c with one rounding (almost always: Dekker's exact product, then two sums),
// without an FMA instruction. Only for TERN_IMAGE_HOST_FMA, see Pendulum::deriv.
inline double fused_multiply_add(double a, double b, double c) {
  const double split = 134217729.0;  // 2^27 + 1
  const double ca = split * a, cb = split * b;
  const double ahi = ca - (ca - a), alo = a - ahi, bhi = cb - (cb - b), blo = b - bhi;
  const double p = a * b;
  const double e = ((ahi * bhi - p) + ahi * blo + alo * bhi) + alo * blo;  // a * b = p + e exactly
  const double s = p + c;
  const double bb = s - p;
  const double t = (p - (s - bb)) + (c - bb);  // p + c = s + t exactly
  return s + (t + e);
}

inline double wrap_pi_plant(double a) {  // to (-pi, pi], as plants.cpp's wrap_pi
  const double two_pi = 2.0 * kPi;
  a = a - two_pi * floor(a / two_pi);
  return a > kPi ? a - two_pi : a;
}

// Pendulum, report Eq. 1: theta from hanging down; (theta, theta_dot) or, with
// Dims = 4, (theta, x2, theta_dot, x4) with passive x2, x4.
template <int Dims>
struct Pendulum {
  static constexpr int kDims = Dims;
  static constexpr int kVel = Dims / 2;
  double m, l, g, angle_tol, vel_tol;

  // e1: an external torque on the joint (the host's disturbances; the image passes 0).
  void deriv(const double* x, double u, double* dx, double e1 = 0.0) const {
    const double ml2 = m * l * l, mgl = m * g * l;
    for (int d = 0; d < Dims; ++d) dx[d] = 0.0;
    dx[0] = x[kVel];
#if TERN_IMAGE_HOST_FMA
    // The host's generator is built with -march=native: on an x86-64 with FMA, GCC
    // contracts (u + e1) - mgl * sin into one fused multiply-add. This reproduces it.
    dx[kVel] = fused_multiply_add(-mgl, sin(x[0]), u + e1) / ml2;
#else
    dx[kVel] = (u + e1 - mgl * sin(x[0])) / ml2;
#endif
  }
  bool in_goal(const double* x) const {
    const double e = wrap_pi_plant(x[0] - kPi);
    return (fabs(e) <= angle_tol) & (fabs(x[kVel]) <= vel_tol);
  }
  double tip_height(const double* x) const { return -l * cos(x[0]); }
};

// Acrobot, report Eq. 3 (Coriolis term with theta1_dot^2); torque at the elbow.
struct Acrobot {
  static constexpr int kDims = 4;
  double m1, l1, lc1, m2, l2, lc2, g, height, vel_tol;

  // e1: an external torque on the shoulder (the host's disturbances; the image passes 0).
  void deriv(const double* x, double u, double* dx, double e1 = 0.0) const {
    const double I1 = m1 * l1 * l1 / 12.0, I2 = m2 * l2 * l2 / 12.0;
    const double a = m2 * l1 * lc2;
    const double s2 = sin(x[1]), c2 = cos(x[1]);
    const double s1 = sin(x[0]);
    const double s12 = sin(x[0] + x[1]);
    const double d1 = (m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2)) + 2.0 * a * c2 + I1 + I2;
    const double d2 = (m2 * lc2 * lc2) + a * c2 + I2;
    const double phi2 = (m2 * lc2 * g) * s12;
    const double phi1 = -a * x[3] * x[3] * s2 - 2.0 * a * x[3] * x[2] * s2 + ((m1 * lc1 + m2 * l1) * g) * s1 + phi2;
    const double den = (m2 * lc2 * lc2) + I2 - d2 * d2 / d1;
    const double dd2 = (u - d2 / d1 * e1 + d2 / d1 * phi1 - a * x[2] * x[2] * s2 - phi2) / den;
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (e1 - d2 * dd2 - phi1) / d1;
    dx[3] = dd2;
  }
  bool in_goal(const double* x) const {
    const double tip = -l1 * cos(x[0]) - l2 * cos(x[0] + x[1]);
    return (tip >= height) & (fabs(x[2]) <= vel_tol) & (fabs(x[3]) <= vel_tol);
  }
  double tip_height(const double* x) const { return -l1 * cos(x[0]) - l2 * cos(x[0] + x[1]); }
};

// One RK4 step of h with the torque held, as firmware_sim/host/sim.cpp's rk4().
template <class P>
void rk4(const P& p, double* x, double u, double h) {
  constexpr int n = P::kDims;
  double k1[4], k2[4], k3[4], k4[4], y[4];
  p.deriv(x, u, k1);
  for (int d = 0; d < n; ++d) y[d] = x[d] + 0.5 * h * k1[d];
  p.deriv(y, u, k2);
  for (int d = 0; d < n; ++d) y[d] = x[d] + 0.5 * h * k2[d];
  p.deriv(y, u, k3);
  for (int d = 0; d < n; ++d) y[d] = x[d] + h * k3[d];
  p.deriv(y, u, k4);
  for (int d = 0; d < n; ++d) x[d] += h / 6.0 * (k1[d] + 2.0 * k2[d] + 2.0 * k3[d] + k4[d]);
}

// sim.cpp's wrap_two_pi / wrap_pi (double): to [0, 2pi) and (-pi, pi].
inline double wrap_two_pi(double a) {
  const double two_pi = 2.0 * kPi;
  double r = a - two_pi * floor(a / two_pi);
  if (r >= two_pi) r -= two_pi;
  if (r < 0) r += two_pi;
  return r;
}
inline double wrap_pi(double a) {
  const double r = wrap_two_pi(a);
  return r > kPi ? r - 2.0 * kPi : r;
}

}  // namespace tern::emb
