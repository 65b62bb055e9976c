// The plant contract (tern/plants/declare.hpp): plants that are not built in, with a
// discrete step, saturating axes, no symmetry, a false symmetry, a non-finite model, an
// incomplete declaration, and parameters outside their ranges.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <string>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant_model.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"
#include "tern/plants/dynamics.hpp"
#include "tern/sim/sim.hpp"
#include "tern/sim/sim_cli.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

// A cart on a lattice, defined by its own update rule: v += u h, then p += v h. With
// h = 1 and u in {-1, 0, 1} every step lands on a node of the integer grid. Both axes
// saturate (the cart stops at the walls; its speed is capped), as many simulators do.
template <class Math>
struct LatticeCart {
  static constexpr int kDims = 2;
  double tol, stop;
  template <class D>
  static void declare(D& d) {
    d.plant("lattice-cart", "test: discrete step, saturating axes; goal at p = 0 (at rest, or at any speed)");
    d.goal("tolerance", &LatticeCart::tol, 0.25, "", plants::positive(), "goal: |p| (and |v|) <= this");
    d.goal("stop", &LatticeCart::stop, 1.0, "", plants::closed(0.0, 1.0), "1: the goal needs |v| <= tolerance; 0: any v");
    d.axis("p", "m", plants::AxisType::bounded, -4, 4, 1);
    d.axis("v", "m/s", plants::AxisType::bounded, -2, 2, 1);
    d.action("force", "N", 1.0);
    d.hold(1.0);
    d.symmetric();
  }
  template <class T>
  void step(T* x, T u, T h) const {
    x[1] = x[1] + u * h;
    x[0] = x[0] + x[1] * h;
  }
  template <class T>
  bool in_goal(const T* x) const {
    const bool still = (stop < 0.5) | (Math::fabs(x[1]) <= static_cast<T>(tol));
    return (Math::fabs(x[0]) <= static_cast<T>(tol)) & still;
  }
};

// Forwards a declaration but for its symmetry and name: the same model, declared
// without a symmetry (or with a name of its own).
template <class D>
struct Renamed {
  D& d;
  const char* name;
  bool keep_symmetry;
  void plant(const char*, const char* doc) { d.plant(name, doc); }
  template <class... A>
  void param(A... a) { d.param(a...); }
  template <class... A>
  void optional_param(A... a) { d.optional_param(a...); }
  template <class... A>
  void goal(A... a) { d.goal(a...); }
  template <class... A>
  void axis(A... a) { d.axis(a...); }
  template <class... A>
  void action(A... a) { d.action(a...); }
  void hold(double h) { d.hold(h); }
  void start(int a, double lo, double hi) { d.start(a, lo, hi); }
  void limit(int a, double lo, double hi) { d.limit(a, lo, hi); }
  void trial_seconds(double s) { d.trial_seconds(s); }
  void symmetric() {
    if (keep_symmetry) d.symmetric();
  }
  void hold_upright(int a) { d.hold_upright(a); }
};

// The pendulum, declared without its symmetry.
template <class Math>
struct AsymmetricPendulum : plants::Pendulum<2, Math> {
  template <class D>
  static void declare(D& d) {
    Renamed<D> r{d, "pendulum-nosym", false};
    plants::Pendulum<2, Math>::declare(r);
  }
};

// A pendulum with a constant bias torque that claims the symmetry it lacks.
template <class Math>
struct BiasedPendulum : plants::Pendulum<2, Math> {
  template <class D>
  static void declare(D& d) {
    Renamed<D> r{d, "pendulum-biased", true};
    plants::Pendulum<2, Math>::declare(r);
  }
  template <class T>
  void deriv(const T* x, T u, T* dx) const {
    plants::Pendulum<2, Math>::deriv(x, u + T(0.5), dx);
  }
};

