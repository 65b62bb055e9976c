// The runtime's lookup() against the generator's policy.
//
// Solves the pendulum preset (18 x 72) and a coarse 4-D grid (the pendulum-4d preset
// at 30 deg / 60 deg/s steps: 6 x 12 x 12 x 12), encodes the policy in memory exactly
// as `tern compile` does, and checks:
//   - every node of both halves: lookup(x) == policy(x), lookup(Mx) == -policy(x) with
//     M x = -x (angles mod 2 pi), in both lookup modes;
//   - seeded random states (seed printed; TERN_TEST_SEED=N reruns one) against
//     straightforward references over the full grid with the mirrored nodes spelled
//     out: brute-force nearest node by distance, and a multilinear vote;
//   - both sides of every cell boundary along every axis, which includes the
//     periodic wrap (theta2 near 360 deg), the mirror seams (theta near 0 and 180 deg)
//     and the velocity edges;
//   - angles of many turns, out-of-grid velocities, NaN/Inf, bad views, the reserved code.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/policy.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

constexpr double kTau = 6.283185307179586476925;

struct Solved {
  ProblemSpec spec;
  GridSpec grid{};
  std::vector<int8_t> policy;
  std::vector<uint8_t> table;
  PolicyView view() const {
    return PolicyView{&grid, static_cast<float>(spec.torque), Encoding::packed2, table.data(),
                      static_cast<uint32_t>(table.size())};
  }
};

Solved solve_spec(const ProblemSpec& s) {
  Solved out;
  out.spec = s;
  out.grid = grid_of(s);
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  out.policy = r.policy;
  out.table = encode_packed2(r.policy);
  REQUIRE(check_view(out.view()) == Status::ok);
  return out;
}

const Solved& pendulum() {
  static const Solved s = solve_spec(preset("pendulum"));
  return s;
}

ProblemSpec coarse_4d_spec() {
  ProblemSpec s = preset("pendulum-4d");
  s.name = "pendulum-4d-coarse";
  REQUIRE(s.axes.size() == 4);
  s.axes[0].min = 15, s.axes[0].max = 165, s.axes[0].step = 30;  // mirror: 6 nodes
  s.axes[1].min = 15, s.axes[1].max = 345, s.axes[1].step = 30;  // periodic: 12 nodes
  for (int d = 2; d < 4; ++d) s.axes[d].min = -330, s.axes[d].max = 330, s.axes[d].step = 60;  // 12 nodes
  validate(s);
  return s;
}

const Solved& coarse_4d() {
  static const Solved s = solve_spec(coarse_4d_spec());
  return s;
}

uint64_t test_seed() {
  if (const char* e = std::getenv("TERN_TEST_SEED")) return std::strtoull(e, nullptr, 10);
  return std::random_device{}();
}

// The full grid, mirrored half included, as plain multi-indices: along the mirror
// axis k in [0, 2n) is the node at min + k*step on the full circle (k >= n being the
// reflection of a stored node); periodic axes wrap; bounded axes do not.
struct FullGrid {
  const Solved& s;
  const GridSpec& g;
  int m;
  explicit FullGrid(const Solved& solved) : s(solved), g(solved.grid), m(mirror_axis(solved.grid)) {}

  uint32_t dims() const { return g.dims; }
  bool angle(uint32_t d) const { return g.axis[d].kind != AxisKind::bounded; }
  int64_t count(uint32_t d) const {
    return static_cast<int64_t>(g.axis[d].count) * (static_cast<int>(d) == m ? 2 : 1);
  }
  double coord(uint32_t d, int64_t k) const {
    return static_cast<double>(g.axis[d].min) + static_cast<double>(k) * static_cast<double>(g.axis[d].step);
  }
  double lo(uint32_t d) const { return coord(d, 0); }
  double hi(uint32_t d) const { return coord(d, g.axis[d].count - 1); }

