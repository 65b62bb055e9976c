#include "tern/gen/solver.hpp"

#include "tern/gen/care.hpp"
#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/interpolate.hpp"

#include "distributed.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <type_traits>

namespace tern::gen {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

int thread_count(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

// The swept nodes (`nodes`) and their extended indices (`ext_of`), in node order.
using NodeList = UnwrittenVector<uint32_t>;

// Runs f on a thread of its own until join() when `beside`, else at once: for an array's
// zero fill, which a std::vector makes on one core and which on this machine kind is mostly
// page faults (docs/SOLVER.md, "Faulting memory in"), beside work of both cores. join()
// rethrows what f threw (std::bad_alloc); the destructor only waits.
class Beside {
 public:
  template <class F>
  Beside(bool beside, F&& f) {
    if (!beside) {
      f();
      return;
    }
    thread_ = std::thread([this, f = std::forward<F>(f)]() mutable {
      try {
        f();
      } catch (...) {
        error_ = std::current_exception();
      }
    });
  }
  Beside(const Beside&) = delete;
  Beside& operator=(const Beside&) = delete;
  ~Beside() {
    if (thread_.joinable()) thread_.join();
  }
  void join() {
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::thread thread_;
  std::exception_ptr error_;
};

// Writes to[0, n) with from's values, or with v when from is null. A fresh value array
// is written here for the first time, and on this machine kind most of that is the page
// faults (docs/SOLVER.md, "Faulting memory in"), which both cores then take.
void first_write(float* to, size_t n, const float* from, float v, int threads) {
  constexpr size_t kChunk = size_t{1} << 20;  // floats: 4 MiB, whole huge pages
  const int64_t chunks = static_cast<int64_t>((n + kChunk - 1) / kChunk);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int64_t c = 0; c < chunks; ++c) {
    const size_t a = static_cast<size_t>(c) * kChunk, b = std::min(n, a + kChunk);
    if (from) std::copy(from + a, from + b, to + a);
    else std::fill(to + a, to + b, v);
  }
}

// Ghost layer map: for each ghost slot of the extended array, in slot order, the extended
// index of the real node it mirrors or repeats. Row by row along the last axis: a row whose
// leading indices are all inside the grid has ghosts at its ends only, so each row's count
// is known beforehand and the rows are filled in parallel (serially, with the map grown
// slot by slot and a lookup per slot, it took 0.46 s of the acrobot's solve).
detail::GhostMap ghost_map(const GridSpec& g, const ExtendedLayout& e) {
  const int last = static_cast<int>(e.dims) - 1;
  const uint32_t row = e.count[last];
  const int64_t rows = static_cast<int64_t>(e.size / row);
  auto outside = [&](int d, int32_t i) { return i < 0 || i >= static_cast<int32_t>(g.axis[d].count); };
  // A row's leading indices (in node units: a ghost layer's are -1 or count).
  auto leading = [&](int64_t r, int32_t* idx) {
    bool ghost_row = false;
    for (int d = last - 1; d >= 0; --d) {
      idx[d] = static_cast<int32_t>(r % e.count[d]) - static_cast<int32_t>(e.offset[d]);
      r /= e.count[d];
      ghost_row = ghost_row || outside(d, idx[d]);
    }
    return ghost_row;
  };
  std::vector<size_t> at(static_cast<size_t>(rows) + 1, 0);  // each row's first entry
  for (int64_t r = 0; r < rows; ++r) {
    int32_t idx[kMaxAxes] = {0, 0, 0, 0};
    at[static_cast<size_t>(r) + 1] = at[static_cast<size_t>(r)] + (leading(r, idx) ? row : row - g.axis[last].count);
  }
  detail::GhostMap map(at.back());
  auto source = [&](int32_t* idx, uint32_t j) {
    idx[last] = static_cast<int32_t>(j) - static_cast<int32_t>(e.offset[last]);
    return extended_index(g, e, corner_node(g, idx).index);
  };
#pragma omp parallel for schedule(static)
  for (int64_t r = 0; r < rows; ++r) {
    int32_t idx[kMaxAxes] = {0, 0, 0, 0};
    const bool ghost_row = leading(r, idx);
    size_t k = at[static_cast<size_t>(r)];
    const uint32_t slot = static_cast<uint32_t>(static_cast<size_t>(r) * row);
    if (ghost_row && row > 1 && g.axis[last].kind == AxisKind::bounded) {
      // A whole ghost row along a bounded last axis stands for one real row, in order or
      // reversed (a mirror), so its sources step by +1 or -1: three lookups a row instead of
      // one a slot (the last one a check).
      const uint32_t first = source(idx, 0), step = source(idx, 1) - first;
      if (source(idx, row - 1) == first + (row - 1) * step) {
        for (uint32_t j = 0; j < row; ++j) map[k++] = detail::Ghost{slot + j, first + j * step};
        continue;
      }
    }
    for (uint32_t j = 0; j < row; ++j) {
      idx[last] = static_cast<int32_t>(j) - static_cast<int32_t>(e.offset[last]);
      if (!ghost_row && !outside(last, idx[last])) continue;
      map[k++] = detail::Ghost{slot + j, source(idx, j)};
    }
  }
  return map;
}

// The sweeps wait on their corner gathers once the values outgrow the caches: then each
// node's corners are requested this many swept nodes ahead, three rows a node in a full
// sweep, one in a held sweep, of the first parameter set only (the others land near them).
// Measured (docs/SOLVER.md): on the acrobot's 121 MB of values full sweeps 30-40% faster at
// 8 or 16 ahead and held sweeps 35% faster at 64 to 512; on pendulum-4d's 14 MB, full sweeps
// 7% slower, so not below kPrefetchFromBytes. Every set's rows: faster with 4 sets, but with
// 16 full sweeps slower than without prefetching.
constexpr int64_t kPrefetchAhead = 16;
constexpr int64_t kHeldPrefetchAhead = 64;
constexpr size_t kPrefetchFromBytes = size_t{32} << 20;
inline int64_t prefetch_distance(const ExtendedLayout& e, int64_t ahead) {
  return e.size * sizeof(float) > kPrefetchFromBytes ? ahead : 0;
}

// The cache lines of a cell's 2^D corners, as offsets from its base corner: corners pair
// up along the last axis (adjacent floats), one line a pair.
template <int D>
struct CornerLines {
  uint32_t off[1 << (D - 1)];
  explicit CornerLines(const ExtendedLayout& e) {
    for (int c = 0; c < (1 << (D - 1)); ++c) {
      off[c] = 0;
      for (int d = 0; d < D - 1; ++d)
        if (c & (1 << d)) off[c] += e.stride[d];
    }
  }
};

// Requests one successor's corner lines, the loop unrolled away: GCC drops __builtin_prefetch
// from a loop it vectorises, which the loop over the lines was.
template <int D>
inline void prefetch_row(const float* v, const CornerLines<D>& lines, const Successor& s) {
  if (s.base >= kSuccGoal) return;
  const float* p = v + s.base;
#pragma GCC unroll 8
  for (int c = 0; c < (1 << (D - 1)); ++c) __builtin_prefetch(p + lines.off[c]);
}

// Requests the corner lines of all three rows of swept node k (the first table's): what
// a full sweep, or any pass over every action's Q-value, reads `ahead` nodes later.
template <int D>
inline void prefetch_rows(const float* v, const CornerLines<D>& lines, const Successor* rows, int64_t k) {
  for (const Successor *row = rows + k * kActions, *end = row + kActions; row < end; ++row) prefetch_row<D>(v, lines, *row);
}

// The swept positions [first, last) a sweep backs up: all of them, or one slab's
// (sweep_order = "slabs").
struct Span {
  size_t first = 0, last = 0;
  int64_t size() const { return static_cast<int64_t>(last - first); }
};

struct SweepOut {
  float max_delta;
  uint32_t changed;
};

// How a backup turns successor values into Q-values (ProblemSpec::value).
// Discounted: Q = gamma * V(next), reward_goal / reward_out on the terminal holds.
// Steps: Q = max(-horizon, -1 + V(next)), -1 for a hold that reaches the goal (the
// hold costs 1, the goal is worth 0) and -horizon for one that leaves the grid.
struct Backup {
  bool steps = false;
  float gamma = 0, r_goal = 0, r_out = 0;
  float floor = 0;  // steps: -horizon
};
Backup backup_of(const ProblemSpec& spec) {
  Backup b;
  b.steps = spec.value == ValueKind::steps;
  b.gamma = static_cast<float>(spec.gamma);
  b.floor = -static_cast<float>(spec.horizon);
  b.r_goal = b.steps ? -1.0f : static_cast<float>(spec.reward_goal);
  b.r_out = b.steps ? b.floor : static_cast<float>(spec.reward_out);
  return b;
}

// The Q-value of one successor.
template <int D, bool Steps, bool Skip>
inline float q_one(const Successor& s, const ExtendedLayout& e, const float* v, const Backup& b) {
  if constexpr (Steps)
    return s.base == kSuccOut ? b.r_out
           : s.base == kSuccGoal ? b.r_goal
           : std::max(b.floor, -1.0f + interpolate<D, Skip>(v, e, s));
  else
    return s.base == kSuccOut ? b.r_out : s.base == kSuccGoal ? b.r_goal : b.gamma * interpolate<D, Skip>(v, e, s);
}

// Q-values of one node from the deterministic table.
template <int D, bool Steps, bool Skip>
inline void q_dense(const Successor* s, const ExtendedLayout& e, const float* v, const Backup& b, float* q) {
  for (int a = 0; a < kActions; ++a) q[a] = q_one<D, Steps, Skip>(s[a], e, v, b);
}

// An action whose Q-value is the best, for the held sweeps. Not the greedy policy's
// tie rule: that gives 0 for a tie of -torque and +torque even when 0 is worse, and
// holding 0 there would evaluate a worse action than the node's value.
inline uint8_t best_index(const float* q, float best) { return q[1] == best ? 1 : q[2] == best ? 2 : 0; }

// The probability-weighted sum of a sparse row's corner values.
inline float row_sum(const SparseTransitions::Row& r, const float* v) {
  float acc = 0.0f;
  r.for_each([&](uint32_t corner, uint32_t weight) { acc += static_cast<float>(weight) * v[corner]; });
  return acc * SparseTransitions::kWeightUnit;
}

// Q-values of one node from the sparse (stochastic) table. A row's terminal part is
// the samples' mean terminal reward: in steps mode 0 for the goal and -horizon for
// leaving, so a row that only leaves is floored to -horizon like a dense one.
template <bool Steps>
inline void q_sparse(const SparseTransitions& t, size_t node, const float* v, const Backup& b, float* q) {
  for (int a = 0; a < kActions; ++a) {
    const SparseTransitions::Row r = t.row(node, a);
    const float acc = row_sum(r, v);
    if constexpr (Steps)
      q[a] = std::max(b.floor, -1.0f + r.terminal + acc);
    else
      q[a] = r.terminal + b.gamma * acc;
  }
}

template <bool Steps>
inline int8_t greedy(const float* q) {
  if constexpr (Steps) return greedy_action_steps(q);
  else return greedy_action(q);
}

// Which Q-values are admissible (ProblemSpec::admissible_delta, admissible_holds).
struct AdmissibleRule {
  enum Kind : uint8_t { q_margin, holds_steps, holds_discounted } kind = q_margin;
  float delta = 0;   // q_margin: admissible_delta; holds_steps: the margin in holds
  float factor = 1;  // holds_discounted: gamma^m, computed once in double
};
AdmissibleRule admissible_rule(const ProblemSpec& spec) {
  AdmissibleRule r;
  if (!spec.admissible_holds) {
    r.delta = static_cast<float>(spec.admissible_delta);
  } else if (spec.value == ValueKind::steps) {
    r.kind = AdmissibleRule::holds_steps;
    r.delta = static_cast<float>(*spec.admissible_holds);
  } else {
    r.kind = AdmissibleRule::holds_discounted;
    r.factor = static_cast<float>(std::pow(spec.gamma, *spec.admissible_holds));
  }
  return r;
}

inline uint8_t admissible_bits(const float* q, const AdmissibleRule& rule) {
  const float best = std::max(q[0], std::max(q[1], q[2]));
  float floor = best - rule.delta;
  if (rule.kind == AdmissibleRule::holds_discounted) {
    // best > 0: reward_goal * gamma^(k-1), so m holds later is best * gamma^m; best < 0:
    // leaving the grid later is worth more, and m holds sooner is best / gamma^m. The
    // greedy action always passes (factor <= 1).
    floor = best > 0 ? best * rule.factor : best < 0 ? best / rule.factor : 0.0f;
  }
  return static_cast<uint8_t>((q[0] >= floor ? kAdmitNeg : 0) | (q[1] >= floor ? kAdmitZero : 0) |
                              (q[2] >= floor ? kAdmitPos : 0));
}

// The deterministic tables a dense backup reads: one per robust parameter set (one
// for a nominal solve), all compacted to the same swept nodes.
struct DenseTables {
  std::vector<const Successor*> succ;
  RobustBackup backup = RobustBackup::mean;
  // With evaluation_sweeps: per set, each swept node's row of the action the last full
  // sweep found best, written by that sweep. A held sweep streams these 12 bytes a node
  // instead of reading one row in three of succ (36 bytes a node, whole cache lines).
  std::vector<Successor*> held;
  // Most successors sit on a grid line along some axis (pendulum-4d's passive coordinates,
  // a one-node axis): then each interpolation tests its fractions for zero and skips
  // those axes' upper corners. Elsewhere the test costs more than it saves (the acrobot's
  // sweeps 10-53% slower in four pairs of runs), so it is made only where it pays.
  bool skip_zero_axes = false;
};

// Whether most non-terminal successors of table (rows rows) have a zero fraction along
// some axis (DenseTables::skip_zero_axes). Only grids of 3 or 4 axes skip.
bool most_on_grid_lines(const Successor* table, size_t rows, uint32_t dims) {
  if (dims < 3) return false;
  uint64_t on_line = 0, inside = 0;
  const int64_t count = static_cast<int64_t>(rows);
#pragma omp parallel for schedule(static) reduction(+ : on_line, inside)
  for (int64_t i = 0; i < count; ++i) {
    const Successor& s = table[i];
    if (s.base >= kSuccGoal) continue;
    ++inside;
    bool zero = false;
    for (uint32_t d = 0; d < dims; ++d) zero |= s.frac[d] == 0;
    on_line += zero ? 1 : 0;
  }
  return inside > 0 && 2 * on_line >= inside;
}

// How the sets' Q-values combine (a template argument, so a nominal solve runs the
// single-table code and its results stay bit-identical).
enum : int { kOneSet = 0, kMeanOfSets = 1, kWorstOfSets = 2 };

// Q-values of the node at swept position k: one table's, or the mean or the smallest
// over the parameter sets (sets summed in order, then divided: thread-independent).
template <int D, bool Steps, int Mode, bool Skip>
inline void q_sets(const DenseTables& t, size_t k, const ExtendedLayout& e, const float* v, const Backup& b,
                   float* q) {
  q_dense<D, Steps, Skip>(t.succ[0] + k * kActions, e, v, b, q);
  if constexpr (Mode != kOneSet) {
    const size_t n = t.succ.size();
    for (size_t p = 1; p < n; ++p) {
      float qp[kActions];
      q_dense<D, Steps, Skip>(t.succ[p] + k * kActions, e, v, b, qp);
      for (int a = 0; a < kActions; ++a) q[a] = Mode == kMeanOfSets ? q[a] + qp[a] : std::min(q[a], qp[a]);
    }
    if constexpr (Mode == kMeanOfSets)
      for (int a = 0; a < kActions; ++a) q[a] /= static_cast<float>(n);
  }
}

// Calls f(D, Steps, Mode, Skip) with the four as compile-time constants (Skip:
// DenseTables::skip_zero_axes, only for 3 and 4 axes).
template <class F>
auto dispatch(uint32_t dims, bool steps, int mode, bool skip, F&& f) {
  auto by_skip = [&](auto d, auto st, auto m) {
    if constexpr (decltype(d)::value >= 3)
      if (skip) return f(d, st, m, std::true_type{});
    return f(d, st, m, std::false_type{});
  };
  auto by_mode = [&](auto d, auto st) {
    if (mode == kMeanOfSets) return by_skip(d, st, std::integral_constant<int, kMeanOfSets>{});
    if (mode == kWorstOfSets) return by_skip(d, st, std::integral_constant<int, kWorstOfSets>{});
    return by_skip(d, st, std::integral_constant<int, kOneSet>{});
  };
  auto by_steps = [&](auto d) {
    return steps ? by_mode(d, std::true_type{}) : by_mode(d, std::false_type{});
  };
  switch (dims) {
    case 1: return by_steps(std::integral_constant<int, 1>{});
    case 2: return by_steps(std::integral_constant<int, 2>{});
    case 3: return by_steps(std::integral_constant<int, 3>{});
    default: return by_steps(std::integral_constant<int, 4>{});
  }
}

int set_mode(const DenseTables& t) {
  if (t.succ.size() == 1) return kOneSet;
  return t.backup == RobustBackup::worst ? kWorstOfSets : kMeanOfSets;
}

// One Jacobi sweep over the nodes that have at least one non-terminal successor
// (the others keep the value their terminal rewards give them). Each new value goes to
// v_new at the node's extended index, or (packed: the slab order's own buffer, SlabSweeps)
// at its position in the span.
template <int D, bool Steps, int Mode, bool Skip>
SweepOut sweep(const ProblemSpec& spec, const ExtendedLayout& e, const NodeList& nodes,
               const NodeList& ext_of, const DenseTables& t, Span span, const float* v_old, float* v_new,
               bool packed, int8_t* policy, bool hold) {
  const Backup bk = backup_of(spec);
  const CornerLines<D> lines(e);
  const int64_t ahead = prefetch_distance(e, kPrefetchAhead);
  float max_delta = 0.0f;
  uint64_t changed = 0;
  const int64_t count = static_cast<int64_t>(span.last);
#pragma omp parallel for schedule(dynamic, 4096) reduction(max : max_delta) reduction(+ : changed) if (span.size() > 50000)
  for (int64_t k = static_cast<int64_t>(span.first); k < count; ++k) {
    if (ahead > 0 && k + ahead < count) prefetch_rows<D>(v_old, lines, t.succ[0], k + ahead);
    float q[kActions];
    q_sets<D, Steps, Mode, Skip>(t, static_cast<size_t>(k), e, v_old, bk, q);
    const float best = std::max(q[0], std::max(q[1], q[2]));
    const uint32_t x = ext_of[static_cast<size_t>(k)];
    max_delta = std::max(max_delta, std::fabs(best - v_old[x]));
    v_new[packed ? static_cast<size_t>(k) - span.first : x] = best;
    const int8_t act = greedy<Steps>(q);
    if (hold) {
      const size_t row = static_cast<size_t>(k) * kActions + best_index(q, best);
      for (size_t s = 0; s < t.held.size(); ++s) t.held[s][k] = t.succ[s][row];
    }
    int8_t& p = policy[nodes[static_cast<size_t>(k)]];
    if (act != p) {
      ++changed;
      p = act;
    }
  }
  return SweepOut{max_delta, static_cast<uint32_t>(changed)};
}

// hold: write t.held for the held sweeps that follow.
SweepOut run_sweep(uint32_t dims, const ProblemSpec& spec, const ExtendedLayout& e, const NodeList& nodes,
                   const NodeList& ext_of, const DenseTables& t, Span span, const float* v_old, float* v_new,
                   bool packed, int8_t* policy, bool hold) {
  const bool steps = spec.value == ValueKind::steps;
  return dispatch(dims, steps, set_mode(t), t.skip_zero_axes, [&](auto d, auto st, auto m, auto z) {
    return sweep<decltype(d)::value, decltype(st)::value, decltype(m)::value, decltype(z)::value>(
        spec, e, nodes, ext_of, t, span, v_old, v_new, packed, policy, hold);
  });
}

// A sweep of modified policy iteration: every swept node backs up only the action
// the last full sweep found best (its row in t.held), over every parameter set as a
// full sweep would. Its max |dV| is not a convergence test: only a full sweep's is.
template <int D, bool Steps, int Mode, bool Skip>
void held_sweep(const ProblemSpec& spec, const ExtendedLayout& e, const NodeList& ext_of,
                const DenseTables& t, Span span, const float* v_old, float* v_new, bool packed) {
  const Backup bk = backup_of(spec);
  const int64_t count = static_cast<int64_t>(span.last);
  const CornerLines<D> lines(e);
  const int64_t ahead = prefetch_distance(e, kHeldPrefetchAhead);
#pragma omp parallel for schedule(dynamic, 4096) if (span.size() > 50000)
  for (int64_t k = static_cast<int64_t>(span.first); k < count; ++k) {
    if (ahead > 0 && k + ahead < count) prefetch_row<D>(v_old, lines, t.held[0][k + ahead]);
    float q = q_one<D, Steps, Skip>(t.held[0][k], e, v_old, bk);
    if constexpr (Mode != kOneSet) {
      const size_t n = t.held.size();
      for (size_t p = 1; p < n; ++p) {
        const float qp = q_one<D, Steps, Skip>(t.held[p][k], e, v_old, bk);
        q = Mode == kMeanOfSets ? q + qp : std::min(q, qp);
      }
      if constexpr (Mode == kMeanOfSets) q /= static_cast<float>(n);
    }
    v_new[packed ? static_cast<size_t>(k) - span.first : ext_of[static_cast<size_t>(k)]] = q;
  }
}

void run_held_sweep(uint32_t dims, const ProblemSpec& spec, const ExtendedLayout& e, const NodeList& ext_of,
                    const DenseTables& t, Span span, const float* v_old, float* v_new, bool packed) {
  const bool steps = spec.value == ValueKind::steps;
  dispatch(dims, steps, set_mode(t), t.skip_zero_axes, [&](auto d, auto st, auto m, auto z) {
    held_sweep<decltype(d)::value, decltype(st)::value, decltype(m)::value, decltype(z)::value>(spec, e, ext_of, t,
                                                                                                 span, v_old, v_new, packed);
  });
}

// One Jacobi sweep with sparse rows (stochastic backups); packed as in sweep().
template <bool Steps>
SweepOut sparse_sweep(const ProblemSpec& spec, const NodeList& nodes, const NodeList& ext_of,
                      const SparseTransitions& t, Span span, const float* v_old, float* v_new, bool packed,
                      int8_t* policy, uint8_t* best_action) {
  const Backup bk = backup_of(spec);
  float max_delta = 0.0f;
  uint64_t changed = 0;
  const int64_t count = static_cast<int64_t>(span.last);
#pragma omp parallel for schedule(dynamic, 1024) reduction(max : max_delta) reduction(+ : changed) if (span.size() > 20000)
  for (int64_t k = static_cast<int64_t>(span.first); k < count; ++k) {
    const size_t node = nodes[static_cast<size_t>(k)];
    float q[kActions];
    q_sparse<Steps>(t, node, v_old, bk, q);
    const float best = std::max(q[0], std::max(q[1], q[2]));
    const uint32_t x = ext_of[static_cast<size_t>(k)];
    max_delta = std::max(max_delta, std::fabs(best - v_old[x]));
    v_new[packed ? static_cast<size_t>(k) - span.first : x] = best;
    const int8_t act = greedy<Steps>(q);
    if (best_action) best_action[k] = best_index(q, best);
    if (act != policy[node]) {
      ++changed;
      policy[node] = act;
    }
  }
  return SweepOut{max_delta, static_cast<uint32_t>(changed)};
}

template <bool Steps>
void sparse_held_sweep(const ProblemSpec& spec, const NodeList& nodes, const NodeList& ext_of,
                       const SparseTransitions& t, Span span, const float* v_old, float* v_new, bool packed,
                       const uint8_t* best_action) {
  const Backup bk = backup_of(spec);
  const int64_t count = static_cast<int64_t>(span.last);
#pragma omp parallel for schedule(dynamic, 1024) if (span.size() > 20000)
  for (int64_t k = static_cast<int64_t>(span.first); k < count; ++k) {
    const SparseTransitions::Row r = t.row(nodes[static_cast<size_t>(k)], best_action[k]);
    const float acc = row_sum(r, v_old);
    float q;
    if constexpr (Steps) q = std::max(bk.floor, -1.0f + r.terminal + acc);
    else q = r.terminal + bk.gamma * acc;
    v_new[packed ? static_cast<size_t>(k) - span.first : ext_of[static_cast<size_t>(k)]] = q;
  }
}

using detail::GhostMap;

// v[ghost] = v[node] for the ghost map's entries [first, last): each ghost slot is written
// once and read from a real node, so in any order and in parallel.
void copy_ghosts(float* v, const GhostMap& gs, size_t first, size_t last) {
#pragma omp parallel for schedule(static) if (last - first > 50000)
  for (int64_t j = static_cast<int64_t>(first); j < static_cast<int64_t>(last); ++j)
    v[gs[static_cast<size_t>(j)].slot] = v[gs[static_cast<size_t>(j)].source];
}

// sweep_order = "slabs" (docs/SOLVER.md): Gauss-Seidel over the slabs of the first axis
// (one slab per index along it). The slabs are backed up one after another, each in
// parallel from the one value array, into which a finished slab's new values, and the
// ghosts that stand for its nodes, are copied at once. So a slab reads this sweep's values
// of the slabs before it and the last sweep's of itself and the rest, whatever the thread
// count.
struct SlabSweeps {
  using Ghosts = GhostMap;
  using Ranges = std::vector<std::pair<size_t, size_t>>;
  std::vector<Span> spans;  // each slab's swept positions
  Ranges ghost_ranges;      // the ghosts that stand for its nodes, in the ghost map
  std::vector<uint32_t> index;  // its index along the first axis
  std::vector<uint32_t> order;  // the order the slabs are backed up in

  // In axis order from the end of the first axis nearer the goal: descending where the
  // holds that meet the goal (goal_holds, per slab) lie above the axis's middle on average,
  // ascending otherwise and where none does. Values flow from the goal back along the
  // holds, so a slab then mostly reads this sweep's values of the slabs its holds lead to.
  // Fixed for the solve. Measured against the alternatives on the acrobot, acrobot-small
  // and pendulum-4d (docs/SOLVER.md): the highest mean value first (this order until
  // 2026-12-25, which came out as the ascending order there, away from the goal), outward
  // from the slab that meets the goal most, and an order minimising the successors' weight
  // in slabs backed up later all took as many sweeps or more.
  void order_from_goal(const GridSpec& g, const std::vector<uint64_t>& goal_holds) {
    const size_t n = spans.size();
    order.resize(n);
    for (uint32_t i = 0; i < n; ++i) order[i] = i;
    uint64_t holds = 0, moment = 0;  // sums of goal holds and of index times goal holds
    for (size_t i = 0; i < n; ++i) holds += goal_holds[i], moment += goal_holds[i] * index[i];
    if (2 * moment > static_cast<uint64_t>(g.axis[0].count - 1) * holds) std::reverse(order.begin(), order.end());
  }

  // backup(span) for each slab in order, writing the slab's new values packed (by position
  // in its span) into `slab`; then copied into v at their extended indices, with the ghosts
  // that stand for them. Only the swept nodes' values move: the unswept ones never change.
  // (A second value array, each slab's block copied from it whole, moved the acrobot's
  // 121 MB twice a sweep where its 11.2 M swept nodes hold 45 MB.)
  template <class Backup>
  void each(float* v, const float* slab, const NodeList& ext_of, const Ghosts& ghosts, Backup&& backup) const {
    for (const uint32_t i : order) {
      const Span sp = spans[i];
      backup(sp);
      const int64_t first = static_cast<int64_t>(sp.first), last = static_cast<int64_t>(sp.last);
#pragma omp parallel for schedule(static) if (sp.size() > 50000)
      for (int64_t k = first; k < last; ++k) v[ext_of[static_cast<size_t>(k)]] = slab[k - first];
      copy_ghosts(v, ghosts, ghost_ranges[i].first, ghost_ranges[i].second);
    }
  }
  size_t largest() const {
    size_t m = 0;
    for (const Span& sp : spans) m = std::max(m, static_cast<size_t>(sp.size()));
    return m;
  }
};

// The slabs of the swept nodes (in node order, so each slab's positions are contiguous),
// and the ghost map sorted by the slab of the node each ghost stands for (ghosts of
// unswept nodes, whose values never change, last).
SlabSweeps slab_sweeps(const GridSpec& g, const ExtendedLayout& e, const NodeList& nodes,
                       SlabSweeps::Ghosts& ghosts) {
  SlabSweeps sl;
  const uint32_t per_slab = grid_size(g) / g.axis[0].count;
  constexpr uint32_t kUnswept = ~uint32_t{0};
  std::vector<uint32_t> slab_of_index(g.axis[0].count, kUnswept);  // axis-0 index -> slab
  for (uint32_t index = 0; index < g.axis[0].count; ++index) {  // nodes are sorted: a search per slab
    const auto first = std::lower_bound(nodes.begin(), nodes.end(), index * per_slab);
    const auto last = std::lower_bound(first, nodes.end(), (index + 1) * per_slab);
    if (first == last) continue;
    slab_of_index[index] = static_cast<uint32_t>(sl.spans.size());
    sl.spans.push_back(Span{static_cast<size_t>(first - nodes.begin()), static_cast<size_t>(last - nodes.begin())});
  }
  // The ghosts grouped by the slab of their source, in map order within each (ghosts of
  // unswept slabs last): a counting sort, each thread's share of the map counted and then
  // placed after the shares before it.
  const size_t slabs = sl.spans.size();
  auto key = [&](const detail::Ghost& gh) -> size_t {
    const uint32_t slab = slab_of_index[gh.source / e.stride[0] - e.offset[0]];
    return slab == kUnswept ? slabs : slab;
  };
  const int shares = omp_get_max_threads();
  const size_t keys = slabs + 1;
  std::vector<size_t> start(static_cast<size_t>(shares) * keys + 1, 0);  // [key][share]
  auto share_range = [&](int t) {
    return std::pair<size_t, size_t>{ghosts.size() * static_cast<size_t>(t) / static_cast<size_t>(shares),
                                     ghosts.size() * static_cast<size_t>(t + 1) / static_cast<size_t>(shares)};
  };
#pragma omp parallel for schedule(static) num_threads(shares)
  for (int t = 0; t < shares; ++t) {
    const auto [a, b] = share_range(t);
    for (size_t j = a; j < b; ++j) ++start[key(ghosts[j]) * static_cast<size_t>(shares) + static_cast<size_t>(t) + 1];
  }
  for (size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
  sl.ghost_ranges.assign(slabs, {0, 0});
  for (size_t k = 0; k < slabs; ++k)
    sl.ghost_ranges[k] = {start[k * static_cast<size_t>(shares)], start[(k + 1) * static_cast<size_t>(shares)]};
  SlabSweeps::Ghosts sorted(ghosts.size());
#pragma omp parallel for schedule(static) num_threads(shares)
  for (int t = 0; t < shares; ++t) {
    const auto [a, b] = share_range(t);
    for (size_t j = a; j < b; ++j) sorted[start[key(ghosts[j]) * static_cast<size_t>(shares) + static_cast<size_t>(t)]++] = ghosts[j];
  }
  ghosts.swap(sorted);
  sl.index.resize(slabs);
  for (uint32_t index = 0; index < g.axis[0].count; ++index)
    if (slab_of_index[index] != kUnswept) sl.index[slab_of_index[index]] = index;
  sl.order.resize(sl.spans.size());
  for (uint32_t i = 0; i < sl.order.size(); ++i) sl.order[i] = i;
  return sl;
}

// The policy (greedy, as a full sweep picks it) and the admissible actions of the swept
// nodes under the final values, by each rule of `outs` (the spec's margin and the care
// region's shell): each node's Q-values computed once, by the sweep's own q_sets or
// q_sparse, its corners requested ahead as the full sweep requests them.
struct AdmissibleOut {
  AdmissibleRule rule;
  uint8_t* adm;
};

template <int D, bool Steps, int Mode, bool Skip>
void dense_final(const ProblemSpec& spec, const ExtendedLayout& e, const NodeList& nodes,
                 const DenseTables& t, const float* v, int8_t* policy, const std::vector<AdmissibleOut>& outs) {
  const Backup bk = backup_of(spec);
  const CornerLines<D> lines(e);
  const int64_t ahead = prefetch_distance(e, kPrefetchAhead), count = static_cast<int64_t>(nodes.size());
#pragma omp parallel for schedule(static)
  for (int64_t k = 0; k < count; ++k) {
    if (ahead > 0 && k + ahead < count) prefetch_rows<D>(v, lines, t.succ[0], k + ahead);
    float q[kActions];
    q_sets<D, Steps, Mode, Skip>(t, static_cast<size_t>(k), e, v, bk, q);
    const uint32_t node = nodes[static_cast<size_t>(k)];
    policy[node] = greedy<Steps>(q);
    for (const AdmissibleOut& o : outs) o.adm[node] = admissible_bits(q, o.rule);
  }
}

template <bool Steps>
void sparse_final(const ProblemSpec& spec, const NodeList& nodes, const SparseTransitions& t,
                  const float* v, int8_t* policy, const std::vector<AdmissibleOut>& outs) {
  const Backup bk = backup_of(spec);
#pragma omp parallel for schedule(static)
  for (int64_t k = 0; k < static_cast<int64_t>(nodes.size()); ++k) {
    float q[kActions];
    const uint32_t node = nodes[static_cast<size_t>(k)];
    q_sparse<Steps>(t, node, v, bk, q);
    policy[node] = greedy<Steps>(q);
    for (const AdmissibleOut& o : outs) o.adm[node] = admissible_bits(q, o.rule);
  }
}

void run_dense_final(uint32_t dims, const ProblemSpec& spec, const ExtendedLayout& e,
                     const NodeList& nodes, const DenseTables& t, const float* v, int8_t* policy,
                     const std::vector<AdmissibleOut>& outs) {
  const bool steps = spec.value == ValueKind::steps;
  dispatch(dims, steps, set_mode(t), t.skip_zero_axes, [&](auto d, auto st, auto m, auto z) {
    dense_final<decltype(d)::value, decltype(st)::value, decltype(m)::value, decltype(z)::value>(spec, e, nodes, t, v,
                                                                                                  policy, outs);
  });
}

// The full sweep's traffic (SweepTraffic) from the tables it reads: per swept node,
// its rows (and with held sweeps to follow, its held rows written), its entries in
// `nodes` and `ext_of`, its policy byte and its value read and written; per
// non-terminal successor (dense) or row entry (sparse), the corners.
SweepTraffic sweep_traffic(uint32_t dims, const NodeList& nodes, const DenseTables* dense,
                           const SparseTransitions* sparse) {
  SweepTraffic t;
  const uint64_t swept = nodes.size();
  t.streamed_bytes = swept * (2 * sizeof(uint32_t) + sizeof(int8_t) + 2 * sizeof(float));
  t.state_actions = swept * kActions * (dense ? dense->succ.size() : 1);
  if (dense) {
    for (const Successor* s : dense->succ) {
      uint64_t live = 0;
      for (uint64_t j = 0; j < swept * kActions; ++j) live += s[j].base < kSuccGoal;
      t.streamed_bytes += swept * kActions * sizeof(Successor);
      t.gathered_bytes += live * (uint64_t{1} << dims) * sizeof(float);
    }
    t.streamed_bytes += swept * dense->held.size() * sizeof(Successor);
  } else if (sparse) {
    for (const uint32_t node : nodes)
      for (int a = 0; a < kActions; ++a) {
        const SparseTransitions::Row r = sparse->row(node, a);
        uint64_t entries = 0;
        r.for_each([&](uint32_t, uint32_t) { ++entries; });
        t.streamed_bytes += sizeof(uint32_t) + sizeof(float) + uint64_t{r.words} * sizeof(uint32_t);
        t.gathered_bytes += entries * sizeof(float);
      }
  }
  return t;
}

}  // namespace

ExtendedLayout extended_layout(const GridSpec& g) {
  ExtendedLayout e;
  e.dims = g.dims;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const Axis& a = g.axis[d];
    e.count[d] = a.count + (a.kind == AxisKind::mirror ? 2u : a.kind == AxisKind::periodic ? 1u : 0u);
    e.offset[d] = a.kind == AxisKind::mirror ? 1u : 0u;
  }
  size_t s = 1;
  for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) {
    e.stride[d] = static_cast<uint32_t>(s);
    s *= e.count[d];
  }
  e.size = s;
  return e;
}

