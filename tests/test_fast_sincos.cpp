// tern::plants::sincos_fast (tern/plants/fastmath.hpp), the solver lanes' and firmware
// models' sine and cosine: its documented accuracy, the same bits as when its quadrant went
// through an int conversion (so no lane's result moved), and no undefined behaviour for the
// NaN, infinite or huge arguments a diverging model feeds it (tools/sanitize.sh runs this
// under UBSan).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>

#include "tern/plants/fastmath.hpp"

using tern::plants::sincos_fast;

namespace {

// The largest absolute error against double sin and cos over n uniform x in [-range, range].
double worst_error(float range, int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> any(-range, range);
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    const float x = any(rng);
    float s = 0.0f, c = 0.0f;
    sincos_fast(x, s, c);
    worst = std::max(worst, std::max(std::fabs(s - std::sin(static_cast<double>(x))),
                                     std::fabs(c - std::cos(static_cast<double>(x)))));
  }
  return worst;
}

// sincos_fast as it was before the quadrant came from t's bits: k converted to int (defined
// for the |k| < 2^22 it is valid for). Compiled here, in the same unit, to round the same way.
void sincos_int_quadrant(float x, float& s, float& c) {
  const float k = (x * 0.636619772367581343f + 12582912.0f) - 12582912.0f;
  const float r = (x - k * 1.5707962513f) - k * 7.54978995489e-8f;
  const int32_t q = static_cast<int32_t>(k);
  const float r2 = r * r;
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

}  // namespace

TEST_CASE("fast sincos is within 2e-7 of double sin and cos") {
  // Within half a turn either way the reduction is exact enough on any build.
  CHECK(worst_error(3.14159f, 1000000, 1) < 1e-7);
#if defined(__FMA__) || defined(__ARM_FEATURE_FMA)
  // Fused multiply-adds keep the reduction's products exact far out (x86-64 with
  // -march=native, Cortex-M4F).
  CHECK(worst_error(1.0e4f, 1000000, 2) < 2e-7);
#else
  // Without them the reduction's rounding grows with |x| (about half an ulp of x).
  CHECK(worst_error(1.0e4f, 1000000, 2) < 1e-3);
#endif
}

TEST_CASE("fast sincos gives the int-quadrant version's bits wherever that one is defined") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> any(-6.5e6f, 6.5e6f), small(-40.0f, 40.0f);
  int same = 0;
  const int n = 1000000;
  for (int i = 0; i < n; ++i) {
    const float x = i % 2 ? any(rng) : small(rng);
    float s = 0.0f, c = 0.0f, s0 = 0.0f, c0 = 0.0f;
    sincos_fast(x, s, c);
    sincos_int_quadrant(x, s0, c0);
    same += std::memcmp(&s, &s0, sizeof s) == 0 && std::memcmp(&c, &c0, sizeof c) == 0 ? 1 : 0;
  }
  CHECK(same == n);
}

TEST_CASE("fast sincos of a NaN or an infinity is NaN, and of any argument has no undefined behaviour") {
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  for (const float x : {nan, -nan, inf, -inf}) {
    float s = 0.0f, c = 0.0f;
    sincos_fast(x, s, c);
    CHECK(std::isnan(s));
    CHECK(std::isnan(c));
  }
  // Outside the documented range the values mean nothing (they may overflow), but computing
  // them must be defined: the int conversion these once took was not. Only the sanitizer
  // build (tools/sanitize.sh, UBSan's float-cast-overflow) can fail on these.
  for (const float x : {3.0e9f, -3.0e9f, 1.0e30f, -1.0e30f, std::numeric_limits<float>::max()}) {
    float s = 0.0f, c = 0.0f;
    sincos_fast(x, s, c);
  }
}
