// Distributed solves (docs/DISTRIBUTED.md): how the processes of one solve share values.
// The solver owns a contiguous range of nodes (node_range) and calls an Exchange at
// fixed points: once to plan which values cross, after every sweep to move them, and
// for the global reductions and the final gather. A single process uses LocalExchange
// (nothing crosses); tern built with MPI adds make_mpi_exchange() (exchange_mpi.cpp).
//
// Every call is collective: all ranks make it, in the same order.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace tern::gen {

// Partition boundaries are multiples of this many nodes: a multiple of the hold
// integrator's lanes (kLanes = 16) and of the sparse block (64), so the batches that
// compute transitions are the same whatever the rank count (the hold chooses its
// sub-step count per batch; a batch split differently would change the results).
inline constexpr uint32_t kPartitionBlock = 4096;

struct NodeRange {
  uint32_t first = 0, last = 0;  // [first, last)
  uint32_t size() const { return last - first; }
};

// Rank `rank` of `ranks` owns an equal share of whole blocks (the last rank the tail).
inline NodeRange node_range(uint32_t n, int ranks, int rank) {
  const uint64_t blocks = (uint64_t{n} + kPartitionBlock - 1) / kPartitionBlock;
  auto cut = [&](int r) {
    const uint64_t b = blocks * static_cast<uint64_t>(r) / static_cast<uint64_t>(ranks);
    return static_cast<uint32_t>(std::min<uint64_t>(n, b * kPartitionBlock));
  };
  return NodeRange{cut(rank), cut(rank + 1)};
}

// What one rank moved (for the report: `tern solve --json`, the progress line).
struct ExchangeStats {
  uint64_t owned_nodes = 0;
  uint64_t ghost_values = 0;        // values received from other ranks every sweep
  uint64_t bytes_per_sweep = 0;     // sent + received
  uint32_t peers = 0;               // ranks it receives from
  uint64_t exchanges = 0;
  double seconds = 0;               // in exchange() (waiting included)
};

// An error one rank met, agreed on by all ranks (first_error): every rank throws it,
// rank 0 reports it.
class RankError : public std::runtime_error {
 public:
  RankError(int rank, int ranks, int code, const std::string& what)
      : std::runtime_error("rank " + std::to_string(rank) + " of " + std::to_string(ranks) + ": " + what),
        rank_(rank), code_(code) {}
  int rank() const { return rank_; }
  int code() const { return code_; }

 private:
  int rank_, code_;
};

class Exchange {
 public:
  virtual ~Exchange() = default;
  virtual int rank() const { return 0; }
  virtual int ranks() const { return 1; }
  // Ranks on this host (to share its memory between them).
  virtual int local_ranks() const { return 1; }
  // need: the extended indices (ascending) this rank reads and `owner` of each, another rank.
  virtual void plan(const std::vector<uint32_t>& need, const std::vector<int>& owner) { (void)need, (void)owner; }
  // Writes into v (the ghost-extended value array) the planned values, from their owners' v.
  virtual void exchange(float* v) { (void)v; }
  virtual float max(float x) { return x; }
  virtual double max(double x) { return x; }
  virtual uint64_t sum(uint64_t x) { return x; }
  virtual bool any(bool x) { return x; }
  // Rank 0's bytes to every rank.
  virtual void broadcast(void* data, size_t bytes) { (void)data, (void)bytes; }
  // Per-node arrays: each rank's `slice` (its range's nodes, `width` bytes each) lands at
  // range.first in rank 0's `all` (n nodes; unused on the others). Rank 0's slice may
  // already be in place.
  virtual void gather(const void* slice, NodeRange range, size_t width, void* all);
  // Rank 0 gets every rank's values, rank by rank.
  virtual std::vector<double> gather_doubles(const std::vector<double>& mine) { return mine; }
  // Collective: the lowest rank with an error (has_error) and its code and message,
  // or -1 when no rank has one.
  struct Failure {
    int rank = -1;
    int code = 0;
    std::string message;
  };
  virtual Failure first_error(bool has_error, int code, const std::string& message) {
    return has_error ? Failure{0, code, message} : Failure{};
  }
  // Ends the whole job now (a rank's error the others cannot see).
  [[noreturn]] virtual void abort(int code);
  virtual ExchangeStats stats() const { return {}; }
};

// The single process.
class LocalExchange : public Exchange {};

// How many processes the launcher started for this job (mpirun, srun: from their
// environment), else 1.
int launched_ranks();

#ifdef TERN_HAVE_MPI
// MPI_Init (threads: funneled) now, MPI_Finalize when the exchange is destroyed.
std::unique_ptr<Exchange> make_mpi_exchange();
#endif

}  // namespace tern::gen