// A model whose derivative is not finite for theta_dot > 3 rad/s.
template <class Math>
struct Blowup : plants::Pendulum<2, Math> {
  template <class D>
  static void declare(D& d) {
    Renamed<D> r{d, "pendulum-blowup", true};
    plants::Pendulum<2, Math>::declare(r);
  }
  template <class T>
  void deriv(const T* x, T u, T* dx) const {
    plants::Pendulum<2, Math>::deriv(x, u, dx);
    dx[1] = Math::fabs(x[1]) > T(3) ? dx[1] / T(0) * T(0) : dx[1];
  }
};

// Declares one axis for a 2-D state.
template <class Math>
struct OneAxisShort {
  static constexpr int kDims = 2;
  template <class D>
  static void declare(D& d) {
    d.plant("one-axis-short", "test");
    d.axis("x", "m", plants::AxisType::bounded, -1, 1, 0.5);
  }
  template <class T>
  void deriv(const T* x, T u, T* dx) const {
    dx[0] = x[1], dx[1] = u;
  }
  template <class T>
  bool in_goal(const T* x) const {
    return x[0] == T(0);
  }
};

void register_test_plants() {
  static const bool done = [] {
    register_plants({describe<LatticeCart>("LatticeCart", "test_plant_contract.cpp"),
                     describe<AsymmetricPendulum>("AsymmetricPendulum", "test_plant_contract.cpp"),
                     describe<BiasedPendulum>("BiasedPendulum", "test_plant_contract.cpp"),
                     describe<Blowup>("Blowup", "test_plant_contract.cpp")});
    return true;
  }();
  (void)done;
}

ProblemSpec lattice_spec(bool stop = true) {
  register_test_plants();
  ProblemSpec s = default_spec("lattice-cart", 2);
  s.goal_params[1].second = stop ? 1.0 : 0.0;
  for (AxisSpec& a : s.axes) a.saturate = true;
  s.gamma = 0.9;
  s.epsilon = 1e-6;
  s.admissible_delta = 0.0;
  validate(s);
  return s;
}

// The cart's step, then tern's saturation (the state clipped after the step), on integers.
void lattice_step(int& p, int& v, int u) {
  v = v + u;
  p = p + v;
  v = std::clamp(v, -2, 2);
  p = std::clamp(p, -4, 4);
}

}  // namespace

namespace {

// The lattice cart solved by tern against a brute-force shortest-path search.
void check_lattice_against_brute_force(bool stop) {
  CAPTURE(stop);
  const ProblemSpec s = lattice_spec(stop);
  auto goal = [stop](int p, int v) { return p == 0 && (!stop || v == 0); };
  const SolveResult r = solve(s);
  REQUIRE(r.converged);
  const GridSpec g = grid_of(s);
  REQUIRE(grid_size(g) == 45);
  // Brute force: shortest paths to the goal over the same lattice (relax until stable).
  auto index = [](int p, int v) { return static_cast<uint32_t>((p + 4) * 5 + (v + 2)); };
  std::vector<int> steps(45, -1);
  for (int v = -2; v <= 2; ++v)
    if (goal(0, v)) steps[index(0, v)] = 0;
  for (bool changed = true; changed;) {
    changed = false;
    for (int p = -4; p <= 4; ++p)
      for (int v = -2; v <= 2; ++v) {
        if (goal(p, v)) continue;
        int& best = steps[index(p, v)];
        for (int u = -1; u <= 1; ++u) {
          int q = p, w = v;
          lattice_step(q, w, u);
          const int t = steps[index(q, w)];
          if (t >= 0 && (best < 0 || t + 1 < best)) best = t + 1, changed = true;
        }
      }
  }
  int checked = 0, saturated_moves = 0;
  for (int p = -4; p <= 4; ++p)
    for (int v = -2; v <= 2; ++v) {
      const uint32_t i = index(p, v);
      CAPTURE(p);
      CAPTURE(v);
      float x[4] = {0, 0, 0, 0};
      node_state(g, i, x);
      REQUIRE(x[0] == static_cast<float>(p));
      REQUIRE(x[1] == static_cast<float>(v));
      REQUIRE(steps[i] >= 0);  // every state can reach the goal
      if (goal(p, v)) continue;
      // V = 1000 gamma^(steps - 1): the goal's reward, discounted per hold after the first.
      CHECK(r.values[i] == doctest::Approx(1000.0 * std::pow(0.9, steps[i] - 1)).epsilon(1e-5));
      // The greedy action is one of the optimal ones.
      int q = p, w = v;
      lattice_step(q, w, r.policy[i]);
      CHECK(steps[index(q, w)] == steps[i] - 1);
      if (std::abs(p + v + 1) > 4 || std::abs(v + 1) > 2) ++saturated_moves;
      ++checked;
    }
  CHECK(checked == (stop ? 44 : 40));
  CHECK(saturated_moves > 0);  // the walls and the speed cap were exercised
}

}  // namespace

