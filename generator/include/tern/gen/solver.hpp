// Value iteration: precomputed transitions, Jacobi sweeps over float32 values.
// What a value means is the spec's `value`: a discounted reward (gamma, rewards) or
// minus the holds to the goal (steps mode, clamped at -horizon; see spec.hpp).
//
// Deterministic by construction: every node's backup reads only the previous
// sweep's values and is computed by the same code whatever the thread count; the
// reductions are max and integer sums. Same spec -> bit-identical values and policy.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tern/gen/huge_buffer.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solution.hpp"
#include "tern/gen/spec.hpp"

namespace tern::gen {

class Exchange;  // tern/gen/exchange.hpp

inline constexpr int kActions = 3;  // index 0: -torque, 1: 0, 2: +torque
inline constexpr int8_t action_sign(int a) { return static_cast<int8_t>(a - 1); }

// The value array carries ghost layers so that every interpolation is a fixed
// stencil of 2^D corners at base + offsets: one layer each side of the mirror axis
// (holding the mirrored images of the first and last nodes) and one at the top of
// each periodic axis (a copy of node 0).
struct ExtendedLayout {
  uint32_t dims = 0;
  uint32_t count[kMaxAxes] = {1, 1, 1, 1};   // extended counts
  uint32_t offset[kMaxAxes] = {0, 0, 0, 0};  // index of real node 0 along each axis
  uint32_t stride[kMaxAxes] = {0, 0, 0, 0};
  size_t size = 0;
};
ExtendedLayout extended_layout(const GridSpec& g);
// Extended index of a real node (flat, last axis fastest).
uint32_t extended_index(const GridSpec& g, const ExtendedLayout& e, uint32_t node);
// The values of real nodes [first, last) out of an extended array, in node order, and
// back into one (ghost slots untouched): row by row along the last axis, which both
// layouts keep contiguous.
void copy_out_of_extended(const GridSpec& g, const ExtendedLayout& e, const float* extended, uint32_t first,
                          uint32_t last, float* out);
void copy_into_extended(const GridSpec& g, const ExtendedLayout& e, const float* values, uint32_t first,
                        uint32_t last, float* extended);

// A successor: the extended index of its cell's lowest corner and the fractions
// along each axis (q / 65535), or a terminal marker.
struct Successor {
  uint32_t base;
  uint16_t frac[kMaxAxes];
};
inline constexpr uint32_t kSuccGoal = 0xFFFFFFFEu;
inline constexpr uint32_t kSuccOut = 0xFFFFFFFFu;

// Where a continuous end-of-hold state lands on the grid (uses the runtime's fold
// and locate). Returns kSuccOut when a bounded coordinate is outside the grid.
Successor encode_successor(const GridSpec& g, const ExtendedLayout& e, const float* x);
// encode_successor of each of a batch's kLanes lanes into out[0 .. kLanes), bit for bit
// (tests/test_successor_encoding.cpp), as loops over the lanes that the compiler can
// vectorise: called lane by lane, the scalar one took 4% of the acrobot's transitions.
// Any float is fine, NaN included: such a lane gets kSuccOut, as encode_successor gives.
void encode_successors(const GridSpec& g, const ExtendedLayout& e, const Batch& b, Successor* out);

struct Transitions {
  HugeBuffer<Successor> succ;  // [node * kActions + action]
  TransitionStats stats;
};

// Stochastic backups (samples_per_cell K > 1): each node stands for its whole cell,
// so a backup averages over K sample points spread over the cell, each integrated
// over the hold. Samples that land on the same corners have their weights merged,
// so a (node, action) keeps one sparse row of (corner, weight) pairs whatever K is.
struct SparseTransitions {
  // Rows live in blocks of block_nodes consecutive nodes (each block filled by one
  // work item and kept as it is, so no stitching copy doubles the memory); within a
  // block, row j = action * nodes_in_block + local node.
  //
  // A row's entries are 4 bytes each, corners in increasing order: a word
  // (delta << 16) | weight, delta the step from the previous corner and weight the
  // probability mass in units of 1/65535. Delta 0 escapes: the next word is the corner
  // itself (each row's first corner, and steps of 65,536 or more). The weights are
  // rounded along the row's running sum, so the row's mass is off by under half a unit
  // and each entry by under one; entries that round to 0 are dropped.
  static constexpr float kWeightUnit = 1.0f / 65535.0f;
  struct Block {
    std::vector<uint32_t> start;   // first word of each row; size rows + 1
    std::vector<uint32_t> word;    // the rows' entries
    std::vector<float> terminal;   // per row: expected terminal reward
  };
  struct Row {
    const uint32_t* word;
    uint32_t words;  // 0: every sample ends in the goal or leaves
    float terminal;
    // f(corner, weight in units of kWeightUnit) for each entry, corners increasing.
    template <class F>
    void for_each(F&& f) const {
      uint32_t corner = 0;
      for (uint32_t j = 0; j < words; ++j) {
        const uint32_t w = word[j];
        const uint32_t delta = w >> 16;
        corner = delta == 0 ? word[++j] : corner + delta;
        f(corner, w & 0xFFFFu);
      }
    }
  };
  uint32_t block_nodes = 64;
  std::vector<Block> blocks;
  TransitionStats stats;

