// The solver's side of a distributed solve (tern/gen/exchange.hpp): what solve() calls
// at its few hooks, kept here so that solver.cpp only gains the calls.
#pragma once

#include <utility>
#include <vector>

#include "tern/gen/exchange.hpp"
#include "tern/gen/huge_buffer.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"

namespace tern::gen::detail {

// A ghost slot of the extended value array and the extended index of the real node whose
// value it holds.
struct Ghost {
  uint32_t slot;
  uint32_t source;
};
using GhostMap = UnwrittenVector<Ghost>;

// The exchange when there are several ranks, else null (the single-process path).
inline Exchange* distributed(const SolveOptions& opt) {
  return opt.exchange && opt.exchange->ranks() > 1 ? opt.exchange : nullptr;
}
// The nodes this process computes and sweeps: all of them when alone.
inline NodeRange owned_range(uint32_t n, const SolveOptions& opt) {
  const Exchange* ex = distributed(opt);
  return ex ? node_range(n, ex->ranks(), ex->rank()) : NodeRange{0, n};
}

// Plans the exchange: the values this rank's swept nodes read (their successors'
// corners, and the sources of the ghost slots among them) that other ranks own.
void plan_dense(Exchange& ex, const GridSpec& g, const ExtendedLayout& e, const GhostMap& ghosts, NodeRange own,
                const std::vector<const Successor*>& tables, size_t swept);
void plan_sparse(Exchange& ex, const GridSpec& g, const ExtendedLayout& e, const GhostMap& ghosts, NodeRange own,
                 const SparseTransitions& t, const uint32_t* nodes, size_t count);

// Rank 0's resume state (or none) on every rank: returns `mine` alone, else `shared`.
const SolveState* share_resume(Exchange* ex, const SolveState* mine, SolveState& shared);
// The whole state on rank 0 (the others: empty), as a single process would have it.
SolveState gather_state(Exchange& ex, const GridSpec& g, const ExtendedLayout& e, const GhostMap& ghosts,
                        NodeRange own, const float* v, const std::vector<int8_t>& policy);
// Sums (and maxima) of every rank's transition counts.
void reduce_stats(Exchange& ex, TransitionStats& s);

// Runs f; with several ranks, an error any of them met is thrown on all of them as a
// RankError (code: 3, a plant's error; 1, any other), so none waits for the others.
template <class F>
void agreed(Exchange* ex, F&& f) {
  if (!ex) return f();
  bool failed = false;
  int code = 1;
  std::string message;
  try {
    f();
  } catch (const PlantError& e) {
    failed = true, code = 3, message = e.what();
  } catch (const std::exception& e) {
    failed = true, message = e.what();
  }
  const Exchange::Failure fl = ex->first_error(failed, code, message);
  if (fl.rank >= 0) throw RankError(fl.rank, ex->ranks(), fl.code, fl.message);
}

}  // namespace tern::gen::detail
