// Problem specs: what to solve. Parsed from TOML or taken from a built-in preset,
// validated completely before anything large is allocated.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tern/grid.hpp"

namespace tern::gen {

// A bad spec: the message names the file, line, key and what to do.
class SpecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct AxisSpec {
  std::string name;     // e.g. "theta1"
  AxisKind kind = AxisKind::bounded;
  // In the axis's own unit as written in the spec: degrees (deg, deg/s) when
  // degrees is true, else radians (rad, rad/s). Use the *_rad() accessors for math.
  // The plant's linear axes (m, m/s) are never in degrees.
  bool degrees = true;
  double min = 0, max = 0, step = 0;
  // Bounded axes: leaving [min, max] ends the hold (exit, the default) or the state is
  // clipped to it (saturate).
  bool saturate = false;
  uint32_t count() const;  // nodes from min to max inclusive (0 if the range is unusable)
  // In radians (the model's units): degrees converted, everything else as written.
  double min_rad() const { return degrees ? min * kRadPerDeg : min; }
  double max_rad() const { return degrees ? max * kRadPerDeg : max; }
  double step_rad() const { return degrees ? step * kRadPerDeg : step; }
  static constexpr double kRadPerDeg = 3.14159265358979323846 / 180.0;
};

using NamedValues = std::vector<std::pair<std::string, double>>;  // ordered as declared

// What the solver's values stand for (`[solver] value`).
enum class ValueKind : uint8_t {
  // V = reward_goal * gamma^(holds - 1) to the goal, reward_out on leaving: the seed
  // report's reading. In float32 it underflows towards 0 for long times (gamma = 0.9:
  // 1.4e-4 at 150 holds), below epsilon, and ties then break arbitrarily.
  discounted,
  // V = -(holds to the goal), clamped to >= -horizon; leaving the grid is -horizon.
  // Minimum time exactly, whatever its length (float32 holds integers to 2^24).
  steps,
};
const char* value_kind_name(ValueKind k);  // "discounted", "steps"

// The hold integrator (`[dynamics] integrator`, docs/SOLVER.md). rk4 is the default
// and, being the default, is not written to a spec: older specs keep their text and hash.
enum class Integrator : uint8_t {
  // Classical RK4, 4 derivative evaluations per sub-step; sub-steps per batch
  // clamp(ceil(dt * fastest_speed / max_substep_angle), substeps_min, substeps_max),
  // the hold integrated again with more when the speed seen grew past 1.5 times that.
  rk4,
  // Cooper-Verner 8th order, 11 evaluations per sub-step; each sub-step sized before
  // it is taken, from the fastest speed v and the largest acceleration a of the running
  // lanes then: the rest of the hold in the fewest equal parts h with
  // h * (v + 2 h a) <= max_substep_angle (and within substeps_min..substeps_max per hold).
  rk8,
};
const char* integrator_name(Integrator i);  // "rk4", "rk8"
uint32_t integrator_stages(Integrator i);   // derivative evaluations per sub-step: 4, 11

// The order in which a sweep backs its nodes up (`[solver] sweep_order`, docs/SOLVER.md).
// jacobi is the default and, being the default, is not written to a spec.
enum class SweepOrder : uint8_t {
  // Every node from the last sweep's values.
  jacobi,
  // Gauss-Seidel over the slabs of the first axis (one per index along it): one slab after
  // another in axis order from the end nearer the goal, each from this sweep's values of
  // the slabs before it. The same fixed point in fewer sweeps; results independent of the
  // thread count; one process only.
  slabs,
};
const char* sweep_order_name(SweepOrder o);  // "jacobi", "slabs"

// Model uncertainty the solve plans for (`[robust]`). Empty by default, and then not
// written at all: nominal specs keep their text and hash.
enum class RobustBackup : uint8_t {
  mean,   // Q = the mean over the parameter sets (the expected time to the goal)
  worst,  // Q = the smallest over them (every set's time bounded)
};
const char* robust_backup_name(RobustBackup b);  // "mean", "worst"

struct ParamRange {
  std::string name;  // a plant parameter
  double lo = 0, hi = 0;  // in the parameter's spec unit
};

struct RobustSpec {
  std::vector<ParamRange> params;  // in the plant's declared order
  // Parameter sets every backup covers: set 0 is the nominal model, sets 1.. a Latin
  // hypercube over the ranges (robust_param_sets). 1: the nominal model alone.
  uint32_t sets = 1;
  RobustBackup backup = RobustBackup::mean;
  // Actuation delay [s] (0..dt) the controller compensates: it predicts the measured
  // state forward over the delay with the nominal model and the commands in flight,
  // then looks the action up (`tern sim` does this by default for such a policy).
  double delay = 0;
  bool empty() const { return params.empty() && sets == 1 && backup == RobustBackup::mean && delay == 0; }
};
inline constexpr uint32_t kMaxRobustSets = 64;

// Where compressed tables must hold the policy (`[care]`): the nodes the nominal closed
// loop looks up when it starts from the plant's start box, at the listed control rates
// (the core), and the nodes within `dilation` cells of them (the shell). The core keeps
// the solver's admissible sets; the shell keeps them too, or with `shell_holds` the sets
// of that margin in holds (as admissible_holds); every other node is marked admissible
// for all three actions, so `blocks` and `runs` may store whatever compresses best
// there. Empty (trials = 0, the default): every node, and the section is not written.
struct CareSpec {
  uint32_t trials = 0;        // closed-loop runs per rate, from a Halton set over the start box
  std::vector<double> rates;  // [Hz] control rates of the runs
  uint32_t dilation = 1;      // [cells] per axis around each looked-up node
  std::optional<double> shell_holds;  // [holds] the shell's margin; unset: the solver's own
  bool empty() const { return trials == 0; }
};
inline constexpr uint32_t kMaxCareTrials = 1u << 20;
inline constexpr uint32_t kMaxCareDilation = 4;

enum class StochasticRows : uint8_t { automatic, merged, samples };

struct ProblemSpec;
// Whether a stochastic solve keeps each sample's successor (ProblemSpec::stochastic_rows,
// automatic resolved by K); false for K = 1.
bool per_sample_rows(const ProblemSpec& spec);
const char* stochastic_rows_name(StochasticRows r);  // "automatic", "merged", "samples"

struct ProblemSpec {
  std::string name;          // free text, e.g. "acrobot"
  std::string plant;         // a registered plant: "pendulum", "acrobot", ...
  NamedValues plant_params;  // every parameter of the plant, defaults filled in
  NamedValues goal_params;   // every goal parameter of the plant, defaults filled in
  std::vector<AxisSpec> axes;

