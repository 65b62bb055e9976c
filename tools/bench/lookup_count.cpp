// lookup_count TABLE --mode nearest|vote --n N
//
// Performs exactly N tern::lookup calls on the table file's policy (bench_table.hpp),
// over a fixed pool of random states, inside one marker function per mode:
// tern_bench_count_nearest / tern_bench_count_vote. For exact instruction counts,
//   valgrind --tool=callgrind --toggle-collect=tern_bench_count_nearest lookup_count T --mode nearest --n N
// counts only that function ("Collected : X"); `tern bench` runs it with N and 2N
// and takes (X(2N) - X(N)) / N: instructions per lookup, the loop's own few included,
// the function's entry and exit cancelled. Prints the lookups done and a checksum.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "bench_table.hpp"

extern "C" __attribute__((noinline)) int64_t tern_bench_count_nearest(const tern::PolicyView* v, const float* states,
                                                                      uint32_t dims, uint64_t n) {
  int64_t sum = 0;
  for (uint64_t i = 0; i < n; ++i)
    sum += tern::lookup(*v, states + (i & (tern::bench::kStatesPool - 1)) * dims, tern::LookupMode::nearest).sign;
  return sum;
}

extern "C" __attribute__((noinline)) int64_t tern_bench_count_vote(const tern::PolicyView* v, const float* states,
                                                                   uint32_t dims, uint64_t n) {
  int64_t sum = 0;
  for (uint64_t i = 0; i < n; ++i)
    sum += tern::lookup(*v, states + (i & (tern::bench::kStatesPool - 1)) * dims, tern::LookupMode::vote).sign;
  return sum;
}

int main(int argc, char** argv) {
  std::string table, mode = "nearest";
  uint64_t n = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mode" && i + 1 < argc) mode = argv[++i];
    else if (a == "--n" && i + 1 < argc) n = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "-h" || a == "--help") {
      std::printf("usage: lookup_count TABLE --mode nearest|vote --n N\n");
      return 0;
    } else if (table.empty() && a[0] != '-') table = a;
    else {
      std::fprintf(stderr, "lookup_count: unexpected argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (table.empty() || n == 0 || (mode != "nearest" && mode != "vote")) {
    std::fprintf(stderr, "usage: lookup_count TABLE --mode nearest|vote --n N\n");
    return 2;
  }
  try {
    const tern::bench::TableFile t = tern::bench::read_table_file(table);
    const std::vector<float> states =
        tern::bench::random_states(t.grid, tern::bench::kStatesPool, tern::bench::kStatesSeed);
    const tern::PolicyView v = t.view();
    const int64_t sum = mode == "nearest" ? tern_bench_count_nearest(&v, states.data(), t.grid.dims, n)
                                          : tern_bench_count_vote(&v, states.data(), t.grid.dims, n);
    std::printf("%s %s lookups %llu checksum %lld\n", t.name.c_str(), mode.c_str(), static_cast<unsigned long long>(n),
                static_cast<long long>(sum));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lookup_count: %s\n", e.what());
    return 3;
  }
  return 0;
}