uint32_t extended_index(const GridSpec& g, const ExtendedLayout& e, uint32_t node) {
  uint32_t x = 0;
  for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) {
    const uint32_t i = node % g.axis[d].count;
    node /= g.axis[d].count;
    x += (i + e.offset[d]) * e.stride[d];
  }
  return x;
}

namespace {

// f(node, ext, len) for each run of nodes [first, last) along one row of the last axis:
// nodes node.. node + len - 1 sit at ext.. ext + len - 1 in the extended layout.
template <class F>
void each_row_run(const GridSpec& g, const ExtendedLayout& e, uint32_t first, uint32_t last, F&& f) {
  const uint32_t row = g.axis[g.dims - 1].count;
  for (uint32_t i = first; i < last;) {
    const uint32_t len = std::min(last - i, row - i % row);
    f(i, extended_index(g, e, i), len);
    i += len;
  }
}

}  // namespace

void copy_out_of_extended(const GridSpec& g, const ExtendedLayout& e, const float* extended, uint32_t first,
                          uint32_t last, float* out) {
  each_row_run(g, e, first, last, [&](uint32_t node, uint32_t ext, uint32_t len) {
    std::copy_n(extended + ext, len, out + (node - first));
  });
}

void copy_into_extended(const GridSpec& g, const ExtendedLayout& e, const float* values, uint32_t first,
                        uint32_t last, float* extended) {
  each_row_run(g, e, first, last, [&](uint32_t node, uint32_t ext, uint32_t len) {
    std::copy_n(values + (node - first), len, extended + ext);
  });
}

