// Plant models: energy conservation, mirror symmetry of the dynamics, and the
// accuracy of the vectorised hold integrator against a much finer integration.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <random>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/plant_model.hpp"
#include "tern/gen/rk_tableaux.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/plants/dynamics.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

void rk4_double(const Plant& p, double* x, double u, double dt, int steps) {
  const int n = static_cast<int>(p.dims());
  const double h = dt / steps;
  double k1[4], k2[4], k3[4], k4[4], y[4];
  for (int s = 0; s < steps; ++s) {
    p.deriv(x, u, k1);
    for (int d = 0; d < n; ++d) y[d] = x[d] + 0.5 * h * k1[d];
    p.deriv(y, u, k2);
    for (int d = 0; d < n; ++d) y[d] = x[d] + 0.5 * h * k2[d];
    p.deriv(y, u, k3);
    for (int d = 0; d < n; ++d) y[d] = x[d] + h * k3[d];
    p.deriv(y, u, k4);
    for (int d = 0; d < n; ++d) x[d] += h / 6.0 * (k1[d] + 2 * k2[d] + 2 * k3[d] + k4[d]);
  }
}

}  // namespace

TEST_CASE("energy is conserved with zero torque") {
  for (const char* name : {"pendulum", "acrobot"}) {
    const ProblemSpec spec = preset(name);
    const auto plant = make_plant(spec);
    double x[4] = {2.0, 1.0, 1.5, -2.0};
    if (plant->dims() == 2) x[1] = 1.5;
    const double e0 = plant->energy(x);
    rk4_double(*plant, x, 0.0, 5.0, 50000);
    CAPTURE(name);
    CHECK(plant->energy(x) == doctest::Approx(e0).epsilon(1e-7));
  }
}

TEST_CASE("dynamics are mirror symmetric: f(Mx, -u) = M f(x, u)") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ang(0, 2 * M_PI), vel(-20, 20);
  for (const char* name : {"pendulum", "pendulum-4d", "acrobot"}) {
    const auto plant = make_plant(preset(name));
    const int n = static_cast<int>(plant->dims());
    for (int t = 0; t < 200; ++t) {
      double x[4], mx[4], f[4], mf[4];
      for (int d = 0; d < n; ++d) x[d] = (d < n / 2) ? ang(rng) : vel(rng), mx[d] = -x[d];
      plant->deriv(x, 5.0, f);
      plant->deriv(mx, -5.0, mf);
      for (int d = 0; d < n; ++d) CHECK(mf[d] == doctest::Approx(-f[d]).epsilon(1e-12).scale(1.0));
    }
  }
}

namespace {

struct HoldAccuracy {
  int compared = 0;
  double mean = 0, p99 = 0, max = 0;
  double substeps = 0;  // per hold, as hold() reports them (rk4: those of its last integration)
  // With goals = true: lanes the hold ended in the goal, lanes whose 2000-step double RK4
  // met the goal after some step (stopping there), and lanes both did.
  int goal = 0, goal_ref = 0, goal_both = 0;
};

// Holds of 256 random batches of grid nodes (16 consecutive nodes each) under the
// three actions, against a 2000-step double RK4 of the same hold: the largest error
// over the coordinates, in cells (angles modulo 2 pi), over the lanes that stayed inside.
HoldAccuracy hold_accuracy(const ProblemSpec& spec, unsigned seed, bool goals = false) {
  const auto plant = make_plant(spec);
  const GridSpec g = grid_of(spec);
  const uint32_t n = grid_size(g);
  const int dims = static_cast<int>(plant->dims());
  const double u_max = spec.torque;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<uint32_t> pick(0, n - 1);
  std::vector<double> errors;
  HoldAccuracy r;
  uint64_t substeps = 0, holds = 0;
  for (int b = 0; b < 256; ++b) {
    Batch batch{};
    const uint32_t first = pick(rng) / kLanes * kLanes;
    for (int l = 0; l < kLanes; ++l) {
      float x[kMaxAxes];
      node_state(g, std::min(n - 1, first + static_cast<uint32_t>(l)), x);
      for (int d = 0; d < dims; ++d) batch.x[d][l] = x[d];
    }
    const Batch start = batch;
    for (float u : {static_cast<float>(-u_max), 0.0f, static_cast<float>(u_max)}) {
      Batch cur = start;
      HoldEnd end[kLanes];
      substeps += plant->hold(cur, kLanes, u, end), ++holds;
      for (int l = 0; l < kLanes; ++l) {
        if (goals) {
          double x[4];
          for (int d = 0; d < dims; ++d) x[d] = start.x[d][l];
          bool met = false;
          for (int s = 0; s < 2000 && !met; ++s) rk4_double(*plant, x, u, spec.dt / 2000, 1), met = plant->in_goal(x);
          r.goal += end[l] == HoldEnd::goal, r.goal_ref += met, r.goal_both += met && end[l] == HoldEnd::goal;
        }
        if (end[l] != HoldEnd::inside) continue;
        double x[4];
        for (int d = 0; d < dims; ++d) x[d] = start.x[d][l];
        rk4_double(*plant, x, u, spec.dt, 2000);
        double worst = 0;
        for (int d = 0; d < dims; ++d) {
          double e = std::fabs(x[d] - cur.x[d][l]);
          if (g.axis[d].kind != AxisKind::bounded) e = std::fabs(std::remainder(x[d] - cur.x[d][l], 2 * M_PI));
          worst = std::max(worst, e / g.axis[d].step);
        }
        errors.push_back(worst);
      }
    }
  }
  std::sort(errors.begin(), errors.end());
  r.compared = static_cast<int>(errors.size());
  for (double e : errors) r.mean += e;
  r.mean /= static_cast<double>(errors.size());
  r.p99 = errors[errors.size() * 99 / 100];
  r.max = errors.back();
  r.substeps = static_cast<double>(substeps) / static_cast<double>(holds);
  return r;
}

}  // namespace