  double torque = 5.0;  // actions are {-torque, 0, +torque}
  double dt = 0.2;      // hold time of one action [s]

  // Sub-steps per hold: with the default integrator (rk4) chosen per batch of states as
  // clamp(ceil(dt * fastest_speed / max_substep_angle), substeps_min, substeps_max);
  // rk8 sizes each sub-step instead (Integrator).
  uint32_t substeps_min = 4;
  uint32_t substeps_max = 64;
  double max_substep_angle = 0.1;  // [rad] travelled by the fastest joint in one sub-step
  // rk4 (the default) or rk8: see Integrator. rk8 wants a larger max_substep_angle
  // and substeps_min = 1 to pay off: 0.6 and 1 match rk4's accuracy at 0.1 and 4 on
  // the acrobot presets with about half the derivative evaluations (docs/SOLVER.md).
  Integrator integrator = Integrator::rk4;

  ValueKind value = ValueKind::discounted;
  // Steps mode only: a node that needs more than this many holds is as bad as leaving
  // the grid (value -horizon). Must stay at its default in discounted mode.
  uint32_t horizon = 1000;

  double gamma = 0.9;  // steps mode: must be 1 (a TOML spec with value = "steps" defaults it to 1)
  double epsilon = 0.001;     // stop when max |V_{k+1} - V_k| < epsilon
  uint32_t max_sweeps = 1000;
  // Modified policy iteration: after each full sweep (the max over actions), this many
  // cheaper sweeps that hold every node's best action and back up that one only. The
  // same fixed point in fewer full sweeps; 0: value iteration (each sweep a full one).
  uint32_t evaluation_sweeps = 0;
  SweepOrder sweep_order = SweepOrder::jacobi;
  // Discounted mode only (steps mode refuses them in a file, and requires the defaults in code).
  double reward_goal = 1000.0;
  double reward_out = -1000.0;  // leaving the velocity range: terminal
  uint32_t samples_per_cell = 1;
  // How a stochastic solve (samples_per_cell K > 1) keeps a (node, action)'s K holds:
  // merged, one row of the distinct corners they land on, 4 bytes each; or samples,
  // each sample's successor as a deterministic solve keeps it (12 bytes), averaged in
  // the sweep: smaller and faster up to K = 16 on the acrobot, while merged rows grow
  // slower with K. automatic: samples for K <= 16 (`[solver] stochastic_rows`, written
  // only when not automatic).
  StochasticRows stochastic_rows = StochasticRows::automatic;
  // Actions whose Q-value is within this of the best are admissible: the policy
  // compiler may pick any of them (e.g. the one that compresses best). In steps mode
  // it is in holds; below 1, every admissible action makes progress towards the goal.
  double admissible_delta = 1.0;
  // A margin in holds instead (`[solver] admissible_holds`): an action is admissible
  // when its Q-value implies at most this many holds more to the goal than the best:
  // steps mode Q >= best - m; discounted Q >= best * gamma^m for best > 0 (the goal
  // reached at most m holds later), Q >= best / gamma^m for best < 0 (the grid left at
  // most m holds sooner), Q >= 0 for best = 0. Unset: admissible_delta decides; set,
  // admissible_delta must stay at its default (one margin, not two).
  std::optional<double> admissible_holds;

