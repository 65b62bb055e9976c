// Joint friction (the pendulum's b, cf; the acrobot's b1, b2, cf1, cf2): optional plant
// parameters that default to a frictionless model, dissipate energy when set, and keep
// the mirror symmetry f(-x, -u) = -f(x, u) that the policy's folded half relies on.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "tern/gen/plant.hpp"
#include "tern/gen/spec.hpp"

using namespace tern::gen;

namespace {

// Free motion (u = 0) for `seconds`, classic RK4 on the plant's deriv() with 1 ms
// steps; returns the energy lost.
double energy_lost(const Plant& p, std::vector<double> x, double seconds) {
  const double e0 = p.energy(x.data());
  const size_t n = x.size();
  const double h = 1e-3;
  std::vector<double> k1(n), k2(n), k3(n), k4(n), y(n);
  auto at = [&](const std::vector<double>& k, double f) {
    for (size_t i = 0; i < n; ++i) y[i] = x[i] + f * h * k[i];
    return y.data();
  };
  for (int s = 0; s < static_cast<int>(std::lround(seconds / h)); ++s) {
    p.deriv(x.data(), 0.0, k1.data());
    p.deriv(at(k1, 0.5), 0.0, k2.data());
    p.deriv(at(k2, 0.5), 0.0, k3.data());
    p.deriv(at(k3, 1.0), 0.0, k4.data());
    for (size_t i = 0; i < n; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  }
  return e0 - p.energy(x.data());
}

ProblemSpec with(const char* preset_name, NamedValues extra) {
  ProblemSpec s = preset(preset_name);
  for (const auto& [k, v] : extra) {
    bool set = false;
    for (auto& kv : s.plant_params)
      if (kv.first == k) kv.second = v, set = true;
    if (!set) s.plant_params.emplace_back(k, v);
  }
  return s;
}

}  // namespace

TEST_CASE("friction parameters are optional: a spec without them is the frictionless model") {
  ProblemSpec s = preset("pendulum");
  s.plant_params = {{"m", 1.0}, {"l", 1.0}, {"g", 9.81}};  // as specs were written before friction existed
  REQUIRE_NOTHROW(validate(s));
  CHECK(s.param("b") == 0.0);
  CHECK(s.param("cf") == 0.0);
  const std::string text = to_toml(s);
  CHECK(text.find("\nb =") == std::string::npos);  // at their defaults they are not written
  CHECK(text.find("\ncf =") == std::string::npos);
  ProblemSpec filled = s;
  fill_defaults(filled);
  CHECK(to_toml(filled) == text);  // present at the default or absent: one canonical spelling

  const ProblemSpec rough = with("pendulum", {{"b", 0.05}, {"cf", 0.1}});
  const std::string rough_text = to_toml(rough);
  CHECK(rough_text.find("\nb = 0.05") != std::string::npos);
  CHECK(rough_text.find("\ncf = 0.1") != std::string::npos);
  CHECK(parse_spec(rough_text, "rough.toml").plant_params == rough.plant_params);

  ProblemSpec bad = with("pendulum", {{"b", -0.1}});
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("plant_params.b: must be >= 0"), SpecError);
}

TEST_CASE("friction dissipates energy, and without it the free swing keeps its energy") {
  for (const char* name : {"pendulum", "acrobot-small"}) {
    CAPTURE(name);
    const bool acrobot = std::string(name) != "pendulum";
    const std::vector<double> x0 = acrobot ? std::vector<double>{2.0, -1.0, 1.5, -2.0}
                                           : std::vector<double>{2.0, 3.0};
    const auto frictionless = make_plant(preset(name));
    CHECK(std::fabs(energy_lost(*frictionless, x0, 2.0)) < 1e-6);
    const NamedValues viscous = acrobot ? NamedValues{{"b1", 0.05}, {"b2", 0.05}} : NamedValues{{"b", 0.05}};
    const NamedValues coulomb = acrobot ? NamedValues{{"cf1", 0.1}, {"cf2", 0.1}} : NamedValues{{"cf", 0.1}};
    for (const NamedValues& f : {viscous, coulomb}) {
      const auto rough = make_plant(with(name, f));
      double before = 0;
      for (double t : {0.5, 1.0, 2.0}) {  // monotone: friction never gives energy back
        const double lost = energy_lost(*rough, x0, t);
        CHECK(lost > before + 1e-6);
        before = lost;
      }
    }
  }
}

TEST_CASE("friction is odd in the joint rates, so the mirror symmetry still holds") {
  for (const char* name : {"pendulum", "acrobot-small"}) {
    CAPTURE(name);
    const bool acrobot = std::string(name) != "pendulum";
    const auto p = make_plant(with(name, acrobot ? NamedValues{{"b1", 0.03}, {"b2", 0.07}, {"cf1", 0.2}, {"cf2", 0.1}}
                                                 : NamedValues{{"b", 0.05}, {"cf", 0.2}}));
    const std::vector<std::vector<double>> xs =
        acrobot ? std::vector<std::vector<double>>{{0.3, -1.2, 2.5, -0.004}, {3.0, 0.1, -0.02, 5.0}}
                : std::vector<std::vector<double>>{{0.3, 2.5}, {3.0, -0.004}};
    for (const auto& x : xs) {
      std::vector<double> mx(x.size()), dx(x.size()), dmx(x.size());
      for (size_t i = 0; i < x.size(); ++i) mx[i] = -x[i];
      p->deriv(x.data(), 1.5, dx.data());
      p->deriv(mx.data(), -1.5, dmx.data());
      for (size_t i = 0; i < x.size(); ++i) CHECK(dmx[i] == doctest::Approx(-dx[i]).epsilon(1e-12));
    }
  }
}
