// tern::fixed, the integer lookup for FPU-less cores, gives the same Action as the float
// lookup of the state's float twin (angle_of_counts, rate_of_q), bit for bit:
//   per axis, the same node (virtual on a mirror axis) and clamping for EVERY count of a
//   turn (and counts several turns away) and EVERY Q value from well below a velocity
//   axis's range to well above it (all of them: the staircase is exact or it is wrong);
//   whole lookups, compiled and run-time forms, over random integer states and the
//   integer extremes, against tern::lookup<V> and tern::lookup(V, twin).
// Grids: the presets' (pendulum, acrobot, acrobot-small, cart-pole, Furuta) and the
// compiled-lookup test's edge grids (mirror nodes on 0 and pi, a periodic axis from
// -157.5 deg); units: several encoders (powers of two and not, 3600 counts whose counts
// fall on cell edges exactly) and Q formats.
#include <doctest/doctest.h>

#include <cstring>
#include <random>
#include <vector>

#include "tern/fixed.hpp"
#include "tern/tern.hpp"

#include "random_packed2.hpp"

using namespace tern;

namespace {

constexpr double kD = 3.14159265358979323846 / 180.0;
constexpr float deg(double d) { return static_cast<float>(d * kD); }  // the generator's floats

constexpr GridSpec kPendulum = {2u, {{deg(5), deg(10), 18u, AxisKind::mirror}, {deg(-355), deg(10), 72u, AxisKind::bounded}}};
constexpr GridSpec kAcrobot = {4u, {{deg(5), deg(10), 18u, AxisKind::mirror}, {deg(5), deg(10), 36u, AxisKind::periodic},
                                    {deg(-715), deg(10), 144u, AxisKind::bounded},
                                    {deg(-1615), deg(10), 324u, AxisKind::bounded}}};
constexpr GridSpec kAcrobotSmall = {4u, {{deg(10), deg(20), 9u, AxisKind::mirror}, {deg(10), deg(20), 18u, AxisKind::periodic},
                                         {deg(-710), deg(20), 72u, AxisKind::bounded},
                                         {deg(-1610), deg(20), 162u, AxisKind::bounded}}};
constexpr GridSpec kCartpole = {4u, {{-2.4f, 0.3f, 17u, AxisKind::bounded}, {deg(3.75), deg(7.5), 24u, AxisKind::mirror},
                                     {-3.5f, 0.25f, 29u, AxisKind::bounded}, {deg(-450), deg(25), 37u, AxisKind::bounded}}};
constexpr GridSpec kFuruta = {4u, {{deg(0), deg(360), 1u, AxisKind::periodic}, {deg(2.5), deg(5), 36u, AxisKind::mirror},
                                   {deg(-1200), deg(50), 49u, AxisKind::bounded}, {deg(-1300), deg(25), 105u, AxisKind::bounded}}};
constexpr float kDg = kPi / 180.0f;
constexpr GridSpec kEdge = {3u, {{0.0f, 30 * kDg, 7u, AxisKind::mirror}, {-157.5f * kDg, 45 * kDg, 8u, AxisKind::periodic},
                                 {-3.0f, 1.0f, 7u, AxisKind::bounded}}};

using test::random_packed2;
constexpr auto kPendulumTable = random_packed2<18u * 72u>(3u);
constexpr PolicyView kPendulumView = {&kPendulum, 5.0f, Encoding::packed2, kPendulumTable.bytes, sizeof kPendulumTable.bytes};
constexpr auto kEdgeTable = random_packed2<7u * 8u * 7u>(13u);
constexpr PolicyView kEdgeView = {&kEdge, 1.0f, Encoding::packed2, kEdgeTable.bytes, sizeof kEdgeTable.bytes};
// Cart-pole's axes, coarser (a constexpr table of the full grid takes too long to build).
constexpr GridSpec kCartCoarse = {4u, {{-2.4f, 0.6f, 9u, AxisKind::bounded}, {deg(3.75), deg(7.5), 24u, AxisKind::mirror},
                                       {-3.5f, 0.5f, 15u, AxisKind::bounded}, {deg(-450), deg(50), 19u, AxisKind::bounded}}};
constexpr auto kCartTable = random_packed2<9u * 24u * 15u * 19u>(5u);
constexpr PolicyView kCartView = {&kCartCoarse, 10.0f, Encoding::packed2, kCartTable.bytes, sizeof kCartTable.bytes};

uint32_t bits(float x) {
  uint32_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

bool same(const Action& a, const Action& b) {
  return a.sign == b.sign && bits(a.torque) == bits(b.torque) && a.status == b.status;
}

float twin(const GridSpec& g, uint32_t d, int32_t s, fixed::Units u) {
  return g.axis[d].kind == AxisKind::bounded ? fixed::rate_of_q(s, u.rate_frac_bits) : fixed::angle_of_counts(s, u.counts_per_rev);
}

// Per axis: fixed node and clamping against the float path's, over every input that matters.
void check_axes(const GridSpec& g, fixed::Units u) {
  std::vector<uint32_t> storage(4096);
  fixed::FixedGrid fg{};
  REQUIRE(fixed::build_fixed_grid(g, u, &fg, storage.data(), static_cast<uint32_t>(storage.size())));
  for (uint32_t d = 0; d < g.dims; ++d) {
    const fixed::FixedAxis& f = fg.axis[d];
    uint64_t compared = 0, bad = 0;
    auto one = [&](int32_t s) {
      bool cf = false, cg = false;
      const uint32_t nf = fixed::detail::fixed_node<0u, true>(f, fg.b[d], u.counts_per_rev, s, &cf);
      const uint32_t ng = fixed::detail::float_node(g.axis[d], twin(g, d, s, u), &cg);
      ++compared;
      if (nf != ng || cf != cg) {
        if (++bad <= 3) MESSAGE("axis " << d << " input " << s << ": fixed " << nf << "/" << cf << ", float " << ng << "/" << cg);
      }
    };
    if (g.axis[d].kind == AxisKind::bounded) {
      // Every Q value from a span below the grid's clamping edge to a span above it.
      const int64_t span = static_cast<int64_t>(f.hi_clamp) - f.lo_clamp + 1;
      const int64_t lo = std::max<int64_t>(INT32_MIN, f.lo_clamp - span), hi = std::min<int64_t>(INT32_MAX, int64_t{f.hi_clamp} + span);
      REQUIRE(hi - lo < (int64_t{1} << 27));  // the grids here: at most ~1e8 values
      for (int64_t s = lo; s <= hi; ++s) one(static_cast<int32_t>(s));
    } else {
      const int32_t n = static_cast<int32_t>(u.counts_per_rev);
      for (int32_t r = 0; r < n; ++r) one(r);
      // Other turns reduce to the same count (and a twin in [0, 2 pi)).
      for (int32_t r = 0; r < n; r += 7) one(r - n), one(r + n), one(r - 5 * n), one(r + 3 * n);
    }
    for (int32_t s : {INT32_MIN, INT32_MIN + 1, -1, 0, 1, INT32_MAX - 1, INT32_MAX}) one(s);
    CHECK_MESSAGE(bad == 0, "axis " << d << ": " << bad << " of " << compared << " inputs differ");
    CHECK(f.slack <= 2u);  // the estimate is off by at most this many steps: the worst case is small
  }
}

// Whole lookups: run-time form against the float lookup of the twin.
void check_lookups(const PolicyView& v, fixed::Units u, uint64_t seed) {
  const GridSpec& g = *v.grid;
  std::vector<uint32_t> storage(4096);
  fixed::FixedGrid fg{};
  REQUIRE(fixed::build_fixed_grid(g, u, &fg, storage.data(), static_cast<uint32_t>(storage.size())));
  std::mt19937_64 rng(seed);
  uint64_t bad = 0, clamped = 0;
  for (int i = 0; i < 200000; ++i) {
    int32_t s[4] = {0, 0, 0, 0};
    float x[4] = {0, 0, 0, 0};
    for (uint32_t d = 0; d < g.dims; ++d) {
      const fixed::FixedAxis& f = fg.axis[d];
      if (g.axis[d].kind == AxisKind::bounded) {
        const int64_t span = int64_t{f.hi_clamp} - f.lo_clamp;
        s[d] = static_cast<int32_t>(std::uniform_int_distribution<int64_t>(f.lo_clamp - span / 8, f.hi_clamp + span / 8)(rng));
      } else {
        s[d] = static_cast<int32_t>(std::uniform_int_distribution<int64_t>(-3 * int64_t{u.counts_per_rev}, 3 * int64_t{u.counts_per_rev})(rng));
      }
      if (i % 1000 == 0) s[d] = (i / 1000) % 2 ? INT32_MAX : INT32_MIN;
      x[d] = twin(g, d, s[d], u);
    }
    const Action a = fixed::lookup(v, fg, s), b = lookup(v, x);
    clamped += b.status == Status::clamped;
    if (!same(a, b) && ++bad <= 3) MESSAGE("state " << s[0] << " " << s[1] << " " << s[2] << " " << s[3] << " differs");
  }
  CHECK(bad == 0);
  CHECK(clamped > 0);
  CHECK(fixed::lookup(v, fg, nullptr).status == Status::invalid);
}

template <const PolicyView& V, uint32_t Cpr, uint32_t Frac>
void check_compiled(uint64_t seed) {
  const fixed::Units u{Cpr, Frac};
  std::vector<uint32_t> storage(4096);
  fixed::FixedGrid fg{};
  REQUIRE(fixed::build_fixed_grid(*V.grid, u, &fg, storage.data(), static_cast<uint32_t>(storage.size())));
  std::mt19937_64 rng(seed);
  uint64_t bad = 0;
  for (int i = 0; i < 200000; ++i) {
    int32_t s[4] = {0, 0, 0, 0};
    for (uint32_t d = 0; d < V.grid->dims; ++d) {
      const fixed::FixedAxis& f = fg.axis[d];
      const bool b = V.grid->axis[d].kind == AxisKind::bounded;
      const int64_t lo = b ? f.lo_clamp - 8 : -2 * int64_t{Cpr}, hi = b ? int64_t{f.hi_clamp} + 8 : 2 * int64_t{Cpr};
      s[d] = static_cast<int32_t>(std::uniform_int_distribution<int64_t>(lo, hi)(rng));
    }
    if (!same(fixed::lookup<V, Cpr, Frac>(s), fixed::lookup(V, fg, s))) ++bad;
  }
  CHECK(bad == 0);
  CHECK(fixed::lookup<V, Cpr, Frac>(nullptr).status == Status::invalid);
}

}  // namespace

TEST_CASE("fixed: every count of a turn and every Q value give the float path's node, presets' grids") {
  for (const GridSpec* g : {&kPendulum, &kAcrobot, &kAcrobotSmall, &kCartpole, &kFuruta, &kEdge})
    for (fixed::Units u : {fixed::Units{4096u, 16u}, fixed::Units{1u << 20, 12u}, fixed::Units{2000u, 10u},
                           fixed::Units{3600u, 8u}, fixed::Units{360u, 4u}})
      check_axes(*g, u);
}

TEST_CASE("fixed: whole lookups equal the float lookup of the float twin (run-time form)") {
  check_lookups(kPendulumView, fixed::Units{4096u, 16u}, 1u);
  check_lookups(kPendulumView, fixed::Units{3600u, 8u}, 2u);
  check_lookups(kEdgeView, fixed::Units{1u << 16, 16u}, 3u);
  check_lookups(kEdgeView, fixed::Units{360u, 4u}, 4u);
  check_lookups(kCartView, fixed::Units{8192u, 14u}, 5u);
}

TEST_CASE("fixed: the compiled form equals the run-time form") {
  check_compiled<kPendulumView, 4096u, 16u>(6u);
  check_compiled<kPendulumView, 3600u, 8u>(7u);
  check_compiled<kEdgeView, 1u << 16, 16u>(8u);
  check_compiled<kCartView, 8192u, 14u>(9u);
}

TEST_CASE("fixed: units that do not suit a grid are refused") {
  std::vector<uint32_t> storage(4096);
  fixed::FixedGrid fg{};
  // Q24 reaches +-128 rad/s: the acrobot's theta2_dot grid (+-28 rad/s) fits, Q27 would not
  // be usable at all, and counts per turn outside 4 .. 2^22 are refused.
  CHECK(fixed::build_fixed_grid(kAcrobot, fixed::Units{4096u, 24u}, &fg, storage.data(), 4096u));
  CHECK_FALSE(fixed::build_fixed_grid(kAcrobot, fixed::Units{4096u, 25u}, &fg, storage.data(), 4096u));
  CHECK_FALSE(fixed::build_fixed_grid(kAcrobot, fixed::Units{2u, 16u}, &fg, storage.data(), 4096u));
  CHECK_FALSE(fixed::build_fixed_grid(kAcrobot, fixed::Units{(1u << 22) + 1u, 16u}, &fg, storage.data(), 4096u));
  CHECK_FALSE(fixed::build_fixed_grid(kAcrobot, fixed::Units{4096u, 16u}, &fg, storage.data(), 100u));  // too little storage
  // Q24 and a velocity grid beyond +-128 rad/s: no clamped values exist, refused.
  constexpr GridSpec wide = {1u, {{-200.0f, 1.0f, 401u, AxisKind::bounded}}};
  CHECK_FALSE(fixed::build_fixed_grid(wide, fixed::Units{4096u, 24u}, &fg, storage.data(), 4096u));
  CHECK(fixed::build_fixed_grid(wide, fixed::Units{4096u, 16u}, &fg, storage.data(), 4096u));
}
