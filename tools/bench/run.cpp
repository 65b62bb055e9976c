#include "bench/run.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>

#include "bench/bandwidth.hpp"
#include "bench/bench_table.hpp"
#include "bench/embedded.hpp"
#include "bench/format.hpp"
#include "bench/machine.hpp"
#include "bench/objects.hpp"
#include "bench/plant_library.hpp"
#include "bench/process.hpp"
#include "bench/tool_output.hpp"
#include "tern/sim/sim.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/encode.hpp"
#include "tern/gen/plant.hpp"
#include "tern/gen/solver.hpp"
#include "tern/gen/spec.hpp"

// Where the build put things; CMake defines them (tools/CMakeLists.txt).
#ifndef TERN_BENCH_CXX
#define TERN_BENCH_CXX "c++"
#endif
#ifndef TERN_BENCH_SIZE
#define TERN_BENCH_SIZE "size"
#endif
#ifndef TERN_BENCH_NM
#define TERN_BENCH_NM "nm"
#endif
#ifndef TERN_BENCH_VALGRIND
#define TERN_BENCH_VALGRIND "valgrind"
#endif
#ifndef TERN_BENCH_RUNTIME_INCLUDE
#define TERN_BENCH_RUNTIME_INCLUDE ""
#endif
#ifndef TERN_BENCH_SOURCE_DIR
#define TERN_BENCH_SOURCE_DIR ""
#endif
#ifndef TERN_BENCH_BINARY_DIR
#define TERN_BENCH_BINARY_DIR ""
#endif
#ifndef TERN_BENCH_INSTALLED_PLANT_DIR
#define TERN_BENCH_INSTALLED_PLANT_DIR "lib/tern"
#endif
#ifndef TERN_BENCH_FLAGS
#define TERN_BENCH_FLAGS ""
#endif

namespace tern::bench {
namespace {

// A C identifier from free text: other characters -> '_', runs collapsed.
std::string ident(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (ok) out += c;
    else if (!out.empty() && out.back() != '_') out += '_';
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  return out;
}

struct Work {  // the work folder, removed at the end unless kept
  std::string dir;
  bool remove = false;
  ~Work() {
    if (remove && !dir.empty()) {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  }
};

struct TableJob {
  size_t row;
  std::string path, name;  // name: "<plant>/<format>", as in the table file
};


// The distributed row: the same spec by `mpirun -np 2 tern solve` (each rank half the
// cores), its artifact compared byte for byte with the one-process solve's. Not run
// (and said why) when there is no mpirun or tern was built without MPI.
SolveFigures distributed_solve(const std::string& tern, int threads, unsigned cores, const std::string& dir,
                               const std::string& id, const std::string& toml, const std::string& single,
                               const std::vector<std::string>& plant_args) {
  SolveFigures f;
  f.ranks = 2;
  const std::string mpirun = find_program("mpirun");
  if (mpirun.empty()) {
    f.not_run = "no mpirun on PATH";
    return f;
  }
  // Open MPI's switches by environment (other MPIs ignore them): run as root if we are,
  // more ranks than cores allowed, no single-copy transport (containers lack it), and no
  // binding (Open MPI binds each of 2 ranks to one core, which its threads would share).
  setenv("OMPI_MCA_hwloc_base_binding_policy", "none", 0);
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 0);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 0);
  setenv("OMPI_MCA_rmaps_base_oversubscribe", "1", 0);
  setenv("OMPI_MCA_btl_vader_single_copy_mechanism", "none", 0);
  const std::string artifact = dir + "/" + id + ".2ranks.tern", json = dir + "/" + id + ".2ranks.solve.json";
  const int per_rank = threads > 0 ? threads : std::max(1, static_cast<int>(cores) / 2);
  std::vector<std::string> argv = {mpirun, "-np", "2", tern, "solve", "--spec", toml, "-o", artifact, "--log",
                                   dir + "/" + id + ".2ranks.log.csv", "--json", json, "--checkpoint-every", "0", "-q",
                                   "--threads", std::to_string(per_rank)};
  argv.insert(argv.end(), plant_args.begin(), plant_args.end());
  const Process p = run_process(argv, dir);
  if (!p.ok() && !(p.exit_code == 1 && access(json.c_str(), R_OK) == 0)) {
    f.not_run = p.err.find("built without MPI") != std::string::npos
                    ? "tern built without MPI"
                    : "`mpirun -np 2 tern solve` failed (exit " + std::to_string(p.exit_code) + "): " + tail(p.err, 200);
    return f;
  }
  f = parse_solve_json(read_file(json));
  f.wall_seconds = p.wall_seconds;
  f.identical = read_file(artifact) == read_file(single);
  return f;
}
}  // namespace

