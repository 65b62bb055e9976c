// A fixed-size array on transparent huge pages where the kernel offers them.
// The sweeps gather 2^D corners from a value array of up to ~140 MB; with 4 KiB
// pages nearly every gather misses the TLB, with 2 MiB pages few do.
#pragma once

#include <sys/mman.h>

#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

namespace tern::gen {

template <class T>
class HugeBuffer {
 public:
  HugeBuffer() = default;
  explicit HugeBuffer(size_t n) : n_(n) {
    if (n == 0) return;
    if (!huge(n * sizeof(T))) {  // small: whole huge pages would cost more than the TLB misses they save
      p_ = static_cast<T*>(std::aligned_alloc(64, (n * sizeof(T) + 63) / 64 * 64));
      if (!p_) throw std::bad_alloc();
      return;
    }
    const size_t bytes = (n * sizeof(T) + kHugePage - 1) / kHugePage * kHugePage;
    p_ = static_cast<T*>(std::aligned_alloc(kHugePage, bytes));
    if (!p_) throw std::bad_alloc();
    madvise(p_, bytes, MADV_HUGEPAGE);  // advisory: ignored where unsupported
  }
  static constexpr size_t kHugePage = size_t{2} << 20;
  // Whether a buffer of this many bytes goes on huge pages (and so is resident in
  // whole 2 MiB pages as it is written).
  static constexpr bool huge(size_t bytes) { return bytes >= 8 * kHugePage; }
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
  void fill(const T& v) {
    for (size_t i = 0; i < n_; ++i) p_[i] = v;
  }

 private:
  T* p_ = nullptr;
  size_t n_ = 0;
};

}  // namespace tern::gen
