// REFERENCE COPY, not the runtime: tern 28cd938's runtime/include/tern/grid.hpp, namespace
// renamed tern_28cd938, kept so that tests/test_nearest_math_against_28cd938.cpp can compare
// issue 19's index math with the one it replaced. Never included by the runtime.
//
// tern runtime: grid descriptors and index math.
//
// This header is the single source of truth for how a continuous state maps onto
// the policy grid: angle wrapping, the mirror fold, nearest-node rounding, cell
// location for interpolation, and velocity clamping. The generator uses these very
// functions to build transitions and extract the policy, so the generator's policy
// and the runtime's lookup cannot disagree about which node a state belongs to.
//
// Freestanding C++17: only <stdint.h>/<stddef.h>; no heap, no exceptions, no libm.
// Every function is total: NaN, +-Inf and huge inputs give a defined result and a
// status, never undefined behaviour.
#pragma once

#include <stddef.h>
#include <stdint.h>

// The compiled lookup (tern/policy.hpp) relies on its per-axis pieces being inlined
// into one function, so that each axis's constants fold in; GCC may otherwise keep a
// piece out of line when a firmware takes the lookup's address as well as calling it.
#if defined(__GNUC__)
#define TERN_ALWAYS_INLINE __attribute__((always_inline)) inline
#else
#define TERN_ALWAYS_INLINE inline
#endif