Options default_options(const std::string& self) {
  Options o;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::weakly_canonical(self, ec);
  o.tern = exe.string();
  const std::filesystem::path dir = exe.parent_path();
  for (auto [name, field] : {std::pair<const char*, std::string*>{"lookup_bench", &o.lookup_bench},
                             std::pair<const char*, std::string*>{"lookup_count", &o.lookup_count}}) {
    const std::string p = (dir / name).string();
    if (executable(p)) *field = p;
  }
  // The bench's plant library: beside tern in the build tree, in <libdir>/tern installed.
  const char* kPlantLibrary = "libtern_bench_pendulum_library.so";
  o.plant_library = (dir / kPlantLibrary).string();  // checked when used
  if (!std::filesystem::exists(o.plant_library, ec)) {
    const std::filesystem::path installed = dir.parent_path() / TERN_BENCH_INSTALLED_PLANT_DIR / kPlantLibrary;
    if (std::filesystem::exists(installed, ec)) o.plant_library = installed.string();
  }
  o.cxx = TERN_BENCH_CXX;
  o.size = TERN_BENCH_SIZE;
  o.nm = TERN_BENCH_NM;
  o.valgrind = TERN_BENCH_VALGRIND;
  o.runtime_include = TERN_BENCH_RUNTIME_INCLUDE;
  // tools/embedded.sh writes its records to OUT/results.txt: OUT is embedded/ of the
  // build tree under ctest, build/embedded of the source tree by default.
  std::vector<std::string> places;
  if (std::string(TERN_BENCH_BINARY_DIR).size()) places.push_back(std::string(TERN_BENCH_BINARY_DIR) + "/embedded");
  if (std::string(TERN_BENCH_SOURCE_DIR).size()) places.push_back(std::string(TERN_BENCH_SOURCE_DIR) + "/build/embedded");
  for (const std::string& p : places) {
    std::string found;
    if (o.embedded.empty()) o.embedded = p;
    try {
      read_embedded(p, &found);
    } catch (const std::exception&) {
      found = p;  // there, but unreadable: run() says why
    }
    if (!found.empty()) {
      o.embedded = p;
      break;
    }
  }
  return o;
}

