// The cart-pole and Furuta models (tern/plants/cartpole.hpp, furuta.hpp), on their own
// with libm: energy conservation without input or damping, the work of constant inputs
// equals the energy gained (checks every coupling term against the separately written
// energy), the mirror symmetry f(-x, -u) = -f(x, u), the textbook cart-pole equations,
// small-oscillation frequencies, and configure() from the declared defaults.
#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

#include "tern/plants/cartpole.hpp"
#include "tern/plants/furuta.hpp"

namespace {

struct LibM {
  template <class T>
  static T sin(T x) { return std::sin(x); }
  template <class T>
  static T cos(T x) { return std::cos(x); }
  template <class T>
  static void sincos(T x, T& s, T& c) { s = std::sin(x), c = std::cos(x); }
  template <class T>
  static T fabs(T x) { return std::fabs(x); }
  template <class T>
  static T floor(T x) { return std::floor(x); }
  template <class T>
  static T fnma(T a, T b, T c) { return c - a * b; }
};

using CartPole = tern::plants::CartPole<LibM>;
using Furuta = tern::plants::Furuta<LibM>;

// The declared defaults, in configure()'s order (plant parameters, then goal ones).
template <class P>
struct Defaults : tern::plants::IgnoreDeclaration {
  std::vector<double> params, goals;
  std::vector<bool> goal_deg;
  void param(const char*, double P::*, double v, const char*, tern::plants::Range r, const char*) {
    CHECK(r.contains(v));
    params.push_back(v);
  }
  void optional_param(const char* n, double P::*m, double v, const char* u, tern::plants::Range r, const char* doc) {
    param(n, m, v, u, r, doc);
  }
  void goal(const char*, double P::*, double v, const char* unit, tern::plants::Range r, const char*) {
    CHECK(r.contains(v));
    goals.push_back(v);
    goal_deg.push_back(tern::plants::is_degrees(unit));
  }
};

template <class P>
P make_default() {
  Defaults<P> d;
  P::declare(d);
  std::vector<double> v = d.params;
  v.insert(v.end(), d.goals.begin(), d.goals.end());
  P p{};
  REQUIRE(tern::plants::configure(p, v.data(), v.size()));
  return p;
}

// RK4 with constant u and e1 over n steps of h.
template <class P>
void integrate(const P& p, double* x, double u, double e1, double h, int n) {
  for (int i = 0; i < n; ++i)
    tern::plants::rk4([&](const double* s, double* k) { p.deriv(s, u, k, e1); }, 4, x, h);
}

}  // namespace

TEST_CASE("configure() fills the models from the declared defaults, degrees to radians") {
  const CartPole cp = make_default<CartPole>();
  CHECK(cp.mc == 1.0);
  CHECK(cp.mp == 0.1);
  CHECK(cp.l == 0.5);
  CHECK(cp.g == 9.8);
  CHECK(cp.angle_tol == doctest::Approx(12.0 * M_PI / 180));
  CHECK(cp.vel_tol == doctest::Approx(60.0 * M_PI / 180));
  CHECK(cp.cart_vel_tol == 0.5);  // m/s: as written
  const Furuta fu = make_default<Furuta>();
  CHECK(fu.mr == 0.095);
  CHECK(fu.lp == 0.129);
  CHECK(fu.rm == 8.4);
  CHECK(fu.angle_tol == doctest::Approx(5.0 * M_PI / 180));
  CHECK(fu.arm_vel_tol == doctest::Approx(M_PI));
}