Successor encode_successor(const GridSpec& g, const ExtendedLayout& e, const float* x) {
  Successor s{kSuccOut, {0, 0, 0, 0}};
  const Folded f = fold(g, x);
  if (f.status == Status::invalid) return s;
  bool outside = false;
  uint32_t base = 0;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const AxisCell c = locate(g.axis[d], f.x[d], &outside);
    base += static_cast<uint32_t>(c.cell + static_cast<int32_t>(e.offset[d])) * e.stride[d];
    float q = c.frac * 65535.0f + 0.5f;
    q = q < 0.0f ? 0.0f : (q > 65535.0f ? 65535.0f : q);
    s.frac[d] = static_cast<uint16_t>(q);
  }
  // The hold already ends lanes that leave the velocity range; a coordinate within
  // float rounding of the edge is clamped onto it by locate(), which is what we want.
  (void)outside;
  s.base = base;
  return s;
}

void encode_successors(const GridSpec& g, const ExtendedLayout& e, const Batch& b, Successor* out) {
  // fold(): every coordinate checked and angles wrapped, then the mirror applied. Each step
  // is its own loop over the lanes, with the axis kinds tested outside it: GCC vectorises
  // loops like these, but not one that selects a lane's input and then wraps it (it folds
  // the wrap of the constant into a branch).
  float f[kMaxAxes][kLanes] = {};
  int32_t valid[kLanes];
  for (int l = 0; l < kLanes; ++l) valid[l] = 1;
  for (uint32_t d = 0; d < g.dims; ++d) {
    const float bound = g.axis[d].kind == AxisKind::bounded ? 3.402823466e38f : kMaxAngle;
#pragma omp simd
    for (int l = 0; l < kLanes; ++l) valid[l] &= tern::detail::within(b.x[d][l], bound) ? 1 : 0;
  }
  for (uint32_t d = 0; d < g.dims; ++d) {
    // An invalid lane's coordinates become 0, so that its arithmetic below stays defined.
#pragma omp simd
    for (int l = 0; l < kLanes; ++l) f[d][l] = valid[l] ? b.x[d][l] : 0.0f;
    if (g.axis[d].kind != AxisKind::bounded) {
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) f[d][l] = wrap_two_pi(f[d][l]);
    }
  }
  const int m = mirror_axis(g);
  if (m >= 0) {
    int32_t flip[kLanes];
#pragma omp simd
    for (int l = 0; l < kLanes; ++l) flip[l] = f[m][l] > kPi ? 1 : 0;
    for (uint32_t d = 0; d < g.dims; ++d) {
      if (g.axis[d].kind == AxisKind::bounded) {
#pragma omp simd
        for (int l = 0; l < kLanes; ++l) f[d][l] = flip[l] ? -f[d][l] : f[d][l];
      } else {
#pragma omp simd
        for (int l = 0; l < kLanes; ++l) {
          const float r = kTwoPi - f[d][l];
          const float folded = r >= kTwoPi ? r - kTwoPi : r;  // -0 maps to 0, never to 2*pi
          f[d][l] = flip[l] ? folded : f[d][l];
        }
      }
    }
  }
  // locate() along each axis, then the corner index and the 16-bit fractions.
  uint32_t base[kLanes] = {};
  uint16_t frac[kMaxAxes][kLanes] = {};
  for (uint32_t d = 0; d < g.dims; ++d) {
    const Axis& a = g.axis[d];
    const uint32_t offset = e.offset[d], stride = e.stride[d];
    int32_t cell[kLanes];
    float t[kLanes];
    if (a.kind == AxisKind::bounded && a.count < 2) {
      for (int l = 0; l < kLanes; ++l) cell[l] = 0, t[l] = 0.0f;
    } else if (a.kind == AxisKind::bounded) {
      const float top = static_cast<float>(a.count - 1);
      const int32_t last = static_cast<int32_t>(a.count) - 2;
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) {
        float u = node_units(a, f[d][l]);
        u = u < 0.0f ? 0.0f : u;
        t[l] = u > top ? top : u;
      }
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) {
        const int32_t c = static_cast<int32_t>(t[l]);
        cell[l] = c > last ? last : c;
      }
    } else if (a.kind == AxisKind::periodic) {
      const float n = static_cast<float>(a.count);
      const int32_t count = static_cast<int32_t>(a.count);
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) {
        const float u = node_units(a, f[d][l]);
        t[l] = u - n * tern::detail::floor_small(u / n);
      }
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) {
        const int32_t c = static_cast<int32_t>(t[l]);
        cell[l] = c >= count ? 0 : c;  // rounding at the top
        t[l] = c >= count ? 0.0f : t[l];
      }
    } else {
      const float lo = -1.0f, hi = static_cast<float>(a.count);
      const int32_t last = static_cast<int32_t>(a.count) - 1;
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) {
        float u = node_units(a, f[d][l]);
        u = u < lo ? lo : u;
        t[l] = u > hi ? hi : u;
      }