  RobustSpec robust;
  CareSpec care;

  double param(std::string_view key) const;       // plant parameter by name (throws if absent)
  double goal_param(std::string_view key) const;  // goal parameter by name (throws if absent)
  bool has_goal_param(std::string_view key) const;
};

// The plant parameters of each robust parameter set (RobustSpec::sets of them): set 0
// the spec's own values; sets 1..m a Latin hypercube over the ranges (each parameter
// takes each of m evenly spaced levels from low to high once, in a fixed shuffled
// order); parameters without a range keep the spec's value.
std::vector<NamedValues> robust_param_sets(const ProblemSpec& spec);

// Parses and validates a TOML spec. `origin` names the file in error messages.
ProblemSpec parse_spec(std::string_view toml_text, std::string_view origin);
ProblemSpec load_spec_file(const std::string& path);

// The plant's own default problem for a state layout of `dims` axes (its declared
// axes, action and hold time; every other setting tern's default): `tern spec new`.
// Throws SpecError for an unknown plant or layout.
ProblemSpec default_spec(const std::string& plant, size_t dims);

// Built-in presets: "pendulum", "pendulum-4d", "acrobot", ...
std::vector<std::string> preset_names();
ProblemSpec preset(std::string_view name);  // throws SpecError for an unknown name

// Canonical TOML: parse_spec(to_toml(s)) == s, and equal specs give equal text.
std::string to_toml(const ProblemSpec& spec);

// Validation shared by parse_spec and programmatic specs (throws SpecError).
void validate(const ProblemSpec& spec);

// Adds the plant's default for every plant/goal parameter the spec lacks, keeping
// the values it has (for specs built in code). Does nothing for an unknown plant.
void fill_defaults(ProblemSpec& spec);

// Nodes of the spec's grid (product of the axis counts, saturating at UINT64_MAX);
// 0 when there are no axes or an axis is unusable.
uint64_t node_count(const ProblemSpec& spec);

// Every axis step times `factor`, the ranges adjusted to keep the grid's contract
// (mirror over [0, pi] at 0 or step/2, periodic over one turn, bounded ranges
// symmetric when they were); name suffixed "-x<factor>". Throws SpecError when the
// factor does not fit an axis.
ProblemSpec coarsen(const ProblemSpec& spec, uint32_t factor);
// The spec itself when it has at most max_nodes nodes, else the least coarsening
// that brings it there, named "<name>-quick" (`tern bench --quick`'s grids).
ProblemSpec quick_spec(const ProblemSpec& spec, uint64_t max_nodes);

// The runtime grid descriptor of a spec (float, radians).
GridSpec grid_of(const ProblemSpec& spec);

// FNV-1a 64 of to_toml(spec): identifies a spec in artifacts and headers.
uint64_t spec_hash(const ProblemSpec& spec);

// Whether a and b pose the same problem and differ at most in how it is solved: their
// names, the hold integrator and its sub-step settings (held to one accuracy by the
// integrator tests), the sweep order and the held sweeps (one fixed point), and how a
// stochastic solve keeps its samples' rows (merged or per sample). Everything
// else (plant, grid, goal, actions, hold time, rewards, epsilon, care region, ...)
// must be equal. `tern bench` judges such a spec against its preset's targets.
bool same_problem(const ProblemSpec& a, const ProblemSpec& b);

}  // namespace tern::gen
