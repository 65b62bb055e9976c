// The sweeps' multilinear interpolation of a successor's value from its cell's corners in
// the extended value array (tern/gen/solver.hpp: ExtendedLayout, Successor). In a header
// so that tests/test_interpolation.cpp checks its zero-fraction path against the full one,
// and the full one against its tree of std::fma.
#pragma once

#include <cstdint>
#include <utility>

// With AVX2 and FMA (a -march=native build on x86-64), the 4-D interpolation's lerps run
// several at a time (interpolate4_pairs): the same bits as the scalar tree, which GCC
// fuses into the same multiply-adds there.
#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#define TERN_INTERPOLATE_PAIRS 1
#else
#define TERN_INTERPOLATE_PAIRS 0
#endif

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

// interpolate_skipping<D, Z> for the runtime mask zero (Z in 1 .. 2^D - 1). GCC compiles
// the fold to one jump through a table; the recursive form it replaced compiled to a chain
// of up to 14 comparisons (pendulum-4d's sweeps 8% slower).
template <int D, unsigned... Z>
inline float interpolate_zero_axes(unsigned zero, const float* p, const ExtendedLayout& e, const Successor& s,
                                   std::integer_sequence<unsigned, Z...>) {
  float r = 0.0f;
  (void)((zero == Z + 1 ? (r = interpolate_skipping<D, Z + 1>(p, e, s), true) : false) || ...);
  return r;
}
template <int D>
inline float interpolate_zero_axes(unsigned zero, const float* p, const ExtendedLayout& e, const Successor& s) {
  return interpolate_zero_axes<D>(zero, p, e, s, std::make_integer_sequence<unsigned, (1u << D) - 1>{});
}

#if TERN_INTERPOLATE_PAIRS
// The 4-D tree of lerps of interpolate() below, its levels as vectors: the 8 corner pairs
// along the last axis loaded 64 bits each, then 8, 4, 2 and 1 lerps, each lo + f (hi - lo)
// with one rounding in the multiply-add, as the scalar tree is compiled with FMA at hand
// (tests/test_interpolation.cpp checks both against std::fma). Once its corners are
// requested ahead, a backup waits on its own instructions as much as on memory: the scalar
// tree compiled to about 80 of a held backup's 130 instructions, this to about 45, and the
// acrobot's sweeps take 10-13% less (docs/SOLVER.md).
inline float interpolate4_pairs(const float* p, const ExtendedLayout& e, const Successor& s) {
  const uint32_t s0 = e.stride[0], s1 = e.stride[1], s2 = e.stride[2];
  // 64-bit loads that may be unaligned (a pair starts at any float): _mm_load_sd would
  // read them as a double, misaligned (undefined; the sanitizer build reports it).
  auto two_pairs = [](const float* a, const float* b) {
    const __m128 lo = _mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(a)));
    return _mm_loadh_pi(lo, reinterpret_cast<const __m64*>(b));
  };
  // Pair k (k = 0..7) at p + (k >> 2) s0 + ((k >> 1) & 1) s1 + (k & 1) s2, as in interpolate().
  const __m128 c01 = two_pairs(p, p + s2), c23 = two_pairs(p + s1, p + s1 + s2);
  const __m128 c45 = two_pairs(p + s0, p + s0 + s2), c67 = two_pairs(p + s0 + s1, p + s0 + s1 + s2);
  const __m256 pa = _mm256_insertf128_ps(_mm256_castps128_ps256(c01), c23, 1);  // pairs 0 1 | 2 3
  const __m256 pb = _mm256_insertf128_ps(_mm256_castps128_ps256(c45), c67, 1);  // pairs 4 5 | 6 7
  const __m128i frac = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(s.frac));
  const __m128 f = _mm_mul_ps(_mm_cvtepi32_ps(_mm_cvtepu16_epi32(frac)), _mm_set1_ps(1.0f / 65535.0f));
  // Along the last axis: c = [c0 c1 c4 c5 | c2 c3 c6 c7].
  const __m256 lo = _mm256_shuffle_ps(pa, pb, _MM_SHUFFLE(2, 0, 2, 0));
  const __m256 hi = _mm256_shuffle_ps(pa, pb, _MM_SHUFFLE(3, 1, 3, 1));
  const __m256 f3 = _mm256_broadcastss_ps(_mm_shuffle_ps(f, f, _MM_SHUFFLE(3, 3, 3, 3)));
  const __m256 c = _mm256_fmadd_ps(f3, _mm256_sub_ps(hi, lo), lo);
  // Along axis 2, b_k from c_2k and c_2k+1: b = [b0 b2 . . | b1 b3 . .].
  const __m256 ce = _mm256_shuffle_ps(c, c, _MM_SHUFFLE(2, 0, 2, 0));
  const __m256 co = _mm256_shuffle_ps(c, c, _MM_SHUFFLE(3, 1, 3, 1));
  const __m256 f2 = _mm256_broadcastss_ps(_mm_shuffle_ps(f, f, _MM_SHUFFLE(2, 2, 2, 2)));
  const __m256 b = _mm256_fmadd_ps(f2, _mm256_sub_ps(co, ce), ce);
  // Along axis 1: a = [a0 a1 . .], a0 from b0 and b1, a1 from b2 and b3.
  const __m128 bl = _mm256_castps256_ps128(b), bh = _mm256_extractf128_ps(b, 1);
  const __m128 f1 = _mm_shuffle_ps(f, f, _MM_SHUFFLE(1, 1, 1, 1));
  const __m128 a = _mm_fmadd_ps(f1, _mm_sub_ps(bh, bl), bl);
  // Along axis 0.
  return _mm_cvtss_f32(_mm_fmadd_ss(f, _mm_sub_ss(_mm_movehdup_ps(a), a), a));
}
#endif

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
#if TERN_INTERPOLATE_PAIRS
    // Not where zero axes are skipped: there the few successors with no zero fraction took
    // it, and pendulum-4d's sweeps got slower (1.22 s against 1.06 s; how the skipping
    // function then compiled was not looked into).
    if constexpr (!SkipZeroAxes) return interpolate4_pairs(p, e, s);
#endif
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