  // The stored node and sign of a full multi-index (in range).
  void resolve(const int64_t* k, uint32_t* node, int* sign) const {
    const bool mirrored = m >= 0 && k[m] >= static_cast<int64_t>(g.axis[m].count);
    uint32_t index = 0;
    for (uint32_t d = 0; d < g.dims; ++d) {
      const int64_t n = g.axis[d].count;
      const int64_t j = !mirrored ? k[d] : (static_cast<int>(d) == m ? 2 * n - 1 - k[d] : n - 1 - k[d]);
      index = index * static_cast<uint32_t>(n) + static_cast<uint32_t>(j);
    }
    *node = index;
    *sign = mirrored ? -1 : 1;
  }
  int action(const int64_t* k) const {
    uint32_t node = 0;
    int sign = 1;
    resolve(k, &node, &sign);
    return sign * s.policy[node];
  }
  // Brings an index into range: wraps angles (the mirror axis over the full circle),
  // clamps bounded axes.
  int64_t normalize(uint32_t d, int64_t k) const {
    const int64_t n = count(d);
    if (angle(d)) return ((k % n) + n) % n;
    return k < 0 ? 0 : (k >= n ? n - 1 : k);
  }
  // The state as the reference sees it: angles in [0, 2 pi), velocities clamped.
  double prepare(uint32_t d, double x, bool* clamped) const {
    if (angle(d)) {
      const double r = std::fmod(x, kTau);
      return r < 0 ? r + kTau : r;
    }
    if (x < lo(d)) { *clamped = true; return lo(d); }
    if (x > hi(d)) { *clamped = true; return hi(d); }
    return x;
  }
};

// Reference nearest node: brute-force distance (in node units) over every node of
// the full grid. Returns the action; *margin is the squared-distance gap to the runner-up.
int reference_nearest(const FullGrid& f, const double* x, double* margin, bool* clamped) {
  double p[kMaxAxes] = {0, 0, 0, 0};
  for (uint32_t d = 0; d < f.dims(); ++d) p[d] = f.prepare(d, x[d], clamped);
  int64_t total = 1;
  for (uint32_t d = 0; d < f.dims(); ++d) total *= f.count(d);
  double best = std::numeric_limits<double>::infinity(), second = best;
  int best_action = 0;
  int64_t k[kMaxAxes] = {0, 0, 0, 0};
  for (int64_t flat = 0; flat < total; ++flat) {
    int64_t rest = flat;
    double dist = 0;
    for (int d = static_cast<int>(f.dims()) - 1; d >= 0; --d) {
      const uint32_t u = static_cast<uint32_t>(d);
      k[d] = rest % f.count(u);
      rest /= f.count(u);
      double delta = std::fabs(p[d] - f.coord(u, k[d]));
      if (f.angle(u)) delta = std::min(delta, kTau - delta);
      delta /= static_cast<double>(f.g.axis[d].step);
      dist += delta * delta;
    }
    if (dist < best) {
      second = best;
      best = dist;
      best_action = f.action(k);
    } else if (dist < second) {
      second = dist;
    }
  }
  *margin = second - best;
  return best_action;
}

// Reference vote: the 2^D corners of the full-grid cell, multilinear weights in double.
int reference_vote(const FullGrid& f, const double* x, double* margin, bool* clamped) {
  int64_t cell[kMaxAxes] = {0, 0, 0, 0};
  double frac[kMaxAxes] = {0, 0, 0, 0};
  for (uint32_t d = 0; d < f.dims(); ++d) {
    const double p = f.prepare(d, x[d], clamped);
    double t = (p - f.lo(d)) / static_cast<double>(f.g.axis[d].step);
    int64_t c = static_cast<int64_t>(std::floor(t));
    if (!f.angle(d) && c > f.count(d) - 2) c = f.count(d) - 2;
    cell[d] = c;
    frac[d] = t - static_cast<double>(c);
  }
  double w[3] = {0, 0, 0};
  for (uint32_t corner = 0; corner < (1u << f.dims()); ++corner) {
    int64_t k[kMaxAxes] = {0, 0, 0, 0};
    double weight = 1;
    for (uint32_t d = 0; d < f.dims(); ++d) {
      const uint32_t up = (corner >> d) & 1u;
      k[d] = f.normalize(d, cell[d] + up);
      weight *= up ? frac[d] : 1 - frac[d];
    }
    w[f.action(k) + 1] += weight;
  }
  const double top = std::max(w[0], std::max(w[1], w[2]));
  double runner = -1;
  for (double v : w)
    if (v != top) runner = std::max(runner, v);
  int ties = 0;
  for (double v : w) ties += v == top;
  *margin = ties > 1 ? 0 : top - runner;
  if (ties > 1 || w[1] == top) return 0;
  return w[0] == top ? -1 : 1;
}

