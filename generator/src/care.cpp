#include "tern/gen/care.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "tern/gen/encode.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solution.hpp"
#include "tern/gen/solver.hpp"
#include "tern/plants/dynamics.hpp"
#include "tern/policy.hpp"

namespace tern::gen {

namespace {

constexpr double kTwoPiD = 6.283185307179586476925286766559;
constexpr double kPlantStep = 1.0e-3;  // [s] the simulator's default: what firmware_sim checks against

struct FloorMath {
  static double floor(double x) { return std::floor(x); }
};

// Closed-loop runs stepped together (plants::rk4_each): on the rk8 + slabs acrobot the
// care region took 1.73 s against 2.30 s one run at a time (docs/SOLVER.md), 1.79 s in fours.
constexpr uint32_t kLockstep = 8;

// One bit per node.
struct NodeBits {
  std::vector<uint64_t> word;
  explicit NodeBits(uint32_t n) : word((n + 63) / 64, 0) {}
  void set(uint32_t i) { word[i >> 6] |= uint64_t{1} << (i & 63); }
  bool test(uint32_t i) const { return (word[i >> 6] >> (i & 63)) & 1u; }
};

}  // namespace

void dilation_nodes(const GridSpec& g, const float* y, uint32_t radius, std::vector<uint32_t>& out) {
  out.clear();
  const uint32_t dims = g.dims, side = 2 * radius + 1;
  // Per axis and offset, the axis's node as nearest_node computes it (a mirror axis: its
  // virtual node, and whether that lies past the stored half), and whether it is valid.
  uint32_t node[kMaxAxes][2 * kMaxCareDilation + 1] = {};
  bool valid[kMaxAxes][2 * kMaxCareDilation + 1] = {}, past[2 * kMaxCareDilation + 1] = {};
  uint32_t stride[kMaxAxes] = {0, 0, 0, 0}, reflected = 0, s = 1;
  const int m = mirror_axis(g);
  for (int d = static_cast<int>(dims) - 1; d >= 0; --d) {
    const Axis& a = g.axis[d];
    stride[d] = s;
    s *= a.count;
    const detail::AnglePlan plan = a.kind == AxisKind::bounded ? detail::AnglePlan{} : detail::angle_plan(a);
    reflected += (d == m ? plan.reflect : a.count - 1u) * stride[d];
    for (uint32_t j = 0; j < side; ++j) {
      const int off = static_cast<int>(j) - static_cast<int>(radius);
      // Fused, as GCC contracted y + off * step here with FMA at hand: the same bits on
      // every build.
      const float z = std::fma(static_cast<float>(off), a.step, y[d]);
      bool clamped = false;
      uint32_t turns = 0, i = 0;
      if (a.kind == AxisKind::bounded) {
        valid[d][j] = detail::bounded_node(detail::bounded_plan(a), z, &i, &clamped);
      } else {
        valid[d][j] = detail::angle_turns(z, &turns);
        i = detail::angle_node(plan, turns);
        if (d == m) past[j] = i >= plan.count;
      }
      node[d][j] = i;
    }
  }
  uint32_t o[kMaxAxes] = {0, 0, 0, 0};
  for (;;) {
    bool ok = true;
    uint32_t flat = 0;
    for (uint32_t d = 0; d < dims; ++d) ok = ok && valid[d][o[d]], flat += node[d][o[d]] * stride[d];
    if (ok) out.push_back(m >= 0 && past[o[m]] ? reflected - flat : flat);
    uint32_t d = 0;
    while (d < dims && ++o[d] == side) o[d++] = 0;
    if (d == dims) break;
  }
}

void start_box(const ProblemSpec& spec, double lo[kMaxAxes], double hi[kMaxAxes]) {
  const size_t n = std::min<size_t>(spec.axes.size(), kMaxAxes);
  for (size_t d = 0; d < n; ++d) {
    const AxisSpec& a = spec.axes[d];
    if (a.kind != AxisKind::bounded) lo[d] = 0.0, hi[d] = kTwoPiD;
    else lo[d] = a.min_rad(), hi[d] = a.max_rad();
  }
  const PlantInfo* p = find_plant(spec.plant);
  const PlantVariant* v = p ? p->variant(spec.axes.size()) : nullptr;
  if (!v) return;
  const bool any = std::find(v->has_start.begin(), v->has_start.end(), true) != v->has_start.end();
  for (size_t d = 0; d < n && any; ++d) {
    if (v->has_start[d]) lo[d] = v->start_lo[d], hi[d] = v->start_hi[d];
    else if (spec.axes[d].kind == AxisKind::bounded) lo[d] = hi[d] = 0.0;
  }
}

std::vector<uint8_t> care_mask(const ProblemSpec& spec, const std::vector<int8_t>& policy, int threads,
                               CareStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  const CareSpec& care = spec.care;
  const GridSpec g = grid_of(spec);
  const uint32_t n = grid_size(g), dims = g.dims;
  if (policy.size() != n)
    throw std::invalid_argument("care_mask: " + std::to_string(policy.size()) + " actions for " + std::to_string(n) +
                                " nodes");
  std::vector<uint8_t> mask(n, kCareCore);
  CareStats st;
  if (care.empty()) {
    st.nodes = st.core_nodes = n;
    if (stats) *stats = st;
    return mask;
  }
  const std::unique_ptr<Plant> plant = make_plant(spec);
  const PlantInfo* info = find_plant(spec.plant);
  const PlantVariant* variant = info ? info->variant(dims) : nullptr;
  const double duration = info ? info->trial_seconds : 10.0;
  const double plant_step = variant && variant->discrete ? spec.dt : kPlantStep;
  bool angle[kMaxAxes] = {false, false, false, false};
  bool limited[kMaxAxes] = {false, false, false, false}, saturate[kMaxAxes] = {false, false, false, false};
  double limit_lo[kMaxAxes] = {0, 0, 0, 0}, limit_hi[kMaxAxes] = {0, 0, 0, 0};
  for (uint32_t d = 0; d < dims; ++d) {
    angle[d] = g.axis[d].kind != AxisKind::bounded;
    saturate[d] = !angle[d] && spec.axes[d].saturate;
    if (variant && d < variant->has_limit.size() && variant->has_limit[d])
      limited[d] = true, limit_lo[d] = variant->limit_lo[d], limit_hi[d] = variant->limit_hi[d];
  }
  double lo[kMaxAxes] = {0, 0, 0, 0}, hi[kMaxAxes] = {0, 0, 0, 0};
  start_box(spec, lo, hi);

  // The policy as firmware reads it: its packed2 table through tern::lookup.
  const std::vector<uint8_t> table = encode_packed2(policy);
  const PolicyView view{&g, static_cast<float>(spec.torque), Encoding::packed2, table.data(),
                        static_cast<uint32_t>(table.size())};

  const uint32_t runs = care.trials * static_cast<uint32_t>(care.rates.size());
  // Runs in groups of kLockstep trials at one rate, stepped together (plants::rk4_each).
  const uint32_t groups_per_rate = (care.trials + kLockstep - 1) / kLockstep;
  const int64_t groups = static_cast<int64_t>(groups_per_rate) * static_cast<int64_t>(care.rates.size());
  const int nt = threads > 0 ? threads : omp_get_max_threads();
  std::vector<NodeBits> bits(static_cast<size_t>(nt), NodeBits(0)), core(static_cast<size_t>(nt), NodeBits(0));
  uint32_t reached = 0;
  uint64_t lookups = 0;
  // The threads' bit sets zeroed by both cores: on one, their page faults were serial.
#pragma omp parallel for schedule(static, 1) num_threads(nt)
  for (int t = 0; t < 2 * nt; ++t) (t < nt ? bits[static_cast<size_t>(t)] : core[static_cast<size_t>(t - nt)]) = NodeBits(n);
#pragma omp parallel for schedule(dynamic, 2) num_threads(nt) reduction(+ : reached, lookups)
  for (int64_t group = 0; group < groups; ++group) {
    NodeBits& mine = bits[static_cast<size_t>(omp_get_thread_num())];
    NodeBits& looked_up = core[static_cast<size_t>(omp_get_thread_num())];
    std::vector<uint32_t> box;  // the dilation box's nodes at one lookup
    const double rate = care.rates[static_cast<size_t>(group / groups_per_rate)];
    const uint32_t first = static_cast<uint32_t>(group % groups_per_rate) * kLockstep;
    const uint32_t count = std::min(kLockstep, care.trials - first);
    const double period = 1.0 / rate;
    const uint64_t per_tick = static_cast<uint64_t>(std::max(1.0, std::ceil(period / plant_step - 1e-9)));
    const double h = period / static_cast<double>(per_tick);
    const uint64_t ticks = static_cast<uint64_t>(std::ceil(duration / period - 1e-9));
    double x[kLockstep][kMaxAxes] = {};
    double u[kLockstep] = {};
    bool done[kLockstep] = {};
    for (uint32_t r = 0; r < count; ++r) {
      // Start: a Halton point over the axes that have a spread (primes 2, 3, 5, 7 in order).
      static const uint32_t primes[kMaxAxes] = {2, 3, 5, 7};
      const uint32_t trial = first + r;
      for (uint32_t d = 0, k = 0; d < dims; ++d)
        x[r][d] = lo[d] == hi[d] ? lo[d] : lo[d] + (hi[d] - lo[d]) * radical_inverse(trial + 1u, primes[k++]);
      done[r] = plant->in_goal(x[r]);  // a start in the goal needs no lookup
      reached += done[r] ? 1u : 0u;
    }
    uint32_t live[kLockstep];
    auto gather_live = [&] {
      uint32_t m = 0;
      for (uint32_t r = 0; r < count; ++r)
        if (!done[r]) live[m++] = r;
      return m;
    };
    for (uint64_t k = 0; k < ticks; ++k) {
      uint32_t m = gather_live();
      if (m == 0) break;
      for (uint32_t i = 0; i < m; ++i) {
        const uint32_t r = live[i];
        float y[kMaxAxes] = {0, 0, 0, 0};
        for (uint32_t d = 0; d < dims; ++d)
          y[d] = static_cast<float>(angle[d] ? plants::wrap_two_pi<FloorMath>(x[r][d]) : x[r][d]);
        ++lookups;
        const NodeRef at = nearest_node(g, y);
        if (at.status != Status::invalid) looked_up.set(at.index);
        dilation_nodes(g, y, care.dilation, box);
        for (const uint32_t node : box) mine.set(node);
        u[r] = lookup(view, y).torque;
      }
      for (uint64_t j = 0; j < per_tick && m > 0; ++j) {
        if (plant->discrete()) {
          for (uint32_t i = 0; i < m; ++i) plant->step(x[live[i]], u[live[i]], h);
        } else {
          plants::rk4_each<kLockstep>([&](uint32_t r, const double* s, double* dx) { plant->deriv(s, u[r], dx); },
                                      dims, live, m, x, h);
        }
        for (uint32_t i = 0; i < m; ++i) {
          double* const xr = x[live[i]];
          bool inside = true;
          for (uint32_t d = 0; d < dims; ++d) {
            if (saturate[d]) xr[d] = std::min(spec.axes[d].max_rad(), std::max(spec.axes[d].min_rad(), xr[d]));
            inside = inside && std::isfinite(xr[d]);
            if (limited[d] && !(xr[d] >= limit_lo[d] && xr[d] <= limit_hi[d])) inside = false;
          }
          if (plant->in_goal(xr)) done[live[i]] = true, ++reached;
          else if (!inside) done[live[i]] = true;
        }
        m = gather_live();
      }
    }
  }
  // The threads' sets merged into the first's, then the mask and its counts, 64 nodes a word.
  const int64_t words = static_cast<int64_t>(bits[0].word.size());
  uint32_t core_nodes = 0, outside = 0;
#pragma omp parallel for schedule(static) num_threads(nt) reduction(+ : core_nodes, outside)
  for (int64_t w = 0; w < words; ++w) {
    uint64_t any = 0, looked = 0;
    for (int t = 0; t < nt; ++t) {
      any |= bits[static_cast<size_t>(t)].word[static_cast<size_t>(w)];
      looked |= core[static_cast<size_t>(t)].word[static_cast<size_t>(w)];
    }
    const uint32_t last = std::min<uint32_t>(64, n - static_cast<uint32_t>(w) * 64);
    for (uint32_t b = 0; b < last; ++b) {
      const uint8_t level = (looked >> b) & 1u ? kCareCore : (any >> b) & 1u ? kCareShell : kCareOutside;
      mask[static_cast<size_t>(w) * 64 + b] = level;
      core_nodes += level == kCareCore ? 1u : 0u;
      outside += level == kCareOutside ? 1u : 0u;
    }
  }
  st.core_nodes = core_nodes;
  st.nodes = n - outside;
  st.runs = runs;
  st.reached = reached;
  st.lookups = lookups;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = st;
  return mask;
}

CareStats apply_care_region(const ProblemSpec& spec, const std::vector<int8_t>& policy,
                            std::vector<uint8_t>& admissible, const std::vector<uint8_t>* shell_admissible,
                            int threads) {
  CareStats st;
  if (spec.care.empty()) {  // every node: nothing to compute or allocate
    st.nodes = st.core_nodes = static_cast<uint32_t>(admissible.size());
    return st;
  }
  const std::vector<uint8_t> mask = care_mask(spec, policy, threads, &st);
  if (admissible.size() != mask.size() || (shell_admissible && shell_admissible->size() != mask.size()))
    throw std::invalid_argument("apply_care_region: " + std::to_string(admissible.size()) +
                                " admissible sets for " + std::to_string(mask.size()) + " nodes");
#pragma omp parallel for schedule(static) num_threads(threads > 0 ? threads : omp_get_max_threads())
  for (int64_t i = 0; i < static_cast<int64_t>(mask.size()); ++i) {
    const size_t j = static_cast<size_t>(i);
    if (mask[j] == kCareOutside) admissible[j] = kAdmitNeg | kAdmitZero | kAdmitPos;
    else if (mask[j] == kCareShell && shell_admissible) admissible[j] = (*shell_admissible)[j];
  }
  return st;
}

}  // namespace tern::gen
