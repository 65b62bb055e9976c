// The sweeps' multilinear interpolation of a successor's value from its cell's corners in
// the extended value array (tern/gen/solver.hpp: ExtendedLayout, Successor). In a header
// so that tests/test_interpolation.cpp checks its zero-fraction path against the full one.
#pragma once

#include <cstdint>

#include "tern/gen/solver.hpp"

namespace tern::gen {

// The interpolation along axes A.. of a cell whose base corner is p, each axis's lerp
// lo + f (hi - lo) over the values interpolated along the axes after it: the same tree
// of operations as interpolate()'s, except that an axis in Zero (whose fraction is 0)
// gives its lower value without reading its upper corners. That is exact: lo + 0 (hi - lo)
// is lo, since values are finite and never -0 (no sum or product of the backups makes one).
template <int D, unsigned Zero, int A = 0>
inline float interpolate_skipping(const float* p, const ExtendedLayout& e, const Successor& s) {
  if constexpr (A == D) {
    return *p;
  } else {
    const float lo = interpolate_skipping<D, Zero, A + 1>(p, e, s);
    if constexpr ((Zero >> A) & 1u) {
      return lo;
    } else {
      const uint32_t stride = A == D - 1 ? 1u : e.stride[A];
      const float hi = interpolate_skipping<D, Zero, A + 1>(p + stride, e, s);
      return lo + s.frac[A] * (1.0f / 65535.0f) * (hi - lo);
    }
  }
}

// interpolate_skipping<D, Z> for the runtime mask zero (Z in 1 .. 2^D - 1).
template <int D, unsigned Z = 1>
inline float interpolate_zero_axes(unsigned zero, const float* p, const ExtendedLayout& e, const Successor& s) {
  if constexpr (Z + 1 < (1u << D)) {
    if (zero != Z) return interpolate_zero_axes<D, Z + 1>(zero, p, e, s);
  }
  return interpolate_skipping<D, Z>(p, e, s);
}

// SkipZeroAxes (chosen per solve, where most successors sit on a grid line along some
// axis: solver.cpp, DenseTables::skip_zero_axes): a successor with a zero fraction along
// some axis reads only the corners it needs, half of them or fewer per such axis.
template <int D, bool SkipZeroAxes = false>
inline float interpolate(const float* v, const ExtendedLayout& e, const Successor& s) {
  constexpr float kScale = 1.0f / 65535.0f;
  const float* p = v + s.base;
  if constexpr (SkipZeroAxes) {
    unsigned zero = 0;
    for (int d = 0; d < D; ++d) zero |= (s.frac[d] == 0 ? 1u : 0u) << d;
    if (zero != 0) return interpolate_zero_axes<D>(zero, p, e, s);
  }
  if constexpr (D == 1) {
    const float f0 = s.frac[0] * kScale;
    return p[0] + f0 * (p[e.stride[0]] - p[0]);
  } else if constexpr (D == 2) {
    const float f0 = s.frac[0] * kScale, f1 = s.frac[1] * kScale;
    const uint32_t s0 = e.stride[0];
    const float a = p[0] + f1 * (p[1] - p[0]);
    const float b = p[s0] + f1 * (p[s0 + 1] - p[s0]);
    return a + f0 * (b - a);
  } else if constexpr (D == 3) {
    const float f0 = s.frac[0] * kScale, f1 = s.frac[1] * kScale, f2 = s.frac[2] * kScale;
    const uint32_t s0 = e.stride[0], s1 = e.stride[1];
    float c[4];
    for (int k = 0; k < 4; ++k) {
      const float* q = p + (k >> 1) * s0 + (k & 1) * s1;
      c[k] = q[0] + f2 * (q[1] - q[0]);
    }
    const float a = c[0] + f1 * (c[1] - c[0]), b = c[2] + f1 * (c[3] - c[2]);
    return a + f0 * (b - a);
  } else {
    const float f0 = s.frac[0] * kScale, f1 = s.frac[1] * kScale, f2 = s.frac[2] * kScale,
                f3 = s.frac[3] * kScale;
    const uint32_t s0 = e.stride[0], s1 = e.stride[1], s2 = e.stride[2];
    float c[8];
    for (int k = 0; k < 8; ++k) {
      const float* q = p + (k >> 2) * s0 + ((k >> 1) & 1) * s1 + (k & 1) * s2;
      c[k] = q[0] + f3 * (q[1] - q[0]);
    }
    float b[4];
    for (int k = 0; k < 4; ++k) b[k] = c[2 * k] + f2 * (c[2 * k + 1] - c[2 * k]);
    const float a0 = b[0] + f1 * (b[1] - b[0]), a1 = b[2] + f1 * (b[3] - b[2]);
    return a0 + f0 * (a1 - a0);
  }
}

}  // namespace tern::gen
