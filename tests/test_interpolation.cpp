// The sweeps' interpolation (tern/gen/interpolate.hpp): its path for successors with a
// zero fraction along some axis, which reads only the corners it needs, gives the bits
// of the full interpolation, so that a solve that takes it (DenseTables::skip_zero_axes,
// on grids where most successors sit on a grid line) keeps its artifacts.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "tern/gen/interpolate.hpp"
#include "tern/gen/solver.hpp"

using namespace tern::gen;

namespace {

// n random corner values on the scale of a solve's (rewards of 1000), never -0, and
// successors in an 8^D extended layout whose fractions are each zero half the time.
template <int D>
void check_skipping_matches_full(uint32_t seed) {
  ExtendedLayout e;
  e.dims = D;
  uint32_t stride = 1;
  for (int d = D - 1; d >= 0; --d) e.count[d] = 8, e.stride[d] = stride, stride *= 8;
  e.size = stride;
  std::mt19937 rng(seed);
  std::normal_distribution<float> value(0.0f, 400.0f);
  std::vector<float> v(e.size);
  for (float& x : v) x = value(rng);
  std::uniform_int_distribution<uint32_t> cell(0, 6), frac(1, 65535), coin(0, 1);
  int skipped = 0;
  for (int i = 0; i < 20000; ++i) {
    Successor s{0, {0, 0, 0, 0}};
    bool any_zero = false;
    for (int d = 0; d < D; ++d) {
      s.base += cell(rng) * e.stride[d];
      const bool zero = coin(rng) == 1;
      s.frac[d] = zero ? 0 : static_cast<uint16_t>(frac(rng));
      any_zero |= zero;
    }
    if (i % 7 == 0) s.frac[0] = 65535;  // the cell's far corner along an axis: weight 1, not skipped
    const float full = interpolate<D, false>(v.data(), e, s), skipping = interpolate<D, true>(v.data(), e, s);
    CHECK(std::memcmp(&full, &skipping, sizeof(float)) == 0);
    skipped += any_zero ? 1 : 0;
  }
  CHECK(skipped > 10000);
}

}  // namespace

TEST_CASE("interpolating with zero-fraction axes skipped gives the full interpolation's bits") {
  check_skipping_matches_full<3>(20261225);
  check_skipping_matches_full<4>(20261225);
  check_skipping_matches_full<4>(7);
}

// The skip is exact only because a solve's values are never -0 (lo + 0 (hi - lo) is +0 for
// lo = -0): the test does see the difference there, so it does compare bits.
TEST_CASE("the zero-fraction path differs from the full one on a -0 corner, which solves never hold") {
  ExtendedLayout e;
  e.dims = 3;
  e.count[0] = e.count[1] = e.count[2] = 2;
  e.stride[0] = 4, e.stride[1] = 2, e.stride[2] = 1;
  e.size = 8;
  std::vector<float> v(8, 1.0f);
  v[0] = -0.0f;
  v[1] = -0.0f;
  const Successor s{0, {0, 0, 0, 0}};
  const float full = interpolate<3, false>(v.data(), e, s), skipping = interpolate<3, true>(v.data(), e, s);
  CHECK(full == skipping);  // equal as numbers
  CHECK(std::signbit(skipping));
  CHECK_FALSE(std::signbit(full));
}

namespace {

// One lerp as the solver's build computes it: with FMA at hand (a -march=native build, as
// the generator's and this test's are), lo + f (hi - lo) with one rounding in the
// multiply-add, which is what GCC contracts the scalar tree into there.
float reference_lerp(float lo, float hi, float f) {
#if defined(__FMA__)
  return std::fma(f, hi - lo, lo);
#else
  return lo + f * (hi - lo);
#endif
}

// interpolate<4>'s tree written out with reference_lerp: the last axis first, then axes 2, 1, 0.
float reference_interpolate4(const float* v, const ExtendedLayout& e, const Successor& s) {
  const float* p = v + s.base;
  float f[4];
  for (int d = 0; d < 4; ++d) f[d] = s.frac[d] * (1.0f / 65535.0f);
  float c[8];
  for (int k = 0; k < 8; ++k) {
    const float* q = p + (k >> 2) * e.stride[0] + ((k >> 1) & 1) * e.stride[1] + (k & 1) * e.stride[2];
    c[k] = reference_lerp(q[0], q[1], f[3]);
  }
  float b[4];
  for (int k = 0; k < 4; ++k) b[k] = reference_lerp(c[2 * k], c[2 * k + 1], f[2]);
  return reference_lerp(reference_lerp(b[0], b[1], f[1]), reference_lerp(b[2], b[3], f[1]), f[0]);
}

}  // namespace

// The 4-D interpolation (its vector form where the build has AVX2 and FMA, interpolate4_pairs)
// gives the bits of its tree of lerps, on unequal strides, at the cell's far corners and on
// values of both signs and every scale a solve holds.
TEST_CASE("the 4-D interpolation gives the bits of its tree of lerps") {
  const std::string form = TERN_INTERPOLATE_PAIRS ? "vector (interpolate4_pairs)" : "scalar";
  MESSAGE("the build's 4-D interpolation: " << form);
  ExtendedLayout e;
  e.dims = 4;
  const uint32_t count[4] = {5, 7, 6, 9};
  uint32_t stride = 1;
  for (int d = 3; d >= 0; --d) e.count[d] = count[d], e.stride[d] = stride, stride *= count[d];
  e.size = stride;
  std::mt19937 rng(20261225);
  std::normal_distribution<float> value(0.0f, 400.0f);
  std::uniform_real_distribution<float> exponent(-30.0f, 30.0f);
  std::vector<float> v(e.size);
  for (size_t i = 0; i < v.size(); ++i) v[i] = i % 5 == 0 ? std::exp2(exponent(rng)) * (i % 2 ? 1.0f : -1.0f) : value(rng);
  std::uniform_int_distribution<uint32_t> frac(0, 65535);
  int differ = 0;
  for (int i = 0; i < 50000; ++i) {
    Successor s{0, {0, 0, 0, 0}};
    for (int d = 0; d < 4; ++d) {
      s.base += std::uniform_int_distribution<uint32_t>(0, count[d] - 2)(rng) * e.stride[d];
      const uint32_t r = frac(rng);
      s.frac[d] = static_cast<uint16_t>(i % 11 == 0 ? 65535 : i % 13 == 0 ? 0 : r);
    }
    const float got = interpolate<4, false>(v.data(), e, s), want = reference_interpolate4(v.data(), e, s);
    differ += std::memcmp(&got, &want, sizeof(float)) != 0 ? 1 : 0;
  }
  CHECK(differ == 0);
}
