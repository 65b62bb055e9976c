// Problem specs: presets, canonical TOML round trip, hashing, and one table of bad
// specs whose messages must name the right key on the right line.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "tern/gen/spec.hpp"

using namespace tern;
using namespace tern::gen;

namespace {

// Field-by-field equality; doubles compared exactly (the round trip must be exact).
void check_equal(const ProblemSpec& a, const ProblemSpec& b) {
  CHECK(a.name == b.name);
  CHECK(a.plant == b.plant);
  CHECK(a.plant_params == b.plant_params);
  CHECK(a.goal_params == b.goal_params);
  REQUIRE(a.axes.size() == b.axes.size());
  for (size_t i = 0; i < a.axes.size(); ++i) {
    CAPTURE(i);
    CHECK(a.axes[i].name == b.axes[i].name);
    CHECK(a.axes[i].kind == b.axes[i].kind);
    CHECK(a.axes[i].degrees == b.axes[i].degrees);
    CHECK(a.axes[i].min == b.axes[i].min);
    CHECK(a.axes[i].max == b.axes[i].max);
    CHECK(a.axes[i].step == b.axes[i].step);
  }
  CHECK(a.torque == b.torque);
  CHECK(a.dt == b.dt);
  CHECK(a.substeps_min == b.substeps_min);
  CHECK(a.substeps_max == b.substeps_max);
  CHECK(a.max_substep_angle == b.max_substep_angle);
  CHECK(a.integrator == b.integrator);
  CHECK(a.gamma == b.gamma);
  CHECK(a.epsilon == b.epsilon);
  CHECK(a.max_sweeps == b.max_sweeps);
  CHECK(a.reward_goal == b.reward_goal);
  CHECK(a.reward_out == b.reward_out);
  CHECK(a.samples_per_cell == b.samples_per_cell);
  CHECK(a.value == b.value);
  CHECK(a.horizon == b.horizon);
  CHECK(a.admissible_delta == b.admissible_delta);
  CHECK(a.admissible_holds == b.admissible_holds);
  CHECK(a.care.trials == b.care.trials);
  CHECK(a.care.rates == b.care.rates);
  CHECK(a.care.dilation == b.care.dilation);
  CHECK(a.care.shell_holds == b.care.shell_holds);
}

std::string parse_error(const std::string& text) {
  try {
    parse_spec(text, "test.toml");
  } catch (const SpecError& e) {
    return e.what();
  }
  return "";
}

// A 2-D pendulum with every table present. Line numbers matter: the cases below edit
// lines by number and expect errors on them.
const char* const kPendulum =
    "name = \"pendulum\"\n"          // 1
    "plant = \"pendulum\"\n"         // 2
    "\n"                             // 3
    "[plant_params]\n"               // 4
    "m = 1.0\n"                      // 5
    "\n"                             // 6
    "[goal]\n"                       // 7
    "angle_tolerance = 5.0\n"        // 8
    "\n"                             // 9
    "[[axis]]\n"                     // 10
    "name = \"theta\"\n"             // 11
    "kind = \"mirror\"\n"            // 12
    "unit = \"deg\"\n"               // 13
    "min = 5.0\n"                    // 14
    "max = 175.0\n"                  // 15
    "step = 10.0\n"                  // 16
    "\n"                             // 17
    "[[axis]]\n"                     // 18
    "name = \"theta_dot\"\n"         // 19
    "kind = \"bounded\"\n"           // 20
    "min = -355\n"                   // 21  (integers where floats are expected)
    "max = 355\n"                    // 22
    "step = 10\n"                    // 23
    "\n"                             // 24
    "[actions]\n"                    // 25
    "torque = 5.0\n"                 // 26
    "\n"                             // 27
    "[dynamics]\n"                   // 28
    "dt = 0.2\n"                     // 29
    "substeps_min = 4\n"             // 30
    "substeps_max = 64\n"            // 31
    "max_substep_angle = 0.1\n"     // 32
    "\n"                             // 33
    "[solver]\n"                     // 34
    "gamma = 0.9\n"                  // 35
    "epsilon = 0.001\n"              // 36
    "max_sweeps = 1000\n"            // 37
    "samples_per_cell = 16\n"         // 38
    "\n"                             // 39
    "[rewards]\n"                    // 40
    "goal = 1000.0\n"                // 41
    "out = -1000.0\n";               // 42

// The acrobot of the seed report's Table 2 with only the required keys.
const char* const kAcrobot =
    "name = \"acrobot\"\n"           // 1
    "plant = \"acrobot\"\n"          // 2
    "\n"                             // 3
    "[[axis]]\n"                     // 4
    "name = \"theta1\"\n"            // 5
    "kind = \"mirror\"\n"            // 6
    "min = 5\n"                      // 7
    "max = 175\n"                    // 8
    "step = 10\n"                    // 9
    "\n"                             // 10
    "[[axis]]\n"                     // 11
    "name = \"theta2\"\n"            // 12
    "kind = \"periodic\"\n"          // 13
    "min = 5\n"                      // 14
    "max = 355\n"                    // 15
    "step = 10\n"                    // 16
    "\n"                             // 17
    "[[axis]]\n"                     // 18
    "name = \"theta1_dot\"\n"        // 19
    "kind = \"bounded\"\n"           // 20
    "min = -715\n"                   // 21
    "max = 715\n"                    // 22
    "step = 10\n"                    // 23
    "\n"                             // 24
    "[[axis]]\n"                     // 25
    "name = \"theta2_dot\"\n"        // 26
    "kind = \"bounded\"\n"           // 27
    "min = -1615\n"                  // 28
    "max = 1615\n"                   // 29
    "step = 10\n";                   // 30

// Replaces lines first..last (1-based, inclusive) by `text`; first == 0 means text is
// the whole document.
std::string edit(const char* base, int first, int last, const std::string& text) {
  if (first == 0) return text;
  std::istringstream in(base);
  std::string out, l;
  for (int n = 1; std::getline(in, l); ++n) {
    if (n == first) out += text + (text.empty() || text.back() == '\n' ? "" : "\n");
    if (n < first || n > last) out += l + "\n";
  }
  return out;
}

struct BadCase {
  const char* what;
  const char* base;
  int first, last;    // lines replaced
  std::string text;   // their replacement
  const char* path;   // key path the message must name ("" for a syntax error)
  int line;           // line the message must point at
  const char* extra;  // another substring the message must contain (or nullptr)
};

const std::string kExtraAxis = "\n[[axis]]\nname = \"x5\"\nkind = \"bounded\"\nmin = -1\nmax = 1\nstep = 1\n";

const std::vector<BadCase>& bad_cases() {
  static const std::vector<BadCase> cases = {
      {"TOML syntax error", kPendulum, 26, 26, "torque = = 5", "", 26, "TOML syntax error"},
      {"unknown key with hint", kPendulum, 32, 32, "max_substep_angel = 0.1", "dynamics.max_substep_angel", 32,
       "did you mean 'max_substep_angle'?"},
      {"unknown table with hint", kPendulum, 34, 34, "[solvr]", "solvr", 34, "did you mean 'solver'?"},
      {"unknown top-level key", kPendulum, 2, 2, "plant = \"pendulum\"\nplnt = 3", "plnt", 3, "did you mean 'plant'?"},
      {"unknown axis key", kPendulum, 16, 16, "stp = 10.0", "axis[0].stp", 16, "did you mean 'step'?"},
      {"string where number", kPendulum, 35, 35, "gamma = \"0.9\"", "solver.gamma", 35, "string \"0.9\""},
      {"float where integer", kPendulum, 37, 37, "max_sweeps = 10.5", "solver.max_sweeps", 37, "whole number"},
      {"negative integer", kPendulum, 30, 30, "substeps_min = -1", "dynamics.substeps_min", 30, "-1"},
      {"table expected", kPendulum, 4, 5, "plant_params = 5", "plant_params", 4, "expected a table"},
      {"name not a string", kPendulum, 1, 1, "name = 5", "name", 1, "expected a string"},
      {"missing name", kPendulum, 1, 1, "", "name", 1, "missing"},
      {"missing plant", kPendulum, 2, 2, "", "plant", 1, "acrobot"},
      {"unknown plant", kPendulum, 2, 2, "plant = \"pendulm\"", "plant", 2, "did you mean 'pendulum'?"},
      {"unknown plant, no close match", kPendulum, 2, 2, "plant = \"unicycle\"", "plant", 2,
       "known plants: pendulum, acrobot, integrator, cartpole, furuta"},
      {"unknown plant parameter", kPendulum, 5, 5, "mass = 1.0", "plant_params.mass", 5, "known parameters: m, l, g"},
      {"unknown goal key", kPendulum, 8, 8, "angle_tolerence = 5.0", "goal.angle_tolerence", 8,
       "did you mean 'angle_tolerance'?"},
      {"goal parameter NaN", kPendulum, 8, 8, "angle_tolerance = nan", "goal.angle_tolerance", 8, "finite"},
      {"missing axis table", kPendulum, 0, 0, "name = \"p\"\nplant = \"pendulum\"\n", "axis", 1, "missing"},
      {"empty axis list", kPendulum, 0, 0, "name = \"p\"\nplant = \"pendulum\"\naxis = []\n", "axis", 3, "got 0"},
      {"too few axes for the plant", kAcrobot, 25, 30, "", "axis", 4, "takes 4 axes"},
      {"5 axes", kAcrobot, 30, 30, "step = 10\n" + kExtraAxis, "axis", 4, "got 5"},
      {"missing axis key", kPendulum, 16, 16, "", "axis[0].step", 10, "missing"},
      {"unknown axis kind", kPendulum, 20, 20, "kind = \"bound\"", "axis[1].kind", 20, "did you mean 'bounded'?"},
      {"unknown unit", kPendulum, 13, 13, "unit = \"deg/s\"", "axis[0].unit", 13, "\"deg\""},
      {"angle axis declared bounded", kAcrobot, 13, 13, "kind = \"bounded\"", "axis[1].kind", 13, "is an angle"},
      {"velocity axis declared periodic", kPendulum, 20, 20, "kind = \"periodic\"", "axis[1].kind", 20, "not an angle"},
      {"NaN axis value", kPendulum, 14, 14, "min = nan", "axis[0].min", 14, "got nan"},
      {"negative step", kPendulum, 23, 23, "step = -10", "axis[1].step", 23, "got -10"},
      {"zero step", kPendulum, 23, 23, "step = 0", "axis[1].step", 23, "> 0"},
      {"max below min", kPendulum, 22, 22, "max = -400", "axis[1].max", 22, "less than min"},
      {"step does not divide the range", kPendulum, 23, 23, "step = 7", "axis[1].step", 23, "whole number"},
      {"bounded axis with one node", kPendulum, 21, 22, "min = 0\nmax = 0", "axis[1].max", 22, "at least 2 nodes"},
      {"two mirror axes", kAcrobot, 13, 13, "kind = \"mirror\"", "axis[1].kind", 13, "at most one axis can be mirror"},
      {"mirror min off the fold", kPendulum, 14, 14, "min = 10.0", "axis[0].min", 14, "[0, 180 deg]"},
      {"mirror max off the fold", kPendulum, 15, 15, "max = 165.0", "axis[0].max", 15, "175"},
      {"periodic axis short of a turn", kAcrobot, 15, 15, "max = 345", "axis[1].max", 15, "exactly one turn"},
      {"periodic axis not symmetric", kAcrobot, 14, 15, "min = 0\nmax = 350", "axis[1].min", 14, "count-1-i"},
      {"bounded axis not symmetric", kPendulum, 21, 21, "min = -345", "axis[1].min", 21, "-max"},
      {"huge grid", kAcrobot, 23, 23, "step = 0.01", "axis", 4, "has 30023345952 nodes (18 x 36 x 143001 x 324)"},
      {"integrator takes no parameters", kPendulum, 0, 0,
       "name = \"i\"\nplant = \"integrator\"\n[plant_params]\nk = 1\n", "plant_params.k", 4, "takes none"},
      {"torque zero", kPendulum, 26, 26, "torque = 0", "actions.torque", 26, "> 0"},
      {"torque NaN", kPendulum, 26, 26, "torque = nan", "actions.torque", 26, "finite"},
      {"dt negative", kPendulum, 29, 29, "dt = -0.2", "dynamics.dt", 29, "> 0"},
      {"substeps_min zero", kPendulum, 30, 30, "substeps_min = 0", "dynamics.substeps_min", 30, "at least 1"},
      {"substeps_max below substeps_min", kPendulum, 31, 31, "substeps_max = 2", "dynamics.substeps_max", 31,
       "substeps_min"},
      {"substeps_max too large", kPendulum, 31, 31, "substeps_max = 200000", "dynamics.substeps_max", 31, "100000"},
      {"max_substep_angle zero", kPendulum, 32, 32, "max_substep_angle = 0.0", "dynamics.max_substep_angle", 32, "> 0"},
      {"gamma one", kPendulum, 35, 35, "gamma = 1", "solver.gamma", 35, "between 0 and 1"},
      {"gamma zero", kPendulum, 35, 35, "gamma = 0.0", "solver.gamma", 35, "between 0 and 1"},
      {"epsilon zero", kPendulum, 36, 36, "epsilon = 0", "solver.epsilon", 36, "> 0"},
      {"max_sweeps zero", kPendulum, 37, 37, "max_sweeps = 0", "solver.max_sweeps", 37, "at least 1"},
      {"samples_per_cell too large", kPendulum, 38, 38, "samples_per_cell = 5000", "solver.samples_per_cell", 38, "4096"},
      {"goal reward not above out", kPendulum, 41, 41, "goal = -2000.0", "rewards.goal", 41, "greater than rewards.out"},
      {"missing default reward compared", kPendulum, 41, 42, "out = 2000", "rewards.goal", 40, "goal = 1000"},
      {"goal reward past float's range", kPendulum, 41, 41, "goal = 1e38", "rewards.goal", 41, "(1 - gamma)"},
      {"out reward past float's range", kPendulum, 42, 42, "out = -1e35", "rewards.out", 42, "+-1e+29"},
  };
  return cases;
}

}  // namespace