  Row row(size_t node, int action) const {
    const Block& b = blocks[node / block_nodes];
    const size_t nodes_in = b.terminal.size() / 3;
    const size_t j = static_cast<size_t>(action) * nodes_in + node % block_nodes;
    return Row{b.word.data() + b.start[j], b.start[j + 1] - b.start[j], b.terminal[j]};
  }
  uint64_t words() const {
    uint64_t w = 0;
    for (const Block& b : blocks) w += b.word.size();
    return w;
  }
};

// K sample offsets in units of one grid step, each coordinate in (-0.5, 0.5):
// sub-cell centres when K = 2^m (m <= D, axes split in order), else a Halton set.
std::vector<float> sample_offsets(uint32_t dims, uint32_t k);
// The radical inverse of n in `base` (in [0, 1)): coordinate `base` of the n-th Halton point.
double radical_inverse(uint32_t n, uint32_t base);

struct SweepProgress {
  SweepRecord record;
  double seconds = 0;        // this sweep
  double elapsed = 0;        // since the solve started (transitions included)
  uint32_t max_sweeps = 0;
};

// Everything a solve needs to continue after sweep `sweeps`: with the same spec,
// a resumed solve ends bit-identical to an uninterrupted one.
struct SolveState {
  uint64_t spec_hash = 0;
  uint32_t sweeps = 0;
  std::vector<float> values;    // the ghost-extended value array after `sweeps`
  std::vector<int8_t> policy;   // greedy actions of the last sweep (for the changed counts)
  std::vector<SweepRecord> log;
};

struct SolveOptions {
  int threads = 0;  // 0: all cores
  std::function<void(const char* phase, double fraction)> on_phase;
  std::function<void(const SweepProgress&)> on_sweep;
  // Resume from this state (its spec_hash must match the spec).
  const SolveState* resume = nullptr;
  // Called after a sweep when checkpoint_seconds have passed since the last call,
  // and when stop_requested() turns true (the solve then returns, interrupted).
  double checkpoint_seconds = 0;  // 0: never
  std::function<void(const SolveState&)> on_checkpoint;
  std::function<bool()> stop_requested;
  // Distributed solve (docs/DISTRIBUTED.md): this process is one rank of several; it
  // computes and sweeps its node_range() only, and solve() returns the whole result on
  // rank 0 (the others: policy, values, admissible not filled). Checkpoints reach
  // on_checkpoint on rank 0 only, whole, as a single process writes them. null: alone.
  Exchange* exchange = nullptr;
};

// Bytes the solve will allocate, for refusing grids that do not fit (before allocating);
// with `ranks` processes, the most any one of them allocates.
// Deterministic grids keep the transitions of their swept nodes only (a non-terminal
// successor for some action), which the estimate predicts from a sample of holds
// (about 1/256 of the transitions' work, remembered for the last spec asked).
uint64_t solve_memory_bytes(const ProblemSpec& spec, int ranks = 1);

// The swept nodes the memory estimate counts: a sampled prediction of a solve's
// dynamic_nodes.
uint64_t estimated_swept_nodes(const ProblemSpec& spec);

Transitions compute_transitions(const ProblemSpec& spec, const Plant& plant, const SolveOptions& opt);
SparseTransitions compute_sparse_transitions(const ProblemSpec& spec, const Plant& plant, const SolveOptions& opt);
// The same over robust parameter sets (one plant per set): every (sample, set) pair
// weighs 1 / (K * sets), so a row is the mean over the sets of each set's cell average.
SparseTransitions compute_sparse_transitions(const ProblemSpec& spec, const std::vector<const Plant*>& plants,
                                             const SolveOptions& opt);

// One plant per robust parameter set (robust_param_sets): the spec's own first.
std::vector<std::unique_ptr<Plant>> make_set_plants(const ProblemSpec& spec);
SolveResult solve(const ProblemSpec& spec, const SolveOptions& opt = {});

// Greedy action with symmetric tie-breaking: exact ties prefer 0, and a tie between
// -torque and +torque (which no mirror-symmetric rule can split) also gives 0.
inline int8_t greedy_action(const float* q) {
  const float best = q[0] > q[1] ? (q[0] > q[2] ? q[0] : q[2]) : (q[1] > q[2] ? q[1] : q[2]);
  if (q[1] == best) return 0;
  if (q[0] == best && q[2] == best) return 0;
  return q[0] == best ? -1 : 1;
}

// Steps mode (ProblemSpec::value): Q-values are whole holds, so exact ties are the
// rule, and a tie between -torque and +torque with 0 worse is a real one, where
// greedy_action's 0 would not be optimal. Ties prefer 0 when 0 is among the best,
// else +torque. (A node on a mirror seam that is its own reflection still gets 0.)
inline int8_t greedy_action_steps(const float* q) {
  const float best = q[0] > q[1] ? (q[0] > q[2] ? q[0] : q[2]) : (q[1] > q[2] ? q[1] : q[2]);
  if (q[1] == best) return 0;
  return q[2] == best ? 1 : -1;
}

}  // namespace tern::gen