TEST_CASE("energy is conserved without input or damping") {
  const CartPole cp = make_default<CartPole>();
  double x[4] = {0.3, 2.0, 1.5, -2.0};
  const double e0 = cp.energy(x);
  integrate(cp, x, 0.0, 0.0, 1e-4, 50000);  // 5 s
  CHECK(cp.energy(x) == doctest::Approx(e0).epsilon(1e-9));

  Furuta fu = make_default<Furuta>();
  fu.dr = fu.dp = 0.0;
  fu.km = 0.0;  // no back-EMF braking: zero volts is zero torque
  double y[4] = {0.3, 2.0, 5.0, -8.0};
  const double f0 = fu.energy(y);
  integrate(fu, y, 0.0, 0.0, 1e-4, 50000);
  CHECK(fu.energy(y) == doctest::Approx(f0).epsilon(1e-9));
}

TEST_CASE("the work of constant inputs equals the energy gained") {
  // Cart-pole: dE/dt = F x' + e1 theta', so E(T) - E(0) = F dx + e1 dtheta.
  const CartPole cp = make_default<CartPole>();
  double x[4] = {0.1, 0.7, 0.3, 1.1};
  const double e0 = cp.energy(x), x0 = x[0], t0 = x[1];
  integrate(cp, x, 3.0, 0.2, 1e-4, 20000);
  CHECK(cp.energy(x) - e0 == doctest::Approx(3.0 * (x[0] - x0) + 0.2 * (x[1] - t0)).epsilon(1e-8));

  // Furuta without back-EMF or damping: the motor's torque kt V / Rm and e1 act on the arm.
  Furuta fu = make_default<Furuta>();
  fu.dr = fu.dp = 0.0;
  fu.km = 0.0;
  double y[4] = {0.1, 0.7, 0.3, 1.1};
  const double f0 = fu.energy(y), a0 = y[0];
  const double volts = 4.0, e1 = 1e-3, tau = fu.kt / fu.rm * volts;
  integrate(fu, y, volts, e1, 1e-4, 20000);
  CHECK(fu.energy(y) - f0 == doctest::Approx((tau + e1) * (y[0] - a0)).epsilon(1e-8));

  // With damping and back-EMF the links only lose energy at zero volts.
  const Furuta damped = make_default<Furuta>();
  double z[4] = {0.0, 2.5, 10.0, -5.0};
  double last = damped.energy(z);
  for (int i = 0; i < 100; ++i) {
    integrate(damped, z, 0.0, 0.0, 1e-4, 100);
    const double e = damped.energy(z);
    CHECK(e <= last + 1e-15);
    last = e;
  }
}

TEST_CASE("dynamics and goals are symmetric under full negation: f(-x, -u) = -f(x, u)") {
  const CartPole cp = make_default<CartPole>();
  const Furuta fu = make_default<Furuta>();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> any(-10, 10);
  for (int t = 0; t < 500; ++t) {
    double x[4], mx[4], f[4], mf[4];
    for (int d = 0; d < 4; ++d) x[d] = any(rng), mx[d] = -x[d];
    const double u = any(rng);
    cp.deriv(x, u, f);
    cp.deriv(mx, -u, mf);
    for (int d = 0; d < 4; ++d) CHECK(mf[d] == -f[d]);
    fu.deriv(x, u, f);
    fu.deriv(mx, -u, mf);
    for (int d = 0; d < 4; ++d) CHECK(mf[d] == -f[d]);
    // Near upright so that the goal test is sometimes true.
    double g[4] = {any(rng) * 0.1, M_PI + any(rng) * 0.03, any(rng) * 0.1, any(rng) * 0.2}, mg[4];
    for (int d = 0; d < 4; ++d) mg[d] = -g[d];
    CHECK(cp.in_goal(g) == cp.in_goal(mg));
    CHECK(fu.in_goal(g) == fu.in_goal(mg));
  }
}

