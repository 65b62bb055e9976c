// tern solve: spec -> value iteration -> .tern artifact.
#include <omp.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/checkpoint.hpp"
#include "tern/gen/exchange.hpp"
#include "tern/gen/spec.hpp"

namespace tern::cli {
namespace {

struct SolveArgs {
  std::string preset, spec_file, output, log_file, npy, json;
  int threads = 0;
  double max_memory_gb = 0;
  double checkpoint_seconds = 60;
  bool quiet = false, resume = false;
};

std::atomic<int> g_interrupts{0};

// First Ctrl-C (or SIGTERM): finish the sweep, checkpoint, stop. Second: stop now.
extern "C" void on_interrupt(int) {
  if (g_interrupts.fetch_add(1) >= 1) _exit(kInterrupted);
  const char msg[] = "\ntern: stopping after this sweep with a checkpoint (Ctrl-C again to abort now)\n";
  (void)!write(STDERR_FILENO, msg, sizeof msg - 1);
}

gen::ProblemSpec load_problem(const std::string& preset, const std::string& spec_file) {
  if (!preset.empty() && !spec_file.empty()) throw CommandError{kUsage, "give --preset or --spec, not both"};
  if (!preset.empty()) return gen::preset(preset);
  if (!spec_file.empty()) {
    try {
      return gen::load_spec_file(spec_file);
    } catch (const gen::SpecError&) {
      throw;
    } catch (const std::exception& e) {
      throw CommandError{kIoError, e.what()};
    }
  }
  throw CommandError{kUsage, "give --preset NAME or --spec FILE (see `tern spec list`)"};
}

// A distributed rank other than 0 whose error rank 0 reports: exits silently, with 0, so
// that mpirun does not end the job (killing rank 0) before rank 0 has printed the error;
// the job's exit code is rank 0's.
struct QuietExit {
  int code;
};

std::string bytes_text(uint64_t b) {
  char buf[32];
  if (b >= 1000000000ull) std::snprintf(buf, sizeof buf, "%.1f GB", static_cast<double>(b) / 1e9);
  else std::snprintf(buf, sizeof buf, "%llu MB", static_cast<unsigned long long>((b + 999999) / 1000000));
  return buf;
}

// Test hook (tests/distributed_solve.sh): TERN_TEST_KILL_RANK=R and
// TERN_TEST_KILL_AFTER_SWEEP=K make rank R kill itself after sweep K, as a machine lost
// mid-solve would (SIGKILL), or, with TERN_TEST_KILL_SIGNAL=TERM, as a rank asked to
// stop would (SIGTERM: every rank stops after that sweep with a checkpoint).
void maybe_kill_for_test(int rank, uint32_t sweep) {
  static const char* r = std::getenv("TERN_TEST_KILL_RANK");
  static const char* k = std::getenv("TERN_TEST_KILL_AFTER_SWEEP");
  static const char* sig = std::getenv("TERN_TEST_KILL_SIGNAL");
  if (r && k && std::atoi(r) == rank && static_cast<uint32_t>(std::atoi(k)) == sweep)
    raise(sig && std::string(sig) == "TERM" ? SIGTERM : SIGKILL);
}

uint64_t available_memory() {
  const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGESIZE);
  return pages > 0 && size > 0 ? static_cast<uint64_t>(pages) * static_cast<uint64_t>(size) : 0;
}

// Sweeps left until max|dV| < epsilon, from the recent geometric rate of decay.
std::optional<double> eta_seconds(const std::vector<gen::SweepRecord>& log, double epsilon, double per_sweep) {
  if (log.size() < 4) return std::nullopt;
  const double a = log[log.size() - 4].max_delta, b = log.back().max_delta;
  if (!(a > 0 && b > 0 && b < a)) return std::nullopt;
  const double rate = std::pow(b / a, 1.0 / 3.0);
  const double left = std::log(epsilon / b) / std::log(rate);
  return left > 0 ? left * per_sweep : 0.0;
}

// Refuses a grid over the memory limit (per rank: --max-memory, or this host's RAM
// shared by its ranks), naming a rank count whose ranks would fit.
void check_memory(const gen::ProblemSpec& spec, const SolveArgs& args, const gen::Exchange& ex) {
  const int ranks = ex.ranks();
  const uint64_t need = gen::solve_memory_bytes(spec, ranks);
  const uint64_t limit = args.max_memory_gb > 0 ? static_cast<uint64_t>(args.max_memory_gb * 1e9)
                                                : available_memory() / static_cast<uint64_t>(ex.local_ranks());
  if (limit == 0 || need <= limit) return;
  std::string what = "the grid of '" + spec.name + "' (" + std::to_string(gen::node_count(spec)) + " nodes) needs " +
                     bytes_text(need) + (ranks > 1 ? " per rank with " + std::to_string(ranks) + " ranks" : "") +
                     " to solve, over the " + bytes_text(limit) +
                     (args.max_memory_gb > 0 ? " of --max-memory" : " available") + (ranks > 1 ? " per rank" : "");
  std::string plan;
  for (int n = ranks + 1; n <= 4096 && plan.empty(); n = n < 64 ? n + 1 : n * 2) {
    const uint64_t per = gen::solve_memory_bytes(spec, n);
    if (per <= limit)
      plan = "; e.g. " + std::to_string(n) + " ranks of " + bytes_text(per) + " (mpirun -np " + std::to_string(n) +
             " tern solve ...; docs/DISTRIBUTED.md),";
  }
  throw CommandError{kBadInput, what + (plan.empty() ? ";" : plan) + " or coarsen a grid step or raise --max-memory"};
}

void run(const SolveArgs& args, gen::Exchange& ex) {
  const int rank = ex.rank(), ranks = ex.ranks();
  const bool root = rank == 0;
  // Before the solve: every rank loads the spec and checks memory; rank 0 reads the
  // checkpoint. An error on any rank is reported once, by rank 0, and all stop.
  gen::ProblemSpec spec;
  gen::SolveState resumed;
  bool have_resume = false;
  const std::string ckpt = args.output + ".ckpt";
  auto prepare = [&] {
    spec = load_problem(args.preset, args.spec_file);
    check_memory(spec, args, ex);
    if (!args.resume || !root) return;
    if (access(ckpt.c_str(), F_OK) == 0) {
      try {
        resumed = gen::read_checkpoint(ckpt);
      } catch (const gen::ArtifactError& e) {
        throw CommandError{kBadInput, e.what()};
      }
      if (resumed.spec_hash != gen::spec_hash(spec))
        throw CommandError{kBadInput, ckpt + " was written for another spec (hash differs); delete it or solve that spec"};
      have_resume = true;
      std::fprintf(stderr, "resuming from %s after sweep %u\n", ckpt.c_str(), resumed.sweeps);
    } else {
      std::fprintf(stderr, "no checkpoint at %s: solving from the start\n", ckpt.c_str());
    }
  };
  if (ranks == 1) {
    prepare();
  } else {
    bool failed = false;
    int code = kFailure;
    std::string message;
    try {
      prepare();
    } catch (const CommandError& e) {
      failed = true, code = e.code, message = e.message;
    } catch (const gen::SpecError& e) {
      failed = true, code = kBadInput, message = e.what();
    } catch (const std::exception& e) {
      failed = true, message = e.what();
    }
    const gen::Exchange::Failure f = ex.first_error(failed, code, message);
    if (f.rank >= 0) {
      if (!root) throw QuietExit{f.code};
      throw CommandError{f.code, "rank " + std::to_string(f.rank) + " of " + std::to_string(ranks) + ": " + f.message};
    }
  }
  const bool tty = isatty(fileno(stderr)) && !args.quiet && root;
  std::vector<gen::SweepRecord> seen;
  gen::SolveOptions opt;
  opt.threads = args.threads;
  opt.exchange = &ex;
  opt.on_sweep = [&](const gen::SweepProgress& p) { maybe_kill_for_test(rank, p.record.sweep); };
  if (tty) {
    opt.on_phase = [](const char* phase, double f) {
      std::fprintf(stderr, "\r%s %5.1f%%", phase, 100.0 * f);
      std::fflush(stderr);
    };
    opt.on_sweep = [&](const gen::SweepProgress& p) {
      maybe_kill_for_test(rank, p.record.sweep);
      seen.push_back(p.record);
      const auto eta = eta_seconds(seen, spec.epsilon, p.seconds);
      char eta_text[32] = "?";
      if (eta) std::snprintf(eta_text, sizeof eta_text, "%.0f s", *eta);
      std::fprintf(stderr, "\rsweep %4u  max|dV| %-10.4g changed %-9u %6.3f s/sweep  elapsed %6.1f s  ETA %s   \n",
                   p.record.sweep, static_cast<double>(p.record.max_delta), p.record.changed, p.seconds, p.elapsed,
                   eta_text);
    };
  }
  if (have_resume) opt.resume = &resumed;
  opt.checkpoint_seconds = args.checkpoint_seconds;
  opt.on_checkpoint = [&](const gen::SolveState& st) {
    try {
      gen::write_checkpoint(st, ckpt);
    } catch (const std::exception& e) {
      throw CommandError{kIoError, e.what()};
    }
  };
  opt.stop_requested = [] { return g_interrupts.load() > 0; };
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  gen::SolveResult r;
  try {
    r = gen::solve(spec, opt);
  } catch (const gen::RankError& e) {  // every rank has it: rank 0 reports it
    if (!root) throw QuietExit{e.code()};
    throw CommandError{e.code(), e.what()};
  } catch (const std::exception& e) {
    if (ranks == 1) throw;
    // This rank's alone (e.g. out of memory): the others would wait for it forever.
    std::fprintf(stderr, "tern: rank %d of %d: %s\n", rank, ranks, e.what());
    ex.abort(kFailure);
  }
  if (r.interrupted && !root) throw QuietExit{kInterrupted};
  if (r.interrupted)
    throw CommandError{kInterrupted, "interrupted after sweep " + std::to_string(r.sweeps) + "; checkpoint in " + ckpt +
                                         "; run the same command with --resume to continue"};

  // Per rank: owned nodes, values received, bytes moved per sweep, and the exchange's
  // share of the sweep time (waiting for slower ranks included), for the report.
  const double sweeps_seconds_here = [&] {
    double t = 0;
    for (const double x : r.sweep_seconds) t += x;
    return t;
  }();
  std::vector<double> rank_stats;
  if (ranks > 1) {
    const gen::ExchangeStats xs = ex.stats();
    struct rusage ru {};
    getrusage(RUSAGE_SELF, &ru);
    rank_stats = ex.gather_doubles({static_cast<double>(gen::node_range(static_cast<uint32_t>(gen::node_count(spec)), ranks, rank).size()),
                                    static_cast<double>(xs.ghost_values), static_cast<double>(xs.bytes_per_sweep),
                                    static_cast<double>(xs.peers), xs.seconds, sweeps_seconds_here,
                                    static_cast<double>(ru.ru_maxrss) * 1024.0});
    if (!root) return;
  }
  constexpr size_t kRankStats = 7;

  // r keeps its timings and counts; its values, policy and log move into the artifact.
  const gen::Artifact a = gen::make_artifact(spec, std::move(r));
  try {
    gen::write_artifact(a, args.output);
    const std::string log_path = args.log_file.empty() ? args.output + ".log.csv" : args.log_file;
    std::string csv = "sweep,max_delta,changed,seconds\n";
    char line[128];
    for (size_t i = 0; i < a.log.size(); ++i) {
      std::snprintf(line, sizeof line, "%u,%.9g,%u,%.6f\n", a.log[i].sweep, static_cast<double>(a.log[i].max_delta),
                    a.log[i].changed, r.sweep_seconds[i]);
      csv += line;
    }
    gen::write_file_atomic(log_path, csv.data(), csv.size());
    std::remove(ckpt.c_str());  // the artifact supersedes it
    if (!args.npy.empty()) {
      std::vector<uint32_t> shape;
      for (const auto& ax : spec.axes) shape.push_back(ax.count());
      gen::write_npy(args.npy, a.values, shape);
    }
  } catch (const std::exception& e) {
    throw CommandError{kIoError, e.what()};
  }
  const auto& st = r.transition_stats;
  const double sweep_total = r.total_seconds - st.seconds - r.care.seconds;
  // Backups of the swept (node, action) pairs only: nodes whose successors are all
  // terminal are set once and never swept.
  // A held sweep backs up one action of every swept node.
  const double updates_per_second =
      sweep_total > 0 ? static_cast<double>(r.traffic.state_actions) * (r.sweeps + r.evaluation_sweeps / 3.0) / sweep_total
                      : 0.0;
  const double full_seconds = sweep_total - r.evaluation_seconds;  // what the full sweeps took
  const double streamed_per_second =
      full_seconds > 0 ? static_cast<double>(r.traffic.streamed_bytes) * r.sweeps / full_seconds : 0.0;
  if (!args.json.empty()) {  // the summary, machine-readable (read by `tern bench`)
    struct rusage ru {};
    getrusage(RUSAGE_SELF, &ru);
    std::string name;  // JSON string escapes for the free-text spec name
    for (const char ch : spec.name) {
      char e[8];
      std::snprintf(e, sizeof e, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(ch)));
      name += ch == '"' || ch == '\\' || static_cast<unsigned char>(ch) < 0x20 ? std::string(e) : std::string(1, ch);
    }
    char buf[1024];
    std::snprintf(buf, sizeof buf,
                  "  \"nodes\": %zu,\n  \"dynamic_nodes\": %u,\n  \"threads\": %d,\n"
                  "  \"transitions\": %llu,\n  \"transitions_seconds\": %.6f,\n  \"sweeps\": %u,\n"
                  "  \"evaluation_sweeps\": %u,\n  \"converged\": %s,\n"
                  "  \"sweeps_seconds\": %.6f,\n  \"updates_per_second\": %.6g,\n  \"total_seconds\": %.6f,\n"
                  "  \"last_max_delta\": %.9g,\n  \"peak_rss_bytes\": %lld,\n"
                  "  \"sweep_state_actions\": %llu,\n  \"sweep_streamed_bytes\": %llu,\n  \"sweep_gathered_bytes\": %llu,\n"
                  "  \"sweep_seconds\": [",
                  a.values.size(), r.dynamic_nodes, args.threads > 0 ? args.threads : omp_get_max_threads(),
                  static_cast<unsigned long long>(st.transitions), st.seconds, r.sweeps, r.evaluation_sweeps,
                  r.converged ? "true" : "false",
                  sweep_total, updates_per_second, r.total_seconds,
                  a.log.empty() ? 0.0 : static_cast<double>(a.log.back().max_delta),
                  static_cast<long long>(ru.ru_maxrss) * 1024, static_cast<unsigned long long>(r.traffic.state_actions),
                  static_cast<unsigned long long>(r.traffic.streamed_bytes),
                  static_cast<unsigned long long>(r.traffic.gathered_bytes));
    std::string json = "{\n  \"spec\": \"" + name + "\",\n" + buf;
    for (size_t i = 0; i < r.sweep_seconds.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%s%.6f", i ? ", " : "", r.sweep_seconds[i]);
      json += buf;
    }
    // Distributed: one entry per rank (a single process: one entry, nothing exchanged).
    std::snprintf(buf, sizeof buf, "],\n  \"ranks\": %d,\n  \"per_rank\": [", ranks);
    json += buf;
    for (int k = 0; k < ranks; ++k) {
      const double* q = ranks > 1 ? &rank_stats[static_cast<size_t>(k) * kRankStats] : nullptr;
      std::snprintf(buf, sizeof buf,
                    "%s\n    {\"rank\": %d, \"owned_nodes\": %.0f, \"ghost_values\": %.0f, \"bytes_per_sweep\": %.0f, "
                    "\"peers\": %.0f, \"exchange_seconds\": %.6f, \"sweeps_seconds\": %.6f, \"exchange_share\": %.6f, "
                    "\"peak_rss_bytes\": %.0f}",
                    k ? "," : "", k, q ? q[0] : static_cast<double>(a.values.size()), q ? q[1] : 0.0, q ? q[2] : 0.0,
                    q ? q[3] : 0.0, q ? q[4] : 0.0, q ? q[5] : sweeps_seconds_here,
                    q && q[5] > 0 ? q[4] / q[5] : 0.0, q ? q[6] : static_cast<double>(ru.ru_maxrss) * 1024.0);
      json += buf;
    }
    json += "\n  ]";
    if (!spec.care.empty()) {  // the care region (spec [care]); only then, so other summaries keep their keys
      std::snprintf(buf, sizeof buf,
                    ",\n  \"care_nodes\": %u,\n  \"care_core_nodes\": %u,\n  \"care_runs\": %u,\n"
                    "  \"care_reached\": %u,\n  \"care_lookups\": %llu,\n  \"care_seconds\": %.6f",
                    r.care.nodes, r.care.core_nodes, r.care.runs, r.care.reached, static_cast<unsigned long long>(r.care.lookups),
                    r.care.seconds);
      json += buf;
    }
    json += "\n}\n";
    try {
      gen::write_file_atomic(args.json, json.data(), json.size());
    } catch (const std::exception& e) {
      throw CommandError{kIoError, e.what()};
    }
  }
  const std::string held_text =
      r.evaluation_sweeps ? " + " + std::to_string(r.evaluation_sweeps) + " with actions held" : std::string();
  std::fprintf(stderr,
               "%s: %s %u nodes (%u swept), %u sweeps%s (%s, last max|dV| %.3g), transitions %.2f s (%.1f%% out, %.2f%% goal, "
               "%.1f sub-steps per hold), "
               "sweeps %.2f s (%.3f s each, %.3g state-action updates/s, %.2f GB/s streamed), total %.2f s\n",
               args.output.c_str(), spec.name.c_str(), static_cast<unsigned>(a.values.size()), r.dynamic_nodes, r.sweeps,
               held_text.c_str(), r.converged ? "converged" : "NOT converged", a.log.empty() ? 0.0 : static_cast<double>(a.log.back().max_delta),
               st.seconds, 100.0 * static_cast<double>(st.out) / static_cast<double>(st.transitions),
               100.0 * static_cast<double>(st.goal) / static_cast<double>(st.transitions),
               static_cast<double>(st.substeps_total) * gen::kLanes / static_cast<double>(st.transitions), sweep_total,
               r.sweeps ? full_seconds / r.sweeps : 0.0,
               updates_per_second, streamed_per_second / 1e9, r.total_seconds);
  if (!spec.care.empty())
    std::fprintf(stderr,
                 "  care region: %u of %u nodes (%.1f%%; %u looked up, %u around them) from %u closed-loop runs (%u "
                 "reached the goal, %llu lookups), %.2f s; compressed tables may store any action elsewhere\n",
                 r.care.nodes, static_cast<unsigned>(a.values.size()),
                 100.0 * r.care.nodes / static_cast<double>(a.values.size()), r.care.core_nodes,
                 r.care.nodes - r.care.core_nodes, r.care.runs, r.care.reached,
                 static_cast<unsigned long long>(r.care.lookups), r.care.seconds);
  for (int k = 0; k < ranks && ranks > 1; ++k) {
    const double* q = &rank_stats[static_cast<size_t>(k) * kRankStats];
    std::fprintf(stderr,
                 "  rank %d of %d: %.0f nodes owned, %.0f ghost values from %.0f ranks, %.1f kB exchanged per sweep "
                 "(%.1f%% of its sweep time), peak %s\n",
                 k, ranks, q[0], q[1], q[3], q[2] / 1e3, q[5] > 0 ? 100.0 * q[4] / q[5] : 0.0,
                 bytes_text(static_cast<uint64_t>(q[6])).c_str());
  }
  if (!r.converged) throw CommandError{kFailure, "value iteration did not converge within max_sweeps; artifact written anyway"};
}

}  // namespace

