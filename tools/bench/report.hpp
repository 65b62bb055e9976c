// The bench report: what `tern bench` measured, on what, and its two forms (JSON for
// programs, Markdown for people). Nothing here judges a time: the bench report
// states what was measured.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bench/json.hpp"
#include "bench/plant_library.hpp"
#include "bench/tool_output.hpp"

namespace tern::bench {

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
  // Time to goal over the successful trials [s] (tern sim's summary): median, p90.
  std::optional<double> t_goal_median, t_goal_p90;
  // The same table against a plant whose masses, lengths and centres of mass are each
  // off by up to 10%, drawn per trial, at 50 Hz (tern sim --param-error 10 --rate 50):
  // what a model known to 10% costs; none for a plant without such parameters.
  std::optional<uint32_t> successes_model_error;
  std::optional<double> t_goal_median_model_error;
  std::optional<uint64_t> total_bytes() const;  // data + decoder
};

// A row's time to goal over the packed2 row's of the same plant (median, p90); none
// when either lacks a time. The policy is minimum-time: a table that is smaller but
// slower to the goal has given away what the solve bought.
struct TimeRatio {
  double median = 0, p90 = 0;
};
struct Report;
std::optional<TimeRatio> time_vs_packed2(const Report& r, const PolicyRow& row);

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
  // STREAM triad with the solves' thread count (bench/bandwidth.hpp); none when skipped.
  std::optional<double> stream_bytes_per_second;
  std::vector<PolicyRow> rows;
  std::vector<ObjectSizes> objects;
  std::vector<RuntimeCode> runtime;
  std::string embedded_source;     // the file the embedded numbers came from ("" when none)
  Json embedded;                   // that file's content, as read
  std::vector<PlantLibraryFigures> plant_libraries;  // a plant library's transitions against the built-in model's
  std::vector<std::string> notes;  // what was skipped and why, protocol remarks
};

// The seed report's figures for its own code (built -O3, this machine kind, one
// core): the reference row of the solver table.
struct ReferenceFigures {
  const char* what = "seed report's code, -O3, 1 core (acrobot)";
  uint64_t nodes = 30233088;
  uint32_t sweeps = 68;
  double seconds_per_sweep = 45;
  double total_seconds = 50 * 60;  // ~50 min
};

// The solver's targets (issue #17) against the figures measured before that work
// (2026-12, this machine kind, run alone) and a run's: one row per target whose
// preset the run solved.
struct SolverTarget {
  const char* preset;
  const char* what;     // "whole solve", "peak memory", ...
  const char* unit;     // "s", "GB", "sweeps"
  double before, target;
};
const std::vector<SolverTarget>& solver_targets();
// The figure a target names, from a solve ("whole solve" seconds, "peak memory" GB, ...).
double target_figure(const SolverTarget& t, const SolveFigures& s);

std::string to_json(const Report& r);
std::string to_markdown(const Report& r);

}  // namespace tern::bench