#pragma omp simd
      for (int l = 0; l < kLanes; ++l) {
        const int32_t c = static_cast<int32_t>(tern::detail::floor_small(t[l]));
        cell[l] = c > last ? last : c;
      }
    }
#pragma omp simd
    for (int l = 0; l < kLanes; ++l) {
      base[l] += static_cast<uint32_t>(cell[l] + static_cast<int32_t>(offset)) * stride;
      float q = (t[l] - static_cast<float>(cell[l])) * 65535.0f + 0.5f;
      q = q < 0.0f ? 0.0f : (q > 65535.0f ? 65535.0f : q);
      frac[d][l] = static_cast<uint16_t>(q);
    }
  }
  for (int l = 0; l < kLanes; ++l) {
    out[l] = valid[l] ? Successor{base[l], {frac[0][l], frac[1][l], frac[2][l], frac[3][l]}}
                      : Successor{kSuccOut, {0, 0, 0, 0}};
  }
}

// The first (lowest) node whose hold went non-finite, kept across threads so that
// the error names the same node whatever the thread count.
struct BadHold {
  uint64_t item = UINT64_MAX;  // node * kActions + action (sparse: sample item)
  float x[kMaxAxes] = {0, 0, 0, 0};
  float u = 0;
  void note(uint64_t it, const float* start, uint32_t dims, float torque) {
#pragma omp critical(tern_bad_hold)
    if (it < item) {
      item = it;
      for (uint32_t d = 0; d < dims; ++d) x[d] = start[d];
      u = torque;
    }
  }
  void raise(const ProblemSpec& spec, const Plant& plant) const {
    if (item == UINT64_MAX) return;
    std::string state;
    for (size_t d = 0; d < spec.axes.size(); ++d) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%s%s = %.9g", d ? ", " : "", spec.axes[d].name.c_str(), static_cast<double>(x[d]));
      state += buf;
    }
    char u_text[32];
    std::snprintf(u_text, sizeof u_text, "%.9g", static_cast<double>(u));
    throw PlantError("plant '" + spec.plant + "': the state became NaN or infinite over one hold from (" + state +
                     ") [model units] with u = " + u_text + ": its " + (plant.discrete() ? "step()" : "deriv()") +
                     " is not finite there; fix the model or keep the grid where it is defined");
  }
};

std::vector<std::unique_ptr<Plant>> make_set_plants(const ProblemSpec& spec) {
  std::vector<std::unique_ptr<Plant>> plants;
  const std::vector<NamedValues> sets = robust_param_sets(spec);
  for (size_t p = 0; p < sets.size(); ++p) {
    if (p == 0) {
      plants.push_back(make_plant(spec));
      continue;
    }
    ProblemSpec s = spec;
    s.plant_params = sets[p];
    plants.push_back(make_plant(s));
  }
  return plants;
}

namespace {

// The parameter sets' plants, and the plain pointers the transitions take.
struct SetPlants {
  std::vector<std::unique_ptr<Plant>> owned;
  std::vector<const Plant*> ptrs;
  explicit SetPlants(const ProblemSpec& spec) : owned(make_set_plants(spec)) {
    for (const auto& p : owned) ptrs.push_back(p.get());
  }
};

// Whether the stochastic holds are kept as merged sparse rows (else as deterministic
// tables: one per parameter set, and per sample with per-sample rows).
bool merged_rows(const ProblemSpec& spec) { return spec.samples_per_cell > 1 && !per_sample_rows(spec); }

}  // namespace


namespace {

struct HoldCounts {
  uint64_t goal = 0, out = 0, substeps_total = 0;
  uint32_t substeps_max = 0;
  // TransitionStats::goal_by_index, shared by the threads (such holds are rare enough to
  // count atomically); null: not counted.
  uint64_t* goal_by_index = nullptr;
  uint32_t nodes_per_index = 1;
  HoldCounts sharing() const {  // zero counts that count the goal into the same array
    HoldCounts c;
    c.goal_by_index = goal_by_index, c.nodes_per_index = nodes_per_index;
    return c;
  }
  void goal_from(uint32_t node) const {
    if (!goal_by_index) return;
#pragma omp atomic
    ++goal_by_index[node / nodes_per_index];
  }
};

// Counts of a solve's holds, with the goal counted by first-axis index into st.
HoldCounts counting_goal_by_index(const GridSpec& g, TransitionStats& st) {
  st.goal_by_index.assign(g.axis[0].count, 0);
  HoldCounts c;
  c.goal_by_index = st.goal_by_index.data();
  c.nodes_per_index = grid_size(g) / g.axis[0].count;
  return c;
}

// Where one deterministic table's holds start: its plant (a robust parameter set's),
// and for per-sample stochastic rows the sample's offset in grid steps (null: the node).
struct HoldSource {
  const Plant* plant = nullptr;
  const float* offset = nullptr;
};

// A sample's start state: node state x moved by offset grid steps, kept inside the
// bounded axes (the cell ends at the grid's edge).
void sample_start(const GridSpec& g, const float* offset, float* x) {
  for (uint32_t d = 0; d < g.dims; ++d) {
    const Axis& a = g.axis[d];
    float v = x[d] + offset[d] * a.step;
    if (a.kind == AxisKind::bounded) {
      const float hi = a.min + a.step * static_cast<float>(a.count - 1);
      v = std::min(hi, std::max(a.min, v));
    }
    x[d] = v;
  }
}

// The holds of nodes [first, last) under one plant: row (node - first) * kActions + a
// of `rows`. first is a multiple of kLanes, so that every node meets the batch (and
// the sub-step count) it meets in any other split of the grid. `done` counts the
// batches finished by every caller, for the progress report (thread 0 reports).
void hold_rows(const ProblemSpec& spec, const GridSpec& g, const ExtendedLayout& e, HoldSource source,
               uint32_t first, uint32_t last, int threads, Successor* rows, HoldCounts& counts, BadHold& bad,
               const SolveOptions& opt, int64_t& done, int64_t total_batches) {
  const int64_t first_batch = first / kLanes, batches = (static_cast<int64_t>(last) + kLanes - 1) / kLanes;
  const float torque = static_cast<float>(spec.torque);
  uint64_t goal = 0, out = 0, sub_total = 0;
  uint32_t sub_max = 0;
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads) \
    reduction(+ : goal, out, sub_total) reduction(max : sub_max)
  for (int64_t b = first_batch; b < batches; ++b) {
    const uint32_t batch_first = static_cast<uint32_t>(b * kLanes);
    const int lanes = static_cast<int>(std::min<int64_t>(kLanes, static_cast<int64_t>(last) - batch_first));
    Batch start{};
    for (int l = 0; l < lanes; ++l) {
      float x[kMaxAxes] = {0, 0, 0, 0};
      node_state(g, batch_first + static_cast<uint32_t>(l), x);
      if (source.offset) sample_start(g, source.offset, x);
      for (uint32_t d = 0; d < g.dims; ++d) start.x[d][l] = x[d];
    }
    for (int a = 0; a < kActions; ++a) {
      Batch cur = start;
      HoldEnd end[kLanes];
      const uint32_t used = source.plant->hold(cur, lanes, torque * action_sign(a), end);
      sub_total += used;
      sub_max = std::max(sub_max, used);
      // Most of the acrobot's batches leave the grid on every lane: nothing to encode.
      Successor inside[kLanes];
      if (std::any_of(end, end + lanes, [](HoldEnd h) { return h == HoldEnd::inside; }))
        encode_successors(g, e, cur, inside);
      for (int l = 0; l < lanes; ++l) {
        Successor& s = rows[(static_cast<size_t>(batch_first - first) + static_cast<size_t>(l)) * kActions + static_cast<size_t>(a)];
        if (end[l] == HoldEnd::bad) {
          float x0[kMaxAxes] = {0, 0, 0, 0};
          for (uint32_t d = 0; d < g.dims; ++d) x0[d] = start.x[d][l];
          bad.note((static_cast<uint64_t>(batch_first) + static_cast<uint64_t>(l)) * kActions + static_cast<uint64_t>(a), x0,
                   g.dims, torque * action_sign(a));
          s = Successor{kSuccOut, {0, 0, 0, 0}};
        } else if (end[l] == HoldEnd::goal) {
          s = Successor{kSuccGoal, {0, 0, 0, 0}};
          ++goal;
          counts.goal_from(batch_first + static_cast<uint32_t>(l));
        } else if (end[l] == HoldEnd::out) {
          s = Successor{kSuccOut, {0, 0, 0, 0}};
          ++out;
        } else {
          s = inside[l];
          if (s.base == kSuccOut) ++out;
        }
      }
    }
    if (opt.on_phase && omp_get_thread_num() == 0 && (b & 1023) == 0) {
      int64_t seen;
#pragma omp atomic read
      seen = done;
      opt.on_phase("transitions", static_cast<double>(seen) / static_cast<double>(total_batches));
    }
#pragma omp atomic
    ++done;
  }
  counts.goal += goal, counts.out += out, counts.substeps_total += sub_total;
  counts.substeps_max = std::max(counts.substeps_max, sub_max);
}

