// A branch-free float sine and cosine, freestanding (no libm): the solver's float lanes
// use it (GCC vectorises it inside `omp simd` loops, where libm's sinf/cosf would force
// scalar calls), and a firmware's plant model may too, for prediction on a single-precision
// FPU (docs/embedded.md: one acrobot RK4 step with it against newlib's sinf/cosf).
// Absolute error < 1e-7 for |x| < pi on any build, and for |x| < 1e4 where the compiler
// fuses the reduction's multiply-adds (x86-64 with -march=native, Cortex-M4F); without
// fused multiply-adds it grows with |x| to about half an ulp of x (2.5e-7 at 4, 1e-6 at
// 20, 5e-4 at 1e4; tests/test_fast_sincos.cpp).
#pragma once

#include <stdint.h>

namespace tern::plants {

inline void sincos_fast(float x, float& s, float& c) {
  // Cody-Waite reduction by pi/2 into r in [-pi/4, pi/4] and quadrant q.
  // Round to nearest by the 1.5 * 2^23 trick (valid for |x| < 2^22): unlike
  // std::nearbyint it vectorises without -fno-trapping-math.
  // The quadrant q comes from t's bits, whose low mantissa bits hold the rounded integer
  // there (2^23 <= t < 2^24): converting k to int instead would be undefined behaviour for
  // a NaN or an x far out of range, which a diverging model can feed in.
  const float t = x * 0.636619772367581343f + 12582912.0f;
  const float k = t - 12582912.0f;
  const float r = (x - k * 1.5707962513f) - k * 7.54978995489e-8f;
  uint32_t t_bits;
  __builtin_memcpy(&t_bits, &t, sizeof t_bits);
  const uint32_t q = t_bits - 0x4B400000u;  // k's value modulo 2^32: only its low two bits are used
  const float r2 = r * r;
  // Minimax polynomials on [-pi/4, pi/4] (Cephes sinf/cosf coefficients).
  const float ps = r + r * r2 * (-1.6666654611e-1f + r2 * (8.3321608736e-3f + r2 * -1.9515295891e-4f));
  const float pc = 1.0f - 0.5f * r2 + r2 * r2 * (4.166664568298827e-2f + r2 * (-1.388731625493765e-3f + r2 * 2.443315711809948e-5f));
  const bool swap = (q & 1u) != 0;
  float sv = swap ? pc : ps;
  float cv = swap ? ps : pc;
  sv = ((q & 2u) != 0) ? -sv : sv;
  cv = (((q + 1u) & 2u) != 0) ? -cv : cv;
  s = sv;
  c = cv;
}

}  // namespace tern::plants
