// tern runtime: the compiled ternary policy and lookup(state) -> -1, 0, +1.
//
// A generated header (`tern compile`) defines a PolicyView over constexpr data: the
// grid, the torque, the encoding and the table. lookup() maps a continuous state to
// an action with the index math of tern/grid.hpp, the same functions the generator
// used to extract the policy, so the two sides agree by construction.
//
// Freestanding C++17: only <stdint.h>/<stddef.h>; no heap, no exceptions, no RTTI,
// no iostream, no libm. Everything is constexpr and noexcept.
//
// Edge inputs (every case gives a defined action and a status, never UB):
//   NaN or +-Inf in any coordinate, or |angle| > kMaxAngle (1e5 rad)
//                      -> sign 0, torque 0, Status::invalid
//   angle of any number of turns (|angle| <= 1e5 rad)
//                      -> wrapped to [0, 2*pi) first; result as for the wrapped angle
//   mirror-axis angle in (pi, 2*pi)
//                      -> the state is reflected (x -> -x) and the stored action negated
//   velocity beyond the grid (any finite value, 1e38 included)
//                      -> clamped to the edge node (nearest) or edge cell (vote);
//                         the action there, Status::clamped
//   table code 11 (reserved), or a corrupt entry of a compressed table, at the
//   chosen node (nearest) or at a corner carrying weight (vote)
//                      -> counts as action 0, Status::reserved_code
//   unusable view (null pointers, dims not 1..4, unknown encoding, table shorter
//   than the grid, axis data that could make the index math overflow), or an
//   unknown LookupMode -> sign 0, torque 0, Status::invalid (check_view says why)
// Status priority when several apply: invalid > reserved_code > clamped > ok.
// The state pointer must point to grid->dims floats (radians, rad/s), in axis order.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "tern/formats.hpp"
#include "tern/grid.hpp"

// The layout of generated headers. A header generated for another format refuses
// to compile (it static_asserts on this number). Bump it on any incompatible change.
#define TERN_FORMAT_VERSION 1