// Collects mismatches and reports the first few.
struct Tally {
  int checked = 0, failed = 0;
  std::ostringstream first;
  void fail(const std::string& what) {
    if (failed++ < 8) first << what << "\n";
  }
};

std::string describe(const float* x, uint32_t dims) {
  std::ostringstream o;
  o.precision(9);
  o << "(";
  for (uint32_t d = 0; d < dims; ++d) o << (d ? ", " : "") << x[d];
  o << ")";
  return o.str();
}

void node_and_mirror(const Solved& s, Tally& t) {
  const PolicyView v = s.view();
  const uint32_t n = grid_size(s.grid), dims = s.grid.dims;
  for (uint32_t i = 0; i < n; ++i) {
    float x[kMaxAxes] = {0, 0, 0, 0}, neg[kMaxAxes] = {0, 0, 0, 0}, comp[kMaxAxes] = {0, 0, 0, 0};
    node_state(s.grid, i, x);
    for (uint32_t d = 0; d < dims; ++d) {
      neg[d] = -x[d];  // M x as raw negation: lookup wraps the angle
      comp[d] = s.grid.axis[d].kind == AxisKind::bounded ? -x[d] : kTwoPi - x[d];  // M x with angles in [0, 2 pi)
    }
    const int want = s.policy[i];
    for (LookupMode mode : {LookupMode::nearest, LookupMode::vote}) {
      const char* mname = mode == LookupMode::nearest ? "nearest" : "vote";
      const Action a = lookup(v, x, mode), b = lookup(v, neg, mode), c = lookup(v, comp, mode);
      t.checked += 3;
      if (a.sign != want || a.status != Status::ok)
        t.fail(std::string(mname) + " node " + std::to_string(i) + " " + describe(x, dims) + ": got " +
               std::to_string(a.sign) + ", policy " + std::to_string(want));
      if (b.sign != -want || b.status != Status::ok)
        t.fail(std::string(mname) + " mirror of node " + std::to_string(i) + " " + describe(neg, dims) + ": got " +
               std::to_string(b.sign) + ", want " + std::to_string(-want));
      if (c.sign != -want || c.status != Status::ok)
        t.fail(std::string(mname) + " mirror of node " + std::to_string(i) + " " + describe(comp, dims) + ": got " +
               std::to_string(c.sign) + ", want " + std::to_string(-want));
      if (a.torque != static_cast<float>(a.sign) * v.torque || std::signbit(a.torque) != (a.sign < 0))
        t.fail("torque of node " + std::to_string(i) + " is not sign * torque");
    }
  }
}