TEST_CASE("the cart-pole matches Florian's frictionless equations (theta from upright)") {
  // R. V. Florian (2007), frictionless, with his phi = pi - theta measured from upright
  // (positive towards +x):
  //   phi'' = (g sin phi + cos phi (-F - mp l phi'^2 sin phi) / M) / (l (4/3 - mp cos^2 phi / M))
  //   x''   = (F + mp l (phi'^2 sin phi - phi'' cos phi)) / M
  const CartPole cp = make_default<CartPole>();
  const double M = cp.mc + cp.mp;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ang(-M_PI, M_PI), vel(-8, 8), force(-10, 10);
  for (int t = 0; t < 200; ++t) {
    const double theta = ang(rng), w = vel(rng), F = force(rng);
    const double x[4] = {0.5, theta, 1.0, w};
    double dx[4];
    cp.deriv(x, F, dx);
    const double phi = M_PI - theta, pd = -w;
    const double sp = std::sin(phi), c = std::cos(phi);
    const double pdd = (cp.g * sp + c * (-F - cp.mp * cp.l * pd * pd * sp) / M) /
                       (cp.l * (4.0 / 3.0 - cp.mp * c * c / M));
    const double xdd = (F + cp.mp * cp.l * (pd * pd * sp - pdd * c)) / M;
    CHECK(dx[2] == doctest::Approx(xdd).epsilon(1e-12).scale(1.0));
    CHECK(dx[3] == doctest::Approx(-pdd).epsilon(1e-12).scale(1.0));
  }
}

TEST_CASE("small oscillations about hanging down have the linearised frequencies") {
  // Cart-pole, cart free: omega^2 = g / (l (4/3 - mp / (mc + mp))).
  const CartPole cp = make_default<CartPole>();
  double x[4] = {0, 1e-6, 0, 0}, dx[4];
  cp.deriv(x, 0.0, dx);
  CHECK(-dx[3] / x[1] == doctest::Approx(cp.g / (cp.l * (4.0 / 3.0 - cp.mp / (cp.mc + cp.mp)))).epsilon(1e-6));
  // Furuta, arm free: omega^2 = mp g Lp/2 / (Jp - h^2 / J0).
  const Furuta fu = make_default<Furuta>();
  double y[4] = {0, 1e-6, 0, 0}, dy[4];
  fu.deriv(y, 0.0, dy);
  const double jp = fu.mp * fu.lp * fu.lp / 3, h = fu.mp * fu.lr * fu.lp / 2;
  const double j0 = fu.jm + fu.mr * fu.lr * fu.lr / 3 + fu.mp * fu.lr * fu.lr;
  CHECK(-dy[3] / y[1] == doctest::Approx(fu.mp * fu.g * fu.lp / 2 / (jp - h * h / j0)).epsilon(1e-6));
  // From rest, hanging: the stall torque kt V / Rm accelerates the arm against J0 less
  // what the pendulum's reaction takes (h^2 / Jp), and the pendulum lags (theta'' < 0).
  double z[4] = {0, 0, 0, 0}, dz[4];
  fu.deriv(z, 10.0, dz);
  CHECK(dz[2] == doctest::Approx(fu.kt * 10.0 / fu.rm / (j0 - h * h / jp)).epsilon(1e-9));
  CHECK(dz[3] == doctest::Approx(-h / jp * dz[2]).epsilon(1e-9));
}

TEST_CASE("float and double derivatives agree") {
  const CartPole cp = make_default<CartPole>();
  const Furuta fu = make_default<Furuta>();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> any(-6, 6);
  for (int t = 0; t < 200; ++t) {
    double x[4], d[4];
    float xf[4], df[4];
    for (int k = 0; k < 4; ++k) x[k] = static_cast<float>(any(rng)), xf[k] = static_cast<float>(x[k]);
    cp.deriv(x, 10.0, d);
    cp.deriv(xf, 10.0f, df);
    for (int k = 0; k < 4; ++k) CHECK(df[k] == doctest::Approx(d[k]).epsilon(1e-4).scale(1.0));
    fu.deriv(x, -10.0, d);
    fu.deriv(xf, -10.0f, df);
    for (int k = 0; k < 4; ++k) CHECK(df[k] == doctest::Approx(d[k]).epsilon(1e-4).scale(10.0));
  }
}