namespace tern {

inline constexpr uint32_t kFormatVersion = TERN_FORMAT_VERSION;

// How the table stores one action per node; every decoder is one case of the switch
// in detail::decode(). Values are never renumbered (generated headers name them).
enum class Encoding : uint8_t {
  // 2 bits per node: 00 = 0, 01 = +1, 10 = -1, 11 = reserved (decodes as 0, with
  // Status::reserved_code). Node i lives in byte i / 4, bits 2*(i % 4) and up (LSB
  // first); unused bits of the last byte are 0.
  packed2 = 1,
  // 5 nodes per byte: node i is base-3 digit i % 5 of byte i / 5, codes as packed2
  // (0 = 0, 1 = +1, 2 = -1); bytes above 242 are reserved (tern/formats.hpp).
  base3 = 2,
  // A multi-level block dictionary: a tree over the grid, uniform sub-boxes cut off,
  // identical sub-boxes stored once; self-describing header (tern/formats.hpp).
  blocks = 3,
};

// The encoding's enumerator name ("packed2", "base3", "blocks"), or "unknown".
inline constexpr const char* encoding_name(Encoding e) {
  return e == Encoding::packed2 ? "packed2" : e == Encoding::base3 ? "base3" : e == Encoding::blocks ? "blocks" : "unknown";
}

// The packed2 codes and bit positions, shared by the generator's encoder.
inline constexpr uint8_t kCodeZero = 0u, kCodePos = 1u, kCodeNeg = 2u, kCodeReserved = 3u;
inline constexpr uint32_t packed2_byte(uint32_t node) { return node >> 2; }
inline constexpr uint32_t packed2_shift(uint32_t node) { return (node & 3u) * 2u; }
inline constexpr uint8_t packed2_code(int8_t sign) {
  return sign > 0 ? kCodePos : (sign < 0 ? kCodeNeg : kCodeZero);
}

// Bytes a table of `nodes` actions takes in an encoding (0 for an unknown encoding).
// For blocks, whose size depends on the policy, the least a table can take (its
// header declares the full size: see encoded_table_bytes below).
inline constexpr uint64_t table_bytes_for(Encoding e, uint64_t nodes) {
  switch (e) {
    case Encoding::packed2: return (nodes + 3u) / 4u;
    case Encoding::base3: return fmt::base3_bytes(nodes);
    case Encoding::blocks: return nodes != 0u ? fmt::kBlocksMinBytes : 0u;
  }
  return 0u;
}

// A compiled policy: what a generated header's kView holds. All pointers refer to
// static read-only data; the view itself is a few words and is copied freely.
struct PolicyView {
  const GridSpec* grid;
  float torque;  // actions are -torque, 0, +torque
  Encoding encoding;
  const uint8_t* table;
  uint32_t table_bytes;
};

enum class LookupMode : uint8_t {
  nearest = 0,  // the action of the nearest grid node
  vote = 1,     // the multilinear-weighted vote of the 2^D surrounding nodes; ties -> 0
};

struct Action {
  int8_t sign;   // -1, 0 or +1
  float torque;  // sign * view.torque (0.0f, never -0.0f, when sign is 0)
  Status status;
};

// Per-axis limits of a usable view: they keep every float -> int conversion of the
// index math in range, whatever state comes in.
inline constexpr uint32_t kMaxAxisCount = 1u << 30;
inline constexpr float kMinAngleStep = 1.0e-5f;  // [rad]

namespace detail {

inline constexpr float abs_f(float x) { return x < 0.0f ? -x : x; }

// What lookup() needs to run without undefined behaviour or out-of-bounds reads.
inline constexpr bool axis_usable(const Axis& a) {
  if (a.count < 1u || a.count > kMaxAxisCount) return false;
  if (!is_finite(a.min) || !is_finite(a.step) || !(a.step > 0.0f)) return false;
  const float span = a.step * static_cast<float>(a.count);
  switch (a.kind) {
    case AxisKind::bounded:
      return is_finite(a.min + a.step * static_cast<float>(a.count - 1u));
    case AxisKind::periodic:
    case AxisKind::mirror:
      // An angle axis spans at most two turns, starts within a turn of 0 and has a
      // step of at least kMinAngleStep: node units of any wrapped angle stay small.
      return a.min >= -kTwoPi && a.min <= kTwoPi && a.step >= kMinAngleStep && span <= 2.0f * kTwoPi;
  }
  return false;  // an AxisKind value outside the enum
}

inline constexpr bool view_usable(const PolicyView& v) {
  if (v.grid == nullptr || v.table == nullptr) return false;
  const GridSpec& g = *v.grid;
  if (g.dims < 1u || g.dims > static_cast<uint32_t>(kMaxAxes)) return false;
  uint64_t nodes = 1u;
  for (uint32_t d = 0; d < g.dims; ++d) {
    if (!axis_usable(g.axis[d])) return false;
    nodes *= g.axis[d].count;  // at most 2^30 each: no overflow before the check
    if (nodes > 0xFFFFFFFFu) return false;
  }
  const uint64_t need = table_bytes_for(v.encoding, nodes);
  return need != 0u && v.table_bytes >= need;
}

inline constexpr bool near(float a, float b, float tol) { return abs_f(a - b) <= tol; }

// The mirror contract of grid.hpp: the mirror axis covers [0, pi] with nodes at 0 or
// step/2 and pi or pi - step/2; every other axis maps node i onto node count-1-i
// under negation; a periodic axis spans exactly one turn.
inline constexpr bool grid_consistent(const GridSpec& g) {
  const int m = mirror_axis(g);
  for (uint32_t d = 0; d < g.dims; ++d) {
    const Axis& a = g.axis[d];
    const float tol = 1.0e-3f * a.step;
    const float max = a.min + a.step * static_cast<float>(a.count - 1u);
    if (a.kind == AxisKind::mirror) {
      if (static_cast<int>(d) != m) return false;  // a second mirror axis
      if (!near(a.min, 0.0f, tol) && !near(a.min, 0.5f * a.step, tol)) return false;
      if (!near(max, kPi, tol) && !near(max, kPi - 0.5f * a.step, tol)) return false;
      continue;
    }
    if (a.kind == AxisKind::periodic && !near(a.step * static_cast<float>(a.count), kTwoPi, tol)) return false;
    if (m < 0) continue;
    if (a.kind == AxisKind::bounded && !near(a.min, -max, tol)) return false;
    if (a.kind == AxisKind::periodic) {
      const float r = a.min + max;  // must be a multiple of 2*pi
      if (!near(r, 0.0f, tol) && !near(r, kTwoPi, tol) && !near(r, -kTwoPi, tol) && !near(r, 2.0f * kTwoPi, tol))
        return false;
    }
  }
  return true;
}

// Per-axis indices of a flat node index (unused axes 0).
inline constexpr void unflatten(const GridSpec& g, uint32_t node, uint32_t* idx) {
  for (uint32_t d = g.dims; d-- > 0u;) {
    idx[d] = node % g.axis[d].count;
    node /= g.axis[d].count;
  }
}

inline constexpr int8_t sign_of_code(uint32_t code, bool* reserved) {
  if (code == kCodePos) return 1;
  if (code == kCodeNeg) return -1;
  if (code != kCodeZero) *reserved = true;
  return 0;
}

// The action stored for a node (index < nodes, checked by the caller). idx holds the
// node's per-axis indices (formats addressed by them, blocks) or is null (computed
// from node then).
inline constexpr int8_t decode(const PolicyView& v, uint32_t node, bool* reserved, const uint32_t* idx = nullptr) {
  switch (v.encoding) {
    case Encoding::packed2: {
      const uint32_t code = (static_cast<uint32_t>(v.table[packed2_byte(node)]) >> packed2_shift(node)) & 3u;
      return sign_of_code(code, reserved);
    }
    case Encoding::base3: return sign_of_code(fmt::base3_code(v.table, node), reserved);
    case Encoding::blocks: {
      uint32_t own[kMaxAxes] = {0u, 0u, 0u, 0u};
      if (idx == nullptr) {
        unflatten(*v.grid, node, own);
        idx = own;
      }
      return sign_of_code(fmt::blocks_code(v.table, v.table_bytes, idx), reserved);
    }
  }
  *reserved = true;  // unreachable for a usable view
  return 0;
}

// The size the table says it has (blocks: from its header; 0 when that is invalid).
inline constexpr uint64_t declared_bytes(const PolicyView& v) {
  const GridSpec& g = *v.grid;
  if (v.encoding != Encoding::blocks) return table_bytes_for(v.encoding, grid_size(g));
  uint32_t count[kMaxAxes] = {1u, 1u, 1u, 1u};
  for (uint32_t d = 0; d < g.dims; ++d) count[d] = g.axis[d].count;
  return fmt::blocks_declared_bytes(v.table, v.table_bytes, g.dims, count);
}

inline constexpr Action make_action(int sign, float torque, Status status) {
  return Action{static_cast<int8_t>(sign), sign > 0 ? torque : (sign < 0 ? -torque : 0.0f), status};
}

inline constexpr Action no_action(Status status) { return Action{0, 0.0f, status}; }

}  // namespace detail

// Whether a view can be used, evaluated at compile time by every generated header.
// Status::ok, or Status::bad_table when: a pointer is null; dims is not 1..4; an
// axis has count 0 or more than 2^30, a non-finite or non-positive step, a
// non-finite min or max, or (angles) a step under 1e-5 rad, a min beyond one turn
// or a span over two turns; there is more than one mirror axis; the grid breaks
// the mirror contract of grid.hpp (tolerance 1e-3 step); the node count exceeds
// 2^32 - 1; the encoding is unknown; table_bytes is below what the grid needs; a
// blocks table's header is not valid for the grid or declares more bytes than
// table_bytes (see fmt::blocks_declared_bytes).
// lookup() itself re-checks only what memory safety needs (not the contract): its
// decoders check every read against table_bytes, so a corrupt table gives
// Status::reserved_code, never an out-of-bounds read.
inline constexpr Status check_view(const PolicyView& v) noexcept {
  if (!detail::view_usable(v)) return Status::bad_table;
  if (!detail::grid_consistent(*v.grid)) return Status::bad_table;
  const uint64_t declared = detail::declared_bytes(v);
  if (declared == 0u || declared > v.table_bytes) return Status::bad_table;
  return Status::ok;
}

// The number of bytes a table declares (packed2, base3: what the grid needs; blocks:
// what its header says), 0 for an unusable view: generated headers static_assert
// that it equals kTableBytes.
inline constexpr uint64_t encoded_table_bytes(const PolicyView& v) noexcept {
  if (!detail::view_usable(v)) return 0u;
  return detail::declared_bytes(v);
}

namespace detail {

// lookup() for a view that view_usable() accepted and a non-null state. One function
// for both modes: GCC specialises it for a constant mode and view (IPA-CP), which
// gives less code than two functions taking the view by reference.
inline constexpr Action lookup_usable(const PolicyView& v, const float* state, LookupMode mode) noexcept {
  const GridSpec& g = *v.grid;
  const uint32_t nodes = grid_size(g);
  bool reserved = false;

  if (mode == LookupMode::nearest && v.encoding != Encoding::blocks) {
    const NodeRef r = nearest_node(g, state);
    if (r.status == Status::invalid || r.index >= nodes) return detail::no_action(Status::invalid);
    const int a = detail::decode(v, r.index, &reserved) * r.sign;
    return detail::make_action(a, v.torque, reserved ? Status::reserved_code : r.status);
  }
  if (mode == LookupMode::nearest) {  // nearest_node(), keeping the per-axis indices
    const Folded f = fold(g, state);
    if (f.status == Status::invalid) return detail::no_action(Status::invalid);
    bool clamped = false;
    uint32_t idx[kMaxAxes] = {0u, 0u, 0u, 0u};
    uint32_t index = 0;
    for (uint32_t d = 0; d < g.dims; ++d) {
      idx[d] = nearest_index(g.axis[d], f.x[d], &clamped);
      index = index * g.axis[d].count + idx[d];
    }
    if (index >= nodes) return detail::no_action(Status::invalid);
    const int a = detail::decode(v, index, &reserved, idx) * f.sign;
    return detail::make_action(a, v.torque, reserved ? Status::reserved_code : (clamped ? Status::clamped : Status::ok));
  }
  if (mode != LookupMode::vote) return detail::no_action(Status::invalid);

  const Folded f = fold(g, state);
  if (f.status == Status::invalid) return detail::no_action(Status::invalid);
  bool outside = false;
  AxisCell cell[kMaxAxes] = {{0, 0.0f}, {0, 0.0f}, {0, 0.0f}, {0, 0.0f}};
  for (uint32_t d = 0; d < g.dims; ++d) cell[d] = locate(g.axis[d], f.x[d], &outside);
  // Weights per action, summed in a fixed corner order (deterministic).
  float w_neg = 0.0f, w_zero = 0.0f, w_pos = 0.0f;
  const uint32_t corners = 1u << g.dims;
  for (uint32_t k = 0; k < corners; ++k) {
    int32_t idx[kMaxAxes] = {0, 0, 0, 0};
    float w = 1.0f;
    for (uint32_t d = 0; d < g.dims; ++d) {
      const uint32_t up = (k >> (g.dims - 1u - d)) & 1u;  // first axis slowest
      idx[d] = cell[d].cell + static_cast<int32_t>(up);
      w *= up != 0u ? cell[d].frac : 1.0f - cell[d].frac;
    }
    if (!(w > 0.0f)) continue;  // a corner without weight neither votes nor reports
    const NodeRef r = corner_node(g, idx);
    if (r.index >= nodes) return detail::no_action(Status::invalid);  // only on a broken grid
    const int a = detail::decode(v, r.index, &reserved) * r.sign;
    if (a > 0) w_pos += w;
    else if (a < 0) w_neg += w;
    else w_zero += w;
  }
  int a = 0;  // exact ties, including -1 against +1, give 0
  if (w_pos > w_neg && w_pos > w_zero) a = 1;
  if (w_neg > w_pos && w_neg > w_zero) a = -1;
  const Status s = reserved ? Status::reserved_code : (outside ? Status::clamped : Status::ok);
  return detail::make_action(a * f.sign, v.torque, s);
}

}  // namespace detail

// The action for a state (see the top of this file for edge inputs).
inline constexpr Action lookup(const PolicyView& v, const float* state,
                               LookupMode mode = LookupMode::nearest) noexcept {
  if (state == nullptr || !detail::view_usable(v)) return detail::no_action(Status::invalid);
  return detail::lookup_usable(v, state, mode);
}

// ---- The compiled lookup: lookup<kView>(state) ----
//
// The same function of the state as lookup(kView, state, mode), bit for bit, for a
// view known at compile time (a generated header's kView): the view is checked once,
// by the compiler, instead of on every call, and the axis loops are unrolled over
// the grid's constant axes, so each axis costs only its own index math. This is the
// form for firmware; tests/test_compiled_lookup_matches_generic.cpp holds it to the
// generic lookup on every node of both halves, rounding edge and edge input of several grids.

namespace detail {

// Checks, wraps and stores the angles from axis D on, and copies the velocities;
// false for an invalid angle (fold()'s test). A velocity is checked in
// nearest_axes(), off the common path: NaN and +-Inf never land inside the grid.
template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr bool fold_axes(const float* state, float* x) noexcept {
  if constexpr (D >= G.dims || D >= static_cast<uint32_t>(kMaxAxes)) {
    return true;
  } else {
    const float v = state[D];
    if constexpr (G.axis[D].kind == AxisKind::bounded) {
      x[D] = v;
    } else {
      if (!within(v, kMaxAngle)) return false;
      x[D] = wrap_two_pi(v);
    }
    return fold_axes<G, D + 1u>(state, x);
  }
}

// The mirror reflection x -> -x of fold(), axis D and after.
template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr void reflect_axes(float* x) noexcept {
  if constexpr (D < G.dims && D < static_cast<uint32_t>(kMaxAxes)) {
    if constexpr (G.axis[D].kind == AxisKind::bounded) {
      x[D] = -x[D];
    } else if constexpr (G.axis[D].kind == AxisKind::mirror) {
      x[D] = kTwoPi - x[D];  // x in (pi, 2*pi): never 2*pi, so fold()'s correction is a no-op
    } else {
      const float r = kTwoPi - x[D];
      x[D] = r >= kTwoPi ? r - kTwoPi : r;
    }
    reflect_axes<G, D + 1u>(x);
  }
}

// Flat index of the nearest node from axis D on (into *index, per-axis indices into
// idx), as nearest_index(); false for a velocity that is NaN or +-Inf.
template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr bool nearest_axes(const float* x, uint32_t* index, uint32_t* idx,
                                                bool* clamped) noexcept {
  if constexpr (D >= G.dims || D >= static_cast<uint32_t>(kMaxAxes)) {
    return true;
  } else {
    constexpr Axis a = G.axis[D];
    if constexpr (a.kind == AxisKind::bounded) {
      // nearest_index()'s interior case first: a finite velocity strictly inside.
      const float t = node_units(a, x[D]);
      if (t > 0.0f && t < static_cast<float>(a.count - 1u)) {
        idx[D] = static_cast<uint32_t>(t + 0.5f);
      } else {
        if (!is_finite(x[D])) return false;
        idx[D] = nearest_index(a, x[D], clamped);
      }
    } else {
      idx[D] = nearest_index(a, x[D], clamped);
    }
    *index = *index * a.count + idx[D];
    return nearest_axes<G, D + 1u>(x, index, idx, clamped);
  }
}

template <const PolicyView& V>
TERN_ALWAYS_INLINE constexpr int8_t decode_static(uint32_t node, const uint32_t* idx, bool* reserved) noexcept {
  if constexpr (V.encoding == Encoding::packed2) {
    const uint32_t code = (static_cast<uint32_t>(V.table[packed2_byte(node)]) >> packed2_shift(node)) & 3u;
    return sign_of_code(code, reserved);
  } else if constexpr (V.encoding == Encoding::base3) {
    return sign_of_code(fmt::base3_code(V.table, node), reserved);
  } else {
    return sign_of_code(fmt::blocks_code(V.table, V.table_bytes, idx), reserved);
  }
}

// The compiled nearest-node lookup (state not null), inlined into its caller whole:
// a few hundred bytes, folded over the grid's constants.
template <const PolicyView& V>
TERN_ALWAYS_INLINE constexpr Action nearest_compiled(const float* state) noexcept {
  constexpr const GridSpec& g = *V.grid;
  float x[kMaxAxes] = {0.0f, 0.0f, 0.0f, 0.0f};
  if (!detail::fold_axes<g, 0u>(state, x)) return detail::no_action(Status::invalid);
  int sign = 1;
  constexpr int m = mirror_axis(g);
  if constexpr (m >= 0) {
    if (x[m] > kPi) {
      sign = -1;
      detail::reflect_axes<g, 0u>(x);
    }
  }
  bool clamped = false, reserved = false;
  uint32_t idx[kMaxAxes] = {0u, 0u, 0u, 0u};
  uint32_t node = 0u;
  if (!detail::nearest_axes<g, 0u>(x, &node, idx, &clamped)) return detail::no_action(Status::invalid);
  const Status status_if_kept = clamped ? Status::clamped : Status::ok;
  // torque > 0 (not >= 0: -0.0f * 0 would give -0.0f where make_action() gives +0.0f).
  if constexpr (V.encoding == Encoding::packed2 && V.torque > 0.0f && V.torque <= 3.402823466e38f) {
    // sign_of_code() and make_action() without branches: codes 0, 1, 2, 3 give
    // (code & 1) - (code >> 1) = 0, +1, -1, 0, and the torque a * torque is exact.
    const uint32_t code = (static_cast<uint32_t>(V.table[packed2_byte(node)]) >> packed2_shift(node)) & 3u;
    const int a = (static_cast<int>(code & 1u) - static_cast<int>(code >> 1)) * sign;
    return Action{static_cast<int8_t>(a), static_cast<float>(a) * V.torque,
                  code == kCodeReserved ? Status::reserved_code : status_if_kept};
  } else {
    const int a = detail::decode_static<V>(node, idx, &reserved) * sign;
    return detail::make_action(a, V.torque, reserved ? Status::reserved_code : status_if_kept);
  }
}

}  // namespace detail

// The compiled lookup. Always inlined: a call with a constant mode is that mode's
// code alone (call it from one place, or wrap it in a function of your own, to have
// its code once).
template <const PolicyView& V>
TERN_ALWAYS_INLINE constexpr Action lookup(const float* state, LookupMode mode = LookupMode::nearest) noexcept {
  static_assert(detail::view_usable(V), "tern::lookup<V>: the view cannot be used (see tern::check_view)");
  static_assert(detail::grid_consistent(*V.grid), "tern::lookup<V>: the grid breaks the mirror contract");
  if (state == nullptr) return detail::no_action(Status::invalid);
  if (mode == LookupMode::nearest) return detail::nearest_compiled<V>(state);
  if (mode == LookupMode::vote) return detail::lookup_usable(V, state, LookupMode::vote);
  return detail::no_action(Status::invalid);
}

}  // namespace tern
