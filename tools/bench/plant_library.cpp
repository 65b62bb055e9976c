#include "bench/plant_library.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <vector>

#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/plant.hpp"

namespace tern::bench {
namespace {

// Seconds for one pass: every sampled node x {-u, 0, +u}, kLanes at a time; with
// `out`, every end state and how the hold ended, for comparing two plants.
double pass(const gen::Plant& p, const std::vector<float>& states, uint32_t dims, float torque,
            std::vector<float>* out = nullptr) {
  const size_t n = states.size() / dims;
  gen::Batch b;
  gen::HoldEnd end[gen::kLanes];
  volatile float sink = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const float u : {-torque, 0.0f, torque})
    for (size_t i = 0; i < n; i += gen::kLanes) {
      const int lanes = static_cast<int>(std::min<size_t>(gen::kLanes, n - i));
      for (int l = 0; l < lanes; ++l)
        for (uint32_t d = 0; d < dims; ++d) b.x[d][l] = states[(i + l) * dims + d];
      p.hold(b, lanes, u, end);
      sink = sink + b.x[0][0];
      if (out)
        for (int l = 0; l < lanes; ++l) {
          for (uint32_t d = 0; d < dims; ++d) out->push_back(b.x[d][l]);
          out->push_back(static_cast<float>(end[l]));
        }
    }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The fastest pass: on a shared machine the other work only ever adds time.
double best(const std::vector<double>& v) { return v.empty() ? 0 : *std::min_element(v.begin(), v.end()); }

}  // namespace

PlantLibraryFigures bench_plant_library(const std::string& library, const std::string& loaded,
                                        const gen::ProblemSpec& spec, uint64_t max_nodes, int repetitions) {
  if (library.empty()) throw std::runtime_error("no plant library given");
  std::error_code ec;
  if (!std::filesystem::exists(library, ec))
    throw std::runtime_error("no plant library at " + library + " (build the target tern_bench_pendulum_library)");
  if (!gen::find_plant(loaded)) gen::load_plant_library(library);  // throws PlantError (a runtime_error)
  if (!gen::find_plant(loaded)) throw std::runtime_error(library + " does not register the plant '" + loaded + "'");

  gen::ProblemSpec other = spec;
  other.plant = loaded;
  const std::unique_ptr<gen::Plant> builtin = gen::make_plant(spec), lib = gen::make_plant(other);
  const GridSpec grid = gen::grid_of(spec);
  const uint32_t dims = grid.dims;
  const uint64_t nodes = gen::node_count(spec);
  const uint64_t stride = std::max<uint64_t>(1, (nodes + max_nodes - 1) / std::max<uint64_t>(1, max_nodes));
  std::vector<float> states;
  for (uint64_t i = 0; i < nodes; i += stride) {
    float x[kMaxAxes] = {};
    gen::node_state(grid, static_cast<uint32_t>(i), x);
    states.insert(states.end(), x, x + dims);
  }
  PlantLibraryFigures f;
  f.what = "plant library vs built in: " + spec.name + " transitions";
  f.library = library;
  f.builtin = spec.plant;
  f.loaded = loaded;
  f.grid_nodes = nodes;
  f.state_actions = states.size() / dims * 3;
  f.repetitions = std::max(1, repetitions);
  const float torque = static_cast<float>(spec.torque);
  std::vector<float> ends_builtin, ends_library;  // warm-up (pages, caches, frequency) and the comparison
  pass(*builtin, states, dims, torque, &ends_builtin);
  pass(*lib, states, dims, torque, &ends_library);
  f.identical = ends_builtin.size() == ends_library.size() &&
                std::memcmp(ends_builtin.data(), ends_library.data(), ends_builtin.size() * sizeof(float)) == 0;
  std::vector<double> a, b;
  for (int r = 0; r < f.repetitions; ++r) {
    a.push_back(pass(*builtin, states, dims, torque));
    b.push_back(pass(*lib, states, dims, torque));
  }
  f.ns_builtin = best(a) * 1e9 / static_cast<double>(f.state_actions);
  f.ns_library = best(b) * 1e9 / static_cast<double>(f.state_actions);
  return f;
}

}  // namespace tern::bench