TEST_CASE("presets have the seed report's grids and validate") {
  REQUIRE(preset_names() ==
          std::vector<std::string>{"pendulum", "pendulum-4d", "acrobot", "acrobot-small", "acrobot-robust",
                                   "acrobot-robust-report", "cartpole", "furuta"});
  const std::vector<std::string> names = {"pendulum", "pendulum-4d", "acrobot", "acrobot-small"};
  const uint64_t expected[] = {1296, 3359232, 30233088, 1889568};  // acrobot-small: 16.0x fewer
  for (size_t i = 0; i < names.size(); ++i) {
    CAPTURE(names[i]);
    const ProblemSpec s = preset(names[i]);
    CHECK_NOTHROW(validate(s));
    CHECK(s.name == names[i]);
    CHECK(node_count(s) == expected[i]);
    const GridSpec g = grid_of(s);
    CHECK(g.dims == s.axes.size());
    CHECK(grid_size(g) == expected[i]);
    CHECK(s.torque == 5.0);
    CHECK(s.dt == 0.2);
    CHECK(s.gamma == 0.9);
    CHECK(s.epsilon == 0.001);
    CHECK(s.reward_goal == 1000.0);
    CHECK(s.reward_out == -1000.0);
    CHECK(s.max_sweeps == 1000);
    CHECK(mirror_axis(g) == 0);
    const double step_deg = names[i] == "acrobot-small" ? 20.0 : 10.0;
    CHECK(g.axis[0].min == doctest::Approx(step_deg / 2 * M_PI / 180.0));
    CHECK(g.axis[0].step == doctest::Approx(step_deg * M_PI / 180.0));
  }
  const ProblemSpec acro = preset("acrobot");
  CHECK(acro.goal_param("height") == 2.0);
  CHECK(acro.goal_param("velocity_tolerance") == 10.0);
  CHECK(acro.param("l2") == 2.0);  // plant default filled in
  CHECK(acro.axes[3].count() == 324);
  CHECK(acro.axes[2].count() == 144);
  CHECK(acro.axes[1].kind == AxisKind::periodic);
  const ProblemSpec pend = preset("pendulum");
  CHECK(pend.goal_param("angle_tolerance") == 5.0);
  CHECK(pend.goal_param("velocity_tolerance") == 5.0);
  CHECK_THROWS_AS(pend.param("mass"), SpecError);
  CHECK_THROWS_AS(pend.goal_param("height"), SpecError);
  CHECK_THROWS_WITH_AS(preset("acrobat"), doctest::Contains("did you mean 'acrobot'?"), SpecError);
}

