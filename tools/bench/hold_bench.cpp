// hold_bench: the solver's holds timed alone, on one thread. The transitions of a whole
// solve run on both cores of a host whose speed drifts by a tenth within seconds; this
// times a fixed sample of the same 16-node batches the solver holds (every Nth batch of
// the grid, in node order, under each action) and reports the fastest of R repetitions,
// which resolves a few percent. The checksum sums the end states and how each hold
// ended, so two builds can be seen to compute the same holds.
//
//   hold_bench --preset acrobot [--spec FILE] [--every 1000] [--repetitions 60]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

int main(int argc, char** argv) {
  using namespace tern;
  using namespace tern::gen;
  CLI::App app{"Time the solver's holds of a spec on one thread (microseconds per 16-node hold)"};
  std::string preset_name, spec_path;
  int64_t every = 1000;
  int repetitions = 60;
  app.add_option("--preset", preset_name, "Built-in problem");
  app.add_option("--spec", spec_path, "Problem spec file (TOML)");
  app.add_option("--every", every, "Hold every Nth batch of the grid (default 1000)")->check(CLI::PositiveNumber);
  app.add_option("--repetitions", repetitions, "Repetitions; the fastest is reported (default 60)")
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    if (preset_name.empty() == spec_path.empty()) throw std::runtime_error("give one of --preset or --spec");
    const ProblemSpec spec = spec_path.empty() ? preset(preset_name) : load_spec_file(spec_path);
    const auto plant = make_plant(spec);
    const GridSpec g = grid_of(spec);
    const int64_t batches = (static_cast<int64_t>(grid_size(g)) + kLanes - 1) / kLanes;
    const float torque = static_cast<float>(spec.torque);
    double best = 0.0, checksum = 0.0;
    uint64_t holds = 0, substeps = 0;
    for (int rep = 0; rep < repetitions; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      holds = 0, substeps = 0, checksum = 0.0;
      for (int64_t b = 0; b < batches; b += every) {
        const uint32_t first = static_cast<uint32_t>(b * kLanes);
        const int lanes = static_cast<int>(std::min<int64_t>(kLanes, grid_size(g) - first));
        Batch start{};
        for (int l = 0; l < lanes; ++l) {
          float x[kMaxAxes] = {0, 0, 0, 0};
          node_state(g, first + static_cast<uint32_t>(l), x);
          for (uint32_t d = 0; d < g.dims; ++d) start.x[d][l] = x[d];
        }
        for (int a = 0; a < kActions; ++a) {
          Batch cur = start;
          HoldEnd end[kLanes];
          substeps += plant->hold(cur, lanes, torque * action_sign(a), end);
          for (int l = 0; l < lanes; ++l) {
            checksum += 10.0 * static_cast<int>(end[l]);
            for (uint32_t d = 0; d < g.dims; ++d) checksum += cur.x[d][l];
          }
          ++holds;
        }
      }
      const double us = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() * 1e6 /
                        static_cast<double>(holds);
      best = rep == 0 ? us : std::min(best, us);
    }
    std::printf("%s: %.3f us per 16-node hold (fastest of %d), %llu holds, %.2f sub-steps a hold, checksum %.12g\n",
                spec.name.c_str(), best, repetitions, static_cast<unsigned long long>(holds),
                static_cast<double>(substeps) / static_cast<double>(holds), checksum);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hold_bench: %s\n", e.what());
    return 2;
  }
}
