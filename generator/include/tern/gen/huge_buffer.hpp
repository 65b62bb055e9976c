// A fixed-size array, 2 MiB-aligned when large, and on transparent huge pages (where
// the kernel offers them) when it is gathered from: the sweeps gather 2^D corners from
// value arrays of up to ~140 MB, where 4 KiB pages miss the TLB on nearly every gather.
// Arrays that are streamed (the transition tables, read in order) stay on 4 KiB pages:
// on this project's machine kind (a VM) faulting huge pages in cost 2.4-2.8 s per GB
// against 0.4 s for 4 KiB pages on 2026-12-24 (the next day the host gave the reverse
// order), and streaming gains little from them (docs/SOLVER.md, "Memory").
#pragma once

#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <utility>
#include <vector>

namespace tern::gen {

// An allocator whose resize() leaves new trivial elements unwritten, for arrays that a
// parallel loop fills right after: a std::vector zero-fills them first, on one core, and
// on this project's machine kind that is mostly page faults (docs/SOLVER.md, "Faulting
// memory in").
template <class T>
struct UnwrittenAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UnwrittenAllocator<U>;
  };
  UnwrittenAllocator() = default;
  template <class U>
  UnwrittenAllocator(const UnwrittenAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
template <class T>
using UnwrittenVector = std::vector<T, UnwrittenAllocator<T>>;

template <class T>
class HugeBuffer {
 public:
  enum class Access { streamed, gathered };
  HugeBuffer() = default;
  explicit HugeBuffer(size_t n, Access access = Access::streamed) : n_(n) {
    if (n == 0) return;
    if (!huge(n * sizeof(T))) {  // small: whole huge pages would cost more than the TLB misses they save
      p_ = static_cast<T*>(std::aligned_alloc(64, (n * sizeof(T) + 63) / 64 * 64));
      if (!p_) throw std::bad_alloc();
      return;
    }
    const size_t bytes = (n * sizeof(T) + kHugePage - 1) / kHugePage * kHugePage;
    p_ = static_cast<T*>(std::aligned_alloc(kHugePage, bytes));
    if (!p_) throw std::bad_alloc();
    if (access == Access::gathered) madvise(p_, bytes, MADV_HUGEPAGE);  // advisory: ignored where unsupported
  }
  static constexpr size_t kHugePage = size_t{2} << 20;
  // Whether a buffer of this many bytes is allocated in whole huge pages (and, when
  // gathered from, lives on them).
  static constexpr bool huge(size_t bytes) { return bytes >= 8 * kHugePage; }
  // Bytes resident once `used` bytes of a buffer of `size` bytes are written from its
  // start: whole 2 MiB pages where it lives on huge pages.
  static constexpr uint64_t resident(uint64_t used, uint64_t size, Access access) {
    return huge(size) && access == Access::gathered ? (used + kHugePage - 1) / kHugePage * kHugePage : used;
  }
  HugeBuffer(const HugeBuffer&) = delete;
  HugeBuffer& operator=(const HugeBuffer&) = delete;
  HugeBuffer(HugeBuffer&& o) noexcept : p_(std::exchange(o.p_, nullptr)), n_(std::exchange(o.n_, 0)) {}
  HugeBuffer& operator=(HugeBuffer&& o) noexcept {
    std::swap(p_, o.p_);
    std::swap(n_, o.n_);
    return *this;
  }
  ~HugeBuffer() { std::free(p_); }

  T* data() { return p_; }
  const T* data() const { return p_; }
  size_t size() const { return n_; }
  T& operator[](size_t i) { return p_[i]; }
  const T& operator[](size_t i) const { return p_[i]; }

 private:
  T* p_ = nullptr;
  size_t n_ = 0;
};

}  // namespace tern::gen