TEST_CASE("the cart-pole and Furuta presets: their plants' defaults, linear axes in the plant's units") {
  const ProblemSpec cp = preset("cartpole");
  CHECK(cp.plant == "cartpole");
  CHECK(node_count(cp) == 17u * 24u * 29u * 37u);
  CHECK(cp.torque == 10.0);
  CHECK(cp.dt == 0.05);
  CHECK(cp.param("mc") == 1.0);
  CHECK(cp.param("l") == 0.5);
  CHECK(cp.goal_param("angle_tolerance") == 12.0);
  CHECK(cp.goal_param("cart_velocity_tolerance") == 0.5);
  CHECK_FALSE(cp.axes[0].degrees);  // x in m: as written
  CHECK(cp.axes[0].max_rad() == 2.4);
  CHECK_FALSE(cp.axes[2].degrees);  // x_dot in m/s
  CHECK(cp.axes[1].kind == AxisKind::mirror);
  CHECK(mirror_axis(grid_of(cp)) == 1);

  const ProblemSpec fu = preset("furuta");
  CHECK(fu.plant == "furuta");
  CHECK(node_count(fu) == 1u * 36u * 49u * 105u);
  CHECK(fu.torque == 10.0);  // volts
  CHECK(fu.dt == 0.02);
  CHECK(fu.param("rm") == 8.4);
  CHECK(fu.goal_param("angle_tolerance") == 5.0);
  CHECK(fu.axes[0].kind == AxisKind::periodic);
  CHECK(fu.axes[0].count() == 1);  // the arm angle: one node, a full turn
  CHECK(mirror_axis(grid_of(fu)) == 1);
  // The plant's own default problem is the preset's grid, less the solver's settings.
  for (const char* name : {"cartpole", "furuta"}) {
    CAPTURE(name);
    const ProblemSpec d = default_spec(name, 4), p = preset(name);
    for (size_t i = 0; i < 4; ++i) {
      CHECK(d.axes[i].kind == p.axes[i].kind);
      CHECK(d.axes[i].degrees == p.axes[i].degrees);
      CHECK(d.axes[i].min == p.axes[i].min);
      CHECK(d.axes[i].max == p.axes[i].max);
      CHECK(d.axes[i].step == p.axes[i].step);
    }
    CHECK(d.torque == p.torque);
    CHECK(d.dt == p.dt);
  }
}

