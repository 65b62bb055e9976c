// `tern bench`: the report's data, its JSON and Markdown, the parsers of what the
// measuring tools print, and the run that ties them together. Kept apart from the
// verb (cmd_bench.cpp) so that tests/test_bench_report.cpp can drive every part.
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
//   success  the closed loop of tern sim (fw::Simulator) on each encoded table, the
//            report's protocol (400 trials; --quick: 40).
// Nothing here judges a time: the report states what was measured, on what.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tern/gen/spec.hpp"

namespace tern::bench {

// ---- A small JSON value and parser (enough for the tools' outputs) ----

class Json {
 public:
  enum class Type { null, boolean, number, string, array, object };
  Json() = default;
  static Json boolean(bool b);
  static Json number(double d);
  static Json string(std::string s);
  static Json array();
  static Json object();

  Type type() const { return type_; }
  bool is_null() const { return type_ == Type::null; }
  bool is_number() const { return type_ == Type::number; }
  bool is_string() const { return type_ == Type::string; }
  bool is_array() const { return type_ == Type::array; }
  bool is_object() const { return type_ == Type::object; }
  bool as_bool() const;           // throws std::runtime_error when not a boolean
  double as_number() const;       // ... not a number
  const std::string& as_string() const;
  const std::vector<Json>& items() const;                             // array elements
  const std::vector<std::pair<std::string, Json>>& members() const;   // object members, in order
  const Json* find(std::string_view key) const;                       // object member or null
  const Json& at(std::string_view key) const;                         // throws when absent
  void push(Json v);                                                  // to an array
  void set(std::string key, Json v);                                  // to an object (replaces)

