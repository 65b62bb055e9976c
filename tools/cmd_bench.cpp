// `tern bench`: solver speed, lookup latency and instruction counts, policy sizes and
// closed-loop success per table format, in one bench report (JSON + Markdown). The
// work is in tools/bench/ (run.hpp); this file is the command line.
#include <cstdio>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench/report.hpp"
#include "bench/run.hpp"
#include "commands.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/spec.hpp"

namespace tern::cli {
namespace {

struct BenchArgs {
  bool quick = false, quiet = false, keep_work = false, no_valgrind = false;
  std::string json = "bench.json", markdown = "bench.md", work, embedded, lookup_bench, lookup_count, plant_library;
  std::vector<std::string> presets, formats, specs;
  int threads = 0;
  uint32_t trials = 0;
  double min_time = 0;
  int repetitions = 0;
};

// The command line as typed (argv[0] as given), for the bench report.
std::string command_line() {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::string all, arg, out;
  std::getline(f, all, '\0');
  out = all;
  while (std::getline(f, arg, '\0')) {
    const bool plain = !arg.empty() && arg.find_first_of(" \t\"'$`\\") == std::string::npos;
    out += " " + (plain ? arg : "'" + arg + "'");
  }
  return out.empty() ? "tern bench" : out;
}

void write(const std::string& path, const std::string& text) {
  try {
    gen::write_file_atomic(path, text.data(), text.size());
  } catch (const std::exception& e) {
    throw CommandError{kIoError, e.what()};
  }
}

void run(const BenchArgs& args) {
  bench::Options o = bench::default_options("/proc/self/exe");
  o.quick = args.quick;
  o.presets = args.presets;
  o.spec_files = args.specs;
  o.formats = args.formats;
  o.threads = args.threads;
  o.trials = args.trials;
  o.min_time = args.min_time;
  o.repetitions = args.repetitions;
  o.work_dir = args.work;
  o.keep_work = args.keep_work;
  if (!args.embedded.empty()) o.embedded = args.embedded;
  if (!args.lookup_bench.empty()) o.lookup_bench = args.lookup_bench;
  if (!args.lookup_count.empty()) o.lookup_count = args.lookup_count;
  if (!args.plant_library.empty()) o.plant_library = args.plant_library;
  if (args.no_valgrind) o.valgrind.clear();
  o.command = command_line();
  if (!args.quiet)
    o.progress = [](const std::string& line) {
      std::fprintf(stderr, "bench: %s\n", line.c_str());
      std::fflush(stderr);
    };
  for (const std::string& p : o.presets) gen::preset(p);  // an unknown name: SpecError, exit 3, with a hint
  bench::Report r;
  try {
    r = bench::run(o);
  } catch (const gen::SpecError&) {
    throw;
  } catch (const std::exception& e) {
    throw CommandError{kFailure, std::string("bench: ") + e.what()};
  }
  const std::string md = bench::to_markdown(r);
  if (!args.json.empty()) write(args.json, bench::to_json(r));
  if (!args.markdown.empty()) write(args.markdown, md);
  std::fputs(md.c_str(), stdout);
  if (!args.quiet) std::fprintf(stderr, "bench: wrote %s and %s\n", args.json.c_str(), args.markdown.c_str());
}

}  // namespace

void add_bench(CLI::App& app) {
  auto args = std::make_shared<BenchArgs>();
  CLI::App* c = app.add_subcommand(
      "bench", "Measure solver speed, lookup latency, instructions, sizes and closed-loop success in one report");
  c->add_flag("--quick", args->quick,
              "Small grids (presets coarsened to <= 60,000 nodes), 40 trials, short benchmarks: a smoke run");
  c->add_option("--json", args->json, "Write the bench report as JSON")->capture_default_str();
  c->add_option("--markdown", args->markdown, "Write the bench report as Markdown (also printed)")->capture_default_str();
  c->add_option("--preset", args->presets, "Preset(s) to measure (repeatable; default: every preset)");
  c->add_option("--spec", args->specs,
                "Spec file(s) to measure after the presets (repeatable; with --spec alone, no presets); one that "
                "poses a preset's problem, solved another way (hold integrator, sweep method), is judged against "
                "that preset's solver targets; a plant library's plant needs --plants, which the child solves get too");
  c->add_option("--format", args->formats, "Table format(s) (repeatable; default: every format tern compile offers)");
  c->add_option("--threads", args->threads, "Solver threads (default: all cores)");
  c->add_option("--trials", args->trials, "Closed-loop trials per table (default 400, --quick 40)")
      ->check(CLI::PositiveNumber);
  c->add_option("--min-time", args->min_time, "Seconds per lookup benchmark repetition (default 0.5, --quick 0.05)");
  c->add_option("--repetitions", args->repetitions, "Lookup benchmark repetitions, median reported (default 5, --quick 3)");
  c->add_option("--work", args->work, "Keep artifacts, headers, objects and tables in this folder");
  c->add_flag("--keep-work", args->keep_work, "Keep the temporary work folder (its path is in the notes)");
  c->add_option("--embedded", args->embedded,
                "Embedded-target numbers to include: a .json file (rows), a text file of 'KIND key=value ...' records "
                "(tools/embedded.sh's results.txt), or a folder holding bench.json or results.txt "
                "(default: embedded/ of this build, else build/embedded of the source tree: where tools/embedded.sh "
                "writes)");
  c->add_option("--lookup-bench", args->lookup_bench, "The lookup_bench executable (default: beside tern)");
  c->add_option("--lookup-count", args->lookup_count, "The lookup_count executable (default: beside tern)");
  c->add_option("--plant-library", args->plant_library,
                "The plant library of the 'plant library vs built in' row: tern::plants::Pendulum4 registered as "
                "pendulum-library (default: libtern_bench_pendulum_library.so beside tern)");
  c->add_flag("--no-valgrind", args->no_valgrind, "Skip the instruction counts");
  c->add_flag("-q,--quiet", args->quiet, "No progress lines");
  c->footer(
      "Each preset is solved by a child `tern solve` (so its peak memory is its own), its policy compiled in every\n"
      "table format, each table measured: ns/lookup (lookup_bench, Google Benchmark), instructions/lookup\n"
      "(lookup_count under valgrind --tool=callgrind), decoder bytes (-Os object of the generated header),\n"
      "closed-loop success (tern sim's protocol). The full run solves the acrobot: minutes, both cores.\n"
      "Nothing is judged: exit 0 unless a stage could not run at all.");
  c->callback([args] { run(*args); });
}

}  // namespace tern::cli
