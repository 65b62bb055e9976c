// tern embedded: the firmware image's plant model, in double, as the host simulator
// integrates it.
//
// The equations of motion are the plant's own header (the registry's, named by the
// image configuration), instantiated with ImageMath: newlib's libm. The RK4 step and
// the sensor wraps are the simulator's (tern/plants/dynamics.hpp). Bit-identical results are not promised: the host's libm (glibc) and newlib
// may round sin/cos differently in the last bit, and the host build may contract
// a*b+c into fused multiply-adds (-march=native); see docs/embedded.md.
//
// Needs <math.h> (newlib's libm in the image). The runtime itself needs no libm.
#pragma once

#include <math.h>
#include <stdint.h>

#include "tern/plants/dynamics.hpp"

namespace tern::emb {

inline constexpr double kPi = plants::kPi;

// a * b + c with one rounding (almost always: Dekker's exact product, then two sums),
// without an FMA instruction. Only for TERN_IMAGE_HOST_FMA, see ImageMath::fnma.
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

// The image's elementary functions (double only: the plant model runs in double).
struct ImageMath {
  static double sin(double x) { return ::sin(x); }
  static double cos(double x) { return ::cos(x); }
  static void sincos(double x, double& s, double& c) { s = ::sin(x), c = ::cos(x); }
  static double fabs(double x) { return ::fabs(x); }
  static double floor(double x) { return ::floor(x); }
  static double fnma(double a, double b, double c) {
#if TERN_IMAGE_HOST_FMA
    // The host's generator is built with -march=native: on an x86-64 with FMA, GCC
    // contracts the pendulum's (u + e1) - mgl * sin into one fused multiply-add.
    return fused_multiply_add(-a, b, c);
#else
    return c - a * b;
#endif
  }
};

// One RK4 step of h with the torque held, as firmware_sim/host/src/sim.cpp's rk4().
template <class P>
void rk4(const P& p, double* x, double u, double h) {
  plants::rk4([&](const double* s, double* k) { p.deriv(s, u, k); }, static_cast<uint32_t>(P::kDims), x, h);
}

// The simulator's sensor wraps: to [0, 2pi) and (-pi, pi].
inline double wrap_two_pi(double a) { return plants::wrap_two_pi<ImageMath>(a); }
inline double wrap_pi(double a) { return plants::wrap_pi_sensor<ImageMath>(a); }

}  // namespace tern::emb