TEST_CASE("a minimal file takes every default and equals the preset") {
  // The presets choose admissible_delta (or holds, and a care region) for their
  // compressed tables; the files leave them out, so they take the struct's defaults.
  ProblemSpec acro = parse_spec(kAcrobot, "acrobot.toml"), pend = parse_spec(kPendulum, "pendulum.toml");
  CHECK(acro.admissible_delta == ProblemSpec{}.admissible_delta);
  CHECK(pend.admissible_delta == ProblemSpec{}.admissible_delta);
  acro.admissible_delta = preset("acrobot").admissible_delta;
  pend.admissible_delta = preset("pendulum").admissible_delta;
  acro.admissible_holds = preset("acrobot").admissible_holds;
  pend.admissible_holds = preset("pendulum").admissible_holds;
  acro.care = preset("acrobot").care;  // and its care region
  check_equal(acro, preset("acrobot"));
  check_equal(pend, preset("pendulum"));
}

TEST_CASE("to_toml round-trips every preset exactly") {
  for (const std::string& n : preset_names()) {
    CAPTURE(n);
    const ProblemSpec s = preset(n);
    const std::string text = to_toml(s);
    const ProblemSpec back = parse_spec(text, n + ".toml");
    check_equal(s, back);
    CHECK(to_toml(back) == text);
    CHECK(text.rfind("# tern problem spec\nname = \"" + n + "\"\n", 0) == 0);
  }
  // The documented layout, comments included.
  const std::string t = to_toml(preset("acrobot"));
  CHECK(t.find("plant = \"acrobot\"            # a registered plant\n") != std::string::npos);
  CHECK(t.find("[[axis]]                     # one per state dimension, in the plant's state order, 1 to 4 of them\n"
               "name = \"theta1\"\nkind = \"mirror\"              # mirror | periodic | bounded\n"
               "unit = \"deg\"                 # deg (deg or deg/s) | rad ; default deg\n"
               "min = 5.0\nmax = 175.0\nstep = 10.0\n") != std::string::npos);
  CHECK(t.find("[dynamics]\ndt = 0.2                     # hold time [s]\nsubsteps_min = 4\nsubsteps_max = 64\n"
               "max_substep_angle = 0.1      # [rad]\n") != std::string::npos);
  CHECK(t.find("[rewards]\ngoal = 1000.0\nout = -1000.0\n") != std::string::npos);
}