TEST_CASE("the float hold integrator matches a 2000-step double RK4 to a small fraction of a cell") {
  const ProblemSpec spec = preset("acrobot");
  const unsigned seed = 20261213;
  const HoldAccuracy r = hold_accuracy(spec, seed);
  MESSAGE("seed " << seed << ": " << r.compared << " transitions; error in cells: mean " << r.mean << ", p99 "
                  << r.p99 << ", max " << r.max);
  CHECK(r.compared > 4000);
  CHECK(r.mean < 0.01);
  CHECK(r.p99 < 0.1);
}

// [dynamics] integrator = "rk8" at the sizes docs/SOLVER.md measured (max_substep_angle
// 0.6, substeps_min 1): on the same batches, well inside rk4's error at its defaults
// (mean 9.7e-5, p99 0.0015, max 0.0041 cells) with about half the evaluations. The
// same bounds refuse rk8 at four times the angle: they do measure the integration.
TEST_CASE("the rk8 hold integrator matches the 2000-step double RK4 at least as well as rk4") {
  ProblemSpec spec = preset("acrobot");
  spec.integrator = Integrator::rk8;
  spec.max_substep_angle = 0.6;
  spec.substeps_min = 1;
  const unsigned seed = 20261213;
  const HoldAccuracy r = hold_accuracy(spec, seed);
  MESSAGE("rk8, seed " << seed << ": " << r.compared << " transitions, " << r.substeps
                       << " sub-steps per hold; error in cells: mean " << r.mean << ", p99 " << r.p99 << ", max "
                       << r.max);
  CHECK(r.compared > 4000);
  CHECK(r.mean < 4e-5);
  CHECK(r.p99 < 5e-4);
  CHECK(r.max < 2e-3);
  // Derivative evaluations per hold, every one counted: 11 per sub-step, one more at the
  // hold's end for the goal tests of the last sub-step, and no hold integrated twice.
  CHECK(r.substeps * 11 + 1 < 60);

  spec.max_substep_angle = 2.4;
  const HoldAccuracy coarse = hold_accuracy(spec, seed);
  MESSAGE("rk8 at max_substep_angle 2.4: " << coarse.substeps << " sub-steps per hold; mean " << coarse.mean
                                           << ", p99 " << coarse.p99 << ", max " << coarse.max);
  CHECK_FALSE((coarse.mean < 4e-5 && coarse.p99 < 5e-4 && coarse.max < 2e-3));
}

