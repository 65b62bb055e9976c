// tern runtime: the nearest-node lookup in integer arithmetic, for cores without an FPU
// (Cortex-M0/M0+; also cheaper on an M3).
//
// Inputs are the integers a firmware already has:
//   angle  encoder counts, Units::counts_per_rev per turn (any int32: reduced mod one turn)
//   rate   a Q-format, rad/s * 2^Units::rate_frac_bits, as int32
// The integer state s stands for the float state x = twin(s): angle_of_counts() and
// rate_of_q() below. The fixed lookup gives the same Action as the float lookup of twin(s),
// for every s: the same node, sign, torque bits and status. It is built that way, not
// approximated: each axis's node is a staircase over the integer input whose steps are
// the float path's own (found at compile time by running the float index math of
// tern/grid.hpp on the twins, which is monotone in s), so the run time only compares
// integers: an estimate (shift, multiply, shift: 32-bit, no libgcc call), then at most
// `slack` steps of correction, slack proven at compile time.
// tests/test_fixed_lookup.cpp checks it against the float lookup for every count of a
// turn, every Q value over each velocity axis's range, and the edge inputs.
//
// Freestanding C++17, no float operation at run time (the torque is a constant picked by
// the sign), no heap. Both forms: fixed::lookup<kView, Cpr, Frac>(s) (tables at compile
// time, in flash) and fixed::lookup(view, grid, s) over a FixedGrid built at run time by
// build_fixed_grid() (the host's `tern sim --encoder-counts`).
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "tern/grid.hpp"
#include "tern/policy.hpp"