TEST_CASE("a discrete-step plant with saturating axes matches a brute-force solution on a tiny grid") {
  SUBCASE("goal at rest") { check_lattice_against_brute_force(true); }
  SUBCASE("a goal with no velocity condition") { check_lattice_against_brute_force(false); }
}

TEST_CASE("leaving a range that does not saturate ends the hold as out") {
  ProblemSpec s = lattice_spec();
  s.axes[0].saturate = false;  // the walls are now the edge of the track
  const SolveResult r = solve(s);
  const auto plant = make_plant(s);
  Batch b{};
  b.x[0][0] = 4.0f, b.x[1][0] = 1.0f;  // at the wall, moving on
  HoldEnd end[kLanes];
  plant->hold(b, 1, 0.0f, end);
  CHECK(end[0] == HoldEnd::out);
  CHECK(r.transition_stats.out > 0);
  ProblemSpec sat = lattice_spec();
  const auto clipped = make_plant(sat);
  b.x[0][0] = 4.0f, b.x[1][0] = 1.0f;
  clipped->hold(b, 1, 0.0f, end);
  CHECK(end[0] == HoldEnd::inside);
  CHECK(b.x[0][0] == 4.0f);
}

TEST_CASE("a plant without symmetry is solved on the full grid and agrees with its mirrored twin") {
  register_test_plants();
  ProblemSpec full = preset("pendulum");
  full.plant = "pendulum-nosym";
  full.name = "pendulum-nosym";
  full.samples_per_cell = 1;
  full.axes[0].kind = AxisKind::periodic;
  full.axes[0].min = 5.0, full.axes[0].max = 355.0;
  validate(full);
  ProblemSpec half = preset("pendulum");
  half.samples_per_cell = 1;
  // Without a declared symmetry no axis may be a mirror.
  ProblemSpec bad = full;
  bad.axes[0] = half.axes[0];
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("declares no symmetry"), SpecError);

  const SolveResult a = solve(full), b = solve(half);
  REQUIRE(a.converged);
  REQUIRE(b.converged);
  const GridSpec gf = grid_of(full), gh = grid_of(half);
  CHECK(grid_size(gf) == 2 * grid_size(gh));
  double worst = 0;
  int disagree = 0;
  for (uint32_t i = 0; i < grid_size(gf); ++i) {
    float x[4] = {0, 0, 0, 0};
    node_state(gf, i, x);
    const NodeRef h = nearest_node(gh, x);
    worst = std::max(worst, static_cast<double>(std::fabs(a.values[i] - b.values[h.index])));
    if (a.policy[i] != h.sign * b.policy[h.index]) ++disagree;
  }
  MESSAGE("no symmetry, full grid vs mirrored: max |dV| " << worst << ", disagreements " << disagree << " of "
                                                          << grid_size(gf));
  CHECK(worst < 0.5);
  CHECK(disagree <= static_cast<int>(grid_size(gf)) / 200);
}