// Accuracy survey behind docs/SOLVER.md's table, not run by default (about a minute):
// ./tests/test_plant_dynamics -tc="*survey*" --no-skip
TEST_CASE("hold integrator survey: rk4 and rk8 over presets and seeds" * doctest::skip()) {
  for (const char* p : {"acrobot", "acrobot-small", "pendulum-4d"})
    for (Integrator i : {Integrator::rk4, Integrator::rk8}) {
      ProblemSpec spec = preset(p);
      spec.integrator = i;
      if (i == Integrator::rk8) spec.max_substep_angle = 0.6, spec.substeps_min = 1;
      for (unsigned seed : {20261213u, 1u, 2u, 3u}) {
        const HoldAccuracy r = hold_accuracy(spec, seed, true);
        std::printf("%-14s %s seed %-9u %5d transitions, %5.1f evaluations per hold (as reported), error in cells: "
                    "mean %.3g p99 %.3g max %.3g; goal %d, reference %d, both %d\n",
                    p, integrator_name(i), seed, r.compared, r.substeps * integrator_stages(i), r.mean, r.p99, r.max,
                    r.goal, r.goal_ref, r.goal_both);
      }
    }
}

// The tableau is 8th order: one double step of it on a pendulum, against a fine solution,
// loses about 2^8 in error per halving of the step.
TEST_CASE("the Cooper-Verner tableau converges at 8th order") {
  using T = rk::CooperVerner8;
  double sum_b = 0;
  for (double w : T::b) sum_b += w;
  CHECK(sum_b == doctest::Approx(1.0).epsilon(1e-15));
  auto f = [](const double* y, double* dy) { dy[0] = y[1], dy[1] = -9.8 * std::sin(y[0]); };
  auto run = [&](int steps, double* x) {
    const double h = 2.0 / steps;
    for (int s = 0; s < steps; ++s) {
      double k[T::kStages][2];
      for (int i = 0; i < T::kStages; ++i) {
        double y[2] = {x[0], x[1]};
        for (int j = 0; j < i; ++j) y[0] += h * T::a[i][j] * k[j][0], y[1] += h * T::a[i][j] * k[j][1];
        f(y, k[i]);
      }
      for (int i = 0; i < T::kStages; ++i) x[0] += h * T::b[i] * k[i][0], x[1] += h * T::b[i] * k[i][1];
    }
  };
  double fine[2] = {2.5, 1.0};
  run(4096, fine);
  auto error = [&](int steps) {
    double x[2] = {2.5, 1.0};
    run(steps, x);
    return std::max(std::fabs(x[0] - fine[0]), std::fabs(x[1] - fine[1]));
  };
  const double e16 = error(16), e32 = error(32);
  MESSAGE("16 steps " << e16 << ", 32 steps " << e32 << ": order " << std::log2(e16 / e32));
  CHECK(std::log2(e16 / e32) > 7.5);
}

TEST_CASE("work done by constant joint torques equals the energy gained (both acrobot joints)") {
  // dE/dt = e1 * q1' + u * q2', so with constant torques E(T) - E(0) = e1 dq1 + u dq2.
  const auto plant = make_plant(preset("acrobot"));
  const double e1 = 1.5, u = -2.0, h = 1e-4;
  double x[4] = {0.7, -0.4, 0.3, 1.1};
  const double e0 = plant->energy(x), q1 = x[0], q2 = x[1];
  for (int s = 0; s < 20000; ++s) {  // 2 s of RK4 with both torques held
    double k1[4], k2[4], k3[4], k4[4], y[4];
    plant->deriv_disturbed(x, u, e1, k1);
    for (int d = 0; d < 4; ++d) y[d] = x[d] + 0.5 * h * k1[d];
    plant->deriv_disturbed(y, u, e1, k2);
    for (int d = 0; d < 4; ++d) y[d] = x[d] + 0.5 * h * k2[d];
    plant->deriv_disturbed(y, u, e1, k3);
    for (int d = 0; d < 4; ++d) y[d] = x[d] + h * k3[d];
    plant->deriv_disturbed(y, u, e1, k4);
    for (int d = 0; d < 4; ++d) x[d] += h / 6 * (k1[d] + 2 * k2[d] + 2 * k3[d] + k4[d]);
  }
  CHECK(plant->energy(x) - e0 == doctest::Approx(e1 * (x[0] - q1) + u * (x[1] - q2)).epsilon(1e-6));
  double a[4], b[4];
  plant->deriv(x, u, a);
  plant->deriv_disturbed(x, u, 0.0, b);
  for (int d = 0; d < 4; ++d) CHECK(a[d] == b[d]);
}