Report run(const Options& in) {
  Options o = in;
  if (o.presets.empty() && o.spec_files.empty()) o.presets = gen::preset_names();
  if (o.trials == 0) o.trials = o.quick ? 40 : 400;
  if (!(o.min_time > 0)) o.min_time = o.quick ? 0.05 : 0.5;
  if (o.repetitions <= 0) o.repetitions = o.quick ? 3 : 5;
  if (o.count_lookups == 0) o.count_lookups = kStatesPool;
  std::vector<gen::TableFormat> formats;
  if (o.formats.empty()) {
    formats = gen::concrete_table_formats();
  } else {
    for (const std::string& f : o.formats) {
      const std::optional<gen::TableFormat> t = gen::parse_table_format(f);
      if (!t || *t == gen::TableFormat::automatic) {
        std::string names;
        for (gen::TableFormat c : gen::concrete_table_formats()) names += std::string(names.empty() ? "" : ", ") + gen::table_format_name(c);
        throw std::runtime_error("unknown table format '" + f + "' (formats: " + names + ")");
      }
      formats.push_back(*t);
    }
  }
  auto say = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  if (!executable(o.tern)) throw std::runtime_error("the tern binary is needed for the solves (got '" + o.tern + "')");

  Work work;
  if (o.work_dir.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/tern-bench-XXXXXX";
    if (!mkdtemp(pattern.data())) throw std::runtime_error(std::string("mkdtemp: ") + std::strerror(errno));
    work.dir = pattern;
    work.remove = !o.keep_work;
  } else {
    std::filesystem::create_directories(o.work_dir);
    work.dir = o.work_dir;
  }
  const std::string& dir = work.dir;

  Report r;
  r.command = o.command.empty() ? "tern bench" + std::string(o.quick ? " --quick" : "") : o.command;
  r.version = TERN_VERSION;
  r.commit = git_commit(TERN_BENCH_SOURCE_DIR, dir);
  r.date = utc_now();
  r.machine = machine_info();
  r.compiler = compiler_text();
  r.flags = TERN_BENCH_FLAGS;
  r.quick = o.quick;
  r.trials = o.trials;
  // The memory the sweeps stream against: measured first, while nothing else of ours runs.
  say("memory bandwidth (STREAM triad)");
  r.stream_bytes_per_second = stream_triad_bytes_per_second(o.threads, o.quick ? size_t{64} << 20 : size_t{256} << 20);

  const Tools tools{find_program(o.cxx), find_program(o.size), find_program(o.nm), o.runtime_include};
  const std::string valgrind = find_program(o.valgrind);
  const bool sizes = !tools.cxx.empty() && !tools.size.empty() && !o.runtime_include.empty();
  if (sizes) r.size_compiler = std::filesystem::path(tools.cxx).filename().string() + " -Os (host)";
  else r.notes.push_back("sizes skipped: no compiler, `size` or runtime include folder found");
  if (o.quick)
    r.notes.push_back("quick mode: presets coarsened to at most " + with_commas(o.quick_max_nodes) + " nodes, " +
                      std::to_string(o.trials) + " trials, lookup benchmarks " + fixed(o.min_time, 2) + " s x " +
                      std::to_string(o.repetitions));

  std::vector<TableJob> tables;
  bool objects_done = false;
  // What to measure: the presets, then the spec files (named by their spec's name).
  struct Problem {
    std::string name, preset;  // preset: the one whose problem it poses ("" if none)
    gen::ProblemSpec spec;
  };
  std::vector<Problem> problems;
  for (const std::string& p : o.presets) problems.push_back({p, p, gen::preset(p)});
  for (const std::string& f : o.spec_files) {
    gen::ProblemSpec s = gen::load_spec_file(f);
    std::string same;
    for (const std::string& p : gen::preset_names())
      if (same.empty() && gen::same_problem(s, gen::preset(p))) same = p;
    problems.push_back({s.name.empty() ? ident(f) : s.name, same, s});
  }
  for (const Problem& pr : problems) {
    const std::string& preset = pr.name;
    const gen::ProblemSpec& problem = pr.spec;
    gen::ProblemSpec spec = problem;
    if (o.quick) spec = gen::quick_spec(spec, o.quick_max_nodes);
    const std::string id = ident(preset);
    const std::string toml = dir + "/" + id + ".toml", artifact = dir + "/" + id + ".tern";
    const std::string json = dir + "/" + id + ".solve.json";
    write_file(toml, gen::to_toml(spec));

    // 1. Solver, in its own process.
    say("solve " + preset + " (" + with_commas(gen::node_count(spec)) + " nodes)");
    std::vector<std::string> argv = {o.tern, "solve", "--spec", toml, "-o", artifact, "--log", dir + "/" + id + ".log.csv",
                                     "--json", json, "--checkpoint-every", "0", "-q"};
    if (o.threads > 0) argv.insert(argv.end(), {"--threads", std::to_string(o.threads)});
    std::vector<std::string> loaded;  // the plant libraries this process has loaded, for the child too
    for (const gen::PlantInfo& info : gen::plant_registry())
      if (info.origin != "built in" && std::find(loaded.begin(), loaded.end(), info.origin) == loaded.end())
        loaded.push_back(info.origin);
    std::vector<std::string> plant_args;
    for (const std::string& lib : loaded) plant_args.insert(plant_args.end(), {"--plants", lib});
    argv.insert(argv.end(), plant_args.begin(), plant_args.end());
    const Process p = run_process(argv, dir);
    if (!p.ok() && !(p.exit_code == 1 && access(json.c_str(), R_OK) == 0))  // 1: written, not converged
      throw std::runtime_error("`" + joined(argv) + "` failed (exit " + std::to_string(p.exit_code) +
                               "): " + tail(p.err));
    SolveFigures f = parse_solve_json(read_file(json));
    f.preset = preset;
    f.problem = pr.preset;
    f.peak_rss_bytes = p.max_rss_bytes;
    f.estimate_bytes = gen::solve_memory_bytes(spec);
    f.wall_seconds = p.wall_seconds;
    r.solves.push_back(f);
    say("  " + seconds_text(f.total_seconds) + ", " + std::to_string(f.sweeps) + " sweeps, peak " +
        bytes_text(f.peak_rss_bytes));
    if (r.solves.size() == 1) {  // the first problem, once more on 2 ranks
      say("solve " + preset + " on 2 ranks (mpirun)");
      SolveFigures d;
      if (spec.sweep_order == gen::SweepOrder::slabs) {  // tern solve refuses it on ranks: say so, run nothing
        d.ranks = 2;
        d.not_run = "sweep_order = \"slabs\" solves in one process (a distributed solve sweeps in Jacobi order)";
      } else {
        d = distributed_solve(o.tern, o.threads, r.machine.cores, dir, id, toml, artifact, plant_args);
      }
      d.preset = preset;
      d.problem = pr.preset;
      if (d.not_run.empty()) d.estimate_bytes = gen::solve_memory_bytes(spec, 2);
      say(d.not_run.empty() ? "  " + seconds_text(d.total_seconds) + (*d.identical ? ", identical" : ", DIFFERENT artifact")
                            : "  n/a: " + d.not_run);
      r.solves.push_back(d);
    }

    // 2. Per format: table, sizes, closed loop.
    const gen::Artifact a = gen::read_artifact(artifact);
    const GridSpec grid = gen::grid_of(a.spec);
    const sim::Simulator sim(a.spec);
    sim::SimSettings settings = sim::default_settings(a.spec);
    settings.trials = o.trials;
    // The robustness column: masses, lengths, centres of mass off by up to 10% at 50 Hz,
    // for plants that have such parameters (the ones --param-error draws).
    std::optional<sim::SimSettings> model_error;
    bool has_physical = false;
    if (const gen::PlantInfo* info = gen::find_plant(a.spec.plant))
      for (const gen::ParamInfo& q : info->params) has_physical |= q.unit == "kg" || q.unit == "m";
    if (has_physical) {
      model_error = settings;
      model_error->param_error = 0.1;
      model_error->rate_hz = 50;
    }
    for (const gen::TableFormat format : formats) {
      const std::string fname = gen::table_format_name(format);
      const std::string name = "bench_" + ident(preset + "_" + fname);
      gen::CompileOptions copt;
      copt.name = name;
      copt.format = format;
      copt.table_storage = gen::TableStorage::incbin;  // the table outside the object: the decoder alone
      gen::CompiledPolicy c;
      try {
        say("  " + fname + ": encode");
        c = gen::compile_policy(a, copt);
      } catch (const std::exception& e) {
        r.notes.push_back(preset + "/" + fname + ": not compiled (" + e.what() + ")");
        continue;
      }
      if (c.encoding != gen::encoding_of(format))
        r.notes.push_back(preset + "/" + fname + ": tern compile wrote encoding " + encoding_name(c.encoding) +
                          " (the compiler does not offer this format yet)");
      PolicyRow row;
      row.plant = preset;
      row.format = gen::table_format_name(c.format);
      row.layout = c.layout;
      row.nodes = c.nodes;
      row.exact = c.exact;
      row.data_bytes = c.table.size();

      TableFile t;
      t.name = preset + "/" + row.format;
      t.grid = grid;
      t.torque = static_cast<float>(a.spec.torque);
      t.encoding = c.encoding;
      t.bytes = c.table;
      const std::string table_path = dir + "/" + ident(preset + "_" + row.format) + ".table";
      write_file(table_path, serialize_table_file(t));
      tables.push_back({r.rows.size(), table_path, t.name});

      if (sizes) {
        say("  " + row.format + ": decoder size");
        const std::string header = "policy_" + c.name + ".hpp";
        write_file(dir + "/" + header, c.header);
        const std::string ns = "tern_policy_" + c.name;
        std::vector<Symbol> syms;
        auto near = compile_object(tools, dir, c.name + "_nearest", lookup_tu(header, ns, "nearest"), &syms, r.notes);
        if (near && c.encoding == Encoding::packed2 && r.rows.empty()) {  // once: what a packed2 lookup drags in
          std::string other;
          uint64_t other_bytes = 0;
          for (const Symbol& y : syms)
            if (y.name.find("blocks_") != std::string::npos || y.name.find("runs_") != std::string::npos ||
                y.name.find("base3") != std::string::npos ||
                y.name.find("Base3") != std::string::npos) {
              other += (other.empty() ? "" : ", ") + std::string("`") + y.name + "` " + std::to_string(y.size);
              other_bytes += y.size;
            }
          if (!other.empty())
            r.notes.push_back("decoder bytes include every encoding's decoder: the packed2 lookup object of " + preset +
                              " also holds " + other + " (" + with_commas(other_bytes) +
                              " bytes), since at -Os the compiler keeps the decoder switch out of line instead of "
                              "specialising it for the header's constant encoding");
        }
        auto vote = compile_object(tools, dir, c.name + "_vote", lookup_tu(header, ns, "vote"), nullptr, r.notes);
        if (near) row.decoder_bytes = loaded_bytes(*near);
        if (vote) row.vote_code_bytes = loaded_bytes(*vote);
      }

      say("  " + row.format + ": closed loop, " + std::to_string(o.trials) + " trials");
      const PolicyView view{&grid, static_cast<float>(a.spec.torque), c.encoding, c.table.data(),
                            static_cast<uint32_t>(c.table.size())};
      if (check_view(view) == Status::ok) {
        const sim::RunResult res = sim.run(view, settings);
        row.successes = res.summary.successes;
        row.trials = res.summary.trials;
        row.success_rate = res.summary.success_rate();
        if (res.summary.successes > 0) {
          row.t_goal_median = res.summary.t_goal_median;
          row.t_goal_p90 = res.summary.t_goal_p90;
        }
        if (model_error) {
          const sim::RunResult off = sim.run(view, *model_error);
          row.successes_model_error = off.summary.successes;
          if (off.summary.successes > 0) row.t_goal_median_model_error = off.summary.t_goal_median;
        }
      } else {
        r.notes.push_back(preset + "/" + row.format + ": check_view refused the table; no closed loop");
      }
      r.rows.push_back(row);
    }

    // 3. The generated object of the first plant: the header with the table inside.
    if (sizes && !objects_done) {
      objects_done = true;
      for (const gen::TableFormat format : formats) {
        gen::CompileOptions copt;
        copt.name = "bench_obj_" + ident(preset + "_" + gen::table_format_name(format));
        copt.format = format;
        try {
          const gen::CompiledPolicy c = gen::compile_policy(a, copt);
          const std::string header = "policy_" + c.name + ".hpp";
          write_file(dir + "/" + header, c.header);
          say("  " + std::string(gen::table_format_name(c.format)) + ": generated object");
          auto secs = compile_object(tools, dir, c.name, lookup_tu(header, "tern_policy_" + c.name, "nearest"), nullptr,
                                     r.notes);
          if (secs) r.objects.push_back({preset, gen::table_format_name(c.format), gen::table_storage_name(c.storage), *secs});
        } catch (const std::exception& e) {
          r.notes.push_back(preset + "/" + gen::table_format_name(format) + ": no generated object (" + e.what() + ")");
        }
      }
    }
  }

  // 4. The runtime alone, per encoding.
  if (sizes) {
    std::vector<Encoding> encodings;
    for (const gen::TableFormat f : formats) {
      const Encoding e = gen::encoding_of(f);
      if (std::find(encodings.begin(), encodings.end(), e) == encodings.end()) encodings.push_back(e);
    }
    for (const Encoding e : encodings) {
      say(std::string("runtime code, ") + encoding_name(e));
      RuntimeCode rc;
      rc.encoding = encoding_name(e);
      auto secs = compile_object(tools, dir, "runtime_" + rc.encoding, runtime_tu(e), &rc.symbols, r.notes);
      if (!secs) continue;
      rc.code_bytes = code_bytes(*secs);
      r.runtime.push_back(rc);
    }
  }

  // 4b. A plant library's transitions against the same model built in.
  if (std::find(o.presets.begin(), o.presets.end(), "pendulum-4d") != o.presets.end()) {
    gen::ProblemSpec spec = gen::preset("pendulum-4d");
    if (o.quick) spec = gen::quick_spec(spec, o.quick_max_nodes);
    say("plant library vs built in: pendulum-4d transitions");
    try {
      r.plant_libraries.push_back(
          bench_plant_library(o.plant_library, "pendulum-library", spec, o.quick ? 20000 : 200000, o.quick ? 3 : 9));
      const PlantLibraryFigures& f = r.plant_libraries.back();
      say("  built in " + fixed(f.ns_builtin, 1) + " ns, library " + fixed(f.ns_library, 1) + " ns per state-action");
    } catch (const std::exception& e) {
      r.notes.push_back(std::string("plant library vs built in: not measured: ") + e.what());
    }
  }

  // 5. ns per lookup: one Google Benchmark process for every table.
  if (!executable(o.lookup_bench)) {
    r.notes.push_back("ns/lookup skipped: lookup_bench not built (Google Benchmark: libbenchmark-dev)");
  } else if (!tables.empty()) {
    say("lookup latency (Google Benchmark, " + std::to_string(tables.size()) + " tables)");
    std::vector<std::string> argv = {o.lookup_bench, "--min-time", fixed(o.min_time, 3), "--repetitions",
                                     std::to_string(o.repetitions)};
    for (const TableJob& t : tables) argv.push_back(t.path);
    const Process p = run_process(argv, dir);
    if (!p.ok()) {
      r.notes.push_back("lookup_bench failed (exit " + std::to_string(p.exit_code) + "): " + tail(p.err, 300));
    } else {
      const std::map<std::string, double> ns = parse_benchmark_json(p.out);
      for (const TableJob& t : tables) {
        auto n = ns.find(t.name + "/nearest");
        auto v = ns.find(t.name + "/vote");
        if (n != ns.end()) r.rows[t.row].ns_per_lookup = n->second;
        if (v != ns.end()) r.rows[t.row].ns_per_lookup_vote = v->second;
      }
      try {
        const Json j = parse_json(p.out);
        if (const Json* ctx = member(j, "context")) {
          const Json* mhz = member(*ctx, "mhz_per_cpu");
          const Json* scaling = member(*ctx, "cpu_scaling_enabled");
          std::string note = "lookup_bench: Google Benchmark";
          if (mhz && mhz->is_number()) note += ", " + std::to_string(static_cast<int>(mhz->get<double>())) + " MHz";
          if (scaling && scaling->is_boolean() && scaling->get<bool>()) note += ", CPU scaling on";
          r.notes.push_back(note + "; " + std::to_string(o.repetitions) + " repetitions of at least " +
                            fixed(o.min_time, 2) + " s, median of the CPU time per lookup (not wall time, which "
                            "counts the time a shared machine runs other work)");
        }
      } catch (const std::exception&) {
      }
    }
  }

  // 6. Instructions per lookup: callgrind, N and 2N lookups, the difference over N.
  if (valgrind.empty()) {
    r.notes.push_back("instr/lookup skipped: valgrind not found");
  } else if (!executable(o.lookup_count)) {
    r.notes.push_back("instr/lookup skipped: lookup_count not built");
  } else {
    for (const TableJob& t : tables) {
      say("instructions per lookup, " + t.name);
      for (const char* mode : {"nearest", "vote"}) {
        std::optional<uint64_t> counted[2];
        for (int k = 0; k < 2; ++k) {
          const uint64_t n = o.count_lookups * static_cast<uint64_t>(k + 1);
          const Process p = run_process({valgrind, "--tool=callgrind", "--callgrind-out-file=/dev/null",
                                         std::string("--toggle-collect=tern_bench_count_") + mode, o.lookup_count, t.path,
                                         "--mode", mode, "--n", std::to_string(n)},
                                        dir);
          if (p.ok()) counted[k] = parse_callgrind_collected(p.err);
          else r.notes.push_back("callgrind on " + t.name + " " + mode + " failed: " + tail(p.err, 300));
        }
        if (counted[0] && counted[1] && *counted[1] >= *counted[0]) {
          const double per = static_cast<double>(*counted[1] - *counted[0]) / static_cast<double>(o.count_lookups);
          (std::string(mode) == "nearest" ? r.rows[t.row].instructions_per_lookup
                                          : r.rows[t.row].instructions_per_lookup_vote) = per;
        }
      }
    }
    r.notes.push_back("instr/lookup: valgrind --tool=callgrind over " + with_commas(o.count_lookups) + " and " +
                      with_commas(2 * o.count_lookups) + " lookups of the same " + with_commas(kStatesPool) +
                      " random states, the difference over " + with_commas(o.count_lookups) + " (the loop's own few included)");
  }

  // 7. Embedded targets, when their numbers exist.
  if (!o.embedded.empty()) {
    try {
      r.embedded = read_embedded(o.embedded, &r.embedded_source);
      // Named from the source tree when it lies there, so that a report names no path of this machine.
      const std::string tree = std::string(TERN_BENCH_SOURCE_DIR) + "/";
      auto from_tree = [&](std::string path) {
        if (tree.size() > 1 && path.rfind(tree, 0) == 0) path.erase(0, tree.size());
        return path;
      };
      r.embedded_source = from_tree(r.embedded_source);
      const std::string looked = from_tree(o.embedded);
      if (r.embedded_source.empty())
        r.notes.push_back("no embedded numbers: neither " + looked + "/bench.json nor " + looked +
                          "/results.txt (nor the file " + looked + ") exists");
      else if (embedded_markdown(r.embedded).empty())
        r.notes.push_back(r.embedded_source + ": no rows to show");
    } catch (const std::exception& e) {
      r.notes.push_back(o.embedded + ": embedded numbers not read (" + e.what() + ")");
      r.embedded = Json();
      r.embedded_source.clear();
    }
  }
  if (!work.remove) r.notes.push_back("work files kept in " + dir);
  return r;
}

}  // namespace tern::bench
