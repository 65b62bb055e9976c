// Issue 19 replaced the nearest-node math (integer turn units, the mirror in index space,
// a multiply by 1/step). This holds it to the math it replaced (tests/reference: 28cd938's
// grid.hpp), on every preset's grid and the compiled-lookup test's edge grids: every node
// of both halves, 129 floats around every rounding edge of every axis (angles shifted by
// -2..2 turns, both signs, the other axes random), 1M random states over two turns and a
// step beyond the velocity range, and the special values. Every difference must be one of
//   - a seam node (a mirror node on 0 or pi) reached from the other side: the same node,
//     reflected, the action negated (the same action by the mirror contract);
//   - the status alone, within kEdgeSlack of a velocity grid's edge;
//   - a state within kNear of a cell boundary, where both are float rounding (the old
//     math's float wrap of a negative angle was off by up to ~5e-7 rad by itself).
// Measured: differences up to 5.4e-6 from a boundary (the acrobot's 28 rad/s axis: ~3 ulp).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "tern/grid.hpp"
#include "reference/grid_28cd938.hpp"

namespace {

using tern::AxisKind;
using tern::GridSpec;
constexpr double kNear = 1.0e-5;  // state units (rad, rad/s, m)
constexpr double kD = 3.14159265358979323846 / 180.0;
constexpr float deg(double d) { return static_cast<float>(d * kD); }
constexpr float kDg = tern::kPi / 180.0f;

tern_28cd938::GridSpec to_old(const GridSpec& g) {
  tern_28cd938::GridSpec o{};
  o.dims = g.dims;
  for (int d = 0; d < 4; ++d)
    o.axis[d] = tern_28cd938::Axis{g.axis[d].min, g.axis[d].step, g.axis[d].count,
                                  static_cast<tern_28cd938::AxisKind>(g.axis[d].kind)};
  return o;
}

// The distance of x to the nearest cell boundary or mirror seam on any axis, in double.
double edge_distance(const GridSpec& g, const float* x) {
  constexpr double tp = 6.283185307179586;
  double best = 1e30;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const tern::Axis& a = g.axis[d];
    if (!std::isfinite(x[d])) return 0;
    double v = x[d];
    const bool angle = a.kind != AxisKind::bounded;
    if (angle) v -= tp * std::floor(v / tp);
    auto near = [&](double b) {
      double e = std::fabs(v - b);
      if (angle) e = std::min({e, std::fabs(v - b - tp), std::fabs(v - b + tp)});
      best = std::min(best, e);
    };
    for (int j = -1; j <= static_cast<int>(a.count); ++j) {
      near(a.min + a.step * (j + 0.5));
      if (a.kind == AxisKind::mirror) near(tp - (a.min + a.step * (j + 0.5)));
    }
    if (a.kind == AxisKind::mirror) near(0), near(tp / 2);
  }
  return best;
}

// Node n reflected in index space when its mirror-axis node is a seam node, else ~0u.
uint32_t seam_partner(const GridSpec& g, uint32_t n) {
  uint32_t idx[4] = {0, 0, 0, 0};
  for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) idx[d] = n % g.axis[d].count, n /= g.axis[d].count;
  uint32_t k = 0;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const tern::Axis& a = g.axis[d];
    uint32_t r = a.count - 1 - idx[d];
    if (a.kind == AxisKind::mirror) {
      const float th = a.min + a.step * static_cast<float>(idx[d]);
      if (!(std::fabs(th) < 1e-3f * a.step || std::fabs(th - tern::kPi) < 1e-3f * a.step)) return ~0u;
      r = idx[d];
    } else if (a.kind == AxisKind::periodic) {  // node i at min + i*step reflects to -min - i*step
      const double t = std::round((-(a.min + a.step * static_cast<double>(idx[d])) - a.min) / a.step);
      r = static_cast<uint32_t>(std::fmod(std::fmod(t, a.count) + a.count, a.count));
    }
    k = k * a.count + r;
  }
  return k;
}

struct Tally {
  long compared = 0, seam = 0, status_only = 0, near_edge = 0, other = 0;
  double worst = 0;
};

void compare(const GridSpec& g, const tern_28cd938::GridSpec& o, const float* x, Tally* t) {
  const tern::NodeRef a = tern::nearest_node(g, x);
  const tern_28cd938::NodeRef b = tern_28cd938::nearest_node(o, x);
  ++t->compared;
  const bool same_status = static_cast<int>(a.status) == static_cast<int>(b.status);
  if (a.index == b.index && a.sign == b.sign && same_status) return;
  if (a.index == b.index && a.sign == b.sign) { ++t->status_only; return; }
  if (a.sign != b.sign && same_status && seam_partner(g, a.index) == b.index) { ++t->seam; return; }
  const double e = edge_distance(g, x);
  t->worst = std::max(t->worst, e);
  if (e <= kNear) { ++t->near_edge; return; }
  if (++t->other <= 3)
    MESSAGE("differs away from any edge: (" << x[0] << ", " << x[1] << ", " << x[2] << ", " << x[3] << "): new " << a.index
                                            << "/" << int(a.sign) << ", old " << b.index << "/" << int(b.sign));
}