 private:
  Type type_ = Type::null;
  bool b_ = false;
  double d_ = 0;
  std::string s_;
  std::vector<Json> a_;
  std::vector<std::pair<std::string, Json>> o_;
};

// Throws std::runtime_error("JSON: <what> at offset N").
Json parse_json(std::string_view text);
// Compact for scalars, indented objects and arrays; numbers round-trip (%.17g when needed).
std::string to_json_text(const Json& v, int indent = 0);
std::string json_quote(std::string_view s);

// ---- What the measuring tools print ----

// `tern solve --json` (tools/cmd_solve.cpp).
struct SolveFigures {
  std::string preset;        // the preset it came from (not in the solve's JSON)
  std::string spec;
  uint64_t nodes = 0, dynamic_nodes = 0, transitions = 0;
  int threads = 0;
  double transitions_seconds = 0, sweeps_seconds = 0, total_seconds = 0, updates_per_second = 0;
  uint32_t sweeps = 0;
  bool converged = false;
  double last_max_delta = 0;
  std::vector<double> sweep_seconds;
  uint64_t peak_rss_bytes = 0;   // the child's ru_maxrss (from wait4 when run by the bench)
  double wall_seconds = 0;       // the child process, start to exit (0 when not run here)
  double median_sweep_seconds() const;
};
SolveFigures parse_solve_json(std::string_view text);  // throws std::runtime_error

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
// `nm --size-sort -S -C OBJECT`: symbols with a size, largest first.
std::vector<Symbol> parse_nm_sizes(std::string_view text);

// valgrind's "==PID== Collected : N" line (callgrind, --toggle-collect).
std::optional<uint64_t> parse_callgrind_collected(std::string_view text);

// Google Benchmark's JSON: per benchmark name (the settings Google Benchmark appends,
// "/min_time:0.050/repeats:3", taken off), nanoseconds per iteration of `field`
// ("cpu_time" or "real_time"): the median aggregate when repetitions were run, else
// the median of the runs.
std::map<std::string, double> parse_benchmark_json(std::string_view text, const std::string& field = "cpu_time");

// ---- The report ----

struct PolicyRow {
  std::string plant, format, layout;
  uint64_t nodes = 0;
  bool exact = true;            // decodes to the artifact's own policy at every node
  uint64_t data_bytes = 0;      // the encoded table
  std::optional<uint64_t> decoder_bytes;    // -Os code (+ constants) of lookup(kView, x), nearest
  std::optional<uint64_t> vote_code_bytes;  // the same, vote
  std::optional<double> ns_per_lookup, ns_per_lookup_vote;
  std::optional<double> instructions_per_lookup, instructions_per_lookup_vote;
  std::optional<double> success_rate;
  uint32_t successes = 0, trials = 0;
  std::optional<uint64_t> total_bytes() const;  // data + decoder
};

struct ObjectSizes {        // a compiled generated header (size -A)
  std::string plant, format, form;
  std::vector<Section> sections;
};

struct RuntimeCode {        // the runtime alone, grid and table at run time, one encoding
  std::string encoding;
  uint64_t code_bytes = 0;  // .text* of nearest + vote + decode
  std::vector<Symbol> symbols;
};

struct MachineInfo {
  std::string cpu;
  unsigned cores = 0;
  uint64_t memory_bytes = 0;
  std::string load;         // /proc/loadavg at the start
};

struct Report {
  std::string command;      // as typed, e.g. "tern bench --quick"
  std::string version, commit, date;
  MachineInfo machine;
  std::string compiler, flags;     // the build of the tools (solver, lookup benchmarks)
  std::string size_compiler;       // what compiled the size objects, e.g. "c++ -Os (x86-64)"
  bool quick = false;
  uint32_t trials = 0;
  std::vector<SolveFigures> solves;
  std::vector<PolicyRow> rows;
  std::vector<ObjectSizes> objects;
  std::vector<RuntimeCode> runtime;
  std::string embedded_source;     // the file the embedded numbers came from ("" when none)
  Json embedded;                   // that file's content, as read
  std::vector<std::string> notes;  // what was skipped and why, protocol remarks
};

// The report's figures for the report's own code (seed report, built -O3, this machine
// kind, one core): the reference row of the solver table.
struct ReferenceFigures {
  const char* what = "report's code, -O3, 1 core (acrobot)";
  uint64_t nodes = 30233088;
  uint32_t sweeps = 68;
  double seconds_per_sweep = 45;
  double total_seconds = 50 * 60;  // ~50 min
};

std::string to_json(const Report& r);
std::string to_markdown(const Report& r);
// The embedded numbers as Markdown tables. Accepted shapes: an array of flat objects
// (one table); an object with such an array under "rows" (optional "title",
// "command", "note" shown above it); an object with "tables": [such objects].
// Empty when there are no rows.
std::string embedded_markdown(const Json& embedded);
// Records "KIND key=value key=value ..." (what tools/embedded.sh writes to
// DIR/results.txt; an "@result " before KIND, as the images print them, is accepted),
// one table per KIND in first-seen order: {"tables": [{"title", "rows"}]}. Values
// that parse as numbers become numbers. Lines that are not such records are ignored.
Json parse_result_lines(std::string_view text);
// Reads embedded numbers from FILE (.json: JSON; otherwise @result lines) or from a
// folder (its bench.json, else its results.txt). *source gets the file read; a
// null Json and "" when there is none. Throws std::runtime_error for an unreadable file.
Json read_embedded(const std::string& path, std::string* source);

// ---- Formatting helpers (shared by the Markdown and the verb's progress lines) ----
std::string with_commas(uint64_t n);        // 30233088 -> "30,233,088"
std::string seconds_text(double s);         // "45 s", "1.23 s", "4.56 ms", "78.9 us"
std::string bytes_text(uint64_t b);         // "1.6 GB", "12.3 MB", "5.1 kB", "324 B"
std::string rate_text(double per_second);   // "1.23e+09"
double median(std::vector<double> v);       // 0 for an empty vector

// ---- Running it ----

struct Options {
  bool quick = false;
  std::vector<std::string> presets;        // default: every preset (gen::preset_names())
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
  uint64_t count_lookups = 0;              // lookup_count N (0: 20000, --quick 4096)
  std::string embedded;                    // embedded numbers: a file or folder (read_embedded), when it exists
  std::string command;                     // for the report
  std::function<void(const std::string&)> progress;  // one line per step (may be empty)
};

// Paths baked in at build time (compiler, size, nm, valgrind, the runtime's include
// folder) and the lookup executables beside `self` (the tern binary).
Options default_options(const std::string& self);

// Runs every stage; a stage whose tool is missing is skipped with a note. Throws
// std::runtime_error when a solve fails.
Report run(const Options& options);

}  // namespace tern::bench