void record(const HoldCounts& c, uint64_t transitions, double seconds, TransitionStats& st) {
  st.transitions = transitions;
  st.goal = c.goal;
  st.out = c.out;
  st.substeps_total = c.substeps_total;
  st.substeps_max = c.substeps_max;
  st.seconds = seconds;
}

// Nodes a wave of the dense transitions holds: 2.4 MB of rows per parameter set.
constexpr uint32_t kWaveNodes = uint32_t{1} << 16;

// The rows of one wave, for `nodes` owned nodes.
uint64_t wave_bytes(uint64_t nodes) { return std::min<uint64_t>(nodes, kWaveNodes) * kActions * sizeof(Successor); }

// The deterministic tables' sources: one per robust parameter set, and with
// per-sample stochastic rows one per (set, sample), set-major. `offsets` (the
// sample offsets) must outlive the sources.
std::vector<HoldSource> hold_sources(const ProblemSpec& spec, const std::vector<const Plant*>& plants,
                                     const std::vector<float>& offsets) {
  std::vector<HoldSource> sources;
  const uint32_t K = per_sample_rows(spec) ? spec.samples_per_cell : 1;
  const size_t dims = spec.axes.size();
  for (const Plant* p : plants)
    for (uint32_t k = 0; k < K; ++k) sources.push_back(HoldSource{p, K > 1 ? &offsets[k * dims] : nullptr});
  return sources;
}

}  // namespace

Transitions compute_transitions(const ProblemSpec& spec, const Plant& plant, const SolveOptions& opt) {
  const auto t0 = Clock::now();
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  // This rank's nodes only (all when alone), in the same batches whatever the ranks.
  const NodeRange own = detail::owned_range(grid_size(g), opt);
  Transitions t;
  t.succ = HugeBuffer<Successor>(static_cast<size_t>(own.size()) * kActions);
  HoldCounts counts;
  BadHold bad;
  int64_t done = 0;
  hold_rows(spec, g, e, HoldSource{&plant, nullptr}, own.first, own.last, thread_count(opt.threads), t.succ.data(), counts, bad, opt, done,
            (static_cast<int64_t>(own.size()) + kLanes - 1) / kLanes);
  bad.raise(spec, plant);
  record(counts, static_cast<uint64_t>(own.size()) * kActions, since(t0), t.stats);
  return t;
}

double radical_inverse(uint32_t n, uint32_t base) {
  double f = 1.0, r = 0.0;
  for (; n > 0; n /= base) {
    f /= base;
    r += f * (n % base);
  }
  return r;
}

std::vector<float> sample_offsets(uint32_t dims, uint32_t k) {
  std::vector<float> off(static_cast<size_t>(k) * dims, 0.0f);
  uint32_t m = 0;
  while ((1u << m) < k) ++m;
  if ((1u << m) == k && m <= dims) {
    for (uint32_t i = 0; i < k; ++i)
      for (uint32_t d = 0; d < m; ++d) off[i * dims + d] = ((i >> d) & 1u) ? 0.25f : -0.25f;
    return off;
  }
  static const uint32_t primes[kMaxAxes] = {2, 3, 5, 7};
  for (uint32_t i = 0; i < k; ++i)
    for (uint32_t d = 0; d < dims; ++d) {
      off[i * dims + d] = static_cast<float>(radical_inverse(i + 1, primes[d]) - 0.5);  // centred on the cell
    }
  return off;
}

SparseTransitions compute_sparse_transitions(const ProblemSpec& spec, const Plant& plant, const SolveOptions& opt) {
  return compute_sparse_transitions(spec, std::vector<const Plant*>{&plant}, opt);
}