void random_states(const Solved& s, int samples, Tally& nearest, Tally& vote, int* skipped) {
  const FullGrid f(s);
  const PolicyView v = s.view();
  const uint64_t seed = test_seed();
  MESSAGE(s.spec.name << ": " << samples << " random states, seed " << seed << " (rerun with TERN_TEST_SEED="
                      << seed << ")");
  std::mt19937_64 rng(seed);
  for (int i = 0; i < samples; ++i) {
    float x[kMaxAxes] = {0, 0, 0, 0};
    double xd[kMaxAxes] = {0, 0, 0, 0};
    bool near_edge = false;
    for (uint32_t d = 0; d < f.dims(); ++d) {
      const double step = s.grid.axis[d].step;
      std::uniform_real_distribution<double> u =
          f.angle(d) ? std::uniform_real_distribution<double>(-2 * kTau, 2 * kTau)
                     : std::uniform_real_distribution<double>(f.lo(d) - 3 * step, f.hi(d) + 3 * step);
      x[d] = static_cast<float>(u(rng));
      xd[d] = x[d];
      if (!f.angle(d) && (std::fabs(std::fabs(xd[d]) - f.hi(d)) < 1e-4 * step)) near_edge = true;
    }
    for (int mode = 0; mode < 2; ++mode) {
      double margin = 0;
      bool clamped = false;
      const int want = mode == 0 ? reference_nearest(f, xd, &margin, &clamped) : reference_vote(f, xd, &margin, &clamped);
      if (margin < 1e-3) {  // within float rounding of a tie: either answer is right
        ++*skipped;
        continue;
      }
      const Action a = lookup(v, x, mode == 0 ? LookupMode::nearest : LookupMode::vote);
      Tally& t = mode == 0 ? nearest : vote;
      ++t.checked;
      const Status want_status = clamped ? Status::clamped : Status::ok;
      if (a.sign != want || (!near_edge && a.status != want_status))
        t.fail(std::string(mode == 0 ? "nearest" : "vote") + " " + describe(x, f.dims()) + ": got " +
               std::to_string(a.sign) + " status " + std::to_string(static_cast<int>(a.status)) + ", reference " +
               std::to_string(want) + " status " + std::to_string(static_cast<int>(want_status)));
    }
  }
}

// Both sides of every cell boundary along every axis, from every node (pendulum) or
// a seeded sample of nodes (4-D): offsets of +-(0.5 -+ eps) steps.
void cell_boundaries(const Solved& s, uint32_t stride, Tally& t) {
  const FullGrid f(s);
  const PolicyView v = s.view();
  const uint32_t n = grid_size(s.grid), dims = s.grid.dims;
  const double offsets[] = {0.49, -0.49, 0.51, -0.51, 0.99, -0.99};
  for (uint32_t i = 0; i < n; i += stride) {
    float x[kMaxAxes] = {0, 0, 0, 0};
    node_state(s.grid, i, x);
    int64_t k[kMaxAxes] = {0, 0, 0, 0};
    uint32_t rest = i;
    for (int d = static_cast<int>(dims) - 1; d >= 0; --d) {
      k[d] = rest % s.grid.axis[d].count;
      rest /= s.grid.axis[d].count;
    }
    for (uint32_t d = 0; d < dims; ++d)
      for (double off : offsets) {
        float y[kMaxAxes] = {x[0], x[1], x[2], x[3]};
        const double shifted = static_cast<double>(x[d]) + off * static_cast<double>(s.grid.axis[d].step);
        y[d] = static_cast<float>(shifted);
        int64_t kk[kMaxAxes] = {k[0], k[1], k[2], k[3]};
        kk[d] = f.normalize(d, k[d] + static_cast<int64_t>(std::lround(off)));
        const int want = f.action(kk);
        const bool clamped = !f.angle(d) && (shifted < f.lo(d) || shifted > f.hi(d));
        // A velocity on the edge node of a state in the mirrored half is reflected to
        // -v, which float rounding may put a hair outside the grid: either status is right.
        bool on_edge = false;
        for (uint32_t e = 0; e < dims; ++e)
          if (!f.angle(e) && std::fabs(std::fabs(static_cast<double>(y[e])) - f.hi(e)) < 1e-4 * s.grid.axis[e].step)
            on_edge = true;
        const Action a = lookup(v, y);
        ++t.checked;
        const bool status_ok = a.status == (clamped ? Status::clamped : Status::ok) ||
                               (on_edge && !clamped && a.status == Status::clamped);
        if (a.sign != want || !status_ok)
          t.fail("node " + std::to_string(i) + " axis " + std::to_string(d) + " offset " + std::to_string(off) +
                 " steps " + describe(y, dims) + ": got " + std::to_string(a.sign) + " status " +
                 std::to_string(static_cast<int>(a.status)) + ", want " + std::to_string(want));
      }
  }
}

}  // namespace

