// `tern bench`'s run: every stage, from the solves to the embedded numbers, into one
// bench report (bench/report.hpp). Kept apart from the verb (tools/cmd_bench.cpp) so
// that tests/test_bench_report.cpp can drive it.
//
// What is measured, and how:
//   solver   a child `tern solve --spec P.toml --json P.solve.json` per preset (its own
//            process, so ru_maxrss from wait4 is that solve's peak memory): transitions
//            seconds, seconds per sweep (median over all sweeps), sweeps to epsilon,
//            total, state-action updates per second, threads.
//   lookup   ns per lookup (lookup_bench, Google Benchmark, CPU time, median of repetitions) and
//            instructions per lookup (lookup_count under valgrind --tool=callgrind,
//            (I(2N) - I(N)) / N), for nearest and vote, per (plant, format).
//   size     per (plant, format): the table's bytes (data), and the code of
//            tern::lookup(kView, state) compiled -Os from the header `tern compile`
//            writes (incbin form, so the table stays outside the object): decoder bytes,
//            nearest and vote separately; total = data + decoder (nearest). The same
//            header with the table inside (array/string form) compiled for the first
//            plant gives the generated object's sections (size -A). The runtime alone
//            (grid and table at run time) per encoding, with its symbols (nm -S).
//   plant library  ns per state-action of a plant library's model against the same
//            model built in, same grid, in this process (bench/plant_library.hpp).
//   success  the closed loop of tern sim (sim::Simulator) on each encoded table, the
//            seed report's protocol (400 trials; --quick: 40).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "bench/report.hpp"

namespace tern::bench {

struct Options {
  bool quick = false;
  std::vector<std::string> presets;        // default: every preset (gen::preset_names())
  // Spec files measured like presets, after them (e.g. a plant library's plant: the
  // child solves get --plants for every loaded plant library).
  std::vector<std::string> spec_files;
  uint64_t quick_max_nodes = 60000;        // --quick: grids coarsened to at most this (gen::quick_spec)
  int threads = 0;                         // tern solve --threads (0: all cores)
  uint32_t trials = 0;                     // closed-loop trials (0: 400, --quick 40)
  std::vector<std::string> formats;        // table formats (default: gen::concrete_table_formats())
  std::string work_dir;                    // where artifacts, headers and objects go (default: a temporary, removed)
  bool keep_work = false;
  // Tools. tern, lookup_bench, lookup_count: paths (empty: that stage is skipped);
  // valgrind, cxx, size, nm: paths or names on PATH (empty: skipped).
  std::string tern, lookup_bench, lookup_count, valgrind, cxx, size, nm;
  std::string runtime_include;             // runtime/include, for the size objects
  double min_time = 0;                     // lookup_bench --min-time (0: 0.5 s, --quick 0.05 s)
  int repetitions = 0;                     // lookup_bench --repetitions (0: 5, --quick 3)
  uint64_t count_lookups = 0;              // lookup_count N (0: kStatesPool, 4096)
  // A plant library of tern::plants::Pendulum4 registered as "pendulum-library"
  // (tern_bench_pendulum_library, beside tern): its transitions against the built-in
  // pendulum-4d's (bench/plant_library.hpp). Measured when the presets include
  // pendulum-4d; missing or refused: a note says so.
  std::string plant_library;
  std::string embedded;                    // embedded numbers: a file or folder (read_embedded), when it exists
  std::string command;                     // for the bench report
  std::function<void(const std::string&)> progress;  // one line per step (may be empty)
};

// Paths baked in at build time (compiler, size, nm, valgrind, the runtime's include
// folder) and the lookup executables beside `self` (the tern binary).
Options default_options(const std::string& self);

// Runs every stage; a stage whose tool is missing is skipped with a note. Throws
// std::runtime_error when a solve fails.
Report run(const Options& options);

}  // namespace tern::bench