namespace {

// A row's merged entries (corner, probability), corners increasing, as words
// (SparseTransitions): each weight rounded to units of 1/65535 along the row's running
// sum, so that the rounding errors do not add up over the row.
void append_row(const std::vector<std::pair<uint32_t, float>>& entries, std::vector<uint32_t>& word) {
  double sum = 0.0;
  int64_t given = 0;
  uint32_t corner = 0;
  bool first = true;
  for (const auto& [c, w] : entries) {
    sum += static_cast<double>(w);
    const int64_t upto = std::llround(sum * 65535.0);
    const uint32_t units = static_cast<uint32_t>(std::min<int64_t>(65535, std::max<int64_t>(0, upto - given)));
    if (units == 0) continue;
    given += units;
    const uint32_t delta = first ? 0 : c - corner;
    if (delta == 0 || delta > 0xFFFFu) {
      word.push_back(units);
      word.push_back(c);
    } else {
      word.push_back(delta << 16 | units);
    }
    corner = c;
    first = false;
  }
}

// The K samples of each node of [first, last) (one block) under every parameter set,
// held under one action at a time. Item (set p, node, sample k) at p * per_set +
// node * K + k: batches of 16 consecutive items, so a batch's sub-step count is sized
// on a few nodes' samples whether the holds are merged or kept per sample.
struct SampleHolds {
  uint32_t first = 0, last = 0, K = 1, sets = 1;
  size_t per_set = 0;            // items of one parameter set
  std::vector<float> start;      // start states of one set, (node, sample) order
  std::vector<HoldEnd> ends;     // per item, this action
  std::vector<float> fin;        // per item, its end state
  size_t item(uint32_t p, uint32_t node, uint32_t k) const {
    return p * per_set + (node - first) * static_cast<size_t>(K) + k;
  }
};

void sample_starts(const ProblemSpec& spec, const GridSpec& g, const std::vector<float>& offsets, uint32_t sets,
                   uint32_t first, uint32_t last, SampleHolds& h) {
  const uint32_t dims = g.dims, K = spec.samples_per_cell;
  h.first = first, h.last = last, h.K = K, h.sets = sets;
  h.per_set = static_cast<size_t>(last - first) * K;
  h.start.assign(h.per_set * kMaxAxes, 0.0f);
  for (uint32_t i = first; i < last; ++i) {
    float x[kMaxAxes] = {0, 0, 0, 0};
    node_state(g, i, x);
    for (uint32_t k = 0; k < K; ++k) {
      float* y = &h.start[((i - first) * static_cast<size_t>(K) + k) * kMaxAxes];
      for (uint32_t d = 0; d < dims; ++d) y[d] = x[d];
      sample_start(g, &offsets[k * dims], y);
    }
  }
  h.ends.resize(h.per_set * sets);
  h.fin.resize(h.per_set * sets * kMaxAxes);
}

void hold_samples(const ProblemSpec& spec, const GridSpec& g, const std::vector<const Plant*>& plants, int a,
                  SampleHolds& h, HoldCounts& counts) {
  const float torque = static_cast<float>(spec.torque);
  for (uint32_t p = 0; p < h.sets; ++p)
    for (size_t s0 = 0; s0 < h.per_set; s0 += kLanes) {
      const int lanes = static_cast<int>(std::min<size_t>(kLanes, h.per_set - s0));
      const size_t o = p * h.per_set + s0;
      Batch batch{};
      for (int l = 0; l < lanes; ++l)
        for (uint32_t d = 0; d < g.dims; ++d) batch.x[d][l] = h.start[(s0 + static_cast<size_t>(l)) * kMaxAxes + d];
      const uint32_t used = plants[p]->hold(batch, lanes, torque * action_sign(a), &h.ends[o]);
      counts.substeps_total += used;
      counts.substeps_max = std::max(counts.substeps_max, used);
      for (int l = 0; l < lanes; ++l)
        for (uint32_t d = 0; d < g.dims; ++d) h.fin[(o + static_cast<size_t>(l)) * kMaxAxes + d] = batch.x[d][l];
    }
}

// A bad sample hold, numbered as ((set * n + node) * K + sample) * kActions + action.
void note_bad(const GridSpec& g, const SampleHolds& h, uint32_t p, uint32_t i, uint32_t k, int a, float u,
              BadHold& bad) {
  const size_t it = h.item(p, i, k);
  bad.note(((static_cast<uint64_t>(p) * grid_size(g) + i) * h.K + k) * kActions + static_cast<uint64_t>(a),
           &h.start[(it - p * h.per_set) * kMaxAxes], g.dims, u);
}

// The merged rows of nodes [first, last) (one block): each (node, action)'s samples
// under every set, as one row of distinct corners.
void sparse_block(const ProblemSpec& spec, const GridSpec& g, const ExtendedLayout& e,
                  const std::vector<const Plant*>& plants, const std::vector<float>& offsets, uint32_t first,
                  uint32_t last, SparseTransitions::Block& br, HoldCounts& counts, BadHold& bad) {
  const uint32_t dims = g.dims, K = spec.samples_per_cell;
  const uint32_t sets = static_cast<uint32_t>(plants.size());
  // Each of the K samples under each of the parameter sets weighs the same.
  const float torque = static_cast<float>(spec.torque), inv_k = 1.0f / static_cast<float>(K * sets);
  // A row's terminal part: the samples' mean terminal reward (steps mode: the goal is
  // worth 0 holds, leaving -horizon; the hold's cost of 1 is added in the backup).
  const bool steps = spec.value == ValueKind::steps;
  const float r_goal = steps ? 0.0f : static_cast<float>(spec.reward_goal);
  const float r_out = steps ? -static_cast<float>(spec.horizon) : static_cast<float>(spec.reward_out);
  SampleHolds h;
  sample_starts(spec, g, offsets, sets, first, last, h);
  br.start.push_back(0);
  std::vector<std::pair<uint32_t, float>> entries;
  for (int a = 0; a < kActions; ++a) {
    hold_samples(spec, g, plants, a, h, counts);
    for (uint32_t i = first; i < last; ++i) {
      entries.clear();
      float terminal = 0.0f;
      for (uint32_t pk = 0; pk < sets * K; ++pk) {
        const uint32_t p = pk / K, k = pk % K;
        const size_t it = h.item(p, i, k);
        if (h.ends[it] == HoldEnd::bad) {
          note_bad(g, h, p, i, k, a, torque * action_sign(a), bad);
          continue;
        }
        if (h.ends[it] == HoldEnd::goal) {
          terminal += inv_k * r_goal;
          ++counts.goal;
          counts.goal_from(i);
          continue;
        }
        if (h.ends[it] == HoldEnd::out) {
          terminal += inv_k * r_out;
          ++counts.out;
          continue;
        }
        const Folded f = fold(g, &h.fin[it * kMaxAxes]);
        bool off_grid = f.status == Status::invalid;
        uint32_t base = 0;
        float frac[kMaxAxes] = {0, 0, 0, 0};
        for (uint32_t d = 0; d < dims && !off_grid; ++d) {
          const AxisCell c = locate(g.axis[d], f.x[d], &off_grid);
          base += static_cast<uint32_t>(c.cell + static_cast<int32_t>(e.offset[d])) * e.stride[d];
          frac[d] = c.frac;
        }
        (void)off_grid;  // the hold already ended lanes leaving the velocity range
        for (uint32_t c = 0; c < (1u << dims); ++c) {
          float w = inv_k;
          uint32_t idx = base;
          for (uint32_t d = 0; d < dims; ++d) {
            const bool up = (c >> (dims - 1 - d)) & 1u;
            w *= up ? frac[d] : 1.0f - frac[d];
            idx += up ? e.stride[d] : 0u;
          }
          if (w > 0.0f) entries.emplace_back(idx, w);
        }
      }
      std::sort(entries.begin(), entries.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
      size_t merged = 0;  // each corner once, its samples' weights summed in order
      for (size_t j = 0; j < entries.size(); ++j) {
        if (merged > 0 && entries[merged - 1].first == entries[j].first) entries[merged - 1].second += entries[j].second;
        else entries[merged++] = entries[j];
      }
      entries.resize(merged);
      append_row(entries, br.word);
      br.start.push_back(static_cast<uint32_t>(br.word.size()));
      br.terminal.push_back(terminal);
    }
  }
  // push_back leaves up to 2x capacity: trim what the block keeps for the solve.
  br.word.shrink_to_fit();
}

// Per-sample rows of nodes [first, last) (one block): the same holds as the merged
// rows, each sample's end kept as a successor in table set * K + sample, row
// (node - table_first) * kActions + action.
void per_sample_block(const ProblemSpec& spec, const GridSpec& g, const ExtendedLayout& e,
                      const std::vector<const Plant*>& plants, const std::vector<float>& offsets, uint32_t first,
                      uint32_t last, uint32_t table_first, Successor* const* tables, HoldCounts& counts, BadHold& bad) {
  const uint32_t K = spec.samples_per_cell, sets = static_cast<uint32_t>(plants.size());
  const float torque = static_cast<float>(spec.torque);
  SampleHolds h;
  sample_starts(spec, g, offsets, sets, first, last, h);
  for (int a = 0; a < kActions; ++a) {
    hold_samples(spec, g, plants, a, h, counts);
    for (uint32_t i = first; i < last; ++i)
      for (uint32_t pk = 0; pk < sets * K; ++pk) {
        const uint32_t p = pk / K, k = pk % K;
        const size_t it = h.item(p, i, k);
        Successor& s = tables[pk][static_cast<size_t>(i - table_first) * kActions + static_cast<size_t>(a)];
        if (h.ends[it] == HoldEnd::bad) {
          note_bad(g, h, p, i, k, a, torque * action_sign(a), bad);
          s = Successor{kSuccOut, {0, 0, 0, 0}};
        } else if (h.ends[it] == HoldEnd::goal) {
          s = Successor{kSuccGoal, {0, 0, 0, 0}};
          ++counts.goal;
          counts.goal_from(i);
        } else if (h.ends[it] == HoldEnd::out) {
          s = Successor{kSuccOut, {0, 0, 0, 0}};
          ++counts.out;
        } else {
          s = encode_successor(g, e, &h.fin[it * kMaxAxes]);
          if (s.base == kSuccOut) ++counts.out;
        }
      }
  }
}

constexpr uint32_t kSparseBlock = 64;  // nodes per work item of the sparse rows

// The deterministic tables (one per source) of the swept nodes only: the holds are
// computed a wave of nodes at a time, and a wave's nodes whose every successor in
// every table is terminal go to fix(node, its extended index, q) instead of into the tables,
// so the whole grid's rows are never held (the acrobot preset sweeps 37% of its
// nodes). Swept nodes keep node order: row k * kActions + a is swept node k's.
template <class Fix>
std::vector<HugeBuffer<Successor>> swept_tables(const ProblemSpec& spec, const GridSpec& g, const ExtendedLayout& e,
                                                const std::vector<const Plant*>& plants,
                                                const std::vector<float>& offsets, const NodeRange& own, const Backup& bk, const SolveOptions& opt,
                                                NodeList& nodes, NodeList& ext_of,
                                                TransitionStats& stats, Fix&& fix) {
  static_assert(kWaveNodes % kLanes == 0 && kWaveNodes % kSparseBlock == 0, "waves must not split a batch or block");
  const auto t0 = Clock::now();
  const std::vector<HoldSource> sources = hold_sources(spec, plants, offsets);
  const bool per_sample = per_sample_rows(spec);
  const size_t sets = sources.size();
  const bool worst = spec.robust.backup == RobustBackup::worst;
  const int threads = thread_count(opt.threads);
  // Sized for every owned node, but only the pages of the rows written become resident.
  std::vector<HugeBuffer<Successor>> tables;
  for (size_t p = 0; p < sets; ++p) tables.emplace_back(static_cast<size_t>(own.size()) * kActions);
  std::vector<std::vector<Successor>> wave(sets, std::vector<Successor>(wave_bytes(own.size()) / sizeof(Successor)));
  std::vector<BadHold> bad(sets);
  HoldCounts counts = counting_goal_by_index(g, stats);
  int64_t done = 0;
  const int64_t total_batches = static_cast<int64_t>(sets) * ((static_cast<int64_t>(own.size()) + kLanes - 1) / kLanes);
  size_t kept = 0;
  constexpr uint32_t kNotSwept = ~uint32_t{0};
  std::vector<uint32_t> place(std::min<size_t>(own.size(), kWaveNodes));  // a wave node's place among its swept ones
  std::vector<uint32_t> ext_in_wave(place.size());
  // Room for every owned node at once: grown wave by wave, both arrays were reallocated,
  // copied and faulted in again at each doubling, on one thread (pendulum-4d's transitions
  // 0.77 s against 0.67 s). Not shrunk afterwards either: the capacity past the swept
  // nodes is never written, so it never becomes resident.
  nodes.reserve(own.size());
  ext_of.reserve(own.size());
  for (uint32_t w = own.first; w < own.last;) {
    const uint32_t end = own.last - w > kWaveNodes ? w + kWaveNodes : own.last;
    if (per_sample) {
      // The wave's 64-node blocks as the merged rows batch them, all tables at once.
      std::vector<Successor*> rows(sets);
      for (size_t p = 0; p < sets; ++p) rows[p] = wave[p].data();
      const int64_t b0 = w / kSparseBlock, b1 = (static_cast<int64_t>(end) + kSparseBlock - 1) / kSparseBlock;
      uint64_t goal = 0, out = 0, sub_total = 0;
      uint32_t sub_max = 0;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) reduction(+ : goal, out, sub_total) \
    reduction(max : sub_max)
      for (int64_t b = b0; b < b1; ++b) {
        const uint32_t first = static_cast<uint32_t>(b) * kSparseBlock, last = std::min(end, first + kSparseBlock);
        HoldCounts c = counts.sharing();
        per_sample_block(spec, g, e, plants, offsets, first, last, w, rows.data(), c, bad[0]);
        goal += c.goal, out += c.out, sub_total += c.substeps_total, sub_max = std::max(sub_max, c.substeps_max);
#pragma omp atomic
        done += static_cast<int64_t>(sets) * (last - first) / kLanes;
        if (opt.on_phase && omp_get_thread_num() == 0 && (b & 63) == 0) {
          int64_t seen;
#pragma omp atomic read
          seen = done;
          opt.on_phase("transitions", static_cast<double>(seen) / static_cast<double>(total_batches));
        }
      }
      counts.goal += goal, counts.out += out, counts.substeps_total += sub_total;
      counts.substeps_max = std::max(counts.substeps_max, sub_max);
    } else {
      for (size_t p = 0; p < sets; ++p)
        hold_rows(spec, g, e, sources[p], w, end, threads, wave[p].data(), counts, bad[p], opt, done, total_batches);
    }
    // Which of the wave's nodes are swept, the others fixed at once; then the swept ones'
    // rows copied to their place, found by a prefix sum so that the tables keep node
    // order. Both passes in parallel: serial, they left a core idle for 4% of the acrobot's
    // transitions.
    const int64_t count = static_cast<int64_t>(end - w);
    // The wave's extended indices, a row of the last axis at a time (a division per axis
    // per row, where one per node took a tenth of the acrobot's transitions outside the holds).
    each_row_run(g, e, w, end, [&](uint32_t node, uint32_t ext, uint32_t len) {
      for (uint32_t t = 0; t < len; ++t) ext_in_wave[node - w + t] = ext + t;
    });
#pragma omp parallel for schedule(static) num_threads(threads)
    for (int64_t j = 0; j < count; ++j) {
      const uint32_t i = w + static_cast<uint32_t>(j);
      const size_t row = static_cast<size_t>(j) * kActions;
      bool dynamic = false;
      float q[kActions];
      for (int a = 0; a < kActions; ++a) {
        // All terminal in every set: the sets' terminal Q-values combined as a sweep would.
        for (size_t p = 0; p < sets; ++p) {
          const uint32_t base = wave[p][row + static_cast<size_t>(a)].base;
          dynamic |= base < kSuccGoal;
          const float qp = base == kSuccGoal ? bk.r_goal : bk.r_out;
          q[a] = p == 0 ? qp : worst ? std::min(q[a], qp) : q[a] + qp;
        }
        if (sets > 1 && !worst) q[a] /= static_cast<float>(sets);
      }
      place[static_cast<size_t>(j)] = dynamic ? 1 : 0;
      if (!dynamic) fix(i, ext_in_wave[static_cast<size_t>(j)], q);
    }
    uint32_t swept = 0;
    for (int64_t j = 0; j < count; ++j) {
      const uint32_t is_swept = place[static_cast<size_t>(j)];
      place[static_cast<size_t>(j)] = is_swept ? swept : kNotSwept;
      swept += is_swept;
    }
    nodes.resize(kept + swept);
    ext_of.resize(kept + swept);
#pragma omp parallel for schedule(static) num_threads(threads)
    for (int64_t j = 0; j < count; ++j) {
      if (place[static_cast<size_t>(j)] == kNotSwept) continue;
      const size_t k = kept + place[static_cast<size_t>(j)];
      const uint32_t i = w + static_cast<uint32_t>(j);
      for (size_t p = 0; p < sets; ++p)
        std::copy_n(wave[p].data() + static_cast<size_t>(j) * kActions, kActions, tables[p].data() + k * kActions);
      nodes[k] = i;
      ext_of[k] = ext_in_wave[static_cast<size_t>(j)];
    }
    kept += swept;
    w = end;
  }
  for (size_t p = 0; p < sets; ++p) bad[p].raise(spec, *sources[p].plant);
  record(counts, static_cast<uint64_t>(sets) * own.size() * kActions, since(t0), stats);
  return tables;
}

}  // namespace

SparseTransitions compute_sparse_transitions(const ProblemSpec& spec, const std::vector<const Plant*>& plants,
                                             const SolveOptions& opt) {
  const auto t0 = Clock::now();
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  const uint32_t n = grid_size(g), K = spec.samples_per_cell;
  const uint32_t sets = static_cast<uint32_t>(plants.size());
  const std::vector<float> offsets = sample_offsets(g.dims, K);
  const uint32_t blocks = (n + kSparseBlock - 1) / kSparseBlock;
  // This rank's blocks only (all when alone); the others stay empty.
  const NodeRange own = detail::owned_range(n, opt);
  SparseTransitions t;
  t.block_nodes = kSparseBlock;
  t.blocks.resize(blocks);
  uint64_t goal = 0, outside = 0, sub_total = 0;
  uint32_t sub_max = 0;
  BadHold bad;
  const HoldCounts shared = counting_goal_by_index(g, t.stats);
#pragma omp parallel for schedule(dynamic, 4) num_threads(thread_count(opt.threads)) \
    reduction(+ : goal, outside, sub_total) reduction(max : sub_max)
  for (int64_t b = own.first / kSparseBlock; b < (static_cast<int64_t>(own.last) + kSparseBlock - 1) / kSparseBlock; ++b) {
    const uint32_t first = static_cast<uint32_t>(b) * kSparseBlock, last = std::min(n, first + kSparseBlock);
    HoldCounts c = shared.sharing();
    sparse_block(spec, g, e, plants, offsets, first, last, t.blocks[static_cast<size_t>(b)], c, bad);
    goal += c.goal, outside += c.out, sub_total += c.substeps_total, sub_max = std::max(sub_max, c.substeps_max);
  }
  bad.raise(spec, *plants[0]);
  t.stats.transitions = static_cast<uint64_t>(own.size()) * kActions * K * sets;
  t.stats.goal = goal;
  t.stats.out = outside;
  t.stats.substeps_total = sub_total;
  t.stats.substeps_max = sub_max;
  t.stats.seconds = since(t0);
  if (opt.on_phase) opt.on_phase("transitions", 1.0);
  return t;
}

