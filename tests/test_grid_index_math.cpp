// The runtime's index math: wrap, mirror fold, nearest node, cells, corners.
#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "tern/grid.hpp"

using namespace tern;

namespace {
constexpr float kDeg = kPi / 180.0f;
// The seed report's acrobot grid (Table 2).
GridSpec acrobot_grid() {
  GridSpec g{};
  g.dims = 4;
  g.axis[0] = Axis{5 * kDeg, 10 * kDeg, 18, AxisKind::mirror};
  g.axis[1] = Axis{5 * kDeg, 10 * kDeg, 36, AxisKind::periodic};
  g.axis[2] = Axis{-715 * kDeg, 10 * kDeg, 144, AxisKind::bounded};
  g.axis[3] = Axis{-1615 * kDeg, 10 * kDeg, 324, AxisKind::bounded};
  return g;
}
}  // namespace

TEST_CASE("grid sizes and strides follow the last-axis-fastest layout") {
  const GridSpec g = acrobot_grid();
  CHECK(grid_size(g) == 30233088u);
  CHECK(grid_stride(g, 3) == 1u);
  CHECK(grid_stride(g, 2) == 324u);
  CHECK(grid_stride(g, 0) == 36u * 144u * 324u);
  CHECK(mirror_axis(g) == 0);
}

TEST_CASE("angles of many turns wrap to [0, 2pi)") {
  CHECK(wrap_two_pi(0.1f + 1000.0f * kTwoPi) == doctest::Approx(0.1f).epsilon(1e-3));
  CHECK(wrap_two_pi(-0.1f) == doctest::Approx(kTwoPi - 0.1f));
  CHECK(wrap_two_pi(-1e-9f) < kTwoPi);
  CHECK(wrap_two_pi(kTwoPi) == doctest::Approx(0.0f));
}

TEST_CASE("fold reflects the lower half and negates everything else") {
  const GridSpec g = acrobot_grid();
  const float x[4] = {1.5f * kPi, 0.5f, 2.0f, -3.0f};
  const Folded f = fold(g, x);
  CHECK(f.status == Status::ok);
  CHECK(f.sign == -1);
  CHECK(f.x[0] == doctest::Approx(0.5f * kPi));
  CHECK(f.x[1] == doctest::Approx(kTwoPi - 0.5f));
  CHECK(f.x[2] == doctest::Approx(-2.0f));
  CHECK(f.x[3] == doctest::Approx(3.0f));
  const float y[4] = {0.25f * kPi, 0.5f, 2.0f, -3.0f};
  CHECK(fold(g, y).sign == 1);
}

TEST_CASE("non-finite and huge inputs are invalid, never undefined") {
  const GridSpec g = acrobot_grid();
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const float bad[][4] = {{nan, 0, 0, 0}, {0, inf, 0, 0}, {0, 0, -inf, 0}, {0, 0, 0, nan}, {1e30f, 0, 0, 0},
                          {0, -1e6f, 0, 0}};
  for (const auto& s : bad) {
    CHECK(fold(g, s).status == Status::invalid);
    CHECK(nearest_node(g, s).status == Status::invalid);
  }
  const float fast[4] = {1.0f, 1.0f, 1e30f, -1e30f};
  const NodeRef r = nearest_node(g, fast);
  CHECK(r.status == Status::clamped);
  CHECK(r.index < grid_size(g));
}

TEST_CASE("nearest node is exact at nodes and rounds at half cells") {
  const GridSpec g = acrobot_grid();
  for (uint32_t i = 0; i < 18; ++i)
    for (uint32_t j = 0; j < 36; j += 7) {
      const float x[4] = {(5.0f + 10.0f * i) * kDeg, (5.0f + 10.0f * j) * kDeg, 0.0f, 0.0f};
      const NodeRef r = nearest_node(g, x);
      // velocities 0 are half-way between nodes 71 and 72 (-5 and +5 deg/s)
      const uint32_t k = r.index % 324, l = (r.index / 324) % 144;
      CHECK(r.index / (36 * 144 * 324) == i);
      CHECK((r.index / (144 * 324)) % 36 == j);
      CHECK((k == 161 || k == 162));
      CHECK((l == 71 || l == 72));
      CHECK(r.sign == 1);
    }
  // across the wrap: 361 deg is nearest to node 0 (5 deg), -1 deg to node 35 (355 deg)
  const float w[4] = {1.0f, 361.0f * kDeg, 0.0f, 0.0f};
  CHECK((nearest_node(g, w).index / (144 * 324)) % 36 == 0);
  const float w2[4] = {1.0f, -1.0f * kDeg, 0.0f, 0.0f};
  CHECK((nearest_node(g, w2).index / (144 * 324)) % 36 == 35);
  // theta1 just above 0 is nearest to node 0 (5 deg), in the stored half
  const float z[4] = {0.5f * kDeg, 1.0f, 0.0f, 0.0f};
  CHECK(nearest_node(g, z).index / (36 * 144 * 324) == 0);
}

TEST_CASE("locate gives cells and fractions, with virtual mirror nodes at the seams") {
  const GridSpec g = acrobot_grid();
  bool out = false;
  AxisCell c = locate(g.axis[0], 2.0f * kDeg, &out);  // between virtual -1 (-5 deg) and 0 (5 deg)
  CHECK(c.cell == -1);
  CHECK(c.frac == doctest::Approx(0.7f));
  c = locate(g.axis[0], 179.0f * kDeg, &out);  // between 17 (175) and virtual 18 (185)
  CHECK(c.cell == 17);
  CHECK(c.frac == doctest::Approx(0.4f).epsilon(1e-3));
  c = locate(g.axis[1], 358.0f * kDeg, &out);  // between 35 (355) and 0 (365)
  CHECK(c.cell == 35);
  CHECK(c.frac == doctest::Approx(0.3f).epsilon(1e-3));
  CHECK_FALSE(out);
  c = locate(g.axis[2], 715.0f * kDeg, &out);  // the top node itself is inside
  CHECK_FALSE(out);
  CHECK(c.cell == 142);
  CHECK(c.frac == doctest::Approx(1.0f));
  locate(g.axis[2], 716.0f * kDeg, &out);
  CHECK(out);
}

TEST_CASE("virtual mirror corners resolve to the reflected real node") {
  const GridSpec g = acrobot_grid();
  // (-5 deg, 15 deg, v1 index 10, v2 index 20) reflects to (5 deg, 345 deg, 133, 303)
  const int32_t idx[4] = {-1, 1, 10, 20};
  const NodeRef r = corner_node(g, idx);
  CHECK(r.sign == -1);
  CHECK(r.index == ((0u * 36 + 34) * 144 + 133) * 324 + 303);
  // (185 deg, periodic corner 36 == 0) reflects to (175 deg, 355 deg)
  const int32_t top[4] = {18, 36, 0, 0};
  const NodeRef t = corner_node(g, top);
  CHECK(t.sign == -1);
  CHECK(t.index == ((17u * 36 + 35) * 144 + 143) * 324 + 323);
  // an ordinary corner is itself, with the periodic wrap
  const int32_t plain[4] = {3, 36, 5, 6};
  CHECK(corner_node(g, plain).index == ((3u * 36 + 0) * 144 + 5) * 324 + 6);
  CHECK(corner_node(g, plain).sign == 1);
}
