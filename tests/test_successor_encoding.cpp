// encode_successors (the transitions' encoding of a batch's end states, as loops over the
// lanes) gives encode_successor's bits for every lane: the same corner index and 16-bit
// fractions, and kSuccOut where the state is not finite or an angle is too large to wrap.
// On every preset's grid (mirror, periodic and bounded axes, 1 to 4 of them), at random
// states inside and around the grid and at the values where fold() and locate() branch.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

bool same(const Successor& a, const Successor& b) {
  return a.base == b.base && std::memcmp(a.frac, b.frac, sizeof a.frac) == 0;
}

// Values where the encoding branches along axis a: its ends and cell edges, a little
// inside and outside them, pi and 2 pi (the fold), and what is not a coordinate at all.
std::vector<float> edge_values(const Axis& a) {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> v = {0.0f, -0.0f, kPi, -kPi, kTwoPi, -kTwoPi, 2 * kTwoPi, kMaxAngle, -kMaxAngle,
                          std::nextafter(kMaxAngle, inf), inf, -inf, std::numeric_limits<float>::quiet_NaN(),
                          3.0e38f, -3.0e38f, std::nextafter(kPi, 0.0f), std::nextafter(kPi, 4.0f)};
  for (uint32_t i = 0; i <= a.count + 1; ++i) {
    const float x = a.min + a.step * (static_cast<float>(i) - 1.0f);
    v.insert(v.end(), {x, std::nextafter(x, -inf), std::nextafter(x, inf), x + 0.5f * a.step, -x});
  }
  return v;
}

// Encodes `batches` batches both ways and counts the lanes compared inside the grid.
int check_grid(const GridSpec& g, uint32_t seed, int batches) {
  const ExtendedLayout e = extended_layout(g);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  std::uniform_int_distribution<int> kind(0, 9);
  std::vector<std::vector<float>> edges;
  for (uint32_t d = 0; d < g.dims; ++d) edges.push_back(edge_values(g.axis[d]));
  int encoded = 0;
  for (int b = 0; b < batches; ++b) {
    Batch batch{};
    for (uint32_t d = 0; d < g.dims; ++d) {
      const Axis& a = g.axis[d];
      const float span = a.step * static_cast<float>(a.count);
      for (int l = 0; l < kLanes; ++l) {
        const int k = kind(rng);
        float x;
        if (k < 6) x = a.min + span * unit(rng);  // on the grid
        else if (k < 8) x = a.min + span * (3.0f * unit(rng) - 1.0f);  // around it (angles: several turns)
        else x = edges[d][std::uniform_int_distribution<size_t>(0, edges[d].size() - 1)(rng)];
        batch.x[d][l] = x;
      }
    }
    Successor lanes[kLanes];
    encode_successors(g, e, batch, lanes);
    for (int l = 0; l < kLanes; ++l) {
      float x[kMaxAxes] = {0, 0, 0, 0};
      for (uint32_t d = 0; d < g.dims; ++d) x[d] = batch.x[d][l];
      const Successor one = encode_successor(g, e, x);
      if (!same(one, lanes[l])) {
        std::string state;
        for (uint32_t d = 0; d < g.dims; ++d) state += std::to_string(x[d]) + " ";
        FAIL_CHECK("lane " << l << " at (" << state << "): base " << lanes[l].base << " against " << one.base);
      }
      encoded += one.base != kSuccOut ? 1 : 0;
    }
  }
  return encoded;
}

}  // namespace

TEST_CASE("the lanes' successor encoding gives encode_successor's bits on every preset's grid") {
  for (const std::string& name : preset_names()) {
    CAPTURE(name);
    const GridSpec g = grid_of(preset(name));
    const int encoded = check_grid(g, 20261225, 4000);
    CHECK(encoded > 4000 * kLanes / 2);  // most states land on the grid, so their bits are compared
    check_grid(g, 7, 500);
  }
}

TEST_CASE("the lanes' successor encoding of a one-node axis and of a 1-D grid") {
  GridSpec g{};
  g.dims = 2;
  g.axis[0] = Axis{0.0f, kTwoPi / 12.0f, 12, AxisKind::periodic};
  g.axis[1] = Axis{0.0f, 1.0f, 1, AxisKind::bounded};
  check_grid(g, 3, 500);
  g.dims = 1;
  g.axis[0] = Axis{-2.0f, 0.25f, 17, AxisKind::bounded};
  CHECK(check_grid(g, 4, 500) > 500 * kLanes / 2);
}
