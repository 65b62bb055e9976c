// lookup<kView>(state), the compiled lookup firmware calls, is the same function of
// the state as the generic lookup(kView, state), bit for bit: sign, torque and
// status, for every node of both halves (centre, and half a step up on every axis),
// the rounding edges between nodes along each axis (and one ulp either side), random
// states over several turns and beyond the velocity range, and every edge input.
// Grids: the pendulum solved at build time in packed2, base3, blocks and runs (generated
// headers), and synthetic packed2 tables (reserved codes included) over an
// acrobot-like 4-D grid, a full-circle grid without a mirror, a mirror grid with
// nodes on 0 and pi, and a 1-D velocity grid (also with torques -0, < 0 and NaN).
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "policy_pendulum_base3.hpp"
#include "policy_pendulum_blocks.hpp"
#include "policy_pendulum_runs.hpp"
#include "policy_pendulum.hpp"
#include "tern/tern.hpp"

#include "random_packed2.hpp"

using namespace tern;

namespace {

constexpr float kDeg = kPi / 180.0f;

using test::random_packed2;

// Acrobot-like: mirror, periodic, two velocities (coarse, to keep the test quick).
constexpr GridSpec kAcroGrid = {4u, {{15 * kDeg, 30 * kDeg, 6u, AxisKind::mirror},
                                     {15 * kDeg, 30 * kDeg, 12u, AxisKind::periodic},
                                     {-330 * kDeg, 60 * kDeg, 12u, AxisKind::bounded},
                                     {-750 * kDeg, 100 * kDeg, 16u, AxisKind::bounded}}};
constexpr uint32_t kAcroNodes = 6u * 12u * 12u * 16u;
constexpr auto kAcroTable = random_packed2<kAcroNodes>(7u);
constexpr PolicyView kAcroView = {&kAcroGrid, 5.0f, Encoding::packed2, kAcroTable.bytes, sizeof kAcroTable.bytes};

// A full circle without a mirror, nodes at 0, 20, ... 340 deg.
constexpr GridSpec kCircleGrid = {2u, {{0.0f, 20 * kDeg, 18u, AxisKind::periodic},
                                       {-4.0f, 0.5f, 17u, AxisKind::bounded}}};
constexpr auto kCircleTable = random_packed2<18u * 17u>(11u);
constexpr PolicyView kCircleView = {&kCircleGrid, 2.5f, Encoding::packed2, kCircleTable.bytes,
                                    sizeof kCircleTable.bytes};

// A mirror axis with nodes on 0 and pi, and a periodic axis starting below 0 (-157.5 deg).
constexpr GridSpec kEdgeGrid = {3u, {{0.0f, 30 * kDeg, 7u, AxisKind::mirror},
                                     {-157.5f * kDeg, 45 * kDeg, 8u, AxisKind::periodic},
                                     {-3.0f, 1.0f, 7u, AxisKind::bounded}}};
constexpr auto kEdgeTable = random_packed2<7u * 8u * 7u>(13u);
constexpr PolicyView kEdgeView = {&kEdgeGrid, 1.0f, Encoding::packed2, kEdgeTable.bytes, sizeof kEdgeTable.bytes};

// One velocity axis.
constexpr GridSpec kLineGrid = {1u, {{-25.0f, 0.25f, 201u, AxisKind::bounded}}};
constexpr auto kLineTable = random_packed2<201u>(17u);
constexpr PolicyView kLineView = {&kLineGrid, 0.5f, Encoding::packed2, kLineTable.bytes, sizeof kLineTable.bytes};
// Torques a generated header never has (the generator wants > 0), but check_view accepts:
// the compiled lookup must still give make_action()'s result (+0.0f for action 0).
constexpr PolicyView kMinusZeroTorqueView = {&kLineGrid, -0.0f, Encoding::packed2, kLineTable.bytes,
                                             sizeof kLineTable.bytes};
constexpr PolicyView kNegativeTorqueView = {&kLineGrid, -2.5f, Encoding::packed2, kLineTable.bytes,
                                            sizeof kLineTable.bytes};
constexpr PolicyView kNanTorqueView = {&kLineGrid, __builtin_nanf(""), Encoding::packed2, kLineTable.bytes,
                                       sizeof kLineTable.bytes};

static_assert(check_view(kAcroView) == Status::ok);
static_assert(check_view(kCircleView) == Status::ok);
static_assert(check_view(kEdgeView) == Status::ok);
static_assert(check_view(kLineView) == Status::ok);

uint32_t bits(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

struct Tally {
  size_t states = 0, mismatches = 0, invalid = 0, clamped = 0, reserved = 0, mirrored = 0;
};

template <const PolicyView& V>
void compare(const float* s, LookupMode mode, Tally* t) {
  const Action c = lookup<V>(s, mode);
  const Action g = lookup(V, s, mode);
  ++t->states;
  if (c.sign != g.sign || bits(c.torque) != bits(g.torque) || c.status != g.status) {
    ++t->mismatches;
    if (t->mismatches <= 5) {
      MESSAGE("mismatch at state (" << s[0] << ", " << s[1] << ", " << s[2] << ", " << s[3] << ") mode "
                                    << static_cast<int>(mode) << ": compiled sign " << int(c.sign) << " torque "
                                    << c.torque << " status " << int(c.status) << ", generic sign " << int(g.sign)
                                    << " torque " << g.torque << " status " << int(g.status));
    }
  }
  t->invalid += g.status == Status::invalid;
  t->clamped += g.status == Status::clamped;
  t->reserved += g.status == Status::reserved_code;
}

// Candidate values along one axis: every node, the rounding edges half a step either
// side (and one ulp either side of them), beyond the range, and the reflections.
std::vector<float> axis_values(const Axis& a) {
  std::vector<float> v;
  const float inf = std::numeric_limits<float>::infinity();
  for (int32_t i = -2; i <= static_cast<int32_t>(a.count) + 1; ++i) {
    const float node = a.min + a.step * static_cast<float>(i);
    const float edge = node + 0.5f * a.step;
    for (float x : {node, edge, std::nextafter(edge, -inf), std::nextafter(edge, inf), std::nextafter(node, inf)}) {
      v.push_back(x);
      v.push_back(-x);
      if (a.kind != AxisKind::bounded) v.push_back(x + kTwoPi), v.push_back(x - 2.0f * kTwoPi);
    }
  }
  if (a.kind != AxisKind::bounded)
    for (float x : {0.0f, -0.0f, kPi, std::nextafter(kPi, 0.0f), std::nextafter(kPi, 4.0f), kTwoPi,
                    std::nextafter(kTwoPi, 0.0f), -kTwoPi, std::nextafter(-0.0f, -1.0f)})
      v.push_back(x);
  return v;
}

// Special values every coordinate gets, alone, with the others at a node.
std::vector<float> special_values() {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  const float big = std::numeric_limits<float>::max(), tiny = std::numeric_limits<float>::denorm_min();
  return {nan,  -nan,     inf,    -inf,  big,        -big,        kMaxAngle, -kMaxAngle, std::nextafter(kMaxAngle, inf),
          std::nextafter(-kMaxAngle, -inf), 1e38f, -1e38f, tiny, -tiny, 0.0f, -0.0f, 12345.678f, -9876.5f};
}

// Every node of both halves: its centre, its reflection, and the point half a step up
// on every axis at once (a rounding edge on all axes), and that point's reflection.
template <const PolicyView& V>
void compare_every_node(LookupMode mode, Tally* t) {
  const GridSpec& g = *V.grid;
  const uint32_t nodes = grid_size(g);
  for (uint32_t n = 0; n < nodes; ++n) {
    uint32_t idx[kMaxAxes] = {0, 0, 0, 0};
    detail::unflatten(g, n, idx);
    float centre[kMaxAxes] = {0, 0, 0, 0}, edge[kMaxAxes] = {0, 0, 0, 0};
    for (uint32_t d = 0; d < g.dims; ++d) {
      centre[d] = g.axis[d].min + g.axis[d].step * static_cast<float>(idx[d]);
      edge[d] = centre[d] + 0.5f * g.axis[d].step;
    }
    for (const float* p : {centre, edge}) {
      float s[kMaxAxes] = {0, 0, 0, 0}, m[kMaxAxes] = {0, 0, 0, 0};
      for (uint32_t d = 0; d < g.dims; ++d) s[d] = p[d], m[d] = -p[d];
      compare<V>(s, mode, t);
      compare<V>(m, mode, t);
    }
  }
}

template <const PolicyView& V>
Tally compare_everywhere(uint32_t random_states) {
  const GridSpec& g = *V.grid;
  Tally t;
  for (LookupMode mode : {LookupMode::nearest, LookupMode::vote}) {
    compare_every_node<V>(mode, &t);
    // Per axis sweeps through the candidate values, the other axes at sampled nodes.
    std::mt19937 rng(1234u);
    for (uint32_t d = 0; d < g.dims; ++d) {
      const std::vector<float> values = axis_values(g.axis[d]);
      for (int rep = 0; rep < 24; ++rep) {
        float s[kMaxAxes] = {0, 0, 0, 0};
        for (uint32_t e = 0; e < g.dims; ++e) {
          const Axis& a = g.axis[e];
          const float node = a.min + a.step * static_cast<float>(rng() % a.count);
          s[e] = (rng() & 1u) ? -node : node;
        }
        for (float x : values) {
          s[d] = x;
          compare<V>(s, mode, &t);
        }
        for (float x : special_values()) {
          s[d] = x;
          compare<V>(s, mode, &t);
        }
      }
    }
    // Random states: angles over three turns either side, velocities two steps beyond.
    for (uint32_t i = 0; i < random_states; ++i) {
      float s[kMaxAxes] = {0, 0, 0, 0};
      for (uint32_t e = 0; e < g.dims; ++e) {
        const Axis& a = g.axis[e];
        std::uniform_real_distribution<float> u =
            a.kind == AxisKind::bounded
                ? std::uniform_real_distribution<float>(a.min - 2 * a.step, a.min + a.step * (a.count + 1))
                : std::uniform_real_distribution<float>(-3 * kTwoPi, 3 * kTwoPi);
        s[e] = u(rng);
      }
      if (mirror_axis(g) >= 0) t.mirrored += fold(g, s).sign < 0;
      compare<V>(s, mode, &t);
    }
  }
  return t;
}

void check_tally(const Tally& t, bool expect_reserved) {
  CHECK(t.mismatches == 0u);
  CHECK(t.invalid > 0u);  // the edge inputs were exercised...
  CHECK(t.clamped > 0u);
  if (expect_reserved) CHECK(t.reserved > 0u);
  MESSAGE(t.states << " states, " << t.invalid << " invalid, " << t.clamped << " clamped, " << t.reserved
                   << " reserved, " << t.mirrored << " random ones mirrored");
}

}  // namespace

TEST_CASE("compiled lookup equals the generic lookup: solved pendulum, packed2") {
  check_tally(compare_everywhere<tern_policy_pendulum::kView>(200000u), false);
}

TEST_CASE("compiled lookup equals the generic lookup: solved pendulum, base3") {
  check_tally(compare_everywhere<tern_policy_pendulum_base3::kView>(50000u), false);
}

TEST_CASE("compiled lookup equals the generic lookup: solved pendulum, blocks") {
  check_tally(compare_everywhere<tern_policy_pendulum_blocks::kView>(50000u), false);
}

TEST_CASE("compiled lookup equals the generic lookup: solved pendulum, runs") {
  check_tally(compare_everywhere<tern_policy_pendulum_runs::kView>(50000u), false);
}

TEST_CASE("compiled lookup equals the generic lookup: acrobot-like 4-D grid with reserved codes") {
  const Tally t = compare_everywhere<kAcroView>(200000u);
  check_tally(t, true);
  CHECK(t.mirrored > 0u);
}

TEST_CASE("compiled lookup equals the generic lookup: full circle, mirror nodes on 0 and pi, one axis") {
  check_tally(compare_everywhere<kCircleView>(50000u), true);
  check_tally(compare_everywhere<kEdgeView>(50000u), true);
  check_tally(compare_everywhere<kLineView>(20000u), true);
}

TEST_CASE("compiled lookup equals the generic lookup for torques -0, negative and NaN") {
  check_tally(compare_everywhere<kMinusZeroTorqueView>(20000u), true);
  check_tally(compare_everywhere<kNegativeTorqueView>(20000u), true);
  check_tally(compare_everywhere<kNanTorqueView>(20000u), true);
  // The -0 torque: action 0 is +0.0f in both.
  const float x = -25.0f + 0.25f * 3.0f;
  CHECK(bits(lookup<kMinusZeroTorqueView>(&x).torque) == bits(lookup(kMinusZeroTorqueView, &x).torque));
}

TEST_CASE("compiled lookup: a null state and an unknown mode are invalid, as in the generic lookup") {
  CHECK(lookup<kAcroView>(nullptr).status == Status::invalid);
  const float s[4] = {1.0f, 1.0f, 0.0f, 0.0f};
  const Action a = lookup<kAcroView>(s, static_cast<LookupMode>(7));
  CHECK(a.status == Status::invalid);
  CHECK(a.sign == 0);
  CHECK(lookup(kAcroView, s, static_cast<LookupMode>(7)).status == Status::invalid);
}

TEST_CASE("compiled lookup is usable in constant expressions") {
  constexpr float s[2] = {3.0f, 0.0f};
  constexpr Action a = lookup<tern_policy_pendulum::kView>(s);
  static_assert(a.status == Status::ok);
  CHECK(a.sign == lookup(tern_policy_pendulum::kView, s).sign);
}