Tally check(const GridSpec& g) {
  const tern_28cd938::GridSpec o = to_old(g);
  std::mt19937_64 rng(42);
  Tally t;
  auto random_state = [&](float* x) {
    for (uint32_t d = 0; d < g.dims; ++d) {
      const tern::Axis& a = g.axis[d];
      x[d] = static_cast<float>(a.min + a.step * (std::uniform_int_distribution<uint32_t>(0, a.count - 1)(rng) +
                                                  std::uniform_real_distribution<double>(-0.49, 0.49)(rng)));
    }
  };
  for (uint32_t d = 0; d < g.dims; ++d) {  // rounding edges
    const tern::Axis& a = g.axis[d];
    const bool angle = a.kind != AxisKind::bounded;
    for (int j = -2; j <= static_cast<int>(a.count) + 1; ++j)
      for (int half = 0; half < 2; ++half)
        for (int turn = angle ? -2 : 0; turn <= (angle ? 2 : 0); ++turn)
          for (int neg = 0; neg < 2; ++neg) {
            const double exact = (a.min + a.step * (j + 0.5 * half) + turn * 6.283185307179586) * (neg ? -1 : 1);
            float v = static_cast<float>(exact);
            for (int k = 0; k < 64; ++k) v = std::nextafter(v, -INFINITY);
            for (int k = 0; k < 129; ++k, v = std::nextafter(v, INFINITY)) {
              float x[4] = {0, 0, 0, 0};
              random_state(x);
              if (k & 1) for (uint32_t e = 0; e < g.dims; ++e) x[e] = -x[e];
              x[d] = v;
              compare(g, o, x, &t);
            }
          }
  }
  const uint32_t nodes = tern::grid_size(g);
  if (nodes <= 2000000u)
    for (uint32_t n = 0; n < nodes; ++n) {  // every node, both halves
      uint32_t idx[4] = {0, 0, 0, 0}, m = n;
      for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) idx[d] = m % g.axis[d].count, m /= g.axis[d].count;
      float x[4] = {0, 0, 0, 0}, y[4] = {0, 0, 0, 0};
      for (uint32_t d = 0; d < g.dims; ++d) x[d] = g.axis[d].min + g.axis[d].step * static_cast<float>(idx[d]), y[d] = -x[d];
      compare(g, o, x, &t);
      compare(g, o, y, &t);
    }
  for (int i = 0; i < 1000000; ++i) {  // random states
    float x[4] = {0, 0, 0, 0};
    for (uint32_t d = 0; d < g.dims; ++d) {
      const tern::Axis& a = g.axis[d];
      const bool b = a.kind == AxisKind::bounded;
      x[d] = static_cast<float>(std::uniform_real_distribution<double>(b ? a.min - a.step : -12.566,
                                                                       b ? a.min + a.step * a.count : 12.566)(rng));
    }
    compare(g, o, x, &t);
  }
  const float special[] = {NAN, INFINITY, -INFINITY, 1e38f, -1e38f, 1e5f, -1e5f, 1.00001e5f, 0.0f, -0.0f,
                           tern::kPi, -tern::kPi, tern::kTwoPi, -tern::kTwoPi, 99999.99f, -99999.99f};
  for (uint32_t d = 0; d < g.dims; ++d)
    for (float v : special)
      for (int rep = 0; rep < 16; ++rep) {
        float x[4];
        random_state(x);
        x[d] = v;
        compare(g, o, x, &t);
      }
  return t;
}

}  // namespace

TEST_CASE("the new nearest-node math differs from 28cd938's only at float rounding of cell edges, and at seams") {
  const GridSpec grids[] = {
      {2u, {{deg(5), deg(10), 18u, AxisKind::mirror}, {deg(-355), deg(10), 72u, AxisKind::bounded}}},  // pendulum
      {4u, {{deg(5), deg(10), 18u, AxisKind::mirror}, {deg(5), deg(10), 36u, AxisKind::periodic},
            {deg(-715), deg(10), 144u, AxisKind::bounded}, {deg(-1615), deg(10), 324u, AxisKind::bounded}}},  // acrobot
      {4u, {{deg(10), deg(20), 9u, AxisKind::mirror}, {deg(10), deg(20), 18u, AxisKind::periodic},
            {deg(-710), deg(20), 72u, AxisKind::bounded}, {deg(-1610), deg(20), 162u, AxisKind::bounded}}},  // acrobot-small
      {4u, {{-2.4f, 0.3f, 17u, AxisKind::bounded}, {deg(3.75), deg(7.5), 24u, AxisKind::mirror},
            {-3.5f, 0.25f, 29u, AxisKind::bounded}, {deg(-450), deg(25), 37u, AxisKind::bounded}}},  // cartpole
      {4u, {{deg(0), deg(360), 1u, AxisKind::periodic}, {deg(2.5), deg(5), 36u, AxisKind::mirror},
            {deg(-1200), deg(50), 49u, AxisKind::bounded}, {deg(-1300), deg(25), 105u, AxisKind::bounded}}},  // furuta
      {3u, {{0.0f, 30 * kDg, 7u, AxisKind::mirror}, {-157.5f * kDg, 45 * kDg, 8u, AxisKind::periodic},
            {-3.0f, 1.0f, 7u, AxisKind::bounded}}},  // mirror nodes on 0 and pi
      {2u, {{0.0f, 20 * kDg, 18u, AxisKind::periodic}, {-4.0f, 0.5f, 17u, AxisKind::bounded}}},  // full circle
      {1u, {{-25.0f, 0.25f, 201u, AxisKind::bounded}}},
  };
  long seam = 0;
  for (const GridSpec& g : grids) {
    const Tally t = check(g);
    MESSAGE(t.compared << " states: " << t.seam << " seam, " << t.status_only << " status only, " << t.near_edge
                       << " within " << t.worst << " of a cell edge, " << t.other << " elsewhere");
    CHECK(t.other == 0);
    CHECK(t.near_edge < t.compared / 100);  // rare: float rounding at edges only
    seam += t.seam;
  }
  CHECK(seam > 0);  // the seam grid exercises the reflected seam nodes
}