TEST_CASE("pendulum: lookup equals the generator's policy at every node of both halves, in both modes") {
  const Solved& s = pendulum();
  REQUIRE(grid_size(s.grid) == 1296u);
  Tally t;
  node_and_mirror(s, t);
  CHECK(t.checked == 1296 * 2 * 3);
  CHECK_MESSAGE(t.failed == 0, t.failed << " of " << t.checked << " lookups disagree; first:\n" << t.first.str());
}

TEST_CASE("4-D coarse grid: lookup equals the generator's policy at every node of both halves") {
  const Solved& s = coarse_4d();
  REQUIRE(grid_size(s.grid) == 6u * 12u * 12u * 12u);
  Tally t;
  node_and_mirror(s, t);
  CHECK_MESSAGE(t.failed == 0, t.failed << " of " << t.checked << " lookups disagree; first:\n" << t.first.str());
}

TEST_CASE("random states agree with brute-force references over the full (mirrored-out) grid") {
  for (const Solved* s : {&pendulum(), &coarse_4d()}) {
    CAPTURE(s->spec.name);
    Tally nearest, vote;
    int skipped = 0;
    const int samples = s->grid.dims == 2 ? 20000 : 2000;
    random_states(*s, samples, nearest, vote, &skipped);
    MESSAGE(s->spec.name << ": nearest " << nearest.checked << " checked, vote " << vote.checked << " checked, "
                         << skipped << " skipped as within rounding of a tie");
    CHECK(skipped < samples / 50);
    CHECK_MESSAGE(nearest.failed == 0, nearest.failed << " nearest lookups disagree; first:\n" << nearest.first.str());
    CHECK_MESSAGE(vote.failed == 0, vote.failed << " vote lookups disagree; first:\n" << vote.first.str());
  }
}

TEST_CASE("cell boundaries, the periodic wrap and the mirror seams") {
  SUBCASE("pendulum, from every node") {
    Tally t;
    cell_boundaries(pendulum(), 1, t);
    CHECK_MESSAGE(t.failed == 0, t.failed << " of " << t.checked << " disagree; first:\n" << t.first.str());
  }
  SUBCASE("4-D, from every 7th node") {
    Tally t;
    cell_boundaries(coarse_4d(), 7, t);
    CHECK_MESSAGE(t.failed == 0, t.failed << " of " << t.checked << " disagree; first:\n" << t.first.str());
  }
  SUBCASE("named cases on the 4-D grid") {
    const Solved& s = coarse_4d();
    const PolicyView v = s.view();
    const FullGrid f(s);
    constexpr float deg = kPi / 180.0f;
    const float v1 = 90 * deg, v2 = -150 * deg;  // velocity nodes 7 and 3
    // theta2 across 360 deg: 359 -> node 11 (345), 361 and 1 -> node 0 (15).
    const float below[4] = {45 * deg, 359 * deg, v1, v2}, above[4] = {45 * deg, 361 * deg, v1, v2},
                one[4] = {45 * deg, 1 * deg, v1, v2};
    const int64_t k_below[4] = {1, 11, 7, 3}, k_above[4] = {1, 0, 7, 3};
    CHECK(lookup(v, below).sign == f.action(k_below));
    CHECK(lookup(v, above).sign == f.action(k_above));
    CHECK(lookup(v, one).sign == f.action(k_above));
    // theta across 0: +1 deg is stored node 0 (15); -1 deg is its mirror image (full index 11).
    const float pos0[4] = {1 * deg, 100 * deg, v1, v2}, neg0[4] = {-1 * deg, 100 * deg, v1, v2};
    const int64_t k_pos0[4] = {0, 3, 7, 3}, k_neg0[4] = {11, 3, 7, 3};
    CHECK(lookup(v, pos0).sign == f.action(k_pos0));
    CHECK(lookup(v, neg0).sign == f.action(k_neg0));
    // theta across 180: 179 is stored node 5 (165); 181 is the mirror image of node 5 (full index 6).
    const float b180[4] = {179 * deg, 100 * deg, v1, v2}, a180[4] = {181 * deg, 100 * deg, v1, v2};
    const int64_t k_b180[4] = {5, 3, 7, 3}, k_a180[4] = {6, 3, 7, 3};
    CHECK(lookup(v, b180).sign == f.action(k_b180));
    CHECK(lookup(v, a180).sign == f.action(k_a180));
    // The image of (181, 100, v1, v2) is (179, 260, -v1, -v2): stored node (5, 8, 4, 8), negated.
    uint32_t node = 0;
    int sign = 0;
    f.resolve(k_a180, &node, &sign);
    CHECK(node == ((5u * 12 + 8) * 12 + 4) * 12 + 8);
    CHECK(sign == -1);
  }
}