TEST_CASE("to_toml round-trips awkward numbers and strings") {
  ProblemSpec s = preset("pendulum");
  s.name = "tab\there \"quoted\" back\\slash\nnewline \x01 ünïcode";
  s.torque = 0.1 + 0.2;  // 0.30000000000000004 needs 17 digits
  s.dt = 1.0 / 3.0;
  s.epsilon = 1e-300;
  s.reward_goal = 1.0000000000000002e28;  // 17 digits, and as large as the values allow (within 1e30 (1 - gamma))
  s.reward_out = -0.0;
  s.max_substep_angle = 5e-324;  // smallest subnormal
  s.plant_params = {{"g", 9.81}, {"m", 2.5}, {"l", 0.75}};  // out of declared order
  s.axes[0].degrees = false;
  s.axes[0].step = M_PI / 9;
  s.axes[0].min = M_PI / 18;
  s.axes[0].max = M_PI - M_PI / 18;
  REQUIRE_NOTHROW(validate(s));
  const std::string text = to_toml(s);
  CHECK(text.find("torque = 0.30000000000000004") != std::string::npos);
  CHECK(text.find("out = 0.0\n") != std::string::npos);  // -0 prints as 0: one canonical spelling
  const ProblemSpec back = parse_spec(text, "awkward.toml");
  CHECK(back.plant_params == NamedValues{{"m", 2.5}, {"l", 0.75}, {"g", 9.81}, {"b", 0.0}, {"cf", 0.0}});  // declared order
  s.plant_params = back.plant_params;
  check_equal(s, back);
  CHECK(to_toml(back) == text);
  CHECK(spec_hash(back) == spec_hash(s));
}

TEST_CASE("spec_hash is stable and tells specs apart") {
  const ProblemSpec a = preset("acrobot");
  CHECK(spec_hash(a) == spec_hash(preset("acrobot")));
  CHECK(spec_hash(a) == spec_hash(parse_spec(to_toml(a), "x")));
  // FNV-1a 64 of the canonical text, computed independently.
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : to_toml(a)) h = (h ^ c) * 1099511628211ull;
  CHECK(spec_hash(a) == h);

  CHECK(spec_hash(preset("pendulum")) != spec_hash(preset("pendulum-4d")));
  CHECK(spec_hash(preset("pendulum")) != spec_hash(a));
  ProblemSpec b = a;
  b.torque = 5.000000000000001;
  CHECK(spec_hash(b) != spec_hash(a));
  b = a;
  b.plant_params[0].second = 1.5;
  CHECK(spec_hash(b) != spec_hash(a));
  b = a;
  b.axes[3].kind = AxisKind::periodic;  // hash does not validate; any difference shows
  CHECK(spec_hash(b) != spec_hash(a));
}

TEST_CASE("same_problem: only the name and how the problem is solved may differ") {
  const ProblemSpec a = preset("acrobot");
  CHECK(same_problem(a, a));
  ProblemSpec b = a;
  b.name = "acrobot-rk8-slabs";
  b.integrator = Integrator::rk8;
  b.substeps_min = 1;
  b.max_substep_angle = 0.6;
  b.sweep_order = SweepOrder::slabs;
  b.evaluation_sweeps = 2;
  CHECK(same_problem(b, a));
  CHECK(same_problem(a, b));
  CHECK_FALSE(same_problem(a, preset("acrobot-small")));  // another grid
  ProblemSpec merged = preset("acrobot-small");
  merged.stochastic_rows = StochasticRows::merged;  // the K samples' rows kept another way
  CHECK(same_problem(merged, preset("acrobot-small")));
  ProblemSpec c = b;
  c.epsilon = 0.01;  // a looser stop is another answer, not another method
  CHECK_FALSE(same_problem(c, a));
  c = b;
  c.torque = 4.0;
  CHECK_FALSE(same_problem(c, a));
  c = b;
  c.care.trials = 16;
  CHECK_FALSE(same_problem(c, a));
  c = b;
  c.samples_per_cell = 4;
  CHECK_FALSE(same_problem(c, a));
  // The specs behind the README's fastest solver rows pose their presets' problems.
  CHECK(same_problem(load_spec_file(TERN_SOURCE_DIR "/docs/figures/solver/acrobot-rk8-slabs.toml"), a));
  CHECK(same_problem(load_spec_file(TERN_SOURCE_DIR "/docs/figures/solver/pendulum-4d-slabs.toml"),
                     preset("pendulum-4d")));
  CHECK(same_problem(load_spec_file(TERN_SOURCE_DIR "/docs/figures/solver/acrobot-small-rk8-slabs.toml"),
                     preset("acrobot-small")));
}

