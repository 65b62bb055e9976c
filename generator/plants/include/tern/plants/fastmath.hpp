// A branch-free float sine and cosine, freestanding (no libm): the solver's float lanes
// use it (GCC vectorises it inside `omp simd` loops, where libm's sinf/cosf would force
// scalar calls), and a firmware's plant model may too, for prediction on a single-precision
// FPU (docs/embedded.md: one acrobot RK4 step with it against newlib's sinf/cosf).
// Absolute error < 2e-7 for |x| < 1e4.
#pragma once

#include <stdint.h>

namespace tern::plants {

inline void sincos_fast(float x, float& s, float& c) {
  // Cody-Waite reduction by pi/2 into r in [-pi/4, pi/4] and quadrant q.
  // Round to nearest by the 1.5 * 2^23 trick (valid for |x| < 2^22): unlike
  // std::nearbyint it vectorises without -fno-trapping-math.
  const float k = (x * 0.636619772367581343f + 12582912.0f) - 12582912.0f;
  const float r = (x - k * 1.5707962513f) - k * 7.54978995489e-8f;
  const int32_t q = static_cast<int32_t>(k);
  const float r2 = r * r;
  // Minimax polynomials on [-pi/4, pi/4] (Cephes sinf/cosf coefficients).
  const float ps = r + r * r2 * (-1.6666654611e-1f + r2 * (8.3321608736e-3f + r2 * -1.9515295891e-4f));
  const float pc = 1.0f - 0.5f * r2 + r2 * r2 * (4.166664568298827e-2f + r2 * (-1.388731625493765e-3f + r2 * 2.443315711809948e-5f));
  const bool swap = (q & 1) != 0;
  float sv = swap ? pc : ps;
  float cv = swap ? ps : pc;
  sv = ((q & 2) != 0) ? -sv : sv;
  cv = (((q + 1) & 2) != 0) ? -cv : cv;
  s = sv;
  c = cv;
}

}  // namespace tern::plants