TEST_CASE("angles of many turns wrap; huge angles, NaN and Inf give 0 with Status::invalid") {
  const Solved& s = coarse_4d();
  const PolicyView v = s.view();
  for (uint32_t i = 0; i < grid_size(s.grid); i += 5) {
    float x[4] = {0, 0, 0, 0};
    node_state(s.grid, i, x);
    for (int turns : {1, -1, 3, -10, 100}) {
      float y[4] = {x[0] + kTwoPi * static_cast<float>(turns), x[1] - kTwoPi * static_cast<float>(turns), x[2], x[3]};
      const Action a = lookup(v, y);
      CHECK(a.sign == s.policy[i]);
      CHECK(a.status == Status::ok);
    }
  }
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  const float bad[][4] = {{nan, 0, 0, 0}, {0, nan, 0, 0}, {0, 0, nan, 0}, {0, 0, 0, -nan}, {inf, 0, 0, 0},
                          {0, -inf, 0, 0}, {0, 0, inf, 0}, {0, 0, 0, -inf}, {2e5f, 0, 0, 0}, {0, -1e30f, 0, 0},
                          {std::numeric_limits<float>::max(), 0, 0, 0}};
  for (const auto& x : bad)
    for (LookupMode mode : {LookupMode::nearest, LookupMode::vote}) {
      const Action a = lookup(v, x, mode);
      CHECK(a.sign == 0);
      CHECK(a.torque == 0.0f);
      CHECK_FALSE(std::signbit(a.torque));
      CHECK(a.status == Status::invalid);
    }
  const float edge[4] = {1.0e5f, -1.0e5f, 0, 0};  // kMaxAngle itself still wraps
  CHECK(lookup(v, edge).status == Status::ok);
}

TEST_CASE("velocities beyond the grid are clamped to the edge node, with Status::clamped") {
  const Solved& s = pendulum();
  const PolicyView v = s.view();
  const FullGrid f(s);
  const float top = static_cast<float>(f.hi(1)), step = s.grid.axis[1].step;
  for (uint32_t i = 0; i < 18; ++i) {
    const float theta = s.grid.axis[0].min + s.grid.axis[0].step * static_cast<float>(i);
    for (float over : {0.6f * step, 5 * step, 1e3f, 1e30f, std::numeric_limits<float>::max()}) {
      const float hi[2] = {theta, top + over}, lo[2] = {theta, -top - over};
      const Action a = lookup(v, hi), b = lookup(v, lo);
      CHECK(a.sign == s.policy[i * 72 + 71]);
      CHECK(a.status == Status::clamped);
      CHECK(b.sign == s.policy[i * 72 + 0]);
      CHECK(b.status == Status::clamped);
      const Action c = lookup(v, hi, LookupMode::vote);
      CHECK(c.status == Status::clamped);
      CHECK(c.sign == s.policy[i * 72 + 71]);  // at a theta node: the edge node alone carries weight
    }
  }
}

