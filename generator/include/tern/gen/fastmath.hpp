// Branch-free float sine/cosine that GCC vectorises inside `omp simd` loops
// (libm's sinf/cosf would force scalar calls). Absolute error < 2e-7 for |x| < 1e4.
// The double overloads forward to <cmath> for the simulator.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace tern::gen {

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

inline float sin_t(float x) { float s, c; sincos_fast(x, s, c); return s; }
inline float cos_t(float x) { float s, c; sincos_fast(x, s, c); return c; }
inline double sin_t(double x) { return std::sin(x); }
inline double cos_t(double x) { return std::cos(x); }
inline void sincos_t(float x, float& s, float& c) { sincos_fast(x, s, c); }
inline void sincos_t(double x, double& s, double& c) { s = std::sin(x); c = std::cos(x); }

}  // namespace tern::gen
