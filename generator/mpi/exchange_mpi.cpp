// The MPI Exchange (tern/gen/exchange.hpp): one rank per process, the main thread
// alone calls MPI (OpenMP threads only sweep). Values cross with one MPI_Alltoallv per
// sweep carrying exactly the planned values; reductions are max and integer sums, so
// every rank sees the same numbers whatever the rank count.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include "tern/gen/exchange.hpp"

namespace tern::gen {
namespace {

using Clock = std::chrono::steady_clock;

class MpiExchange final : public Exchange {
 public:
  MpiExchange() {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks_);
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local);
    MPI_Comm_size(local, &local_ranks_);
    MPI_Comm_free(&local);
    const size_t r = static_cast<size_t>(ranks_);
    send_count_.assign(r, 0), send_disp_.assign(r, 0), recv_count_.assign(r, 0), recv_disp_.assign(r, 0);
  }
  ~MpiExchange() override { MPI_Finalize(); }

  int rank() const override { return rank_; }
  int ranks() const override { return ranks_; }
  int local_ranks() const override { return local_ranks_; }

  void plan(const std::vector<uint32_t>& need, const std::vector<int>& owner) override {
    // What I receive from each peer, grouped by peer, ascending within each.
    std::vector<std::vector<uint32_t>> from(static_cast<size_t>(ranks_));
    for (size_t i = 0; i < need.size(); ++i) from[static_cast<size_t>(owner[i])].push_back(need[i]);
    recv_idx_.clear();
    for (int p = 0; p < ranks_; ++p) {
      recv_disp_[p] = static_cast<int>(recv_idx_.size());
      recv_count_[p] = static_cast<int>(from[p].size());
      recv_idx_.insert(recv_idx_.end(), from[p].begin(), from[p].end());
    }
    MPI_Alltoall(recv_count_.data(), 1, MPI_INT, send_count_.data(), 1, MPI_INT, MPI_COMM_WORLD);
    int total = 0;
    for (int p = 0; p < ranks_; ++p) send_disp_[p] = total, total += send_count_[p];
    send_idx_.assign(static_cast<size_t>(total), 0);
    // The requests: the extended layout is the same on every rank.
    MPI_Alltoallv(recv_idx_.data(), recv_count_.data(), recv_disp_.data(), MPI_UINT32_T, send_idx_.data(),
                  send_count_.data(), send_disp_.data(), MPI_UINT32_T, MPI_COMM_WORLD);
    send_buf_.assign(send_idx_.size(), 0.0f);
    recv_buf_.assign(recv_idx_.size(), 0.0f);
    stats_.ghost_values = recv_idx_.size();
    stats_.bytes_per_sweep = 4 * (send_idx_.size() + recv_idx_.size());
    stats_.peers = 0;
    for (int p = 0; p < ranks_; ++p) stats_.peers += recv_count_[p] > 0;
  }

  void exchange(float* v) override {
    const auto t0 = Clock::now();
    for (size_t i = 0; i < send_idx_.size(); ++i) send_buf_[i] = v[send_idx_[i]];
    MPI_Alltoallv(send_buf_.data(), send_count_.data(), send_disp_.data(), MPI_FLOAT, recv_buf_.data(),
                  recv_count_.data(), recv_disp_.data(), MPI_FLOAT, MPI_COMM_WORLD);
    for (size_t i = 0; i < recv_idx_.size(); ++i) v[recv_idx_[i]] = recv_buf_[i];
    ++stats_.exchanges;
    stats_.seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }

  float max(float x) override {
    float y = x;
    MPI_Allreduce(&x, &y, 1, MPI_FLOAT, MPI_MAX, MPI_COMM_WORLD);
    return y;
  }
  double max(double x) override {
    double y = x;
    MPI_Allreduce(&x, &y, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    return y;
  }
  uint64_t sum(uint64_t x) override {
    uint64_t y = x;
    MPI_Allreduce(&x, &y, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    return y;
  }
  bool any(bool x) override {
    int a = x ? 1 : 0, b = 0;
    MPI_Allreduce(&a, &b, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return b != 0;
  }

  void broadcast(void* data, size_t bytes) override {
    // In pieces: MPI counts are int.
    constexpr size_t kPiece = size_t{1} << 30;
    auto* p = static_cast<char*>(data);
    for (size_t done = 0; done < bytes; done += kPiece)
      MPI_Bcast(p + done, static_cast<int>(std::min(kPiece, bytes - done)), MPI_BYTE, 0, MPI_COMM_WORLD);
  }

  void gather(const void* slice, NodeRange range, size_t width, void* all) override {
    // Counts in nodes (a contiguous type of `width` bytes), so they stay ints.
    MPI_Datatype node;
    MPI_Type_contiguous(static_cast<int>(width), MPI_BYTE, &node);
    MPI_Type_commit(&node);
    const int mine_range[2] = {static_cast<int>(range.first), static_cast<int>(range.size())};
    std::vector<int> ranges(rank_ == 0 ? 2 * static_cast<size_t>(ranks_) : 0);
    MPI_Gather(mine_range, 2, MPI_INT, ranges.data(), 2, MPI_INT, 0, MPI_COMM_WORLD);
    std::vector<int> counts, disps;
    for (int p = 0; rank_ == 0 && p < ranks_; ++p) disps.push_back(ranges[2 * p]), counts.push_back(ranges[2 * p + 1]);
    const void* src = slice;
    if (rank_ == 0) {
      // Rank 0's own slice may already be in place.
      const bool in_place = slice == static_cast<const char*>(all) + static_cast<size_t>(range.first) * width;
      MPI_Gatherv(in_place ? MPI_IN_PLACE : src, static_cast<int>(range.size()), node, all, counts.data(),
                  disps.data(), node, 0, MPI_COMM_WORLD);
    } else {
      MPI_Gatherv(src, static_cast<int>(range.size()), node, nullptr, nullptr, nullptr, node, 0, MPI_COMM_WORLD);
    }
    MPI_Type_free(&node);
  }

  std::vector<double> gather_doubles(const std::vector<double>& mine) override {
    std::vector<double> all(rank_ == 0 ? mine.size() * static_cast<size_t>(ranks_) : 0);
    MPI_Gather(mine.data(), static_cast<int>(mine.size()), MPI_DOUBLE, all.data(), static_cast<int>(mine.size()),
               MPI_DOUBLE, 0, MPI_COMM_WORLD);
    return all;
  }

  Failure first_error(bool has_error, int code, const std::string& message) override {
    int mine = has_error ? rank_ : ranks_, lowest = ranks_;
    MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (lowest == ranks_) return Failure{};
    Failure f;
    f.rank = lowest;
    int head[2] = {code, static_cast<int>(message.size())};
    MPI_Bcast(head, 2, MPI_INT, lowest, MPI_COMM_WORLD);
    f.code = head[0];
    f.message = rank_ == lowest ? message : std::string(static_cast<size_t>(head[1]), '\0');
    MPI_Bcast(f.message.data(), head[1], MPI_CHAR, lowest, MPI_COMM_WORLD);
    return f;
  }

  [[noreturn]] void abort(int code) override {
    MPI_Abort(MPI_COMM_WORLD, code);
    std::_Exit(code);
  }

  ExchangeStats stats() const override { return stats_; }

 private:
  int rank_ = 0, ranks_ = 1, local_ranks_ = 1;
  std::vector<int> send_count_, send_disp_, recv_count_, recv_disp_;
  std::vector<uint32_t> send_idx_, recv_idx_;
  std::vector<float> send_buf_, recv_buf_;
  ExchangeStats stats_;
};

}  // namespace

std::unique_ptr<Exchange> make_mpi_exchange() { return std::make_unique<MpiExchange>(); }

}  // namespace tern::gen
