// What a solve produces, as the artifact stores it: the per-sweep log, the admissible
// action bits and the solve's result. Upstream of the artifact (which stores these) and
// of the encoders (which read the admissible sets); the solver fills them in.
#pragma once

#include <cstdint>
#include <vector>

namespace tern::gen {

// One record per value-iteration sweep. Deterministic fields only: timings are
// kept apart (SolveResult::sweep_seconds) so that artifacts stay byte-identical across runs.
struct SweepRecord {
  uint32_t sweep = 0;
  float max_delta = 0;       // max |V_{k+1} - V_k|
  uint32_t changed = 0;      // nodes whose greedy action changed in this sweep
};

// Per-node admissible-action bits: the actions whose Q-value is within the spec's
// admissible_delta of the best, among which a compressor may choose.
inline constexpr uint8_t kAdmitNeg = 1, kAdmitZero = 2, kAdmitPos = 4;

struct TransitionStats {
  uint64_t transitions = 0, goal = 0, out = 0;
  uint64_t substeps_total = 0;  // sum over batches x actions of sub-steps used
  uint32_t substeps_max = 0;
  double seconds = 0;
  // The holds that meet the goal, by the start node's index along the first axis (a
  // solve's own nodes; where the slab sweeps start, SweepOrder::slabs).
  std::vector<uint64_t> goal_by_index;
};

// What one sweep moves through memory, counted from the tables it reads (a model of
// the traffic, not a hardware counter): the arrays it streams in order, and the corner
// values its interpolations gather (most of which the caches serve).
struct SweepTraffic {
  uint64_t state_actions = 0;   // (node, action) backups per sweep, over every parameter set
  uint64_t streamed_bytes = 0;  // successor rows, node and index maps, policy, each node's value read and written
  uint64_t gathered_bytes = 0;  // corner values read by the interpolations (2^D per non-terminal successor)
};

// The care region a solve marked (spec.care, tern/gen/care.hpp).
struct CareStats {
  uint32_t nodes = 0;       // in the region (every node when spec.care is empty)
  uint32_t core_nodes = 0;  // of them, the ones a run looked up (the rest: the shell)
  uint32_t runs = 0;        // closed-loop runs (trials x rates)
  uint32_t reached = 0;     // of them, the ones that reached the goal (or started in it)
  uint64_t lookups = 0;     // control ticks over all runs
  double seconds = 0;
};

struct SolveResult {
  std::vector<float> values;     // per node
  std::vector<int8_t> policy;    // per node: -1, 0, +1
  // Per node: kAdmit* bits, the actions within the spec's margin of the best (admissible_delta
  // or admissible_holds); with a care region, the shell's margin there and all three outside.
  std::vector<uint8_t> admissible;
  std::vector<SweepRecord> log;
  std::vector<double> sweep_seconds;  // full sweeps
  double evaluation_seconds = 0;      // all held sweeps
  TransitionStats transition_stats;
  CareStats care;              // with spec.care: outside the region every action is admissible
  uint32_t dynamic_nodes = 0;  // nodes with a non-terminal successor (the ones swept)
  SweepTraffic traffic;        // per sweep
  uint32_t sweeps = 0;             // full sweeps (the max over actions), the ones the log records
  uint32_t evaluation_sweeps = 0;  // sweeps with the best actions held (spec.evaluation_sweeps after each full one)
  // sweep_order = "slabs": the first axis's indices (of the slabs with swept nodes) in the
  // order every sweep backs them up.
  std::vector<uint32_t> slab_order;
  bool converged = false;
  bool interrupted = false;  // stop_requested() ended the solve early; values are partial
  double total_seconds = 0;
};

}  // namespace tern::gen