TEST_CASE("a declared symmetry the model does not have is refused") {
  register_test_plants();
  ProblemSpec s = preset("pendulum");
  s.plant = "pendulum-biased";
  validate(s);
  CHECK_THROWS_WITH_AS(make_plant(s), doctest::Contains("declares the symmetry x -> -x, u -> -u, but the model does not"),
                       PlantError);
  CHECK_THROWS_AS(solve(s), PlantError);
  // The true symmetry of the pendulum passes the same check.
  CHECK_NOTHROW(make_plant(preset("pendulum")));
}

TEST_CASE("a non-finite derivative on the grid is an error naming the plant and the state") {
  register_test_plants();
  ProblemSpec s = preset("pendulum");
  s.plant = "pendulum-blowup";
  s.samples_per_cell = 1;
  CHECK_THROWS_WITH_AS(solve(s), doctest::Contains("plant 'pendulum-blowup': the state became NaN or infinite"),
                       PlantError);
  s.samples_per_cell = 4;
  CHECK_THROWS_WITH_AS(solve(s), doctest::Contains("deriv() is not finite"), PlantError);
}

TEST_CASE("an incomplete declaration is refused with the plant and the piece") {
  CHECK_THROWS_WITH_AS(describe<OneAxisShort>("OneAxisShort", "x.hpp"),
                       doctest::Contains("declares 1 axes but kDims = 2"), PlantError);
  register_test_plants();
  // A name is registered once.
  CHECK_THROWS_WITH_AS(register_plants({describe<LatticeCart>("LatticeCart", "again.hpp")}),
                       doctest::Contains("the name is taken"), PlantError);
}

TEST_CASE("a parameter outside its valid range is refused at its file:line:key") {
  const std::string base = to_toml(preset("acrobot"));
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = base;
    const size_t at = t.find(from);
    REQUIRE(at != std::string::npos);
    return t.replace(at, from.size(), to);
  };
  CHECK_THROWS_WITH_AS(parse_spec(with("l2 = 2.0", "l2 = 0.0"), "a.toml"),
                       doctest::Contains("a.toml:10:6: plant_params.l2: must be > 0 (got 0)"), SpecError);
  CHECK_THROWS_WITH_AS(parse_spec(with("m1 = 1.0", "m1 = -1.0"), "a.toml"),
                       doctest::Contains("plant_params.m1: must be > 0 (got -1)"), SpecError);
  CHECK_THROWS_WITH_AS(parse_spec(with("velocity_tolerance = 10.0", "velocity_tolerance = -1.0"), "a.toml"),
                       doctest::Contains("goal.velocity_tolerance: must be > 0"), SpecError);
  CHECK_NOTHROW(parse_spec(base, "a.toml"));
}

TEST_CASE("a linear axis is in the plant's unit, and only bounded axes saturate") {
  const ProblemSpec s = lattice_spec();
  const std::string text = to_toml(s);
  CHECK(text.find("unit = \"m/s\"") != std::string::npos);
  CHECK(text.find("bounds = \"saturate\"") != std::string::npos);
  const ProblemSpec back = parse_spec(text, "lattice.toml");
  CHECK(back.axes[0].saturate);
  CHECK_FALSE(back.axes[0].degrees);
  CHECK(spec_hash(back) == spec_hash(s));
  std::string deg = text;
  deg.replace(deg.find("unit = \"m\""), 10, "unit = \"deg\"");
  CHECK_THROWS_WITH_AS(parse_spec(deg, "lattice.toml"), doctest::Contains("is in \"m\""), SpecError);
  // Angles wrap: saturating one is refused.
  std::string pend = to_toml(preset("pendulum"));
  pend.insert(pend.find("min = 5.0"), "bounds = \"saturate\"\n");
  CHECK_THROWS_WITH_AS(parse_spec(pend, "p.toml"), doctest::Contains("only a bounded axis can saturate"), SpecError);
}

