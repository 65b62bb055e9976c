#include "bench/bandwidth.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>

namespace tern::bench {

double stream_triad_bytes_per_second(int threads, size_t bytes_per_array, int repetitions) {
  const int64_t n = static_cast<int64_t>(bytes_per_array / sizeof(float));
  const std::unique_ptr<float[]> a(new float[static_cast<size_t>(n)]), b(new float[static_cast<size_t>(n)]),
      c(new float[static_cast<size_t>(n)]);
  const int t = threads > 0 ? threads : omp_get_max_threads();
  // First touch by the threads that will run the triad (pages land near them).
#pragma omp parallel for schedule(static) num_threads(t)
  for (int64_t i = 0; i < n; ++i) a[i] = 0.0f, b[i] = 1.0f, c[i] = 2.0f;
  double best = 0;
  const float s = 3.0f;
  for (int r = 0; r < repetitions; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(static) num_threads(t)
    for (int64_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (sec > 0) best = std::max(best, 3.0 * static_cast<double>(n) * sizeof(float) / sec);
  }
  // Keep the result observable so the loops are not elided.
  volatile float sink = a[static_cast<size_t>(n / 2)];
  (void)sink;
  return best;
}

}  // namespace tern::bench
