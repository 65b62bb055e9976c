#include "distributed.hpp"

#include <algorithm>
#include <cstring>

namespace tern::gen::detail {
namespace {

// Turns the marked extended indices into the plan: ghost slots stand for their
// sources; real nodes owned by other ranks are what crosses.
void plan_marked(Exchange& ex, const GridSpec& g, const ExtendedLayout& e, const GhostMap& ghosts, NodeRange own,
                 std::vector<bool>& mark) {
  for (const auto& [ghost, src] : ghosts)
    if (mark[ghost]) mark[src] = true, mark[ghost] = false;
  const uint32_t n = grid_size(g);
  std::vector<uint32_t> cut;  // first node of each rank, and n
  for (int r = 0; r < ex.ranks(); ++r) cut.push_back(node_range(n, ex.ranks(), r).first);
  cut.push_back(n);
  uint32_t node_stride[kMaxAxes] = {1, 1, 1, 1};
  for (int d = static_cast<int>(g.dims) - 2; d >= 0; --d) node_stride[d] = node_stride[d + 1] * g.axis[d + 1].count;
  std::vector<uint32_t> need;
  std::vector<int> owner;
  for (size_t x = 0; x < e.size; ++x) {
    if (!mark[x]) continue;
    size_t rest = x;
    uint32_t node = 0;
    for (int d = static_cast<int>(e.dims) - 1; d >= 0; --d) {
      node += static_cast<uint32_t>(rest % e.count[d] - e.offset[d]) * node_stride[d];
      rest /= e.count[d];
    }
    if (node >= own.first && node < own.last) continue;
    need.push_back(static_cast<uint32_t>(x));
    owner.push_back(static_cast<int>(std::upper_bound(cut.begin(), cut.end(), node) - cut.begin()) - 1);
  }
  mark = {};
  ex.plan(need, owner);
}

}  // namespace

void plan_dense(Exchange& ex, const GridSpec& g, const ExtendedLayout& e, const GhostMap& ghosts, NodeRange own,
                const std::vector<const Successor*>& tables, size_t swept) {
  std::vector<bool> mark(e.size, false);  // a bit per extended entry
  const uint32_t corners = 1u << g.dims;
  for (const Successor* t : tables)
    for (size_t j = 0; j < swept * kActions; ++j) {
      if (t[j].base >= kSuccGoal) continue;
      for (uint32_t c = 0; c < corners; ++c) {
        uint32_t x = t[j].base;
        for (uint32_t d = 0; d < g.dims; ++d)
          if (c & (1u << d)) x += e.stride[d];
        mark[x] = true;
      }
    }
  plan_marked(ex, g, e, ghosts, own, mark);
}

void plan_sparse(Exchange& ex, const GridSpec& g, const ExtendedLayout& e, const GhostMap& ghosts, NodeRange own,
                 const SparseTransitions& t, const uint32_t* nodes, size_t count) {
  std::vector<bool> mark(e.size, false);  // a bit per extended entry
  for (size_t k = 0; k < count; ++k)
    for (int a = 0; a < kActions; ++a) {
      t.row(nodes[k], a).for_each([&](uint32_t corner, uint32_t) { mark[corner] = true; });
    }
  plan_marked(ex, g, e, ghosts, own, mark);
}

const SolveState* share_resume(Exchange* ex, const SolveState* mine, SolveState& shared) {
  if (!ex) return mine;
  uint64_t head[5] = {mine != nullptr, 0, 0, 0, 0};
  if (mine) {
    head[1] = mine->spec_hash, head[2] = mine->sweeps, head[3] = mine->values.size(), head[4] = mine->policy.size();
  }
  ex->broadcast(head, sizeof head);
  if (!head[0]) return nullptr;
  if (ex->rank() == 0) shared = *mine;
  shared.spec_hash = head[1];
  shared.sweeps = static_cast<uint32_t>(head[2]);
  shared.values.resize(head[3]);
  shared.policy.resize(head[4]);
  shared.log.resize(shared.sweeps);  // read_checkpoint() checks that there are `sweeps` records
  ex->broadcast(shared.values.data(), shared.values.size() * sizeof(float));
  ex->broadcast(shared.policy.data(), shared.policy.size());
  ex->broadcast(shared.log.data(), shared.log.size() * sizeof(SweepRecord));
  return &shared;
}

SolveState gather_state(Exchange& ex, const GridSpec& g, const ExtendedLayout& e, const GhostMap& ghosts,
                        NodeRange own, const float* v, const std::vector<int8_t>& policy) {
  const uint32_t n = grid_size(g);
  const bool root = ex.rank() == 0;
  std::vector<float> mine(own.size()), all(root ? n : 0);
  copy_out_of_extended(g, e, v, own.first, own.last, mine.data());
  ex.gather(mine.data(), own, sizeof(float), all.data());
  SolveState s;
  if (root) s.policy = policy;
  ex.gather(policy.data() + own.first, own, 1, root ? s.policy.data() : nullptr);
  if (!root) return s;
  s.values.assign(v, v + e.size);
  copy_into_extended(g, e, all.data(), 0, n, s.values.data());
  for (const auto& [ghost, src] : ghosts) s.values[ghost] = s.values[src];
  return s;
}

void reduce_stats(Exchange& ex, TransitionStats& s) {
  s.transitions = ex.sum(s.transitions);
  s.goal = ex.sum(s.goal);
  s.out = ex.sum(s.out);
  s.substeps_total = ex.sum(s.substeps_total);
  s.substeps_max = static_cast<uint32_t>(ex.max(static_cast<double>(s.substeps_max)));
  s.seconds = ex.max(s.seconds);
}

}  // namespace tern::gen::detail