namespace tern {
namespace fixed {

struct Units {
  uint32_t counts_per_rev;  // angles: counts per turn, kMinCounts .. kMaxCounts
  uint32_t rate_frac_bits;  // rates: rad/s * 2^rate_frac_bits, 0 .. kMaxFracBits
};
// Up to 2^22 counts: a count below one turn converts to float exactly, and the angle of
// the last count stays below 2 pi in float.
inline constexpr uint32_t kMinCounts = 4u, kMaxCounts = 1u << 22, kMaxFracBits = 24u;

inline constexpr bool units_usable(Units u) {
  return u.counts_per_rev >= kMinCounts && u.counts_per_rev <= kMaxCounts && u.rate_frac_bits <= kMaxFracBits;
}

// A count reduced to one turn, [0, cpr). Power-of-two cpr: a mask; otherwise one add or
// subtract within a turn either side, and the remainder (a division) only beyond.
TERN_ALWAYS_INLINE constexpr uint32_t reduce_counts(int32_t c, uint32_t cpr) {
  if ((cpr & (cpr - 1u)) == 0u) return static_cast<uint32_t>(c) & (cpr - 1u);
  const int32_t n = static_cast<int32_t>(cpr);
  if (c >= 0 && c < n) return static_cast<uint32_t>(c);
  if (c < 0 && c >= -n) return static_cast<uint32_t>(c + n);
  const int32_t r = c % n;  // c is not INT32_MIN / -1: n >= 4
  return static_cast<uint32_t>(r < 0 ? r + n : r);
}

// The float twin of an integer state (what the fixed lookup agrees with).
inline constexpr float rad_per_count(uint32_t cpr) {
  return static_cast<float>(6.283185307179586476925286766559 / static_cast<double>(cpr));
}
inline constexpr float angle_of_counts(int32_t c, uint32_t cpr) {
  return static_cast<float>(reduce_counts(c, cpr)) * rad_per_count(cpr);
}
inline constexpr float rate_of_q(int32_t q, uint32_t frac_bits) {
  return static_cast<float>(q) * (1.0f / static_cast<float>(1u << frac_bits));  // a power of two: exact
}

// One axis's integer node math. A staircase k(x) = #{j : b[j] <= x} over b[0..m-1]
// (ascending, in the axis's own x), found from an estimate ((x >> pre) * mul) >> shift
// and at most slack steps up or down.
struct FixedAxis {
  AxisKind kind;
  uint32_t count;
  // bounded: s < lo_clamp is clamped below, s >= hi_clamp above; s < first is node 0,
  // s >= last node count-1; in between node 1 + k(s - first).
  int32_t lo_clamp, first, last, hi_clamp;
  // angles: node (virtual on a mirror axis) (v0 + k(r)) mod circle for r = reduce_counts(s).
  uint32_t circle, v0;
  uint32_t m, pre, mul, shift, slack;
  bool ok;  // the build succeeded (see build_axis)
};

namespace detail {

// The float path's node (virtual on a mirror axis) of axis a at a valid float v.
inline constexpr uint32_t float_node(const Axis& a, float v, bool* clamped) {
  uint32_t i = 0u;
  if (a.kind == AxisKind::bounded) {
    tern::detail::bounded_node(tern::detail::bounded_plan(a), v, &i, clamped);
  } else {
    uint32_t t = 0u;
    tern::detail::angle_turns(v, &t);
    i = tern::detail::angle_node(tern::detail::angle_plan(a), t);
  }
  return i;
}

// Bounded axis: the float path's node and clamping at Q value q.
inline constexpr uint32_t rate_node(const Axis& a, int32_t q, uint32_t frac, bool* clamped) {
  return float_node(a, rate_of_q(q, frac), clamped);
}

// Angle axis: the unwrapped node at count r in [0, cpr): the float path's node is this mod
// circle, and it does not decrease with r (turn units grow with the angle, below 2^32 for
// r < cpr, and the node is floor((turns + offset) * circle / 2^32) before the wrap).
inline constexpr uint64_t unwrapped_node(const Axis& a, uint32_t r, uint32_t cpr) {
  uint32_t t = 0u;
  tern::detail::angle_turns(static_cast<float>(r) * rad_per_count(cpr), &t);
  const tern::detail::AnglePlan p = tern::detail::angle_plan(a);
  return ((static_cast<uint64_t>(t) + p.offset) * p.circle) >> 32;
}

// The smallest q in [lo, hi] with pred(q), hi + 1 if none (pred monotone: false then true).
template <typename Pred>
constexpr int64_t first_true(int64_t lo, int64_t hi, Pred pred) {
  int64_t a = lo, b = hi + 1;
  while (a < b) {
    const int64_t mid = a + (b - a) / 2;
    if (pred(mid)) b = mid;
    else a = mid + 1;
  }
  return a;
}

inline constexpr uint32_t stairs_estimate(const FixedAxis& f, uint32_t x) {
  const uint32_t e = ((x >> f.pre) * f.mul) >> f.shift;
  return e < f.m ? e : f.m;
}

inline constexpr uint32_t stairs_exact(const uint32_t* b, uint32_t m, uint32_t x) {
  uint32_t k = 0u;
  while (k < m && b[k] <= x) ++k;
  return k;
}

// Chooses pre, mul, shift for thresholds b[0..m-1] over x in [0, xmax], the one with the
// least worst error (the estimate is monotone and k a step function: the worst error of a
// step is at its ends).
inline constexpr void fit_stairs(FixedAxis* f, const uint32_t* b, uint32_t xmax) {
  f->pre = 0u, f->mul = 0u, f->shift = 0u, f->slack = f->m;
  if (f->m == 0u) { f->slack = 0u; return; }
  for (uint32_t pre = 0u; pre < 32u; ++pre) {
    const uint64_t top = static_cast<uint64_t>(xmax >> pre) + 1u;
    for (uint32_t shift = 32u; shift-- > 0u;) {
      const uint64_t mul = (static_cast<uint64_t>(f->m) << shift) / top;
      if (mul > 0xFFFFFFFFu || (top - 1u) * mul > 0xFFFFFFFFu) continue;
      FixedAxis t = *f;
      t.pre = pre, t.mul = static_cast<uint32_t>(mul), t.shift = shift;
      uint32_t worst = 0u;
      for (uint32_t j = 0; j <= f->m; ++j) {  // step j: x in [b[j-1], b[j] - 1]
        const uint32_t x0 = j == 0u ? 0u : b[j - 1u];
        const uint32_t x1 = j == f->m ? xmax : (b[j] == 0u ? 0u : b[j] - 1u);
        if (j < f->m && j > 0u && b[j] == b[j - 1u]) continue;  // an empty step
        const uint32_t e0 = stairs_estimate(t, x0), e1 = stairs_estimate(t, x1);
        const uint32_t d0 = e0 > j ? e0 - j : j - e0, d1 = e1 > j ? e1 - j : j - e1;
        worst = d0 > worst ? d0 : worst;
        worst = d1 > worst ? d1 : worst;
      }
      if (worst < f->slack) *f = t, f->slack = worst;
      break;  // the largest shift that fits is the most precise for this pre
    }
  }
}

}  // namespace detail

// Thresholds an axis needs at most (the b[] of build_axis): count for a bounded axis, the
// virtual circle + 1 for an angle axis.
inline constexpr uint32_t axis_capacity(const Axis& a) {
  return a.kind == AxisKind::bounded ? a.count : tern::detail::angle_plan(a).circle + 1u;
}

// Builds an axis's integer node math into *f and b[0..cap-1]. ok is false when the units
// do not suit the axis: a velocity grid (and one step beyond) outside the Q range, or a
// capacity too small.
inline constexpr void build_axis(const Axis& a, Units u, FixedAxis* f, uint32_t* b, uint32_t cap) {
  *f = FixedAxis{a.kind, a.count, 0, 0, 0, 0, 0u, 0u, 0u, 0u, 0u, 0u, 0u, false};
  if (!units_usable(u) || a.count < 1u) return;
  if (a.kind == AxisKind::bounded) {
    const uint32_t fb = u.rate_frac_bits;
    const int64_t lo = -2147483647 - 1, hi = 2147483647;
    auto node_at_least = [&](uint32_t k) {
      return [&a, fb, k](int64_t q) {
        bool c = false;
        return detail::rate_node(a, static_cast<int32_t>(q), fb, &c) >= k;
      };
    };
    // Not clamped below from lo_clamp on, clamped above from hi_clamp on: bounded_node()'s
    // two clamping cases, on its own t (prefix and suffix of the Q range: t grows with q).
    const tern::detail::BoundedPlan p = tern::detail::bounded_plan(a);
    const int64_t lo_clamp = detail::first_true(lo, hi, [p, fb](int64_t q) {
      const float t = (rate_of_q(static_cast<int32_t>(q), fb) - p.lo) * p.inv;
      return !(t < 1.0f && t < p.clamp_lo);
    });
    const int64_t hi_clamp = detail::first_true(lo, hi, [p, fb](int64_t q) {
      const float t = (rate_of_q(static_cast<int32_t>(q), fb) - p.lo) * p.inv;
      return t >= 1.0f && t > p.clamp_hi;
    });
    // The Q range must reach beyond the grid on both sides (clamped values exist).
    if (lo_clamp <= lo || hi_clamp > hi) return;
    if (a.count == 1u) {
      f->lo_clamp = static_cast<int32_t>(lo_clamp), f->hi_clamp = static_cast<int32_t>(hi_clamp);
      f->first = f->last = f->hi_clamp;
      f->ok = true;
      return;
    }
    const int64_t first = detail::first_true(lo, hi, node_at_least(1u));
    const int64_t last = detail::first_true(lo, hi, node_at_least(a.count - 1u));
    if (!(lo_clamp <= first && first <= last && last <= hi_clamp)) return;
    f->lo_clamp = static_cast<int32_t>(lo_clamp), f->first = static_cast<int32_t>(first);
    f->last = static_cast<int32_t>(last), f->hi_clamp = static_cast<int32_t>(hi_clamp);
    f->m = a.count - 2u;
    if (f->m > cap) return;
    for (uint32_t k = 0; k < f->m; ++k)
      b[k] = static_cast<uint32_t>(detail::first_true(first, last, node_at_least(k + 2u)) - first);
    detail::fit_stairs(f, b, static_cast<uint32_t>(last - first));
    f->ok = true;
    return;
  }
  const uint32_t cpr = u.counts_per_rev;
  const tern::detail::AnglePlan p = tern::detail::angle_plan(a);
  const uint64_t v0 = detail::unwrapped_node(a, 0u, cpr), vend = detail::unwrapped_node(a, cpr - 1u, cpr);
  f->circle = p.circle;
  f->v0 = static_cast<uint32_t>(v0 % p.circle);
  if (vend < v0 || vend - v0 > cap) return;
  f->m = static_cast<uint32_t>(vend - v0);
  for (uint32_t k = 0; k < f->m; ++k)
    b[k] = static_cast<uint32_t>(detail::first_true(0, cpr - 1u, [&a, cpr, v0, k](int64_t r) {
      return detail::unwrapped_node(a, static_cast<uint32_t>(r), cpr) >= v0 + k + 1u;
    }));
  detail::fit_stairs(f, b, cpr - 1u);
  f->ok = true;
}

namespace detail {

// k(x) of the staircase: the estimate, then Slack steps each way (Slack = f.slack, or a
// compile-time bound of it so that the loops unroll).
template <uint32_t Slack>
TERN_ALWAYS_INLINE constexpr uint32_t stairs(const FixedAxis& f, const uint32_t* b, uint32_t x) {
  uint32_t k = stairs_estimate(f, x);
  for (uint32_t j = 0; j < Slack; ++j)
    if (k < f.m && x >= b[k]) ++k;
  for (uint32_t j = 0; j < Slack; ++j)
    if (k > 0u && x < b[k - 1u]) --k;
  return k;
}

inline constexpr uint32_t stairs_rt(const FixedAxis& f, const uint32_t* b, uint32_t x) {
  uint32_t k = stairs_estimate(f, x);
  for (uint32_t j = 0; j < f.slack; ++j)
    if (k < f.m && x >= b[k]) ++k;
  for (uint32_t j = 0; j < f.slack; ++j)
    if (k > 0u && x < b[k - 1u]) --k;
  return k;
}

// The node (virtual on a mirror axis) of one axis at integer input s.
template <uint32_t Slack, bool RunTime>
TERN_ALWAYS_INLINE constexpr uint32_t fixed_node(const FixedAxis& f, const uint32_t* b, uint32_t cpr, int32_t s,
                                                 bool* clamped) {
  if (f.kind == AxisKind::bounded) {
    if (s < f.first) {
      if (s < f.lo_clamp) *clamped = true;
      return 0u;
    }
    if (s >= f.last) {
      if (s >= f.hi_clamp) *clamped = true;
      return f.count - 1u;
    }
    const uint32_t x = static_cast<uint32_t>(s) - static_cast<uint32_t>(f.first);
    return 1u + (RunTime ? stairs_rt(f, b, x) : stairs<Slack>(f, b, x));
  }
  const uint32_t r = reduce_counts(s, cpr);
  const uint32_t n = f.v0 + (RunTime ? stairs_rt(f, b, r) : stairs<Slack>(f, b, r));
  return n >= f.circle ? n - f.circle : n;
}

// Per-axis tables of a compile-time grid (in flash).
template <const GridSpec& G, uint32_t D, uint32_t Cpr, uint32_t Frac>
struct AxisTable {
  static constexpr uint32_t kCap = axis_capacity(G.axis[D]);
  struct Data {
    FixedAxis f;
    uint32_t b[kCap];
  };
  static constexpr Data make() {
    Data d{};
    build_axis(G.axis[D], Units{Cpr, Frac}, &d.f, d.b, kCap);
    return d;
  }
  static constexpr Data kData = make();
};

template <const GridSpec& G, uint32_t D, uint32_t Cpr, uint32_t Frac>
TERN_ALWAYS_INLINE constexpr void fixed_axes(const int32_t* s, uint32_t* flat, uint32_t* idx, bool* clamped) noexcept {
  if constexpr (D < G.dims && D < static_cast<uint32_t>(kMaxAxes)) {
    using T = AxisTable<G, D, Cpr, Frac>;
    static_assert(T::kData.f.ok, "tern::fixed: these units do not suit the grid (a velocity axis beyond the Q range?)");
    constexpr FixedAxis f = T::kData.f;
    const uint32_t i = fixed_node<f.slack, false>(f, T::kData.b, Cpr, s[D], clamped);
    idx[D] = i;
    *flat = *flat * G.axis[D].count + i;
    fixed_axes<G, D + 1u, Cpr, Frac>(s, flat, idx, clamped);
  }
}

}  // namespace detail

// The compiled fixed-point lookup: the same Action as tern::lookup<V>(twin(s)).
template <const PolicyView& V, uint32_t Cpr, uint32_t Frac>
TERN_ALWAYS_INLINE constexpr Action lookup(const int32_t* s) noexcept {
  static_assert(tern::detail::view_usable(V), "tern::fixed::lookup<V>: the view cannot be used (see tern::check_view)");
  static_assert(tern::detail::grid_consistent(*V.grid), "tern::fixed::lookup<V>: the grid breaks the mirror contract");
  static_assert(units_usable(Units{Cpr, Frac}), "tern::fixed::lookup: counts per turn 4 .. 2^22, rate bits 0 .. 24");
  if (s == nullptr) return tern::detail::no_action(Status::invalid);
  constexpr const GridSpec& g = *V.grid;
  bool clamped = false;
  uint32_t idx[kMaxAxes] = {0u, 0u, 0u, 0u};
  uint32_t node = 0u;
  detail::fixed_axes<g, 0u, Cpr, Frac>(s, &node, idx, &clamped);
  return tern::detail::nearest_finish<V, true>(node, idx, clamped);
}

// ---- The run-time form (a view known only at run time: the host's simulator) ----

struct FixedGrid {
  uint32_t dims;
  Units units;
  FixedAxis axis[kMaxAxes];
  const uint32_t* b[kMaxAxes];
};

// Builds g's fixed tables into *out, thresholds into storage[0..cap-1] (axis_capacity()
// summed over the axes is enough). False when the units do not suit the grid.
inline constexpr bool build_fixed_grid(const GridSpec& g, Units u, FixedGrid* out, uint32_t* storage, uint32_t cap) {
  *out = FixedGrid{g.dims, u, {}, {nullptr, nullptr, nullptr, nullptr}};
  uint32_t used = 0u;
  for (uint32_t d = 0; d < g.dims && d < static_cast<uint32_t>(kMaxAxes); ++d) {
    const uint32_t need = axis_capacity(g.axis[d]);
    if (need > cap - used) return false;
    build_axis(g.axis[d], u, &out->axis[d], storage + used, need);
    out->b[d] = storage + used;
    used += need;
    if (!out->axis[d].ok) return false;
  }
  return true;
}

// The fixed lookup over a built FixedGrid of v's grid: as lookup(v, twin(s)).
inline constexpr Action lookup(const PolicyView& v, const FixedGrid& fg, const int32_t* s) noexcept {
  if (s == nullptr || !tern::detail::view_usable(v) || fg.dims != v.grid->dims) return tern::detail::no_action(Status::invalid);
  const GridSpec& g = *v.grid;
  bool clamped = false, mirrored = false, reserved = false;
  uint32_t idx[kMaxAxes] = {0u, 0u, 0u, 0u};
  uint32_t flat = 0u;
  for (uint32_t d = 0; d < g.dims; ++d) {
    // A FixedGrid built for another grid (or not built) is refused, not read out of bounds.
    const FixedAxis& f = fg.axis[d];
    if (!f.ok || f.kind != g.axis[d].kind || f.count != g.axis[d].count || fg.b[d] == nullptr ||
        (f.kind != AxisKind::bounded && f.circle != tern::detail::angle_plan(g.axis[d]).circle))
      return tern::detail::no_action(Status::invalid);
    const uint32_t i = detail::fixed_node<0u, true>(f, fg.b[d], fg.units.counts_per_rev, s[d], &clamped);
    idx[d] = i;
    if (g.axis[d].kind == AxisKind::mirror && i >= g.axis[d].count) mirrored = true;
  }
  int sign = 1;
  if (mirrored) {  // nearest_node()'s index-space reflection
    sign = -1;
    for (uint32_t d = 0; d < g.dims; ++d)
      idx[d] = (g.axis[d].kind == AxisKind::mirror ? tern::detail::angle_plan(g.axis[d]).reflect : g.axis[d].count - 1u) - idx[d];
  }
  for (uint32_t d = 0; d < g.dims; ++d) {
    if (idx[d] >= g.axis[d].count) return tern::detail::no_action(Status::invalid);  // only on a broken grid
    flat = flat * g.axis[d].count + idx[d];
  }
  if (flat >= grid_size(g)) return tern::detail::no_action(Status::invalid);
  const int a = tern::detail::decode(v, flat, &reserved, idx) * sign;
  return tern::detail::make_action(a, v.torque, reserved ? Status::reserved_code : (clamped ? Status::clamped : Status::ok));
}

}  // namespace fixed
}  // namespace tern
