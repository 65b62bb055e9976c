// lookup_bench [options] INPUT... [--benchmark_* flags]
//
// Nanoseconds per tern::lookup, by Google Benchmark, for each INPUT and mode:
// INPUT is a table file written by `tern bench` (bench_table.hpp) or a .tern
// artifact (encoded here in --format). One benchmark per (input, mode), named
// "<name>/<mode>"; the output is Google Benchmark's JSON on stdout (unless a
// --benchmark_format is given), with the median of --repetitions runs.
//
// Each iteration is one lookup on a pool of 4096 random states (angles over a full
// turn, velocities over the grid's range; fixed seed), and the next state's index
// depends on the action just returned, so lookups do not overlap: this measures the
// latency of one call, as a control loop sees it, not the throughput of a batch.
// The view is a run-time value (as for a table in RAM); a firmware's constexpr kView
// can let the compiler fold the grid constants in and be a little faster.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench_table.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/encode.hpp"
#include "tern/gen/spec.hpp"

namespace {

struct Input {
  tern::bench::TableFile table;
  std::vector<float> states;
};

void usage() {
  std::printf(
      "usage: lookup_bench [--mode nearest|vote|both] [--min-time S] [--repetitions N] [--format F]\n"
      "                    INPUT... [--benchmark_* flags]\n"
      "  INPUT   a table file from `tern bench` (tern-bench-table) or a .tern artifact\n"
      "  --format F        encoding for .tern inputs (packed2, base3, blocks, ...; default packed2)\n"
      "  --mode M          lookup mode(s) to time (default both)\n"
      "  --min-time S      minimum seconds per repetition (default 0.5)\n"
      "  --repetitions N   repetitions; the JSON reports their median (default 5)\n");
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

tern::bench::TableFile from_artifact(const std::string& path, const std::string& format) {
  using namespace tern::gen;
  const Artifact a = read_artifact(path);
  const std::optional<TableFormat> f = parse_table_format(format);
  if (!f) throw std::runtime_error("unknown --format '" + format + "'");
  const tern::GridSpec g = grid_of(a.spec);
  const EncodedTable t = encode_table(g, a.policy, action_masks(a.policy, a.admissible, false), *f);
  tern::bench::TableFile out;
  out.name = a.spec.name + "/" + table_format_name(t.format);
  out.grid = g;
  out.torque = static_cast<float>(a.spec.torque);
  out.encoding = t.encoding;
  out.bytes = t.bytes;
  return out;
}

void run_lookups(benchmark::State& st, const Input* in, tern::LookupMode mode) {
  const tern::PolicyView v = in->table.view();
  const float* states = in->states.data();
  const uint32_t dims = in->table.grid.dims;
  uint32_t i = 0;
  for (auto _ : st) {
    const tern::Action a = tern::lookup(v, states + static_cast<size_t>(i) * dims, mode);
    benchmark::DoNotOptimize(a);
    i = (i + 1u + static_cast<uint32_t>(a.sign + 1)) & static_cast<uint32_t>(tern::bench::kStatesPool - 1);
  }
  st.SetItemsProcessed(static_cast<int64_t>(st.iterations()));
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> inputs;
  std::vector<char*> bench_args = {argv[0]};
  std::string mode = "both", format = "packed2";
  double min_time = 0.5;
  int repetitions = 5;
  bool has_format_flag = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      usage();
      return 0;
    } else if (a.rfind("--benchmark_", 0) == 0) {
      if (a.rfind("--benchmark_format", 0) == 0) has_format_flag = true;
      bench_args.push_back(argv[i]);
    } else if (a == "--mode" && i + 1 < argc) mode = argv[++i];
    else if (a == "--format" && i + 1 < argc) format = argv[++i];
    else if (a == "--min-time" && i + 1 < argc) min_time = std::strtod(argv[++i], nullptr);
    else if (a == "--repetitions" && i + 1 < argc) repetitions = std::atoi(argv[++i]);
    else if (a[0] != '-') inputs.push_back(a);
    else {
      std::fprintf(stderr, "lookup_bench: unknown option '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  if (inputs.empty() || (mode != "nearest" && mode != "vote" && mode != "both") || !(min_time > 0) ||
      repetitions < 1) {
    usage();
    return 2;
  }
  std::vector<std::unique_ptr<Input>> loaded;
  try {
    for (const std::string& path : inputs) {
      auto in = std::make_unique<Input>();
      in->table = ends_with(path, ".tern") ? from_artifact(path, format) : tern::bench::read_table_file(path);
      in->states = tern::bench::random_states(in->table.grid, tern::bench::kStatesPool, tern::bench::kStatesSeed);
      loaded.push_back(std::move(in));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lookup_bench: %s\n", e.what());
    return 3;
  }
  for (const auto& in : loaded)
    for (const tern::LookupMode m : {tern::LookupMode::nearest, tern::LookupMode::vote}) {
      const char* mname = m == tern::LookupMode::nearest ? "nearest" : "vote";
      if (mode != "both" && mode != mname) continue;
      auto* b = benchmark::RegisterBenchmark((in->table.name + "/" + mname).c_str(), run_lookups,
                                                             in.get(), m);
      b->Unit(benchmark::kNanosecond)->MinTime(min_time);
      if (repetitions > 1) b->Repetitions(repetitions)->ReportAggregatesOnly(true);
    }
  static char json_flag[] = "--benchmark_format=json";
  if (!has_format_flag) bench_args.push_back(json_flag);
  int bargc = static_cast<int>(bench_args.size());
  benchmark::Initialize(&bargc, bench_args.data());
  if (benchmark::ReportUnrecognizedArguments(bargc, bench_args.data())) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
