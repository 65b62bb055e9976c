// The memory estimate that `tern solve` checks --max-memory against, against what a
// solve actually holds at its peak (Linux: the resident high-water mark, reset
// before the solve so that only the solve's own memory counts).
#include <doctest/doctest.h>

#include <malloc.h>

#include <fstream>
#include <string>

#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

namespace {

// A field of /proc/self/status in bytes ("VmHWM:   1234 kB"); 0 when missing.
uint64_t status_bytes(const std::string& key) {
  std::ifstream f("/proc/self/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind(key + ":", 0) == 0) return std::stoull(line.substr(key.size() + 1)) * 1024;
  return 0;
}

// The solve's peak resident memory above what the process held before it; its swept
// nodes checked against the estimate's prediction of them.
uint64_t measured_peak(const tern::gen::ProblemSpec& spec) {
  const double predicted = static_cast<double>(tern::gen::estimated_swept_nodes(spec));
  // Memory an earlier case freed but the heap kept would be reused unseen: return it,
  // and keep glibc from raising its mmap threshold after a large free (the solve's
  // arrays would then come from heaps whose freed pages stay resident).
  mallopt(M_MMAP_THRESHOLD, 128 * 1024);
  malloc_trim(0);
  {
    std::ofstream clear("/proc/self/clear_refs");
    clear << "5";  // resets VmHWM to the current resident size
  }
  const uint64_t before = status_bytes("VmRSS");
  tern::gen::SolveOptions opt;
  opt.threads = 2;
  const tern::gen::SolveResult r = tern::gen::solve(spec, opt);
  REQUIRE(r.converged);
  MESSAGE(spec.name << ": " << r.dynamic_nodes << " nodes swept, " << predicted << " predicted");
  CHECK(predicted >= 0.98 * r.dynamic_nodes);
  CHECK(predicted <= 1.02 * r.dynamic_nodes);
#ifdef TERN_SANITIZED
  // AddressSanitizer's shadow memory, redzones and quarantine are resident too, and its
  // allocator ignores mallopt: the peak would measure the sanitizer (tools/sanitize.sh).
  (void)before;
  MESSAGE("sanitized build: the peak is not compared");
  return 0;
#else
  const uint64_t peak = status_bytes("VmHWM");
  REQUIRE(peak > before);
  return peak - before;
#endif
}

// The estimate against the measured peak, within 10% either way; what names the case.
void check_estimate(const tern::gen::ProblemSpec& spec, const std::string& what) {
  const uint64_t peak = measured_peak(spec);
  if (peak == 0) return;  // no /proc (not Linux), or a sanitized build: nothing to compare
  const double estimate = static_cast<double>(tern::gen::solve_memory_bytes(spec));
  MESSAGE(what << ": estimate " << estimate / 1e6 << " MB, measured " << static_cast<double>(peak) / 1e6 << " MB");
  CHECK(estimate >= 0.9 * static_cast<double>(peak));
  CHECK(estimate <= 1.1 * static_cast<double>(peak));
}

}  // namespace

TEST_CASE("the memory estimate is within 10% of a dense solve's measured peak") {
  check_estimate(tern::gen::preset("pendulum-4d"), "pendulum-4d");
}

TEST_CASE("the memory estimate is within 10% of a slab-ordered solve's measured peak (one value array)") {
  tern::gen::ProblemSpec spec = tern::gen::preset("pendulum-4d");
  spec.sweep_order = tern::gen::SweepOrder::slabs;
  spec.evaluation_sweeps = 4;
  check_estimate(spec, "pendulum-4d, slabs");
}

TEST_CASE("the memory estimate is within 10% of a robust solve's measured peak") {
  // Four parameter sets: four transition tables, the largest part of the estimate.
  tern::gen::ProblemSpec spec = tern::gen::preset("pendulum-4d");
  spec.robust.sets = 4;
  spec.robust.params.push_back({"m", 0.9, 1.1});
  check_estimate(spec, "pendulum-4d, 4 sets");
}

TEST_CASE("the memory estimate is within 10% of the measured peak when only a third of the nodes are swept") {
  // The acrobot's grids: most nodes leave the grid whatever the action, and only the
  // swept ones' transitions are kept, so the estimate must predict how many there are.
  tern::gen::ProblemSpec spec = tern::gen::preset("acrobot-small");
  spec.samples_per_cell = 1;
  check_estimate(spec, "acrobot-small, K = 1");
}

TEST_CASE("the memory estimate is within 10% of a stochastic solve's measured peak, in both row layouts") {
  // Merged rows (their size sampled by the estimate) and per-sample rows (a dense table
  // per sample, of the swept nodes only).
  for (const tern::gen::StochasticRows rows : {tern::gen::StochasticRows::merged, tern::gen::StochasticRows::samples}) {
    tern::gen::ProblemSpec spec = tern::gen::coarsen(tern::gen::preset("pendulum-4d"), 2);
    spec.samples_per_cell = 8;
    spec.stochastic_rows = rows;
    check_estimate(spec, "pendulum-4d coarsened 2x, K = " + std::to_string(spec.samples_per_cell) + ", " +
                             std::string(tern::gen::stochastic_rows_name(rows)) + " rows");
  }
}
