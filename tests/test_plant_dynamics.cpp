// Plant models: energy conservation, mirror symmetry of the dynamics, and the
// accuracy of the vectorised hold integrator against a much finer integration.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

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

TEST_CASE("the float hold integrator matches a 2000-step double RK4 to a small fraction of a cell") {
  const ProblemSpec spec = preset("acrobot");
  const auto plant = make_plant(spec);
  const GridSpec g = grid_of(spec);
  const uint32_t n = grid_size(g);
  const unsigned seed = 20261213;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<uint32_t> pick(0, n - 1);
  std::vector<double> errors;
  int compared = 0;
  for (int b = 0; b < 256; ++b) {
    Batch batch{};
    const uint32_t first = pick(rng) / kLanes * kLanes;
    for (int l = 0; l < kLanes; ++l) {
      float x[4];
      node_state(g, first + static_cast<uint32_t>(l), x);
      for (int d = 0; d < 4; ++d) batch.x[d][l] = x[d];
    }
    const Batch start = batch;
    for (float u : {-5.0f, 0.0f, 5.0f}) {
      Batch cur = start;
      HoldEnd end[kLanes];
      plant->hold(cur, kLanes, u, end);
      for (int l = 0; l < kLanes; ++l) {
        if (end[l] != HoldEnd::inside) continue;
        double x[4];
        for (int d = 0; d < 4; ++d) x[d] = start.x[d][l];
        rk4_double(*plant, x, u, spec.dt, 2000);
        double worst = 0;
        for (int d = 0; d < 4; ++d) {
          double e = std::fabs(x[d] - cur.x[d][l]);
          if (d < 2) e = std::fabs(std::remainder(x[d] - cur.x[d][l], 2 * M_PI));
          worst = std::max(worst, e / g.axis[d].step);
        }
        errors.push_back(worst);
        ++compared;
      }
    }
  }
  std::sort(errors.begin(), errors.end());
  const double mean = [&] { double s = 0; for (double e : errors) s += e; return s / errors.size(); }();
  const double p99 = errors[errors.size() * 99 / 100], worst = errors.back();
  MESSAGE("seed " << seed << ": " << compared << " transitions; error in cells: mean " << mean << ", p99 " << p99
                  << ", max " << worst);
  CHECK(compared > 4000);
  CHECK(mean < 0.01);
  CHECK(p99 < 0.1);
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