TEST_CASE("an angle gridded over (-180, 180] solves as the same angle over [0, 360)") {
  ProblemSpec a = preset("pendulum");
  a.samples_per_cell = 1;
  a.axes[0].kind = AxisKind::periodic;
  ProblemSpec b = a;
  a.axes[0].min = 0.0, a.axes[0].max = 350.0;
  b.axes[0].min = -170.0, b.axes[0].max = 180.0;
  validate(a);
  validate(b);
  const SolveResult ra = solve(a), rb = solve(b);
  const GridSpec ga = grid_of(a), gb = grid_of(b);
  REQUIRE(grid_size(ga) == grid_size(gb));
  double worst = 0;
  int disagree = 0;
  for (uint32_t i = 0; i < grid_size(ga); ++i) {
    float x[4] = {0, 0, 0, 0};
    node_state(ga, i, x);
    const NodeRef j = nearest_node(gb, x);
    REQUIRE(j.status == Status::ok);
    worst = std::max(worst, static_cast<double>(std::fabs(ra.values[i] - rb.values[j.index])));
    disagree += ra.policy[i] != rb.policy[j.index];
  }
  MESSAGE("[0, 360) vs (-180, 180]: max |dV| " << worst << ", disagreements " << disagree);
  CHECK(worst < 0.5);
  CHECK(disagree <= static_cast<int>(grid_size(ga)) / 200);
}

TEST_CASE("tern sim fails a trial whose true state leaves the plant's physical limits") {
  const ProblemSpec s = preset("cartpole");
  sim::Simulator simulator(s);
  REQUIRE(simulator.has_limits());
  sim::SimSettings set = sim::default_settings(s);
  set.trials = 20;
  // A deliberately bad policy: full force in the stored half (the mirror half pushes the
  // other way). The cart runs off the track in most trials.
  const sim::PolicyImage push = sim::make_policy_image(s, std::vector<int8_t>(grid_size(grid_of(s)), 1));
  const sim::RunResult bad = simulator.run(push.view(), set);
  CHECK(bad.summary.successes == 0);
  CHECK(bad.summary.left_limits >= 15);
  for (const sim::TrialResult& t : bad.trials) CHECK(t.left_limits == (std::fabs(t.x_end[0]) > 2.4));
  // The solved policy stays on the track.
  const SolveResult r = solve(s);
  const sim::PolicyImage good = sim::make_policy_image(s, r.policy);
  const sim::RunResult ok = simulator.run(good.view(), set);
  CHECK(ok.summary.successes == 20);
  CHECK(ok.summary.left_limits == 0);
}

TEST_CASE("tern sim steps a discrete plant once per hold at the policy's rate") {
  const ProblemSpec s = lattice_spec();
  const sim::SimSettings set = sim::resolve_sim_options(sim::SimCliOptions{}, s);  // tern sim's defaults
  sim::check_settings(set, s);
  sim::Simulator simulator(s);
  CHECK(simulator.plant_step_for(set) == s.dt);  // the solver's step, not 1 ms
  sim::SimSettings fast = set;
  fast.rate_hz = 10.0 / s.dt;
  CHECK(simulator.plant_step_for(fast) == doctest::Approx(s.dt / 10));  // never more than one period
  // From a node, the simulated cart follows the solver's lattice exactly: it reaches the goal in
  // as many holds as the solve's value says.
  const SolveResult r = solve(s);
  const sim::PolicyImage image = sim::make_policy_image(s, r.policy);
  sim::SimSettings one = set;
  one.trials = 1;
  one.init_lo[0] = one.init_hi[0] = 3.0;
  one.init_lo[1] = one.init_hi[1] = -1.0;
  const sim::TrialResult t = simulator.trial(image.view(), one, 0);
  REQUIRE(t.success);
  const GridSpec g = grid_of(s);
  float x[4] = {3.0f, -1.0f, 0, 0};
  const double holds = 1 + std::log(r.values[nearest_node(g, x).index] / 1000.0) / std::log(0.9);
  CHECK(t.t_goal == doctest::Approx(holds * s.dt));
}
