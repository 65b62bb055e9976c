#include "tern/gen/solver.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace tern::gen {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

int thread_count(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

// Ghost layer map: for each ghost slot of the extended array, the extended index of
// the real node it mirrors or repeats.
std::vector<std::pair<uint32_t, uint32_t>> ghost_map(const GridSpec& g, const ExtendedLayout& e) {
  std::vector<std::pair<uint32_t, uint32_t>> map;
  int32_t idx[kMaxAxes] = {0, 0, 0, 0};
  for (size_t flat = 0; flat < e.size; ++flat) {
    size_t rest = flat;
    bool ghost = false;
    for (int d = static_cast<int>(e.dims) - 1; d >= 0; --d) {
      idx[d] = static_cast<int32_t>(rest % e.count[d]) - static_cast<int32_t>(e.offset[d]);
      rest /= e.count[d];
      if (idx[d] < 0 || idx[d] >= static_cast<int32_t>(g.axis[d].count)) ghost = true;
    }
    if (!ghost) continue;
    const NodeRef src = corner_node(g, idx);
    map.emplace_back(static_cast<uint32_t>(flat), extended_index(g, e, src.index));
  }
  return map;
}

template <int D>
inline float interpolate(const float* v, const ExtendedLayout& e, const Successor& s) {
  constexpr float kScale = 1.0f / 65535.0f;
  const float* p = v + s.base;
  if constexpr (D == 1) {
    const float f0 = s.frac[0] * kScale;
    return p[0] + f0 * (p[e.stride[0]] - p[0]);
  } else if constexpr (D == 2) {
    const float f0 = s.frac[0] * kScale, f1 = s.frac[1] * kScale;
    const uint32_t s0 = e.stride[0];
    const float a = p[0] + f1 * (p[1] - p[0]);
    const float b = p[s0] + f1 * (p[s0 + 1] - p[s0]);
    return a + f0 * (b - a);
  } else if constexpr (D == 3) {
    const float f0 = s.frac[0] * kScale, f1 = s.frac[1] * kScale, f2 = s.frac[2] * kScale;
    const uint32_t s0 = e.stride[0], s1 = e.stride[1];
    float c[4];
    for (int k = 0; k < 4; ++k) {
      const float* q = p + (k >> 1) * s0 + (k & 1) * s1;
      c[k] = q[0] + f2 * (q[1] - q[0]);
    }
    const float a = c[0] + f1 * (c[1] - c[0]), b = c[2] + f1 * (c[3] - c[2]);
    return a + f0 * (b - a);
  } else {
    const float f0 = s.frac[0] * kScale, f1 = s.frac[1] * kScale, f2 = s.frac[2] * kScale,
                f3 = s.frac[3] * kScale;
    const uint32_t s0 = e.stride[0], s1 = e.stride[1], s2 = e.stride[2];
    float c[8];
    for (int k = 0; k < 8; ++k) {
      const float* q = p + (k >> 2) * s0 + ((k >> 1) & 1) * s1 + (k & 1) * s2;
      c[k] = q[0] + f3 * (q[1] - q[0]);
    }
    float b[4];
    for (int k = 0; k < 4; ++k) b[k] = c[2 * k] + f2 * (c[2 * k + 1] - c[2 * k]);
    const float a0 = b[0] + f1 * (b[1] - b[0]), a1 = b[2] + f1 * (b[3] - b[2]);
    return a0 + f0 * (a1 - a0);
  }
}

constexpr int64_t kPrefetchAhead = 6;
constexpr bool kPrefetch = false;

template <int D>
inline void prefetch_corners(const float* v, const ExtendedLayout& e, const Successor* s) {
  for (int a = 0; a < kActions; ++a) {
    if (s[a].base >= kSuccGoal) continue;
    const float* p = v + s[a].base;
    if constexpr (D == 1) {
      __builtin_prefetch(p);
    } else {
      // Corners pair up along the last axis (adjacent floats): one line per pair.
      for (int c = 0; c < (1 << (D - 1)); ++c) {
        size_t off = 0;
        for (int d = 0; d < D - 1; ++d)
          if (c & (1 << d)) off += e.stride[d];
        __builtin_prefetch(p + off);
      }
    }
  }
}

struct SweepOut {
  float max_delta;
  uint32_t changed;
};

// One Jacobi sweep over the nodes that have at least one non-terminal successor
// (the others keep the value their terminal rewards give them).
template <int D>
SweepOut sweep(const ProblemSpec& spec, const ExtendedLayout& e, const std::vector<uint32_t>& nodes,
               const std::vector<uint32_t>& ext_of, const Successor* succ, const float* v_old, float* v_new,
               int8_t* policy) {
  const float gamma = static_cast<float>(spec.gamma);
  const float r_goal = static_cast<float>(spec.reward_goal), r_out = static_cast<float>(spec.reward_out);
  float max_delta = 0.0f;
  uint64_t changed = 0;
  const int64_t count = static_cast<int64_t>(nodes.size());
#pragma omp parallel for schedule(dynamic, 4096) reduction(max : max_delta) reduction(+ : changed) if (count > 50000)
  for (int64_t k = 0; k < count; ++k) {
    const Successor* s = succ + k * kActions;
    // The gathers are latency-bound: fetch the corners of a node a few ahead.
    if (kPrefetch && k + kPrefetchAhead < count) prefetch_corners<D>(v_old, e, s + kPrefetchAhead * kActions);
    float q[kActions];
    for (int a = 0; a < kActions; ++a) {
      const uint32_t base = s[a].base;
      q[a] = base == kSuccOut ? r_out : base == kSuccGoal ? r_goal : gamma * interpolate<D>(v_old, e, s[a]);
    }
    const float best = std::max(q[0], std::max(q[1], q[2]));
    const uint32_t x = ext_of[static_cast<size_t>(k)];
    max_delta = std::max(max_delta, std::fabs(best - v_old[x]));
    v_new[x] = best;
    const int8_t act = greedy_action(q);
    int8_t& p = policy[nodes[static_cast<size_t>(k)]];
    if (act != p) {
      ++changed;
      p = act;
    }
  }
  return SweepOut{max_delta, static_cast<uint32_t>(changed)};
}

SweepOut run_sweep(uint32_t dims, const ProblemSpec& spec, const ExtendedLayout& e, const std::vector<uint32_t>& nodes,
                   const std::vector<uint32_t>& ext_of, const Successor* succ, const float* v_old, float* v_new,
                   int8_t* policy) {
  switch (dims) {
    case 1: return sweep<1>(spec, e, nodes, ext_of, succ, v_old, v_new, policy);
    case 2: return sweep<2>(spec, e, nodes, ext_of, succ, v_old, v_new, policy);
    case 3: return sweep<3>(spec, e, nodes, ext_of, succ, v_old, v_new, policy);
    default: return sweep<4>(spec, e, nodes, ext_of, succ, v_old, v_new, policy);
  }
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

void node_state(const GridSpec& g, uint32_t node, float* x) {
  for (int d = static_cast<int>(g.dims) - 1; d >= 0; --d) {
    const uint32_t i = node % g.axis[d].count;
    node /= g.axis[d].count;
    x[d] = g.axis[d].min + g.axis[d].step * static_cast<float>(i);
  }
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

uint64_t solve_memory_bytes(const ProblemSpec& spec) {
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  const uint64_t n = grid_size(g);
  return n * kActions * sizeof(Successor)  // transitions
         + 2 * e.size * sizeof(float)      // two value arrays (Jacobi)
         + n * (sizeof(uint32_t) + 1)      // extended index map, policy
         + (e.size - n) * 8;               // ghost map
}

Transitions compute_transitions(const ProblemSpec& spec, const Plant& plant, const SolveOptions& opt) {
  const auto t0 = Clock::now();
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  const uint32_t n = grid_size(g);
  Transitions t;
  t.succ = HugeBuffer<Successor>(static_cast<size_t>(n) * kActions);
  const int64_t batches = (static_cast<int64_t>(n) + kLanes - 1) / kLanes;
  const float torque = static_cast<float>(spec.torque);
  uint64_t goal = 0, out = 0, sub_total = 0;
  uint32_t sub_max = 0;
  int64_t done_batches = 0;
#pragma omp parallel for schedule(dynamic, 64) num_threads(thread_count(opt.threads)) \
    reduction(+ : goal, out, sub_total) reduction(max : sub_max)
  for (int64_t b = 0; b < batches; ++b) {
    const uint32_t first = static_cast<uint32_t>(b * kLanes);
    const int lanes = static_cast<int>(std::min<int64_t>(kLanes, static_cast<int64_t>(n) - first));
    Batch start{};
    for (int l = 0; l < lanes; ++l) {
      float x[kMaxAxes] = {0, 0, 0, 0};
      node_state(g, first + static_cast<uint32_t>(l), x);
      for (uint32_t d = 0; d < g.dims; ++d) start.x[d][l] = x[d];
    }
    for (int a = 0; a < kActions; ++a) {
      Batch cur = start;
      HoldEnd end[kLanes];
      const uint32_t used = plant.hold(cur, lanes, torque * action_sign(a), end);
      sub_total += used;
      sub_max = std::max(sub_max, used);
      for (int l = 0; l < lanes; ++l) {
        Successor& s = t.succ[(static_cast<size_t>(first) + static_cast<size_t>(l)) * kActions + static_cast<size_t>(a)];
        if (end[l] == HoldEnd::goal) {
          s = Successor{kSuccGoal, {0, 0, 0, 0}};
          ++goal;
        } else if (end[l] == HoldEnd::out) {
          s = Successor{kSuccOut, {0, 0, 0, 0}};
          ++out;
        } else {
          float x[kMaxAxes] = {0, 0, 0, 0};
          for (uint32_t d = 0; d < g.dims; ++d) x[d] = cur.x[d][l];
          s = encode_successor(g, e, x);
          if (s.base == kSuccOut) ++out;
        }
      }
    }
    if (opt.on_phase && omp_get_thread_num() == 0) {
      int64_t seen;
#pragma omp atomic read
      seen = done_batches;
      if ((b & 1023) == 0) opt.on_phase("transitions", static_cast<double>(seen) / static_cast<double>(batches));
    }
#pragma omp atomic
    ++done_batches;
  }
  t.stats.transitions = static_cast<uint64_t>(n) * kActions;
  t.stats.goal = goal;
  t.stats.out = out;
  t.stats.substeps_total = sub_total;
  t.stats.substeps_max = sub_max;
  t.stats.seconds = since(t0);
  return t;
}

SolveResult solve(const ProblemSpec& spec, const SolveOptions& opt) {
  validate(spec);
  const auto t0 = Clock::now();
  const int threads = thread_count(opt.threads);
  const GridSpec g = grid_of(spec);
  const ExtendedLayout e = extended_layout(g);
  const uint32_t n = grid_size(g);
  const auto plant = make_plant(spec);

  SolveResult r;
  if (opt.on_phase) opt.on_phase("transitions", 0.0);
  Transitions t = compute_transitions(spec, *plant, opt);
  r.transition_stats = t.stats;

  // Nodes whose every successor is terminal have a fixed value: set it once and
  // sweep only the others, their successors packed to the front of the table.
  const float r_goal = static_cast<float>(spec.reward_goal), r_out = static_cast<float>(spec.reward_out);
  HugeBuffer<float> v_old(e.size), v_new(e.size);
  v_old.fill(0.0f);
  r.policy.assign(n, 0);
  std::vector<uint32_t> nodes, ext_of;
  for (uint32_t i = 0; i < n; ++i) {
    const Successor* s = &t.succ[static_cast<size_t>(i) * kActions];
    bool dynamic = false;
    float q[kActions];
    for (int a = 0; a < kActions; ++a) {
      dynamic |= s[a].base < kSuccGoal;
      q[a] = s[a].base == kSuccGoal ? r_goal : r_out;
    }
    if (dynamic) {
      const size_t k = nodes.size();
      for (int a = 0; a < kActions; ++a) t.succ[k * kActions + static_cast<size_t>(a)] = s[a];
      nodes.push_back(i);
      ext_of.push_back(extended_index(g, e, i));
    } else {
      v_old[extended_index(g, e, i)] = std::max(q[0], std::max(q[1], q[2]));
      r.policy[i] = greedy_action(q);
    }
  }
  const auto ghosts = ghost_map(g, e);
  for (const auto& [ghost, src] : ghosts) v_old[ghost] = v_old[src];
  std::copy(v_old.data(), v_old.data() + e.size, v_new.data());

  const int saved_threads = omp_get_max_threads();
  omp_set_num_threads(threads);
  for (uint32_t k = 1; k <= spec.max_sweeps; ++k) {
    const auto ts = Clock::now();
    const SweepOut out = run_sweep(g.dims, spec, e, nodes, ext_of, t.succ.data(), v_old.data(), v_new.data(),
                                   r.policy.data());
    for (const auto& [ghost, src] : ghosts) v_new[ghost] = v_new[src];
    std::swap(v_old, v_new);
    SweepProgress p;
    p.record = SweepRecord{k, out.max_delta, out.changed};
    p.seconds = since(ts);
    p.elapsed = since(t0);
    p.max_sweeps = spec.max_sweeps;
    r.log.push_back(p.record);
    r.sweep_seconds.push_back(p.seconds);
    r.sweeps = k;
    if (opt.on_sweep) opt.on_sweep(p);
    if (out.max_delta < static_cast<float>(spec.epsilon)) {
      r.converged = true;
      break;
    }
  }
  // v_old holds V_k; the policy of the last sweep is greedy with respect to V_{k-1},
  // so extract it once more from the final values (Eq. 7).
  run_sweep(g.dims, spec, e, nodes, ext_of, t.succ.data(), v_old.data(), v_new.data(), r.policy.data());
  omp_set_num_threads(saved_threads);
  r.dynamic_nodes = static_cast<uint32_t>(nodes.size());
  r.values.resize(n);
  for (uint32_t i = 0; i < n; ++i) r.values[i] = v_old[extended_index(g, e, i)];
  r.total_seconds = since(t0);
  return r;
}

}  // namespace tern::gen