TEST_CASE("bad specs: the message names the key and the line") {
  const auto& cases = bad_cases();
  CHECK(cases.size() >= 25);
  for (const BadCase& c : cases) {
    const std::string what = c.what;
    CAPTURE(what);
    const std::string text = edit(c.base, c.first, c.last, c.text);
    const std::string msg = parse_error(text);
    CAPTURE(msg);
    REQUIRE_MESSAGE(!msg.empty(), "no error for: " << c.what << "\n" << text);
    CHECK(msg.find('\n') == std::string::npos);  // one line
    const std::string where = "test.toml:" + std::to_string(c.line) + ":";
    CHECK(msg.rfind(where, 0) == 0);
    if (*c.path) CHECK(msg.find(":" + std::string(" ") + c.path + ": ") != std::string::npos);
    if (c.extra) CHECK(msg.find(c.extra) != std::string::npos);
  }
}

TEST_CASE("bad case edits leave valid specs valid") {
  // Guards the table: the unedited bases parse, so each error comes from its edit.
  CHECK_NOTHROW(parse_spec(kPendulum, "test.toml"));
  CHECK_NOTHROW(parse_spec(kAcrobot, "test.toml"));
  CHECK(edit(kPendulum, 26, 26, "torque = 5.0") == kPendulum);
}

TEST_CASE("programmatic specs get the same messages without a file position") {
  ProblemSpec s = preset("acrobot");
  s.axes[2].step = -1;
  CHECK_THROWS_WITH_AS(validate(s), doctest::Contains("<spec>: axis[2].step: must be > 0 (got -1)"), SpecError);

  s = preset("pendulum");
  s.gamma = 1.5;
  CHECK_THROWS_WITH_AS(validate(s), doctest::Contains("<spec>: solver.gamma:"), SpecError);

  s = preset("pendulum");
  s.axes[1].kind = AxisKind::mirror;
  CHECK_THROWS_WITH_AS(validate(s), doctest::Contains("<spec>: axis[1].kind:"), SpecError);

  s = preset("pendulum");
  s.plant = "unicycle";
  CHECK_THROWS_WITH_AS(validate(s), doctest::Contains("<spec>: plant: unknown plant"), SpecError);

  // Built in code without parameters: validate says what is missing, fill_defaults fixes it.
  ProblemSpec t;
  t.name = "integrator";
  t.plant = "integrator";
  AxisSpec x;
  x.name = "x";
  x.kind = AxisKind::bounded;
  x.min = -1;
  x.max = 1;
  x.step = 0.1;
  AxisSpec v = x;
  v.name = "v";
  t.axes = {x, v};
  CHECK_THROWS_WITH_AS(validate(t), doctest::Contains("<spec>: goal.tolerance: missing"), SpecError);
  fill_defaults(t);
  CHECK_NOTHROW(validate(t));
  CHECK(t.goal_param("tolerance") == 0.05);
  CHECK(node_count(t) == 21 * 21);
  CHECK(parse_spec(to_toml(t), "integrator.toml").axes[0].count() == 21);
  t.goal_params.emplace_back("tolerance", 0.1);
  CHECK_THROWS_WITH_AS(validate(t), doctest::Contains("goal.tolerance: given twice"), SpecError);
}

TEST_CASE("radian axes and node counts") {
  ProblemSpec s = preset("pendulum");
  s.axes[1].degrees = false;
  s.axes[1].min = -6.0;
  s.axes[1].max = 6.0;
  s.axes[1].step = 0.25;
  CHECK_NOTHROW(validate(s));
  CHECK(s.axes[1].count() == 49);
  CHECK(s.axes[1].min_rad() == -6.0);
  CHECK(s.axes[0].min_rad() == doctest::Approx(5.0 * M_PI / 180.0));
  CHECK(s.axes[0].max_rad() == doctest::Approx(175.0 * M_PI / 180.0));
  CHECK(node_count(s) == 18 * 49);

  AxisSpec bad;
  bad.min = 1;
  bad.max = 0;
  bad.step = 1;
  CHECK(bad.count() == 0);
  bad.step = std::nan("");
  CHECK(bad.count() == 0);
  ProblemSpec none;
  CHECK(node_count(none) == 0);
}

TEST_CASE("load_spec_file reads files and names the path on I/O errors") {
  const std::string path = std::string(TERN_BINARY_DIR) + "/test_spec_parsing.toml";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    REQUIRE(f);
    const std::string text = to_toml(preset("pendulum-4d"));
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
  }
  check_equal(load_spec_file(path), preset("pendulum-4d"));
  std::remove(path.c_str());

  const std::string missing = std::string(TERN_BINARY_DIR) + "/no-such-spec.toml";
  try {
    load_spec_file(missing);
    FAIL("no error");
  } catch (const SpecError&) {
    FAIL("I/O errors are not SpecErrors");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).rfind("cannot read " + missing + ": ", 0) == 0);
  }
  CHECK_THROWS_WITH_AS(load_spec_file(TERN_BINARY_DIR), doctest::Contains("cannot read"), std::runtime_error);
}