namespace tern_28cd938 {

inline constexpr int kMaxAxes = 4;
inline constexpr float kPi = 3.14159265358979323846f;
inline constexpr float kTwoPi = 6.28318530717958647692f;
// Angles beyond this magnitude (radians, ~16,000 turns) cannot be wrapped with
// float precision worth having; they are reported as invalid input.
inline constexpr float kMaxAngle = 1.0e5f;
// Tolerance, in node units, for a bounded coordinate on the grid's edge.
inline constexpr float kEdgeSlack = 1.0e-4f;

enum class AxisKind : uint8_t {
  bounded = 0,   // a velocity: values outside [min, max] are clamped (status clamped)
  periodic = 1,  // an angle of period count*step (2*pi for a full turn)
  mirror = 2,    // an angle stored over [0, pi] only; the other half by reflection
};

// The kind's name as specs, headers and `tern inspect` spell it.
inline constexpr const char* axis_kind_name(AxisKind k) {
  return k == AxisKind::bounded ? "bounded" : k == AxisKind::periodic ? "periodic" : k == AxisKind::mirror ? "mirror" : "unknown";
}

// One axis of the grid: nodes at min + i*step, i = 0..count-1.
struct Axis {
  float min;
  float step;
  uint32_t count;
  AxisKind kind;
};

// The grid: up to four axes, the last one fastest in memory.
// At most one axis is a mirror axis; when there is one, every other axis is
// symmetric under negation (node i <-> node count-1-i) and the reflection
// M: x -> -x (all coordinates) maps the policy by u(Mx) = -u(x).
struct GridSpec {
  uint32_t dims;
  Axis axis[kMaxAxes];
};

enum class Status : uint8_t {
  ok = 0,
  clamped = 1,  // a bounded coordinate lay outside its grid range and was clamped
  invalid = 2,  // a coordinate was NaN, infinite, or an angle too large to wrap
  // Appended by the policy runtime (tern/policy.hpp):
  bad_table = 3,      // check_view: the PolicyView cannot be used (see check_view)
  reserved_code = 4,  // lookup: the table held the reserved code; the action is 0
};

namespace detail {

// |x| <= bound, false for NaN: one comparison of |x| (vabs is exact) instead of two.
inline constexpr bool within(float x, float bound) {
#if defined(__GNUC__)
  return __builtin_fabsf(x) <= bound;
#else
  return x >= -bound && x <= bound;
#endif
}

inline constexpr bool is_finite(float x) {
  // NaN fails every comparison; +-Inf fail the bound.
  return within(x, 3.402823466e38f);
}

// floor() for |x| < 2^31 without libm.
inline constexpr float floor_small(float x) {
  const float t = static_cast<float>(static_cast<int32_t>(x));
  return t > x ? t - 1.0f : t;
}

}  // namespace detail

inline constexpr uint32_t grid_size(const GridSpec& g) {
  uint32_t n = 1;
  for (uint32_t d = 0; d < g.dims; ++d) n *= g.axis[d].count;
  return n;
}

inline constexpr uint32_t grid_stride(const GridSpec& g, uint32_t d) {
  uint32_t s = 1;
  for (uint32_t e = d + 1; e < g.dims; ++e) s *= g.axis[e].count;
  return s;
}

inline constexpr int mirror_axis(const GridSpec& g) {
  for (uint32_t d = 0; d < g.dims; ++d)
    if (g.axis[d].kind == AxisKind::mirror) return static_cast<int>(d);
  return -1;
}

// Wraps an angle to [0, 2*pi). The caller has checked |x| <= kMaxAngle.
TERN_ALWAYS_INLINE constexpr float wrap_two_pi(float x) {
  float r = x - kTwoPi * detail::floor_small(x * (1.0f / kTwoPi));
  if (r < 0.0f) r += kTwoPi;
  if (r >= kTwoPi) r -= kTwoPi;
  return r;
}

// A state in the stored half of the grid: angles wrapped, the mirror applied.
// sign is -1 when the state was reflected: the stored action must then be negated.
struct Folded {
  float x[kMaxAxes];
  int8_t sign;
  Status status;
};

// Wraps angles and folds the state into the stored half (mirror axis in [0, pi]).
// Invalid input yields status invalid and the state of node-space origin (all zeros).
inline constexpr Folded fold(const GridSpec& g, const float* state) {
  Folded f{{0.0f, 0.0f, 0.0f, 0.0f}, 1, Status::ok};
  for (uint32_t d = 0; d < g.dims; ++d) {
    const float v = state[d];
    const bool angle = g.axis[d].kind != AxisKind::bounded;
    if (!detail::within(v, angle ? kMaxAngle : 3.402823466e38f)) {
      f = Folded{{0.0f, 0.0f, 0.0f, 0.0f}, 1, Status::invalid};
      return f;
    }
    f.x[d] = angle ? wrap_two_pi(v) : v;
  }
  const int m = mirror_axis(g);
  if (m >= 0 && f.x[m] > kPi) {
    f.sign = -1;
    for (uint32_t d = 0; d < g.dims; ++d) {
      if (g.axis[d].kind == AxisKind::bounded) {
        f.x[d] = -f.x[d];
      } else {
        const float r = kTwoPi - f.x[d];
        f.x[d] = r >= kTwoPi ? r - kTwoPi : r;  // -0 maps to 0, never to 2*pi
      }
    }
  }
  return f;
}

// Position of a folded coordinate in node units: (x - min) / step.
TERN_ALWAYS_INLINE constexpr float node_units(const Axis& a, float x) { return (x - a.min) / a.step; }

// Nearest node along one axis of a folded coordinate. Sets *clamped when a bounded
// coordinate lay outside the grid range.
TERN_ALWAYS_INLINE constexpr uint32_t nearest_index(const Axis& a, float x, bool* clamped) {
  const float t = node_units(a, x);
  const float top = static_cast<float>(a.count - 1);
  if (a.kind == AxisKind::periodic) {
    // t lies in about [-count, count] for a wrapped angle; fold to [0, count).
    const float n = static_cast<float>(a.count);
    float r = detail::floor_small(t + 0.5f);
    r -= n * detail::floor_small(r / n);
    const uint32_t i = static_cast<uint32_t>(r);
    return i >= a.count ? 0u : i;
  }
  // A state exactly on an edge node can land a few ulps outside after the mirror
  // fold's negation: that is not clamping. kEdgeSlack is in node units.
  if (t <= 0.0f) {
    if (a.kind == AxisKind::bounded && t < -kEdgeSlack) *clamped = true;
    return 0u;
  }
  if (t >= top) {
    if (a.kind == AxisKind::bounded && t > top + kEdgeSlack) *clamped = true;
    return a.count - 1;
  }
  // 0 < t < top < 2^30 here: truncation is floor, without floor_small's correction.
  return static_cast<uint32_t>(t + 0.5f);
}

// The node nearest to a state, in the stored half. index is the flat node index
// (last axis fastest); sign is -1 when the state was mirrored.
struct NodeRef {
  uint32_t index;
  int8_t sign;
  Status status;
};

inline constexpr NodeRef nearest_node(const GridSpec& g, const float* state) {
  const Folded f = fold(g, state);
  if (f.status == Status::invalid) return NodeRef{0u, 1, Status::invalid};
  bool clamped = false;
  uint32_t index = 0;
  for (uint32_t d = 0; d < g.dims; ++d)
    index = index * g.axis[d].count + nearest_index(g.axis[d], f.x[d], &clamped);
  return NodeRef{index, f.sign, clamped ? Status::clamped : Status::ok};
}

// Interpolation cell along one axis of a folded coordinate: corners cell and cell+1,
// weight frac on cell+1. Periodic axes: cell in [0, count-1], corner count means 0.
// Mirror axis: cell in [-1, count-1]; corners -1 and count are virtual nodes that
// stand for mirrored images of real nodes (see mirror_partner). Bounded axes: cell in
// [0, count-2]; outside the range, *outside is set and the coordinate clamped.
struct AxisCell {
  int32_t cell;
  float frac;
};

inline constexpr AxisCell locate(const Axis& a, float x, bool* outside) {
  float t = node_units(a, x);
  if (a.kind == AxisKind::bounded) {
    const float top = static_cast<float>(a.count - 1);
    if (a.count < 2) {
      if (t != 0.0f) *outside = true;
      return AxisCell{0, 0.0f};
    }
    if (t < 0.0f) { *outside = true; t = 0.0f; }
    if (t > top) { *outside = true; t = top; }
    int32_t c = static_cast<int32_t>(t);
    if (c > static_cast<int32_t>(a.count) - 2) c = static_cast<int32_t>(a.count) - 2;
    return AxisCell{c, t - static_cast<float>(c)};
  }
  if (a.kind == AxisKind::periodic) {
    const float n = static_cast<float>(a.count);
    t -= n * detail::floor_small(t / n);
    int32_t c = static_cast<int32_t>(t);
    if (c >= static_cast<int32_t>(a.count)) c = 0, t = 0.0f;  // rounding at the top
    return AxisCell{c, t - static_cast<float>(c)};
  }
  // Mirror axis: folded x in [0, pi], so t in [-(min/step), count-1 + (pi-max)/step].
  const float lo = -1.0f, hi = static_cast<float>(a.count);
  if (t < lo) t = lo;
  if (t > hi) t = hi;
  int32_t c = static_cast<int32_t>(detail::floor_small(t));
  if (c > static_cast<int32_t>(a.count) - 1) c = static_cast<int32_t>(a.count) - 1;
  return AxisCell{c, t - static_cast<float>(c)};
}

// The real node that a virtual mirror-axis index (-1 or count) stands for.
// Virtual node -1 sits at min - step; its reflection 2*pi - (min - step) folds to
// step - min, i.e. index 1 - 2*min/step; likewise for count. Other axes map i -> count-1-i.
inline constexpr int32_t mirror_partner_index(const Axis& a, int32_t i) {
  const float x = a.min + a.step * static_cast<float>(i);
  const float reflected = (i < 0) ? -x : kTwoPi - x;  // both land in [0, pi]
  return static_cast<int32_t>(detail::floor_small(node_units(a, reflected) + 0.5f));
}

// Resolves a corner multi-index (mirror axis possibly virtual, periodic index
// possibly == count) to a real node and the sign of its action.
inline constexpr NodeRef corner_node(const GridSpec& g, const int32_t* idx) {
  int32_t j[kMaxAxes] = {0, 0, 0, 0};
  int8_t sign = 1;
  for (uint32_t d = 0; d < g.dims; ++d) j[d] = idx[d];
  const int m = mirror_axis(g);
  if (m >= 0 && (j[m] < 0 || j[m] >= static_cast<int32_t>(g.axis[m].count))) {
    sign = -1;
    for (uint32_t d = 0; d < g.dims; ++d) {
      const int32_t n = static_cast<int32_t>(g.axis[d].count);
      if (static_cast<int>(d) == m) {
        j[d] = mirror_partner_index(g.axis[d], j[d]);
      } else {
        const int32_t w = j[d] >= n ? j[d] - n : j[d];
        j[d] = n - 1 - w;
      }
    }
  }
  uint32_t index = 0;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const int32_t n = static_cast<int32_t>(g.axis[d].count);
    int32_t v = j[d];
    if (v >= n) v -= n;
    if (v < 0) v = 0;
    index = index * static_cast<uint32_t>(n) + static_cast<uint32_t>(v);
  }
  return NodeRef{index, sign, Status::ok};
}

}  // namespace tern_28cd938