TEST_CASE("vote: weighted majority of the corners, exact ties give 0") {
  // 1-D bounded grid, nodes 0, 1, 2 with actions +1, -1, 0.
  GridSpec g{};
  g.dims = 1;
  g.axis[0] = Axis{0.0f, 1.0f, 3u, AxisKind::bounded};
  const std::vector<uint8_t> table = encode_packed2({1, -1, 0});
  const PolicyView v{&g, 2.0f, Encoding::packed2, table.data(), static_cast<uint32_t>(table.size())};
  REQUIRE(check_view(v) == Status::ok);
  const auto vote = [&](float x) { return lookup(v, &x, LookupMode::vote); };
  CHECK(vote(0.25f).sign == 1);
  CHECK(vote(0.5f).sign == 0);  // +1 against -1
  CHECK(vote(0.75f).sign == -1);
  CHECK(vote(1.5f).sign == 0);   // -1 against 0
  CHECK(vote(1.25f).sign == -1);
  CHECK(vote(1.25f).torque == -2.0f);
  CHECK(vote(-3.0f).sign == 1);
  CHECK(vote(-3.0f).status == Status::clamped);
  const float mid = 0.5f;
  CHECK(lookup(v, &mid).sign == -1);  // nearest rounds half up
}

TEST_CASE("the reserved code decodes as 0 with Status::reserved_code") {
  GridSpec g{};
  g.dims = 1;
  g.axis[0] = Axis{0.0f, 1.0f, 4u, AxisKind::bounded};
  const uint8_t table[1] = {static_cast<uint8_t>(0x01u | 0x0cu | 0x80u)};  // +1, reserved, 0, -1
  const PolicyView v{&g, 1.0f, Encoding::packed2, table, 1u};
  REQUIRE(check_view(v) == Status::ok);
  const float x[4] = {0.0f, 1.0f, 2.0f, 3.0f};
  CHECK(lookup(v, &x[0]).sign == 1);
  CHECK(lookup(v, &x[1]).sign == 0);
  CHECK(lookup(v, &x[1]).status == Status::reserved_code);
  CHECK(lookup(v, &x[2]).status == Status::ok);
  CHECK(lookup(v, &x[3]).sign == -1);
  const float between = 1.5f;  // vote: the reserved corner carries weight
  CHECK(lookup(v, &between, LookupMode::vote).status == Status::reserved_code);
  const float outside = 9.0f;  // clamped onto node 3, which holds an ordinary code
  CHECK(lookup(v, &outside).sign == -1);
  CHECK(lookup(v, &outside).status == Status::clamped);
  const float outside_low = -9.0f;  // clamped onto node 0
  CHECK(lookup(v, &outside_low).sign == 1);
}

TEST_CASE("bad views: check_view says bad_table and lookup answers 0 with Status::invalid") {
  const Solved& s = pendulum();
  const PolicyView good = s.view();
  const float x[2] = {1.0f, 0.5f};
  std::vector<PolicyView> bad(9, good);
  bad[0].grid = nullptr;
  bad[1].table = nullptr;
  bad[2].table_bytes = good.table_bytes - 1;
  bad[3].encoding = static_cast<Encoding>(7);
  GridSpec zero_dims = s.grid, five_dims = s.grid, zero_count = s.grid, nan_step = s.grid, tiny_step = s.grid,
           asym = s.grid;
  zero_dims.dims = 0;
  five_dims.dims = 5;
  zero_count.axis[1].count = 0;
  nan_step.axis[1].step = std::numeric_limits<float>::quiet_NaN();
  tiny_step.axis[0].step = 1e-30f;
  asym.axis[1].min += 0.5f * asym.axis[1].step;  // breaks the mirror contract only
  bad[4].grid = &zero_dims;
  bad[5].grid = &five_dims;
  bad[6].grid = &zero_count;
  bad[7].grid = &nan_step;
  bad[8].grid = &tiny_step;
  for (size_t i = 0; i < bad.size(); ++i) {
    CAPTURE(i);
    CHECK(check_view(bad[i]) == Status::bad_table);
    for (LookupMode mode : {LookupMode::nearest, LookupMode::vote}) {
      const Action a = lookup(bad[i], x, mode);
      CHECK(a.sign == 0);
      CHECK(a.status == Status::invalid);
    }
  }
  PolicyView contract = good;
  contract.grid = &asym;
  CHECK(check_view(contract) == Status::bad_table);
  CHECK(lookup(contract, x).status != Status::invalid);  // still memory-safe: lookup answers
  CHECK(lookup(good, nullptr).status == Status::invalid);
  CHECK(lookup(good, x, static_cast<LookupMode>(9)).status == Status::invalid);
}