// A steps-mode spec ([solver] value = "steps"); line numbers matter.
const char* const kSteps =
    "name = \"steps\"\n"            // 1
    "plant = \"integrator\"\n"      // 2
    "\n"                             // 3
    "[[axis]]\n"                     // 4
    "name = \"x\"\n"                // 5
    "kind = \"bounded\"\n"          // 6
    "unit = \"rad\"\n"              // 7
    "min = -1.0\n"                   // 8
    "max = 1.0\n"                    // 9
    "step = 0.1\n"                   // 10
    "\n"                             // 11
    "[solver]\n"                     // 12
    "value = \"steps\"\n"           // 13
    "horizon = 500\n";               // 14

TEST_CASE("steps mode: value and horizon parse, gamma defaults to 1, and the canonical text round-trips") {
  const ProblemSpec s = parse_spec(kSteps, "steps.toml");
  CHECK(s.value == ValueKind::steps);
  CHECK(s.horizon == 500);
  CHECK(s.gamma == 1.0);
  const std::string text = to_toml(s);
  CHECK(text.find("[solver]\nvalue = \"steps\"") != std::string::npos);
  CHECK(text.find("horizon = 500") != std::string::npos);
  CHECK(text.find("gamma = 1.0\n") != std::string::npos);
  CHECK(text.find("[rewards]") == std::string::npos);  // unused in steps mode
  const ProblemSpec back = parse_spec(text, "back.toml");
  check_equal(s, back);
  CHECK(to_toml(back) == text);
  CHECK(spec_hash(back) == spec_hash(s));
  // The same spec in discounted mode is another spec.
  ProblemSpec d = s;
  d.value = ValueKind::discounted;
  d.gamma = 0.9;
  d.horizon = 1000;
  CHECK(spec_hash(d) != spec_hash(s));
  // Explicit value = "discounted" is the default, and writes neither key.
  const ProblemSpec explicit_discounted =
      parse_spec("name = \"p\"\nplant = \"pendulum\"\n[[axis]]\nname = \"t\"\nkind = \"mirror\"\nmin = 5\nmax = 175\n"
                 "step = 10\n[[axis]]\nname = \"v\"\nkind = \"bounded\"\nmin = -355\nmax = 355\nstep = 10\n"
                 "[solver]\nvalue = \"discounted\"\n",
                 "d.toml");
  CHECK(explicit_discounted.value == ValueKind::discounted);
  for (const std::string& n : preset_names()) {
    CAPTURE(n);
    const std::string t = to_toml(preset(n));
    CHECK(t.find("value =") == std::string::npos);  // existing specs keep their text and hash
    CHECK(t.find("horizon") == std::string::npos);
  }
}

TEST_CASE("steps mode: bad value, gamma, horizon and rewards name the key and the line") {
  const std::string base = kSteps;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = base;
    const size_t at = t.find(from);
    REQUIRE(at != std::string::npos);
    return t.replace(at, from.size(), to);
  };
  struct Case {
    const char* name;
    std::string text;
    const char* where;  // "test.toml:<line>:" and the key
    const char* what;
  };
  const std::vector<Case> cases = {
      {"unknown value", with("value = \"steps\"", "value = \"step\""), "test.toml:13:9: solver.value:",
       "did you mean 'steps'?"},
      {"value not a string", with("value = \"steps\"", "value = 1"), "test.toml:13:9: solver.value:", "expected a string"},
      {"gamma below 1", base + "gamma = 0.9\n", "test.toml:15:9: solver.gamma:", "must be 1 when solver.value = \"steps\""},
      {"horizon zero", with("horizon = 500", "horizon = 0"), "test.toml:14:11: solver.horizon:",
       "between 1 and 1000000 (got 0)"},
      {"horizon too large", with("horizon = 500", "horizon = 2000000"), "test.toml:14:11: solver.horizon:",
       "between 1 and 1000000 (got 2000000)"},
      {"horizon not whole", with("horizon = 500", "horizon = 1.5"), "test.toml:14:11: solver.horizon:",
       "expected a whole number"},
      {"horizon negative", with("horizon = 500", "horizon = -3"), "test.toml:14:11: solver.horizon:", "non-negative"},
      {"horizon in discounted mode", with("value = \"steps\"", "epsilon = 0.001"), "test.toml:14:11: solver.horizon:",
       "used only when solver.value = \"steps\""},
      {"reward goal in steps mode", base + "\n[rewards]\ngoal = 1000.0\n", "test.toml:17:8: rewards.goal:",
       "not used when solver.value = \"steps\""},
      {"reward out in steps mode", base + "\n[rewards]\nout = -5.0\n", "test.toml:17:7: rewards.out:",
       "not used when solver.value = \"steps\""},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const std::string e = parse_error(c.text);
    CAPTURE(e);
    CHECK(e.find(c.where) == 0);
    CHECK(e.find(c.what) != std::string::npos);
  }
  CHECK(parse_error(base + "\n[rewards]\n") == "");  // an empty table gives nothing: accepted
  CHECK(parse_error(base + "gamma = 1.0\n") == "");

  // Specs built in code: the same rules, without a position.
  ProblemSpec s = parse_spec(kSteps, "steps.toml");
  ProblemSpec bad = s;
  bad.gamma = 0.9;
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("<spec>: solver.gamma: must be 1"), SpecError);
  bad = s;
  bad.horizon = 0;
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("<spec>: solver.horizon:"), SpecError);
  bad = s;
  bad.reward_goal = 1.0;
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("<spec>: rewards.goal: is not used"), SpecError);
  bad = s;
  bad.reward_out = -1.0;
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("<spec>: rewards.out: is not used"), SpecError);
  bad = preset("pendulum");
  bad.horizon = 50;
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("<spec>: solver.horizon: is used only when"), SpecError);
  bad = preset("pendulum");
  bad.value = ValueKind::steps;  // gamma still 0.9
  CHECK_THROWS_WITH_AS(validate(bad), doctest::Contains("<spec>: solver.gamma: must be 1"), SpecError);
  bad.gamma = 1.0;
  CHECK_NOTHROW(validate(bad));
}