namespace {

// The acrobot without its goal hint: maybe_in_goal deleted, so has_maybe_in_goal is false
// and PlantModel evaluates in_goal on every test.
struct AcrobotWithoutHint : plants::Acrobot<GenMath> {
  template <class T>
  bool maybe_in_goal(const T* x) const = delete;
};

plants::Acrobot<GenMath> default_acrobot() {
  return plants::Acrobot<GenMath>{1.0, 1.0, 0.5, 1.0, 2.0, 1.0, 9.8, 0.0, 0.0, 0.0, 0.0, 2.0, 10.0 * M_PI / 180.0};
}

}  // namespace

// A model's maybe_in_goal lets the solver skip in_goal on a batch where it fails on every
// running lane (tern/gen/plant_model.hpp). It must be implied by in_goal, and the skip
// must change no hold: checked on states near the acrobot's goal (upright, slow), where
// holds do end in it, and on states anywhere.
TEST_CASE("the acrobot's maybe_in_goal holds wherever in_goal does, and skipping on it changes no hold") {
  static_assert(plants::has_maybe_in_goal<plants::Acrobot<GenMath>>, "");
  static_assert(!plants::has_maybe_in_goal<AcrobotWithoutHint>, "");
  const plants::Acrobot<GenMath> m = default_acrobot();
  std::mt19937 rng(20261225);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), slow(-0.3, 0.3), near(-0.3, 0.3), fast(-20.0, 20.0);
  int in = 0;
  for (int i = 0; i < 200000; ++i) {
    const bool close = i % 2 == 0;
    const double x[4] = {close ? M_PI + near(rng) : angle(rng), close ? near(rng) : angle(rng),
                         close ? slow(rng) : fast(rng), close ? slow(rng) : fast(rng)};
    const float xf[4] = {static_cast<float>(x[0]), static_cast<float>(x[1]), static_cast<float>(x[2]),
                         static_cast<float>(x[3])};
    if (m.in_goal(x)) CHECK(m.maybe_in_goal(x));
    if (m.in_goal(xf)) CHECK(m.maybe_in_goal(xf));
    in += m.in_goal(x) ? 1 : 0;
  }
  CHECK(in > 1000);

  for (const Integrator method : {Integrator::rk4, Integrator::rk8}) {
    ProblemSpec spec = preset("acrobot");
    spec.integrator = method;
    if (method == Integrator::rk8) spec.max_substep_angle = 0.6, spec.substeps_min = 1;
    const PlantModel<plants::Acrobot<GenMath>> hinted(m, spec);
    AcrobotWithoutHint plain_model;
    static_cast<plants::Acrobot<GenMath>&>(plain_model) = m;
    const PlantModel<AcrobotWithoutHint> plain(plain_model, spec);
    int goals = 0, outs = 0;
    for (int b = 0; b < 400; ++b) {
      const bool close = b % 2 == 0;
      Batch start{};
      for (int l = 0; l < kLanes; ++l) {
        start.x[0][l] = static_cast<float>(close ? M_PI + near(rng) : angle(rng));
        start.x[1][l] = static_cast<float>(close ? near(rng) : angle(rng));
        start.x[2][l] = static_cast<float>(close ? slow(rng) : fast(rng));
        start.x[3][l] = static_cast<float>(close ? slow(rng) : fast(rng));
      }
      for (const float u : {-5.0f, 0.0f, 5.0f}) {
        Batch a = start, c = start;
        HoldEnd end_a[kLanes], end_c[kLanes];
        const int lanes = b % 7 == 3 ? 11 : kLanes;  // a part batch too
        REQUIRE(hinted.hold(a, lanes, u, end_a) == plain.hold(c, lanes, u, end_c));
        for (int l = 0; l < lanes; ++l) {
          CHECK(end_a[l] == end_c[l]);
          for (int d = 0; d < 4; ++d) CHECK(std::memcmp(&a.x[d][l], &c.x[d][l], sizeof(float)) == 0);
          goals += end_a[l] == HoldEnd::goal, outs += end_a[l] == HoldEnd::out;
        }
      }
    }
    MESSAGE((method == Integrator::rk8 ? "rk8" : "rk4") << ": " << goals << " holds ended in the goal, " << outs
                                                        << " left the grid");
    CHECK(goals > 100);
    CHECK(outs > 100);
    double xd[4] = {M_PI, 0.0, 0.0, 0.0};
    CHECK(hinted.in_goal(xd) == plain.in_goal(xd));
    xd[2] = 1.0;
    CHECK(hinted.in_goal(xd) == plain.in_goal(xd));
  }
}