namespace {

// What a partition block of kPartitionBlock nodes keeps, per node, for the memory
// estimate: the share of nodes swept (a non-terminal successor in some parameter set)
// and, for stochastic specs, the sparse rows' words.
struct BlockProfile {
  double swept = 0.0, words = 0.0;
};

// Sampled in every block (in at most kSampledBlocks, each standing for the blocks up
// to the next): one batch of holds (dense) or one work item of sparse rows, about
// 1/256 (dense) or 1/64 (sparse) of the transitions' work. Remembered for the last spec.
constexpr uint64_t kSampledBlocks = 8192;

std::vector<BlockProfile> block_profile(const ProblemSpec& spec) {
  static std::mutex lock;
  static uint64_t cached_hash = 0;
  static std::vector<BlockProfile> cached;
  const uint64_t hash = spec_hash(spec);
  {
    const std::lock_guard<std::mutex> hold(lock);
    if (hash == cached_hash && !cached.empty()) return cached;
  }
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  const uint32_t n = grid_size(g);
  const SetPlants plants(spec);
  const std::vector<const Plant*>& ptrs = plants.ptrs;
  const bool sparse = merged_rows(spec);
  const std::vector<float> offsets = sample_offsets(g.dims, spec.samples_per_cell);
  const std::vector<HoldSource> sources = hold_sources(spec, ptrs, offsets);
  const uint32_t item = sparse || per_sample_rows(spec) ? kSparseBlock : static_cast<uint32_t>(kLanes);  // nodes sampled per block
  const uint64_t blocks = (uint64_t{n} + kPartitionBlock - 1) / kPartitionBlock;
  const uint64_t stride = (blocks + kSampledBlocks - 1) / kSampledBlocks;
  std::vector<BlockProfile> profile(blocks);
  const int64_t samples = static_cast<int64_t>((blocks + stride - 1) / stride);
#pragma omp parallel for schedule(dynamic, 1) num_threads(thread_count(0))
  for (int64_t k = 0; k < samples; ++k) {
    const uint64_t block = static_cast<uint64_t>(k) * stride;
    const uint32_t block_first = static_cast<uint32_t>(block * kPartitionBlock);
    const uint32_t items = (std::min(kPartitionBlock, n - block_first) + item - 1) / item;
    // An item spread over the block (Knuth's multiplicative hash of the block number).
    const uint32_t first = block_first + static_cast<uint32_t>((block * 2654435761u) % items) * item;
    const uint32_t last = std::min(first + item, n);
    std::vector<bool> swept(last - first, false);
    BlockProfile got;
    HoldCounts counts;
    BadHold bad;  // a bad hold counts as leaving; the solve itself reports it
    if (sparse) {
      SparseTransitions::Block rows;
      sparse_block(spec, g, e, ptrs, offsets, first, last, rows, counts, bad);
      const uint32_t nodes = last - first;
      for (uint32_t j = 0; j < nodes * kActions; ++j)
        if (rows.start[j + 1] > rows.start[j]) swept[j % nodes] = true;
      got.words = static_cast<double>(rows.word.size()) / nodes;
    } else if (per_sample_rows(spec)) {
      std::vector<std::vector<Successor>> rows(sources.size(), std::vector<Successor>(size_t{item} * kActions));
      std::vector<Successor*> tables;
      for (auto& t : rows) tables.push_back(t.data());
      per_sample_block(spec, g, e, ptrs, offsets, first, last, first, tables.data(), counts, bad);
      for (const auto& t : rows)
        for (uint32_t j = 0; j < (last - first) * kActions; ++j) swept[j / kActions] = swept[j / kActions] || t[j].base < kSuccGoal;
    } else {
      Successor rows[kLanes * kActions];
      for (const HoldSource& source : sources) {
        int64_t done = 0;
        hold_rows(spec, g, e, source, first, last, 1, rows, counts, bad, SolveOptions{}, done, 1);
        for (uint32_t l = 0; l < last - first; ++l)
          for (int a = 0; a < kActions; ++a) swept[l] = swept[l] || rows[l * kActions + static_cast<uint32_t>(a)].base < kSuccGoal;
      }
    }
    got.swept = static_cast<double>(std::count(swept.begin(), swept.end(), true)) / (last - first);
    for (uint64_t b = block; b < std::min(blocks, block + stride); ++b) profile[b] = got;
  }
  const std::lock_guard<std::mutex> hold(lock);
  cached_hash = hash;
  cached = profile;
  return profile;
}

// The estimated swept nodes and sparse words of [first, last).
struct RangeEstimate {
  uint64_t swept = 0, words = 0;
};
RangeEstimate range_estimate(const std::vector<BlockProfile>& profile, NodeRange r, uint32_t n) {
  double swept = 0.0, words = 0.0;
  for (uint64_t b = r.first / kPartitionBlock; b * kPartitionBlock < r.last; ++b) {
    const uint64_t lo = std::max<uint64_t>(r.first, b * kPartitionBlock);
    const uint64_t hi = std::min<uint64_t>({r.last, (b + 1) * kPartitionBlock, n});
    swept += profile[b].swept * static_cast<double>(hi - lo);
    words += profile[b].words * static_cast<double>(hi - lo);
  }
  return RangeEstimate{static_cast<uint64_t>(std::ceil(swept)), static_cast<uint64_t>(std::ceil(words))};
}

}  // namespace

uint64_t solve_memory_bytes(const ProblemSpec& spec, int ranks) {
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  const uint32_t n = grid_size(g);
  const bool sparse = merged_rows(spec);
  // Dense tables: one per parameter set, and per sample with per-sample rows.
  const uint64_t sets = uint64_t{std::max<uint32_t>(1, spec.robust.sets)} * (per_sample_rows(spec) ? spec.samples_per_cell : 1);
  const std::vector<BlockProfile> profile = block_profile(spec);
  // The held sweeps' rows per swept node: a best action (sparse), or its row per table (dense).
  const uint64_t held = spec.evaluation_sweeps == 0 ? 0 : sparse ? 1 : sets * sizeof(Successor);
  // What one process keeps of the nodes it owns: the transitions (dense: the swept
  // nodes' rows, one table per parameter set, and a wave of holds being sorted; sparse:
  // every row's start and terminal reward, and the words), the swept nodes and their
  // extended indices, and the held sweeps' rows.
  auto owned_bytes = [&](NodeRange own) {
    const RangeEstimate r = range_estimate(profile, own, n);
    const uint64_t tables = sparse ? uint64_t{own.size()} * kActions * (sizeof(uint32_t) + sizeof(float)) + r.words * sizeof(uint32_t)
                                   : sets * (HugeBuffer<char>::resident(r.swept * kActions * sizeof(Successor), uint64_t{own.size()} * kActions * sizeof(Successor), HugeBuffer<char>::Access::streamed) +
                                             wave_bytes(own.size()));
    return tables + r.swept * (2 * sizeof(uint32_t) + held);
  };
  // The care region (spec.care): the shell's sets when it has a margin (a byte per node,
  // from the start), and at the end a level per node, the packed policy and two bit sets
  // per thread.
  const uint64_t shell_sets = !spec.care.empty() && spec.care.shell_holds ? uint64_t{n} : 0;
  const uint64_t care_runs = spec.care.empty() ? 0
                             : uint64_t{n} + uint64_t{n} / 4 +
                                   uint64_t{static_cast<uint32_t>(omp_get_max_threads())} * 2 * (uint64_t{n} / 8 + 8);
  const uint64_t care = shell_sets + care_runs;
  if (ranks > 1) {
    // Each rank: its own nodes' part; full-size value arrays, policy, admissible bits
    // and ghost map; the exchange buffers (4 bytes per value sent or received: half
    // the grid assumed); rank 0 also gathers the whole state for a checkpoint or the
    // result (4 bytes per extended entry and per node).
    uint64_t most = 0;
    for (int r = 0; r < ranks; ++r) most = std::max(most, owned_bytes(node_range(n, ranks, r)));
    return most + 2 * e.size * sizeof(float) + uint64_t{n} * 2 + (e.size - n) * 8 + uint64_t{n} * 4 + e.size * 4 +
           uint64_t{n} * 4 + care;
  }
  // One process: the sweeps' arrays, or, after them, what the care region and the result
  // need (the tables, held rows and a second value array freed), whichever is more.
  const uint64_t kept = uint64_t{n} * 2 + shell_sets  // a policy byte and an admissible byte per node
                        + e.size * sizeof(float)      // the values
                        + (e.size - n) * 8;           // ghost map
  // and the second value array, or with slabs one slab's values (at most a slab's nodes)
  const uint64_t second = spec.sweep_order == SweepOrder::slabs ? uint64_t{n} / g.axis[0].count * sizeof(float)
                                                                 : e.size * sizeof(float);
  const uint64_t sweeping = owned_bytes(NodeRange{0, n}) + kept + second;
  const uint64_t after = kept + range_estimate(profile, NodeRange{0, n}, n).swept * 2 * sizeof(uint32_t)  // index maps
                         + care_runs + uint64_t{n} * sizeof(float);  // and the result's values
  return std::max(sweeping, after);
}

uint64_t estimated_swept_nodes(const ProblemSpec& spec) {
  const uint32_t n = grid_size(grid_of(spec));
  return range_estimate(block_profile(spec), NodeRange{0, n}, n).swept;
}