TEST_CASE("stochastic_rows: parses, round-trips, is written only when set, and bad values name the key") {
  auto with = [](const std::string& lines) {
    std::string t = kPendulum;
    const std::string key = "samples_per_cell = 16\n";
    return t.insert(t.find(key) + key.size(), lines);
  };
  const ProblemSpec s = parse_spec(with("stochastic_rows = \"samples\"\n"), "r.toml");
  CHECK(s.stochastic_rows == StochasticRows::samples);
  const std::string text = to_toml(s);
  CHECK(text.find("stochastic_rows = \"samples\"") != std::string::npos);
  CHECK(to_toml(parse_spec(text, "back.toml")) == text);
  CHECK(parse_spec(with("stochastic_rows = \"merged\"\n"), "m.toml").stochastic_rows == StochasticRows::merged);
  ProblemSpec unset = s;
  unset.stochastic_rows = StochasticRows::automatic;
  CHECK(spec_hash(unset) != spec_hash(s));
  CHECK(to_toml(unset).find("stochastic_rows") == std::string::npos);  // existing specs keep their text and hash
  CHECK(parse_error(with("stochastic_rows = \"mergd\"\n")).find("solver.stochastic_rows: unknown layout") !=
        std::string::npos);
  ProblemSpec one = s;
  one.samples_per_cell = 1;
  CHECK_THROWS_WITH_AS(validate(one), doctest::Contains("solver.stochastic_rows: is about samples_per_cell > 1"),
                       SpecError);
}

TEST_CASE("admissible_holds: parses, round-trips, is written only when set, and bad values name the key") {
  // The pendulum file with lines added to its [solver] table.
  auto with = [](const std::string& lines) {
    std::string t = kPendulum;
    const std::string key = "samples_per_cell = 16\n";
    return t.insert(t.find(key) + key.size(), lines);
  };
  const ProblemSpec s = parse_spec(with("admissible_holds = 0.5\n"), "h.toml");
  REQUIRE(s.admissible_holds);
  CHECK(*s.admissible_holds == 0.5);
  const std::string text = to_toml(s);
  CHECK(text.find("admissible_holds = 0.5") != std::string::npos);
  CHECK(text.find("admissible_delta") == std::string::npos);  // one margin, not two
  const ProblemSpec back = parse_spec(text, "back.toml");
  check_equal(s, back);
  CHECK(to_toml(back) == text);
  ProblemSpec unset = s;
  unset.admissible_holds.reset();
  CHECK(spec_hash(unset) != spec_hash(s));
  CHECK(to_toml(unset).find("admissible_holds") == std::string::npos);  // existing specs keep their text and hash
  CHECK(parse_spec(with("admissible_holds = 2\n"), "i.toml").admissible_holds == 2.0);  // an integer is fine

  CHECK(parse_error(with("admissible_holds = -1\n")).find("solver.admissible_holds: must be between 0 and 1000") !=
        std::string::npos);
  CHECK(parse_error(with("admissible_holds = nan\n")).find("solver.admissible_holds:") != std::string::npos);
  CHECK(parse_error(with("admissible_holds = \"1\"\n")).find("solver.admissible_holds: expected a number") !=
        std::string::npos);
  CHECK(parse_error(with("admissible_holds = 1\nadmissible_delta = 1\n")).find("keep one") != std::string::npos);
  ProblemSpec both = s;
  both.admissible_delta = 50;
  CHECK_THROWS_WITH_AS(validate(both), doctest::Contains("<spec>: solver.admissible_holds: is set together with"),
                       SpecError);
}

TEST_CASE("dynamics.integrator: written only when not rk4, round-trips, refused when unknown with its key") {
  ProblemSpec s = preset("acrobot");
  const std::string before = to_toml(s);
  CHECK(before.find("integrator") == std::string::npos);  // every older spec keeps its text and hash
  CHECK(parse_spec(before, "t.toml").integrator == Integrator::rk4);
  s.integrator = Integrator::rk8;
  const std::string text = to_toml(s);
  CHECK(text.find("integrator = \"rk8\"") != std::string::npos);
  CHECK(parse_spec(text, "t.toml").integrator == Integrator::rk8);
  CHECK(spec_hash(s) != spec_hash(preset("acrobot")));
  std::string bad = text;
  bad.replace(bad.find("\"rk8\""), 5, "\"rk5\"");
  try {
    parse_spec(bad, "t.toml");
    FAIL("an unknown integrator was accepted");
  } catch (const std::exception& e) {
    CHECK(std::string(e.what()).find("dynamics.integrator") != std::string::npos);
  }
}
