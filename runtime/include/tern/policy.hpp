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
  // Each row along the last axis as runs of one action: a row index, then per row
  // the first code and each later run's start (tern/formats.hpp).
  runs = 4,
};

// The encoding's enumerator name ("packed2", "base3", "blocks", "runs"), or "unknown".
inline constexpr const char* encoding_name(Encoding e) {
  return e == Encoding::packed2 ? "packed2"
         : e == Encoding::base3 ? "base3"
         : e == Encoding::blocks ? "blocks"
         : e == Encoding::runs   ? "runs"
                                 : "unknown";
}

// The packed2 codes and bit positions, shared by the generator's encoder.
inline constexpr uint8_t kCodeZero = 0u, kCodePos = 1u, kCodeNeg = 2u, kCodeReserved = 3u;
inline constexpr uint32_t packed2_byte(uint32_t node) { return node >> 2; }
inline constexpr uint32_t packed2_shift(uint32_t node) { return (node & 3u) * 2u; }
inline constexpr uint8_t packed2_code(int8_t sign) {
  return sign > 0 ? kCodePos : (sign < 0 ? kCodeNeg : kCodeZero);
}

// Bytes a table of `nodes` actions takes in an encoding (0 for an unknown encoding).
// For blocks and runs, whose size depends on the policy, the least a table can take
// (its header declares the full size: see encoded_table_bytes below).
inline constexpr uint64_t table_bytes_for(Encoding e, uint64_t nodes) {
  switch (e) {
    case Encoding::packed2: return (nodes + 3u) / 4u;
    case Encoding::base3: return fmt::base3_bytes(nodes);
    case Encoding::blocks: return nodes != 0u ? fmt::kBlocksMinBytes : 0u;
    case Encoding::runs: return nodes != 0u ? fmt::kRunsHeader + 1u : 0u;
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
  // blocks only, optional: the table's parsed level descriptors (a generated header's
  // kBlocksPlan), which the compiled lookup folds in; check_view() requires it to be
  // the table's own plan. Null: every lookup reads the descriptors from the table.
  const fmt::BlocksPlan* blocks = nullptr;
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

// A runs table's code for a node. Out of line: the generic decode() below stays small
// enough to be inlined where the view is a constant, and its other cases then fold away
// (inlined, the runs case made GCC keep all of decode() out of line: 2.5 KB more in
// every generic packed2 lookup on the M4F).
#if defined(__GNUC__)
__attribute__((noinline))
#endif
inline constexpr uint32_t runs_code_of(const PolicyView& v, uint32_t node) {
  const uint32_t last = v.grid->axis[v.grid->dims - 1u].count;
  return fmt::runs_code(v.table, v.table_bytes, grid_size(*v.grid) / last, last, node / last, node % last);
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
    case Encoding::runs: return sign_of_code(runs_code_of(v, node), reserved);
  }
  *reserved = true;  // unreachable for a usable view
  return 0;
}

// The size the table says it has (blocks, runs: from its header; 0 when that is invalid).
inline constexpr uint64_t declared_bytes(const PolicyView& v) {
  const GridSpec& g = *v.grid;
  if (v.encoding == Encoding::runs)
    return fmt::runs_declared_bytes(v.table, v.table_bytes, grid_size(g), g.axis[g.dims - 1u].count);
  if (v.encoding != Encoding::blocks) return table_bytes_for(v.encoding, grid_size(g));
  return fmt::blocks_declared_bytes(v.table, v.table_bytes, g.dims, axis_counts(g).n);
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
// blocks or runs table's header is not valid for the grid or declares more bytes than
// table_bytes (see fmt::blocks_declared_bytes, fmt::runs_declared_bytes); a view carries a blocks plan that is not
// its blocks table's own (fmt::blocks_plan_matches), or a plan with another encoding.
// lookup() itself re-checks only what memory safety needs (not the contract): its
// decoders check every read against table_bytes, so a corrupt table gives
// Status::reserved_code, never an out-of-bounds read.
inline constexpr Status check_view(const PolicyView& v) noexcept {
  if (!detail::view_usable(v)) return Status::bad_table;
  if (!detail::grid_consistent(*v.grid)) return Status::bad_table;
  const uint64_t declared = detail::declared_bytes(v);
  if (declared == 0u || declared > v.table_bytes) return Status::bad_table;
  if (v.blocks != nullptr) {
    if (v.encoding != Encoding::blocks) return Status::bad_table;
    if (!fmt::blocks_plan_matches(*v.blocks, v.table, v.table_bytes, v.grid->dims, axis_counts(*v.grid).n))
      return Status::bad_table;
  }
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

  if (mode == LookupMode::nearest) {
    uint32_t idx[kMaxAxes] = {0u, 0u, 0u, 0u};
    const NodeRef r = nearest_node(g, state, idx);
    if (r.status == Status::invalid || r.index >= nodes) return detail::no_action(Status::invalid);
    const int a = detail::decode(v, r.index, &reserved, idx) * r.sign;
    return detail::make_action(a, v.torque, reserved ? Status::reserved_code : r.status);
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

// The nearest node from axis D on, as nearest_node(): the flat index (Horner, the mirror
// axis's virtual node included) into *flat, per-axis nodes into idx; false for invalid
// input. Each axis's constants are literals here (its plan, at compile time).
template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr bool nearest_axes(const float* state, uint32_t* flat, uint32_t* idx,
                                               bool* clamped) noexcept {
  if constexpr (D >= G.dims || D >= static_cast<uint32_t>(kMaxAxes)) {
    return true;
  } else {
    uint32_t i = 0u;
    if constexpr (G.axis[D].kind == AxisKind::bounded) {
      constexpr BoundedPlan p = bounded_plan(G.axis[D]);
      if (!bounded_node(p, state[D], &i, clamped)) return false;
    } else {
      constexpr AnglePlan p = angle_plan(G.axis[D]);
      uint32_t turns = 0u;
      if (!angle_turns(state[D], &turns)) return false;
      i = angle_node(p, turns);
    }
    idx[D] = i;
    *flat = *flat * G.axis[D].count + i;
    return nearest_axes<G, D + 1u>(state, flat, idx, clamped);
  }
}

// The constant of the index-space reflection: flat' = kReflect - flat (see nearest_node()).
template <const GridSpec& G>
inline constexpr uint32_t reflect_constant() {
  const int m = mirror_axis(G);
  uint32_t k = 0u;
  for (uint32_t d = 0; d < G.dims; ++d)
    k = k * G.axis[d].count + (static_cast<int>(d) == m ? angle_plan(G.axis[d]).reflect : G.axis[d].count - 1u);
  return k;
}

template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr void reflect_idx(uint32_t* idx) noexcept {
  if constexpr (D < G.dims && D < static_cast<uint32_t>(kMaxAxes)) {
    if constexpr (G.axis[D].kind == AxisKind::mirror) idx[D] = angle_plan(G.axis[D]).reflect - idx[D];
    else idx[D] = G.axis[D].count - 1u - idx[D];
    reflect_idx<G, D + 1u>(idx);
  }
}

template <const PolicyView& V>
TERN_ALWAYS_INLINE constexpr int8_t decode_static(uint32_t node, const uint32_t* idx, bool* reserved) noexcept {
  if constexpr (V.encoding == Encoding::packed2) {
    const uint32_t code = (static_cast<uint32_t>(V.table[packed2_byte(node)]) >> packed2_shift(node)) & 3u;
    return sign_of_code(code, reserved);
  } else if constexpr (V.encoding == Encoding::base3) {
    return sign_of_code(fmt::base3_code(V.table, node), reserved);
  } else if constexpr (V.encoding == Encoding::runs) {
    constexpr uint32_t last = V.grid->axis[V.grid->dims - 1u].count;
    return sign_of_code(fmt::runs_code_planned<grid_size(*V.grid) / last, last, V.table_bytes>(
                            V.table, node / last, node % last),
                        reserved);
  } else if constexpr (V.blocks != nullptr) {
    return sign_of_code(fmt::blocks_code_planned<*V.blocks, V.table_bytes>(V.table, idx), reserved);
  } else {
    return sign_of_code(fmt::blocks_code(V.table, V.table_bytes, idx), reserved);
  }
}

// The compiled nearest lookup's second half, shared with the fixed-point one
// (tern/fixed.hpp): node and idx from the per-axis nodes (a mirror axis's possibly
// virtual), reflected when virtual, then decoded. IntegerOnly: no float operation (an
// FPU-less core would call a soft-float helper for a * torque), the torque picked instead.
template <const PolicyView& V, bool IntegerOnly>
TERN_ALWAYS_INLINE constexpr Action nearest_finish(uint32_t node, uint32_t* idx, bool clamped) noexcept {
  constexpr const GridSpec& g = *V.grid;
  bool reserved = false;
  int sign = 1;
  constexpr int m = mirror_axis(g);
  if constexpr (m >= 0) {
    if (idx[m] >= g.axis[m].count) {  // a virtual node: the reflected state, in index space
      sign = -1;
      node = reflect_constant<g>() - node;
      if constexpr (V.encoding == Encoding::blocks) reflect_idx<g, 0u>(idx);
    }
  }
  const Status status_if_kept = clamped ? Status::clamped : Status::ok;
  // torque > 0 (not >= 0: -0.0f * 0 would give -0.0f where make_action() gives +0.0f).
  if constexpr (!IntegerOnly && V.encoding == Encoding::packed2 && V.torque > 0.0f && V.torque <= 3.402823466e38f) {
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

// The compiled nearest-node lookup (state not null), inlined into its caller whole:
// a few hundred bytes, folded over the grid's constants.
template <const PolicyView& V>
TERN_ALWAYS_INLINE constexpr Action nearest_compiled(const float* state) noexcept {
  constexpr const GridSpec& g = *V.grid;
  bool clamped = false;
  uint32_t idx[kMaxAxes] = {0u, 0u, 0u, 0u};
  uint32_t node = 0u;
  if (!detail::nearest_axes<g, 0u>(state, &node, idx, &clamped)) return detail::no_action(Status::invalid);
  return nearest_finish<V, false>(node, idx, clamped);
}

// ---- The compiled vote: lookup_usable()'s vote, unrolled over the axes and corners ----
// Every float is computed by the same expression, in the same order, as the generic vote
// (fold(), locate(), the weights multiplied axis by axis, summed corner by corner), so
// the result is the same bit for bit; only the loops and the per-call view are gone.

// fold()'s first loop, axis D on: false for an invalid coordinate.
template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr bool vote_fold(const float* state, float* x) noexcept {
  if constexpr (D >= G.dims || D >= static_cast<uint32_t>(kMaxAxes)) {
    return true;
  } else {
    const float v = state[D];
    constexpr bool angle = G.axis[D].kind != AxisKind::bounded;
    if (!within(v, angle ? kMaxAngle : 3.402823466e38f)) return false;
    x[D] = angle ? wrap_two_pi(v) : v;
    return vote_fold<G, D + 1u>(state, x);
  }
}

// fold()'s reflection, axis D on.
template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr void vote_reflect(float* x) noexcept {
  if constexpr (D < G.dims && D < static_cast<uint32_t>(kMaxAxes)) {
    if constexpr (G.axis[D].kind == AxisKind::bounded) {
      x[D] = -x[D];
    } else {
      const float r = kTwoPi - x[D];
      x[D] = r >= kTwoPi ? r - kTwoPi : r;
    }
    vote_reflect<G, D + 1u>(x);
  }
}

// locate() per axis, axis D on, with the axis's constants folded in.
template <const GridSpec& G, uint32_t D>
TERN_ALWAYS_INLINE constexpr void vote_locate(const float* x, int32_t* cell, float* frac, bool* outside) noexcept {
  if constexpr (D < G.dims && D < static_cast<uint32_t>(kMaxAxes)) {
    constexpr Axis a = G.axis[D];
    const AxisCell c = locate(a, x[D], outside);
    cell[D] = c.cell;
    frac[D] = c.frac;
    vote_locate<G, D + 1u>(x, cell, frac, outside);
  }
}

// corner_node()'s last step on one index: count means 0, below 0 means 0.
inline constexpr uint32_t corner_wrap(int32_t v, int32_t n) {
  if (v >= n) v -= n;
  return static_cast<uint32_t>(v < 0 ? 0 : v);
}

struct VoteSums {
  float neg, zero, pos;
};

template <const PolicyView& V, uint32_t D, int32_t Up>
TERN_ALWAYS_INLINE constexpr bool vote_branch(const int32_t* cell, const float* frac, float w, uint32_t plain,
                                              uint32_t refl, bool virt, VoteSums* sums, bool* reserved) noexcept;

// The corners below axis D, depth first (up = 0 first, first axis slowest: the generic
// loop's corner order), each corner resolved as corner_node() does: its flat index
// unreflected (plain) and reflected (refl: node count-1-i, and on the mirror axis the
// real node a virtual one stands for), and virt when the mirror axis's corner is virtual
// (then the reflected node, action negated). w is the weight so far, multiplied axis by
// axis as in the generic loop.
template <const PolicyView& V, uint32_t D>
TERN_ALWAYS_INLINE constexpr bool vote_tree(const int32_t* cell, const float* frac, float w, uint32_t plain,
                                            uint32_t refl, bool virt, VoteSums* sums, bool* reserved) noexcept {
  constexpr const GridSpec& g = *V.grid;
  if constexpr (D >= g.dims || D >= static_cast<uint32_t>(kMaxAxes)) {
    if (!(w > 0.0f)) return true;  // a corner without weight neither votes nor reports
    const uint32_t node = virt ? refl : plain;
    if (node >= grid_size(g)) return false;  // only on a broken grid
    int a = 0;
    if constexpr (V.encoding == Encoding::blocks) {  // addressed by per-axis indices
      uint32_t idx[kMaxAxes] = {0u, 0u, 0u, 0u};
      unflatten(g, node, idx);
      a = decode_static<V>(node, idx, reserved);
    } else {
      a = decode_static<V>(node, nullptr, reserved);
    }
    if (virt) a = -a;
    if (a > 0) sums->pos += w;
    else if (a < 0) sums->neg += w;
    else sums->zero += w;
    return true;
  } else {
    return vote_branch<V, D, 0>(cell, frac, w, plain, refl, virt, sums, reserved) &&
           vote_branch<V, D, 1>(cell, frac, w, plain, refl, virt, sums, reserved);
  }
}

// Corner Up (0: cell, 1: cell + 1) along axis D, then the axes below it.
template <const PolicyView& V, uint32_t D, int32_t Up>
TERN_ALWAYS_INLINE constexpr bool vote_branch(const int32_t* cell, const float* frac, float w, uint32_t plain,
                                              uint32_t refl, bool virt, VoteSums* sums, bool* reserved) noexcept {
  constexpr const GridSpec& g = *V.grid;
  constexpr Axis a = g.axis[D];
  constexpr int32_t n = static_cast<int32_t>(a.count);
  constexpr uint32_t stride = grid_stride(g, D);
  const int32_t j = cell[D] + Up;
  const float wd = w * (Up != 0 ? frac[D] : 1.0f - frac[D]);
  if constexpr (a.kind == AxisKind::mirror) {
    // corner_node()'s partners, normalised as its flat index does.
    constexpr uint32_t below = corner_wrap(mirror_partner_index(a, -1), n);
    constexpr uint32_t above = corner_wrap(mirror_partner_index(a, n), n);
    const bool v = Up == 0 ? j < 0 : j >= n;  // cell is in [-1, count-1]
    const uint32_t real = (v ? (Up == 0 ? below : above) : static_cast<uint32_t>(j)) * stride;
    return vote_tree<V, D + 1u>(cell, frac, wd, plain + real, refl + real, v, sums, reserved);
  } else {
    const int32_t wrapped = Up != 0 && j >= n ? j - n : j;  // periodic: corner count is node 0
    return vote_tree<V, D + 1u>(cell, frac, wd, plain + corner_wrap(wrapped, n) * stride,
                                refl + corner_wrap(n - 1 - wrapped, n) * stride, virt, sums, reserved);
  }
}

template <const PolicyView& V>
TERN_ALWAYS_INLINE constexpr Action vote_compiled(const float* state) noexcept {
  constexpr const GridSpec& g = *V.grid;
  float x[kMaxAxes] = {0.0f, 0.0f, 0.0f, 0.0f};
  if (!vote_fold<g, 0u>(state, x)) return no_action(Status::invalid);
  int sign = 1;
  constexpr int m = mirror_axis(g);
  if constexpr (m >= 0) {
    if (x[m] > kPi) {
      sign = -1;
      vote_reflect<g, 0u>(x);
    }
  }
  bool outside = false, reserved = false;
  int32_t cell[kMaxAxes] = {0, 0, 0, 0};
  float frac[kMaxAxes] = {0.0f, 0.0f, 0.0f, 0.0f};
  vote_locate<g, 0u>(x, cell, frac, &outside);
  VoteSums sums{0.0f, 0.0f, 0.0f};
  if (!vote_tree<V, 0u>(cell, frac, 1.0f, 0u, 0u, false, &sums, &reserved)) return no_action(Status::invalid);
  int a = 0;  // exact ties, including -1 against +1, give 0
  if (sums.pos > sums.neg && sums.pos > sums.zero) a = 1;
  if (sums.neg > sums.pos && sums.neg > sums.zero) a = -1;
  const Status st = reserved ? Status::reserved_code : (outside ? Status::clamped : Status::ok);
  return make_action(a * sign, V.torque, st);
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
  if (mode == LookupMode::vote) return detail::vote_compiled<V>(state);
  return detail::no_action(Status::invalid);
}

}  // namespace tern