SolveResult solve(const ProblemSpec& spec, const SolveOptions& opt) {
  validate(spec);
  const auto t0 = Clock::now();
  const int threads = thread_count(opt.threads);
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  const uint32_t n = grid_size(g);
  const SetPlants plants(spec);
  const std::vector<const Plant*>& ptrs = plants.ptrs;
  const bool stochastic = merged_rows(spec);
  const std::vector<float> offsets = sample_offsets(g.dims, spec.samples_per_cell);
  // Distributed (ex non-null): this rank computes and sweeps its own nodes only.
  Exchange* const ex = detail::distributed(opt);
  const NodeRange own = detail::owned_range(n, opt);
  if (ex && spec.sweep_order == SweepOrder::slabs)
    throw std::runtime_error("solver.sweep_order = \"slabs\" solves in one process: a distributed solve (mpirun) "
                             "sweeps with sweep_order = \"jacobi\" (the default)");

  SolveResult r;
  DenseTables dense;
  dense.backup = spec.robust.backup;

  // Nodes whose every successor is terminal have a fixed value: set it once and
  // sweep only the others (deterministic tables keep the rows of these only).
  // The others start at 0 (discounted) or at -horizon (steps): from below, a steps
  // solve settles a node for good once its distance is found (sweep k settles the
  // nodes k holds away), and nodes that cannot reach the goal never move.
  const bool steps = spec.value == ValueKind::steps;
  const Backup bk = backup_of(spec);
  // Slabs update v_old in place, slab by slab, and need no second value array (SlabSweeps).
  const bool slab_order = spec.sweep_order == SweepOrder::slabs;
  HugeBuffer<float> v_old(e.size, HugeBuffer<float>::Access::gathered),
      v_new(slab_order ? 0 : e.size, HugeBuffer<float>::Access::gathered);
  {
    // The result's policy and admissible sets zero-filled while both cores write the first
    // value array: 0.13 s for the acrobot's 60 MB on one core, mostly page faults.
    Beside fill(threads > 1, [&] {
      r.policy.assign(n, 0);
      r.admissible.assign(n, 0);
    });
    first_write(v_old.data(), e.size, nullptr, steps ? bk.floor : 0.0f, threads);
    fill.join();
  }
  const AdmissibleRule rule = admissible_rule(spec);
  // The care region's shell may have a margin of its own (CareSpec::shell_holds): its
  // sets are computed beside the solver's, from the same Q-values.
  ProblemSpec shell_spec = spec;
  const bool shell = !spec.care.empty() && spec.care.shell_holds.has_value();
  if (shell) shell_spec.admissible_holds = spec.care.shell_holds;
  const AdmissibleRule shell_rule = admissible_rule(shell_spec);
  std::vector<uint8_t> shell_admissible(shell ? n : 0, 0);
  auto fix = [&](uint32_t i, uint32_t ext, const float* q) {
    v_old[ext] = std::max(q[0], std::max(q[1], q[2]));
    r.policy[i] = steps ? greedy_action_steps(q) : greedy_action(q);
    r.admissible[i] = admissible_bits(q, rule);
    if (shell) shell_admissible[i] = admissible_bits(q, shell_rule);
  };
  NodeList nodes, ext_of;
  if (opt.on_phase) opt.on_phase("transitions", 0.0);
  // Deterministic: one table per robust parameter set (one for a nominal spec).
  std::vector<HugeBuffer<Successor>> tables;
  SparseTransitions st;
  detail::agreed(ex, [&] {
  if (stochastic) {
    st = compute_sparse_transitions(spec, ptrs, opt);
    r.transition_stats = st.stats;
    for (uint32_t i = own.first; i < own.last; ++i) {
      bool dynamic = false;
      float q[kActions];
      for (int a = 0; a < kActions; ++a) {
        const SparseTransitions::Row sr = st.row(i, a);
        dynamic |= sr.words > 0;
        q[a] = steps ? std::max(bk.floor, -1.0f + sr.terminal) : sr.terminal;
      }
      const uint32_t ext = extended_index(g, e, i);
      if (dynamic) {
        nodes.push_back(i);
        ext_of.push_back(ext);
      } else {
        fix(i, ext, q);
      }
    }
  } else {
    tables = swept_tables(spec, g, e, ptrs, offsets, own, bk, opt, nodes, ext_of, r.transition_stats, fix);
  }
  });
  if (ex) detail::reduce_stats(*ex, r.transition_stats);
  for (const HugeBuffer<Successor>& t : tables) dense.succ.push_back(t.data());
  if (!dense.succ.empty()) dense.skip_zero_axes = most_on_grid_lines(dense.succ[0], nodes.size() * kActions, g.dims);
  auto ghosts = ghost_map(g, e);  // sorted by slab for sweep_order = "slabs"
  if (ex) {  // plan what crosses between ranks; the other ranks' fixed values arrive here
    if (stochastic) detail::plan_sparse(*ex, g, e, ghosts, own, st, nodes.data(), nodes.size());
    else detail::plan_dense(*ex, g, e, ghosts, own, dense.succ, nodes.size());
    ex->exchange(v_old.data());
  }
  copy_ghosts(v_old.data(), ghosts, 0, ghosts.size());
  uint32_t first_sweep = 1;
  SolveState shared;
  if (const SolveState* resume = detail::share_resume(ex, opt.resume, shared)) {
    const SolveState& rs = *resume;
    if (rs.spec_hash != spec_hash(spec) || rs.values.size() != e.size || rs.policy.size() != n ||
        rs.log.size() != rs.sweeps)
      throw std::runtime_error("the checkpoint does not belong to this spec (different spec hash or grid); "
                               "delete it or solve the spec it was made for");
    std::copy(rs.values.begin(), rs.values.end(), v_old.data());
    r.policy = rs.policy;
    r.log = rs.log;
    r.sweep_seconds.assign(rs.sweeps, 0.0);
    r.sweeps = rs.sweeps;
    // A checkpoint follows a full sweep that did not converge and its held sweeps.
    r.evaluation_sweeps = rs.sweeps * spec.evaluation_sweeps;
    first_sweep = rs.sweeps + 1;
    r.converged = !r.log.empty() && r.log.back().max_delta < static_cast<float>(spec.epsilon);
  }
  if (!slab_order) first_write(v_new.data(), e.size, v_old.data(), 0.0f, threads);
  auto snapshot = [&] {
    if (ex) {  // the whole state on rank 0, written there; a failure stops every rank
      SolveState cs = detail::gather_state(*ex, g, e, ghosts, own, v_old.data(), r.policy);
      detail::agreed(ex, [&] {
        if (ex->rank() != 0) return;
        cs.spec_hash = spec_hash(spec);
        cs.sweeps = r.sweeps;
        cs.log = r.log;
        opt.on_checkpoint(cs);
      });
      return;
    }
    SolveState cs;
    cs.spec_hash = spec_hash(spec);
    cs.sweeps = r.sweeps;
    cs.values.assign(v_old.data(), v_old.data() + e.size);
    cs.policy = r.policy;
    cs.log = r.log;
    opt.on_checkpoint(cs);
  };
  auto last_checkpoint = Clock::now();
  // Modified policy iteration: the best action of each swept node, from the last full sweep.
  // (sparse rows: a best action per node; dense: the rows of those actions, DenseTables::held).
  const uint32_t held = spec.evaluation_sweeps;
  std::vector<uint8_t> best_action(held > 0 && stochastic ? nodes.size() : 0, 1);
  std::vector<HugeBuffer<Successor>> held_rows;
  if (held > 0 && !stochastic)
    for (size_t s = 0; s < dense.succ.size(); ++s) {
      held_rows.emplace_back(nodes.size());
      dense.held.push_back(held_rows.back().data());
    }
  uint8_t* const best = held > 0 && stochastic ? best_action.data() : nullptr;
  const Span all{0, nodes.size()};
  // hold: record each node's best action (or its rows) for the held sweeps.
  // packed: to is a slab's own buffer, indexed by position in sp (SlabSweeps::each).
  auto backup_span = [&](Span sp, const float* from, float* to, bool packed, bool hold) {
    if (!stochastic)
      return run_sweep(g.dims, spec, e, nodes, ext_of, dense, sp, from, to, packed, r.policy.data(), hold);
    uint8_t* const best_out = hold ? best : nullptr;
    return steps ? sparse_sweep<true>(spec, nodes, ext_of, st, sp, from, to, packed, r.policy.data(), best_out)
                 : sparse_sweep<false>(spec, nodes, ext_of, st, sp, from, to, packed, r.policy.data(), best_out);
  };
  auto held_span = [&](Span sp, const float* from, float* to, bool packed) {
    if (!stochastic) return run_held_sweep(g.dims, spec, e, ext_of, dense, sp, from, to, packed);
    if (steps) sparse_held_sweep<true>(spec, nodes, ext_of, st, sp, from, to, packed, best);
    else sparse_held_sweep<false>(spec, nodes, ext_of, st, sp, from, to, packed, best);
  };
  // sweep_order = "slabs": Gauss-Seidel over the first axis's slabs (SlabSweeps).
  SlabSweeps slabs;
  std::vector<float> slab_values;  // one slab's new values (SlabSweeps::each)
  if (slab_order) {
    slabs = slab_sweeps(g, e, nodes, ghosts);
    slab_values.resize(slabs.largest());
    std::vector<uint64_t> goal_holds(slabs.spans.size(), 0);  // per slab: its nodes' holds that meet the goal
    for (size_t i = 0; i < goal_holds.size(); ++i) goal_holds[i] = r.transition_stats.goal_by_index[slabs.index[i]];
    slabs.order_from_goal(g, goal_holds);
    for (const uint32_t i : slabs.order) r.slab_order.push_back(slabs.index[i]);
  }
  // A sweep: Jacobi from v_old into v_new, then the ghosts and a swap; or slab by slab
  // into v_old itself.
  auto backup = [&](bool hold) {
    if (!slab_order) {
      SweepOut out = backup_span(all, v_old.data(), v_new.data(), false, hold);
      if (ex) {  // the values other ranks read, then the global max and count
        ex->exchange(v_new.data());
        out.max_delta = ex->max(out.max_delta);
        out.changed = static_cast<uint32_t>(ex->sum(out.changed));
      }
      copy_ghosts(v_new.data(), ghosts, 0, ghosts.size());
      std::swap(v_old, v_new);
      return out;
    }
    SweepOut out{0.0f, 0};
    slabs.each(v_old.data(), slab_values.data(), ext_of, ghosts, [&](Span sp) {
      const SweepOut o = backup_span(sp, v_old.data(), slab_values.data(), true, hold);
      out.max_delta = std::max(out.max_delta, o.max_delta);
      out.changed += o.changed;
    });
    return out;
  };
  auto held_backup = [&] {
    if (!slab_order) {
      held_span(all, v_old.data(), v_new.data(), false);
      if (ex) ex->exchange(v_new.data());
      copy_ghosts(v_new.data(), ghosts, 0, ghosts.size());
      std::swap(v_old, v_new);
      return;
    }
    slabs.each(v_old.data(), slab_values.data(), ext_of, ghosts,
               [&](Span sp) { held_span(sp, v_old.data(), slab_values.data(), true); });
  };

  const int saved_threads = omp_get_max_threads();
  omp_set_num_threads(threads);
  for (uint32_t k = first_sweep; k <= spec.max_sweeps && !r.converged; ++k) {
    const auto ts = Clock::now();
    const SweepOut out = backup(held > 0);
    const double full_seconds = since(ts);
    const auto th = Clock::now();
    if (out.max_delta >= static_cast<float>(spec.epsilon))
      for (uint32_t h = 0; h < held; ++h) {
        held_backup();
        ++r.evaluation_sweeps;
      }
    if (held > 0) r.evaluation_seconds += since(th);
    SweepProgress p;
    p.record = SweepRecord{k, out.max_delta, out.changed};
    p.seconds = full_seconds;
    p.elapsed = since(t0);
    p.max_sweeps = spec.max_sweeps;
    r.log.push_back(p.record);
    r.sweep_seconds.push_back(p.seconds);
    r.sweeps = k;
    if (opt.on_sweep) opt.on_sweep(p);
    if (out.max_delta < static_cast<float>(spec.epsilon)) r.converged = true;
    bool stop = opt.stop_requested && opt.stop_requested();
    bool due = opt.checkpoint_seconds > 0 && since(last_checkpoint) >= opt.checkpoint_seconds;
    if (ex) stop = ex->any(stop), due = ex->any(due && ex->rank() == 0);  // every rank decides alike
    if (opt.on_checkpoint && !r.converged && (stop || due)) {
      snapshot();
      last_checkpoint = Clock::now();
    }
    if (stop && !r.converged) {
      r.interrupted = true;
      break;
    }
  }
  // v_old holds V_k; the policy of the last sweep is greedy with respect to V_{k-1},
  // so extract it once more from the final values (Eq. 7), with the admissible sets.
  if (!r.interrupted) {
    std::vector<AdmissibleOut> outs{{rule, r.admissible.data()}};
    if (shell) outs.push_back({shell_rule, shell_admissible.data()});
    int8_t* const policy = r.policy.data();
    if (!stochastic) run_dense_final(g.dims, spec, e, nodes, dense, v_old.data(), policy, outs);
    else if (steps) sparse_final<true>(spec, nodes, st, v_old.data(), policy, outs);
    else sparse_final<false>(spec, nodes, st, v_old.data(), policy, outs);
  }
  omp_set_num_threads(saved_threads);
  r.traffic = sweep_traffic(g.dims, nodes, stochastic ? nullptr : &dense, stochastic ? &st : nullptr);
  if (!ex) {
    // What the care region and the result do not need: then the solve's peak is its
    // sweeps' (solve_memory_bytes), not the sweeps' arrays and the result's together.
    dense.succ.clear();
    dense.held.clear();
    std::vector<HugeBuffer<Successor>>().swap(tables);
    std::vector<HugeBuffer<Successor>>().swap(held_rows);
    st = SparseTransitions();
    v_new = HugeBuffer<float>();
  }
  if (ex && !r.interrupted) {  // the whole result on rank 0, which finishes it as a single process does
    std::vector<float> mine(own.size());
    copy_out_of_extended(g, e, v_old.data(), own.first, own.last, mine.data());
    const bool root = ex->rank() == 0;
    r.values.resize(root ? n : 0);
    ex->gather(mine.data(), own, sizeof(float), r.values.data());
    ex->gather(r.policy.data() + own.first, own, 1, r.policy.data());
    ex->gather(r.admissible.data() + own.first, own, 1, r.admissible.data());
    if (shell) ex->gather(shell_admissible.data() + own.first, own, 1, shell_admissible.data());
    r.dynamic_nodes = static_cast<uint32_t>(ex->sum(nodes.size()));
    r.traffic.state_actions = ex->sum(r.traffic.state_actions);  // every rank's sweep
    r.traffic.streamed_bytes = ex->sum(r.traffic.streamed_bytes);
    r.traffic.gathered_bytes = ex->sum(r.traffic.gathered_bytes);
    if (!root) {
      r.total_seconds = since(t0);
      return r;
    }
  }
  if (!r.interrupted) {
    // Nodes on the seams (theta1 = 0 or pi) meet their reflections inside the stored
    // half; float rounding may split near-ties differently on the two, so the first
    // of each pair decides for both and a node that is its own mirror takes 0.
    auto mirror_sets = [](uint8_t b) {
      return static_cast<uint8_t>((b & kAdmitZero) | ((b & kAdmitNeg) ? kAdmitPos : 0) | ((b & kAdmitPos) ? kAdmitNeg : 0));
    };
    for (const auto& [i, m] : mirror_pairs(g)) {
      if (m < i) continue;
      const size_t j = m;
      if (j == i) {
        r.policy[i] = 0;
        r.admissible[i] |= kAdmitZero;
        if (shell) shell_admissible[i] |= kAdmitZero;
      } else {
        r.policy[j] = static_cast<int8_t>(-r.policy[i]);
        r.admissible[j] = mirror_sets(r.admissible[i]);
        if (shell) shell_admissible[j] = mirror_sets(shell_admissible[i]);
      }
    }
    // Compressed tables need the policy only where its closed loop goes (spec.care). The
    // result's values are zero-filled meanwhile: on one core, and on this machine kind that
    // is its page faults (0.26 s for the acrobot's 121 MB), which the care region's runs on
    // both cores then share the machine with.
    Beside fill(!ex && !spec.care.empty() && threads > 1, [&] { r.values.resize(n); });
    r.care = apply_care_region(spec, r.policy, r.admissible, shell ? &shell_admissible : nullptr, opt.threads);
    fill.join();
  }
  if (r.interrupted) {
    r.total_seconds = since(t0);
    return r;
  }
  if (ex) {
    r.total_seconds = since(t0);
    return r;
  }
  r.dynamic_nodes = static_cast<uint32_t>(nodes.size());
  r.values.resize(n);
  copy_out_of_extended(g, e, v_old.data(), 0, n, r.values.data());
  r.total_seconds = since(t0);
  return r;
}

}  // namespace tern::gen
