// Readers of what the measuring tools print: `tern solve --json`, `size -A`,
// `nm -S`, callgrind, Google Benchmark's JSON. Each throws std::runtime_error on text
// it cannot read, except where it says otherwise.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tern::bench {

// `tern solve --json` (tools/cmd_solve.cpp).
struct SolveFigures {
  std::string preset;        // the preset it came from (not in the solve's JSON)
  // The preset whose problem it solves (gen::same_problem; the preset itself for a
  // preset, "" for a spec file that poses none): its solver targets apply.
  std::string problem;
  std::string spec;
  uint64_t nodes = 0, dynamic_nodes = 0, transitions = 0;
  int threads = 0;
  double transitions_seconds = 0, sweeps_seconds = 0, total_seconds = 0, updates_per_second = 0;
  uint32_t sweeps = 0;             // full sweeps
  uint32_t evaluation_sweeps = 0;  // sweeps with the best actions held ([solver] evaluation_sweeps)
  bool converged = false;
  double last_max_delta = 0;
  std::vector<double> sweep_seconds;
  uint64_t peak_rss_bytes = 0;   // the child's ru_maxrss (from wait4 when run by the bench)
  uint64_t estimate_bytes = 0;   // gen::solve_memory_bytes: what tern solve checks --max-memory against
  double wall_seconds = 0;       // the child process, start to exit (0 when not run here)
  // Per sweep (the solver's SweepTraffic): backups, bytes streamed, corner bytes gathered.
  uint64_t sweep_state_actions = 0, sweep_streamed_bytes = 0, sweep_gathered_bytes = 0;
  // Distributed (mpirun tern solve, docs/DISTRIBUTED.md): ranks; per sweep, the most
  // bytes one rank moved and the largest share of a rank's sweep time in the exchange;
  // peak_rss_bytes then the largest rank's. `identical`: the artifact equals the
  // one-process solve's, byte for byte (set by the bench). `not_run`: why there is no figure.
  int ranks = 1;
  uint64_t bytes_per_sweep = 0;
  double exchange_share = 0;
  std::optional<bool> identical;
  std::string not_run;
  double median_sweep_seconds() const;
  double streamed_bytes_per_second() const;  // streamed bytes over the median sweep
};
SolveFigures parse_solve_json(std::string_view text);

struct Section {
  std::string name;
  uint64_t size = 0;
};
// `size -A OBJECT`: the section rows (the header and the Total line skipped).
std::vector<Section> parse_size_sections(std::string_view text);
// Bytes that load onto a target: .text*, .rodata*, .data*, .bss* (not notes, comments, unwind tables).
uint64_t loaded_bytes(const std::vector<Section>& sections);
uint64_t code_bytes(const std::vector<Section>& sections);  // .text* only

struct Symbol {
  std::string name;
  uint64_t size = 0;
  char type = '?';
};
// `nm --size-sort -S -C OBJECT`: symbols with a size, largest first (other lines skipped).
std::vector<Symbol> parse_nm_sizes(std::string_view text);

// valgrind's "==PID== Collected : N" line (callgrind, --toggle-collect); none when absent.
std::optional<uint64_t> parse_callgrind_collected(std::string_view text);

// Google Benchmark's JSON: per benchmark name (the settings Google Benchmark appends,
// "/min_time:0.050/repeats:3", taken off), nanoseconds per iteration of `field`
// ("cpu_time" or "real_time"): the median aggregate when repetitions were run, else
// the median of the runs.
std::map<std::string, double> parse_benchmark_json(std::string_view text, const std::string& field = "cpu_time");

}  // namespace tern::bench
