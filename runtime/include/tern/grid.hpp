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
// The common path of the index math is laid out as the fall-through.
#if defined(__GNUC__)
#define TERN_LIKELY(x) __builtin_expect(!!(x), 1)
#else
#define TERN_LIKELY(x) (x)
#endif

namespace tern {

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

// Node counts per axis, 1 on the unused axes (what a blocks table's header is checked against).
struct AxisCounts {
  uint32_t n[kMaxAxes];
};

inline constexpr AxisCounts axis_counts(const GridSpec& g) {
  AxisCounts c{{1u, 1u, 1u, 1u}};
  for (uint32_t d = 0; d < g.dims && d < static_cast<uint32_t>(kMaxAxes); ++d) c.n[d] = g.axis[d].count;
  return c;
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

// ---- The nearest node ----
//
// Every nearest-node lookup (the generic and the compiled one, the fixed-point one of
// tern/fixed.hpp and the generator's nearest_node) maps a state to a node with the
// functions below, so they agree bit for bit. The common path has no division, floor
// or angle wrap, and no a*b+c a compiler could contract into a fused multiply-add (which
// would change the result on one target and not another):
//  - An angle becomes turn units, 2^32 per turn: 4 * trunc(v * 2^30 / 2pi), mod 2^32, so
//    the wrap is the integer overflow. Its node is (u + offset) * circle >> 32: nodes are
//    spaced exactly 1/circle turn apart, node j's cell [j - 1/2, j + 1/2) of a step.
//  - A mirror axis is indexed over its whole virtual circle (2 pi / step nodes). A virtual
//    node j >= count is stored node reflect - j, and the state is reflected in index space
//    (node i -> count - 1 - i on every other axis: the grid's mirror contract), with the
//    action negated. A seam node (on 0 or pi) is its own reflection, so which side claims a
//    state there does not matter for a policy that keeps the contract (tern compile checks).
//  - A velocity's node is trunc((v - (min - step/2)) * (1/step)), clamped to the grid.
namespace detail {

// 2^30 / (2 pi) as a float: v * kTurnScale is v in units of 2^-30 turn.
inline constexpr float kTurnScale = static_cast<float>(1073741824.0 / 6.283185307179586476925286766559);
// The largest |v| whose v * kTurnScale fits an int32 (4 pi - 4e-7): within it the
// conversion is one instruction; beyond it (up to kMaxAngle) it goes through int64.
inline constexpr float kFastAngle = 0x1.921fb4p+3f;
static_assert(kFastAngle * kTurnScale < 2147483648.0f, "kFastAngle: v * kTurnScale must fit an int32");

// Per axis, the constants of its nearest-node math, a function of the Axis alone
// (two structs, each filled member by member: GCC clears a partly zero one with memset).
struct AnglePlan {
  uint32_t count;    // stored nodes
  uint32_t circle;   // nodes per turn (a mirror axis: its virtual circle's)
  uint32_t offset;   // turn units added so that node j's cell starts at j * 2^32 / circle
  uint32_t reflect;  // mirror: virtual node j >= count is stored node reflect - j
};
struct BoundedPlan {
  uint32_t count;
  float lo, inv;             // t = (v - lo) * inv is the node position + 1/2
  float top;                 // 1 <= t < top: an inner node, trunc(t) (the common path)
  float clamp_lo, clamp_hi;  // t below / above these: outside the grid (clamped)
};

// The largest float that is <= x and a whole number (x itself below 2^24).
inline constexpr float float_at_most(uint32_t x) {
  uint32_t shift = 0;
  while ((x >> shift) >= (1u << 24)) ++shift;
  return static_cast<float>((x >> shift) << shift);
}

// Turn units (2^32 per turn) of an angle's position q = trunc(v * kTurnScale).
inline constexpr uint32_t turns_of_int(int32_t q) { return static_cast<uint32_t>(q) * 4u; }

inline constexpr BoundedPlan bounded_plan(const Axis& a) {
  // a.step * 0.5f is exact, so lo is the same whether or not a compiler fuses it.
  return BoundedPlan{a.count, a.min - a.step * 0.5f, 1.0f / a.step, float_at_most(a.count - 1u), 0.5f - kEdgeSlack,
                     float_at_most(a.count) - 0.5f + kEdgeSlack};
}

inline constexpr AnglePlan angle_plan(const Axis& a) {
  uint32_t circle = a.count, reflect = 0u;
  if (a.kind == AxisKind::mirror) {
    // Nodes at 0 or step/2, and at pi or pi - step/2 (the mirror contract): the virtual
    // circle has 2*count nodes less the seam nodes, which are their own reflections.
    const bool on_zero = a.min < 0.25f * a.step;
    const bool on_pi = a.min + a.step * static_cast<float>(a.count - 1u) > kPi - 0.25f * a.step;
    circle = 2u * a.count - (on_zero ? 1u : 0u) - (on_pi ? 1u : 0u);
    if (circle == 0u) circle = 1u;
    reflect = circle - 1u + (on_zero ? 1u : 0u);
  }
  // min in turn units (the same conversion as a state's, so a state on min is the node's
  // centre), less half a cell, ceil(2^31 / circle).
  const uint32_t half = 0x7FFFFFFFu / circle + 1u;
  return AnglePlan{a.count, circle, half - turns_of_int(static_cast<int32_t>(a.min * kTurnScale)), reflect};
}

// Turn units of an angle; false when |v| > kMaxAngle or v is NaN (invalid input).
TERN_ALWAYS_INLINE constexpr bool angle_turns(float v, uint32_t* turns) {
  const float t = v * kTurnScale;
  if (TERN_LIKELY(within(v, kFastAngle))) {
    *turns = turns_of_int(static_cast<int32_t>(t));
    return true;
  }
  if (!within(v, kMaxAngle)) return false;
  // 2^31 <= |t| < 2^44: t is a whole number; t mod 2^30 (all the wrap needs: 4 * 2^30
  // is a whole turn) is exact in float, without an int64 conversion (a libgcc call):
  // k * 2^30 and t - k * 2^30 are exact, so fused or not, the result is the same.
  const float k = static_cast<float>(static_cast<int32_t>(t * 0x1p-30f));
  *turns = turns_of_int(static_cast<int32_t>(t - k * 0x1p30f));
  return true;
}

// The node (mirror: virtual node) of an angle's turn units.
TERN_ALWAYS_INLINE constexpr uint32_t angle_node(const AnglePlan& p, uint32_t turns) {
  return static_cast<uint32_t>((static_cast<uint64_t>(turns + p.offset) * p.circle) >> 32);
}

// The node of a velocity; false for NaN or +-Inf. Sets *clamped beyond the grid's edge
// nodes (by more than kEdgeSlack of a step: a node on the edge is not clamped).
TERN_ALWAYS_INLINE constexpr bool bounded_node(const BoundedPlan& p, float v, uint32_t* node, bool* clamped) {
  const float t = (v - p.lo) * p.inv;
  if (TERN_LIKELY(t >= 1.0f && t < p.top)) {  // NaN fails both
    *node = static_cast<uint32_t>(t);
    return true;
  }
  if (!is_finite(v)) return false;
  if (t < 1.0f) {
    *node = 0u;
    if (t < p.clamp_lo) *clamped = true;
  } else {
    const uint32_t last = p.count - 1u;
    const uint32_t i = t < 1073741824.0f ? static_cast<uint32_t>(t) : last;  // t may be +Inf
    *node = i < last ? i : last;
    if (t > p.clamp_hi) *clamped = true;
  }
  return true;
}

}  // namespace detail

// The node nearest to a state, in the stored half. index is the flat node index
// (last axis fastest); sign is -1 when the state was mirrored.
struct NodeRef {
  uint32_t index;
  int8_t sign;
  Status status;
};

// The nearest node and (into idx, when not null) its per-axis indices. Invalid input
// (NaN, +-Inf, |angle| > kMaxAngle) gives index 0 and Status::invalid.
inline constexpr NodeRef nearest_node(const GridSpec& g, const float* state, uint32_t* idx = nullptr) {
  bool clamped = false;
  uint32_t own[kMaxAxes] = {0u, 0u, 0u, 0u};
  uint32_t* node = idx != nullptr ? idx : own;
  uint32_t flat = 0u, reflect = 0u;
  bool mirrored = false;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const AxisKind kind = g.axis[d].kind;
    uint32_t i = 0u;
    if (kind == AxisKind::bounded) {
      if (!detail::bounded_node(detail::bounded_plan(g.axis[d]), state[d], &i, &clamped))
        return NodeRef{0u, 1, Status::invalid};
    } else {
      const detail::AnglePlan p = detail::angle_plan(g.axis[d]);
      uint32_t turns = 0u;
      if (!detail::angle_turns(state[d], &turns)) return NodeRef{0u, 1, Status::invalid};
      i = detail::angle_node(p, turns);
      if (kind == AxisKind::mirror) mirrored = i >= p.count, reflect = p.reflect;
    }
    node[d] = i;
    flat = flat * g.axis[d].count + i;
  }
  if (!mirrored) return NodeRef{flat, 1, clamped ? Status::clamped : Status::ok};
  // Reflected in index space: flat' = sum (c_d - 1 - i_d) s_d, reflect - j on the mirror axis.
  uint32_t k = 0u;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const uint32_t r = g.axis[d].kind == AxisKind::mirror ? reflect : g.axis[d].count - 1u;
    k = k * g.axis[d].count + r;
    node[d] = r - node[d];
  }
  return NodeRef{k - flat, -1, clamped ? Status::clamped : Status::ok};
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

TERN_ALWAYS_INLINE constexpr AxisCell locate(const Axis& a, float x, bool* outside) {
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

}  // namespace tern
