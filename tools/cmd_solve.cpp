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
#include <optional>
#include <string>

#include "commands.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/checkpoint.hpp"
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

void run(const SolveArgs& args) {
  const gen::ProblemSpec spec = load_problem(args.preset, args.spec_file);
  const uint64_t need = gen::solve_memory_bytes(spec);
  const uint64_t limit = args.max_memory_gb > 0 ? static_cast<uint64_t>(args.max_memory_gb * 1e9) : available_memory();
  if (limit > 0 && need > limit)
    throw CommandError{kBadInput, "the grid of '" + spec.name + "' (" + std::to_string(gen::node_count(spec)) +
                                      " nodes) needs " + std::to_string(need / 1000000) + " MB to solve, over the " +
                                      std::to_string(limit / 1000000) +
                                      " MB available; coarsen a grid step or raise --max-memory"};
  const bool tty = isatty(fileno(stderr)) && !args.quiet;
  std::vector<gen::SweepRecord> seen;
  gen::SolveOptions opt;
  opt.threads = args.threads;
  if (tty) {
    opt.on_phase = [](const char* phase, double f) {
      std::fprintf(stderr, "\r%s %5.1f%%", phase, 100.0 * f);
      std::fflush(stderr);
    };
    opt.on_sweep = [&](const gen::SweepProgress& p) {
      seen.push_back(p.record);
      const auto eta = eta_seconds(seen, spec.epsilon, p.seconds);
      char eta_text[32] = "?";
      if (eta) std::snprintf(eta_text, sizeof eta_text, "%.0f s", *eta);
      std::fprintf(stderr, "\rsweep %4u  max|dV| %-10.4g changed %-9u %6.3f s/sweep  elapsed %6.1f s  ETA %s   \n",
                   p.record.sweep, static_cast<double>(p.record.max_delta), p.record.changed, p.seconds, p.elapsed,
                   eta_text);
    };
  }
  const std::string ckpt = args.output + ".ckpt";
  gen::SolveState resumed;
  if (args.resume) {
    if (access(ckpt.c_str(), F_OK) == 0) {
      try {
        resumed = gen::read_checkpoint(ckpt);
      } catch (const gen::ArtifactError& e) {
        throw CommandError{kBadInput, e.what()};
      }
      if (resumed.spec_hash != gen::spec_hash(spec))
        throw CommandError{kBadInput, ckpt + " was written for another spec (hash differs); delete it or solve that spec"};
      opt.resume = &resumed;
      std::fprintf(stderr, "resuming from %s after sweep %u\n", ckpt.c_str(), resumed.sweeps);
    } else {
      std::fprintf(stderr, "no checkpoint at %s: solving from the start\n", ckpt.c_str());
    }
  }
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
  gen::SolveResult r = gen::solve(spec, opt);
  if (r.interrupted)
    throw CommandError{kInterrupted, "interrupted after sweep " + std::to_string(r.sweeps) + "; checkpoint in " + ckpt +
                                         "; run the same command with --resume to continue"};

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
  const double sweep_total = r.total_seconds - st.seconds;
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
    json += "]\n}\n";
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
  c->callback([args] { run(*args); });
}

}  // namespace tern::cli