void add_solve(CLI::App& app) {
  auto args = std::make_shared<SolveArgs>();
  CLI::App* c = app.add_subcommand("solve", "Solve a problem spec by value iteration and write a .tern artifact");
  c->add_option("--preset", args->preset, "Built-in problem (see `tern spec list`)");
  c->add_option("--spec", args->spec_file, "Problem spec file (TOML; `tern spec show PRESET` prints an example)");
  c->add_option("-o,--output", args->output, "Artifact to write (.tern)")->required();
  c->add_option("--threads", args->threads, "Threads (default: all cores); results are identical for any count");
  c->add_option("--log", args->log_file, "Per-sweep log CSV (default: OUTPUT.log.csv)");
  c->add_option("--values-npy", args->npy, "Also write the value function as a numpy .npy file");
  c->add_option("--max-memory", args->max_memory_gb, "Refuse grids that need more than this many GB (default: RAM)");
  c->add_option("--checkpoint-every", args->checkpoint_seconds,
                 "Write OUTPUT.ckpt every this many seconds of sweeping (0: never; default 60)");
  c->add_flag("--resume", args->resume, "Continue from OUTPUT.ckpt (left by a killed or interrupted solve)");
  c->add_option("--json", args->json,
                 "Also write the summary as JSON (threads, transitions and per-sweep seconds, updates/s, peak memory)");
  c->add_flag("-q,--quiet", args->quiet, "No progress lines");
  c->callback([args] {
    // One process, or one rank of a distributed solve (started by mpirun or srun).
    std::unique_ptr<gen::Exchange> ex;
#ifdef TERN_HAVE_MPI
    if (gen::launched_ranks() > 1) ex = gen::make_mpi_exchange();
#else
    if (gen::launched_ranks() > 1)
      throw CommandError{kUsage, "started as " + std::to_string(gen::launched_ranks()) +
                                     " processes (mpirun or srun), but this tern was built without MPI, so each would "
                                     "solve the whole grid; rebuild with MPI (libopenmpi-dev) or run one process"};
#endif
    if (!ex) ex = std::make_unique<gen::LocalExchange>();
    try {
      run(*args, *ex);
    } catch (const QuietExit& q) {
      (void)q.code;  // rank 0 exits with it
      ex.reset();    // MPI_Finalize
      std::exit(kOk);
    }
  });
}

}  // namespace tern::cli
