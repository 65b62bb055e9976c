#include "bench/report.hpp"

#include "bench/embedded.hpp"
#include "bench/format.hpp"
#include "bench/lines.hpp"
#include "tern/gen/plant.hpp"

namespace tern::bench {

std::optional<uint64_t> PolicyRow::total_bytes() const {
  if (!decoder_bytes) return std::nullopt;
  return data_bytes + *decoder_bytes;
}

std::optional<TimeRatio> time_vs_packed2(const Report& r, const PolicyRow& row) {
  for (const PolicyRow& ref : r.rows)
    if (ref.plant == row.plant && ref.format == "packed2") {
      if (!row.t_goal_median || !row.t_goal_p90 || !ref.t_goal_median || !ref.t_goal_p90) return std::nullopt;
      if (!(*ref.t_goal_median > 0) || !(*ref.t_goal_p90 > 0)) return std::nullopt;
      return TimeRatio{*row.t_goal_median / *ref.t_goal_median, *row.t_goal_p90 / *ref.t_goal_p90};
    }
  return std::nullopt;
}

const std::vector<SolverTarget>& solver_targets() {
  static const std::vector<SolverTarget> t = {
      {"acrobot", "whole solve", "s", 60.1, 15},      {"acrobot", "peak memory", "GB", 1.64, 1.2},
      {"acrobot", "sweeps to epsilon", "sweeps", 90, 30}, {"acrobot", "transitions", "s", 17.3, 6},
      {"pendulum-4d", "whole solve", "s", 2.81, 1},   {"acrobot-small", "whole solve", "s", 48, 20},
      {"acrobot-small", "peak memory", "GB", 1.88, 1},
  };
  return t;
}

double target_figure(const SolverTarget& t, const SolveFigures& s) {
  const std::string what = t.what;
  if (what == "peak memory") return static_cast<double>(s.peak_rss_bytes) / 1e9;
  if (what == "sweeps to epsilon") return s.sweeps;
  if (what == "transitions") return s.transitions_seconds;
  return s.total_seconds;
}

namespace {
template <class T>
Json opt_json(const std::optional<T>& v) {
  return v ? Json(*v) : Json();
}

// Each target with each one-process solve of its preset's problem (the preset itself, or
// a spec file that solves it another way), in the targets' order; none for a quick run,
// whose coarsened grids are not the targets' grids.
struct TargetRow {
  const SolverTarget* target;
  const SolveFigures* solve;
  // The preset, and the spec that solved it when that was not the preset itself.
  std::string label() const {
    return solve->preset == target->preset ? target->preset
                                           : std::string(target->preset) + " (spec " + solve->preset + ")";
  }
};
std::vector<TargetRow> target_rows(const Report& r) {
  std::vector<TargetRow> rows;
  if (r.quick) return rows;
  for (const SolverTarget& t : solver_targets())
    for (const SolveFigures& s : r.solves)
      if (s.problem == t.preset && s.ranks == 1) rows.push_back({&t, &s});
  return rows;
}
}  // namespace

std::string to_json(const Report& r) {
  Json j = Json::object();
  j["tern_bench"] = 1;
  j["command"] = r.command;
  j["version"] = r.version;
  j["commit"] = r.commit;
  j["date"] = r.date;
  j["machine"] = Json::object({{"cpu", r.machine.cpu},
                               {"cores", r.machine.cores},
                               {"memory_bytes", r.machine.memory_bytes},
                               {"load", r.machine.load}});
  j["compiler"] = r.compiler;
  j["flags"] = r.flags;
  j["size_compiler"] = r.size_compiler;
  j["quick"] = r.quick;
  j["trials"] = r.trials;

  Json solver = Json::array();
  for (const SolveFigures& s : r.solves) {
    Json o = Json::object();
    o["preset"] = s.preset;
    o["problem"] = s.problem;  // the preset whose problem (and targets) it solves; "" for none
    o["spec"] = s.spec;
    o["nodes"] = s.nodes;
    o["dynamic_nodes"] = s.dynamic_nodes;
    o["threads"] = s.threads;
    o["transitions"] = s.transitions;
    o["transitions_seconds"] = s.transitions_seconds;
    o["sweeps"] = s.sweeps;
    o["evaluation_sweeps"] = s.evaluation_sweeps;
    o["converged"] = s.converged;
    o["seconds_per_sweep_median"] = s.median_sweep_seconds();
    o["sweeps_seconds"] = s.sweeps_seconds;
    o["total_seconds"] = s.total_seconds;
    o["updates_per_second"] = s.updates_per_second;
    o["peak_rss_bytes"] = s.peak_rss_bytes;
    o["memory_estimate_bytes"] = s.estimate_bytes;
    o["wall_seconds"] = s.wall_seconds;
    o["sweep_seconds"] = s.sweep_seconds;
    o["sweep_state_actions"] = s.sweep_state_actions;
    o["sweep_streamed_bytes"] = s.sweep_streamed_bytes;
    o["sweep_gathered_bytes"] = s.sweep_gathered_bytes;
    o["streamed_bytes_per_second"] = s.streamed_bytes_per_second();
    o["ranks"] = s.ranks;
    if (s.ranks > 1) {  // the distributed row
      o["not_run"] = s.not_run;
      o["identical_to_one_process"] = s.identical ? Json(*s.identical) : Json();
      o["bytes_exchanged_per_sweep"] = s.bytes_per_sweep;
      o["exchange_share"] = s.exchange_share;
    }
    solver.push_back(std::move(o));
  }
  j["solver"] = std::move(solver);
  j["stream_triad_bytes_per_second"] = opt_json(r.stream_bytes_per_second);
  Json targets = Json::array();
  for (const TargetRow& row : target_rows(r)) {
    const SolverTarget& t = *row.target;
    const double m = target_figure(t, *row.solve);
    targets.push_back(Json::object({{"preset", t.preset},
                                    {"solve", row.solve->preset},
                                    {"what", t.what},
                                    {"unit", t.unit},
                                    {"before", t.before},
                                    {"target", t.target},
                                    {"measured", m},
                                    {"met", m <= t.target}}));
  }
  j["solver_targets"] = std::move(targets);
  const ReferenceFigures ref;
  j["reference"] = Json::object({{"what", ref.what},
                                 {"nodes", ref.nodes},
                                 {"sweeps", ref.sweeps},
                                 {"seconds_per_sweep", ref.seconds_per_sweep},
                                 {"total_seconds", ref.total_seconds}});

  Json rows = Json::array();
  for (const PolicyRow& p : r.rows) {
    Json o = Json::object();
    o["plant"] = p.plant;
    o["format"] = p.format;
    o["nodes"] = p.nodes;
    o["exact"] = p.exact;
    o["data_bytes"] = p.data_bytes;
    o["decoder_bytes"] = opt_json(p.decoder_bytes);
    o["total_bytes"] = opt_json(p.total_bytes());
    o["decoder_bytes_vote"] = opt_json(p.vote_code_bytes);
    o["ns_per_lookup"] = opt_json(p.ns_per_lookup);
    o["ns_per_lookup_vote"] = opt_json(p.ns_per_lookup_vote);
    o["instructions_per_lookup"] = opt_json(p.instructions_per_lookup);
    o["instructions_per_lookup_vote"] = opt_json(p.instructions_per_lookup_vote);
    o["success_rate"] = opt_json(p.success_rate);
    o["successes"] = p.successes;
    o["trials"] = p.trials;
    o["t_goal_median_s"] = opt_json(p.t_goal_median);
    o["t_goal_p90_s"] = opt_json(p.t_goal_p90);
    o["successes_param_error_10_at_50hz"] = opt_json(p.successes_model_error);
    o["t_goal_median_param_error_10_at_50hz_s"] = opt_json(p.t_goal_median_model_error);
    const std::optional<TimeRatio> tr = time_vs_packed2(r, p);
    o["t_goal_median_vs_packed2"] = tr ? Json(tr->median) : Json();
    o["t_goal_p90_vs_packed2"] = tr ? Json(tr->p90) : Json();
    o["layout"] = p.layout;
    rows.push_back(std::move(o));
  }
  j["policies"] = std::move(rows);

  Json objects = Json::array();
  for (const ObjectSizes& ob : r.objects) {
    Json secs = Json::object();
    for (const Section& s : ob.sections) secs[s.name] = s.size;
    objects.push_back(Json::object({{"plant", ob.plant},
                                    {"format", ob.format},
                                    {"form", ob.form},
                                    {"sections", std::move(secs)},
                                    {"loaded_bytes", loaded_bytes(ob.sections)}}));
  }
  j["objects"] = std::move(objects);

  Json runtime = Json::array();
  for (const RuntimeCode& rc : r.runtime) {
    Json syms = Json::array();
    for (const Symbol& s : rc.symbols)
      syms.push_back(Json::object({{"name", s.name}, {"size", s.size}, {"type", std::string(1, s.type)}}));
    runtime.push_back(
        Json::object({{"encoding", rc.encoding}, {"code_bytes", rc.code_bytes}, {"symbols", std::move(syms)}}));
  }
  j["runtime"] = std::move(runtime);
  Json libraries = Json::array();
  for (const PlantLibraryFigures& f : r.plant_libraries)
    libraries.push_back(Json::object({{"what", f.what},
                                      {"library", f.library},
                                      {"builtin_plant", f.builtin},
                                      {"library_plant", f.loaded},
                                      {"grid_nodes", f.grid_nodes},
                                      {"state_actions", f.state_actions},
                                      {"repetitions", f.repetitions},
                                      {"ns_per_state_action_builtin", f.ns_builtin},
                                      {"ns_per_state_action_library", f.ns_library},
                                      {"ratio", f.ratio()},
                                      {"identical_end_states", f.identical}}));
  j["plant_libraries"] = std::move(libraries);
  j["embedded_source"] = r.embedded_source.empty() ? Json() : Json(r.embedded_source);
  j["embedded"] = r.embedded;
  j["notes"] = r.notes;
  return to_json_text(j) + "\n";
}

namespace {
template <class T, class F>
std::string opt_text(const std::optional<T>& v, F f) {
  return v ? f(*v) : std::string("–");
}
}  // namespace

std::string to_markdown(const Report& r) {
  std::string md = "## tern bench\n\n";
  md += "Produced by `" + r.command + "`";
  if (r.quick)
    md += " (**quick**: grids coarsened, " + std::to_string(r.trials) +
          " closed-loop trials; a smoke run, not the figures to quote)";
  md += ".\n";
  md += "tern " + r.version + (r.commit.empty() ? "" : " (" + r.commit + ")") + ", " + r.date + "; " + r.machine.cpu +
        ", " + std::to_string(r.machine.cores) + " cores, " + bytes_text(r.machine.memory_bytes) + " RAM, load " +
        r.machine.load + "; tools built by " + r.compiler + (r.flags.empty() ? "" : " " + r.flags) + ".\n\n";

  // Solver
  md += "### Solver\n\n";
  md += "| preset | nodes | swept | threads | transitions | full sweeps to ε | per full sweep (median) | total | state-action "
        "updates/s | streamed / sweep | streamed GB/s | of STREAM | gathered / sweep | peak memory (estimate) |\n";
  md += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  std::string distributed;  // the distributed row's remark, under the table
  for (const SolveFigures& s : r.solves) {
    std::string name = s.preset == s.spec || s.spec.empty() ? s.preset : s.preset + " (" + s.spec + ")";
    if (s.ranks > 1) {
      name += ", " + std::to_string(s.ranks) + " ranks";
      if (!s.not_run.empty()) {
        md += "| " + markdown_cell(name) + " | n/a | | | | | | | | | | | | |\n";
        distributed = "Distributed row (mpirun -np " + std::to_string(s.ranks) + "): n/a, " + s.not_run + ".\n\n";
        continue;
      }
      distributed = "Distributed row: `mpirun -np " + std::to_string(s.ranks) + " tern solve`, threads per rank; artifact " +
                    (s.identical && *s.identical ? "byte-identical to" : "**DIFFERENT** from") +
                    " the one-process solve's; " + fixed(static_cast<double>(s.bytes_per_sweep) / 1e3, 1) +
                    " kB exchanged per sweep by the busiest rank, " + fixed(100.0 * s.exchange_share, 1) +
                    "% of a rank's sweep time in the exchange (waiting included); streamed and gathered: all ranks; "
                    "peak memory: the largest rank, estimate: one rank's for that count.\n\n";
    }
    const double bw = s.streamed_bytes_per_second();
    const std::string share =
        r.stream_bytes_per_second && *r.stream_bytes_per_second > 0 && bw > 0
            ? fixed(100.0 * bw / *r.stream_bytes_per_second, 0) + "%"
            : std::string("–");
    md += "| " + markdown_cell(name) + " | " + with_commas(s.nodes) + " | " + with_commas(s.dynamic_nodes) + " | " +
          std::to_string(s.threads) + " | " + seconds_text(s.transitions_seconds) + " | " + std::to_string(s.sweeps) +
          (s.evaluation_sweeps ? " (+" + std::to_string(s.evaluation_sweeps) + " held)" : std::string()) +
          (s.converged ? "" : " (not converged)") + " | " + seconds_text(s.median_sweep_seconds()) + " | " +
          seconds_text(s.total_seconds) + " | " + rate_text(s.updates_per_second) + " | " +
          (s.sweep_streamed_bytes ? bytes_text(s.sweep_streamed_bytes) : std::string("–")) + " | " +
          (bw > 0 ? fixed(bw / 1e9, 2) : std::string("–")) + " | " + share + " | " +
          (s.sweep_gathered_bytes ? bytes_text(s.sweep_gathered_bytes) : std::string("–")) + " | " +
          (s.peak_rss_bytes ? bytes_text(s.peak_rss_bytes) : std::string("–")) +
          (s.estimate_bytes ? " (est. " + bytes_text(s.estimate_bytes) + ")" : std::string()) + " |\n";
  }
  const ReferenceFigures ref;
  md += std::string("| ") + ref.what + " | " + with_commas(ref.nodes) + " | | 1 | | " + std::to_string(ref.sweeps) +
        " | " + seconds_text(ref.seconds_per_sweep) + " | ~" + seconds_text(ref.total_seconds) + " | | |\n\n";
  md += distributed;

  if (r.stream_bytes_per_second)
    md += "Memory bandwidth, STREAM triad with the solves' threads: " + fixed(*r.stream_bytes_per_second / 1e9, 2) +
          " GB/s. Streamed: the successor rows, node maps, policy and each node's value per sweep; gathered: the "
          "interpolations' corner reads (mostly served by the caches).\n\n";
  std::string targets;
  for (const TargetRow& row : target_rows(r)) {
    const SolverTarget& t = *row.target;
    const SolveFigures& s = *row.solve;
    const double m = target_figure(t, s);
    const int digits = std::string(t.unit) == "sweeps" ? 0 : 2;
    const std::string held = std::string(t.unit) == "sweeps" && s.evaluation_sweeps
                                 ? " (+" + std::to_string(s.evaluation_sweeps) + " held)"
                                 : std::string();
    targets += "| " + markdown_cell(row.label()) + " | " + t.what + " | " + fixed(t.before, digits) + " " + t.unit +
               " | <= " + fixed(t.target, digits) + " " + t.unit + " | " + fixed(m, digits) + " " + t.unit + held + " | " +
               (m <= t.target ? "met" : "not met") + " |\n";
  }
  if (!targets.empty())
    md += "Solver targets (before: measured 2026-12 on this machine kind, run alone):\n\n| preset | figure | before | "
          "target | this run | |\n|---|---|---:|---:|---:|---|\n" + targets + "\n";

  // Policies
  md += "### Policies: size, lookup, closed loop\n\n";
  md += "| plant | format | data bytes | decoder bytes | total bytes | ns/lookup | ns/lookup (vote) | instr/lookup | "
        "instr/lookup (vote) | decoder bytes (vote) | success | time to goal, median / p90 | vs packed2 | "
        "model off by 10%, 50 Hz |\n";
  md += "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  bool any_inexact = false;
  for (const PolicyRow& p : r.rows) {
    any_inexact |= !p.exact;
    auto bytes = [](uint64_t b) { return with_commas(b); };
    auto ns = [](double v) { return fixed(v, v < 100 ? 1 : 0); };
    auto ins = [](double v) { return fixed(v, 1); };
    const std::string success =
        p.success_rate ? std::to_string(p.successes) + "/" + std::to_string(p.trials) + " (" +
                             fixed(100.0 * *p.success_rate, 1) + "%)"
                       : std::string("–");
    const std::string t_goal = p.t_goal_median && p.t_goal_p90
                                   ? fixed(*p.t_goal_median, 2) + " / " + fixed(*p.t_goal_p90, 2) + " s"
                                   : std::string("–");
    const std::optional<TimeRatio> tr = time_vs_packed2(r, p);
    const std::string vs = tr ? fixed(tr->median, 2) + "x / " + fixed(tr->p90, 2) + "x" : std::string("–");
    std::string off = "–";
    if (p.successes_model_error)
      off = std::to_string(*p.successes_model_error) + "/" + std::to_string(p.trials) +
            (p.t_goal_median_model_error ? ", " + fixed(*p.t_goal_median_model_error, 2) + " s" : std::string());
    md += "| " + markdown_cell(p.plant) + " | " + markdown_cell(p.format) + (p.exact ? "" : "*") + " | " +
          with_commas(p.data_bytes) + " | " + opt_text(p.decoder_bytes, bytes) + " | " +
          opt_text(p.total_bytes(), bytes) + " | " + opt_text(p.ns_per_lookup, ns) + " | " +
          opt_text(p.ns_per_lookup_vote, ns) + " | " + opt_text(p.instructions_per_lookup, ins) + " | " +
          opt_text(p.instructions_per_lookup_vote, ins) + " | " + opt_text(p.vote_code_bytes, bytes) + " | " +
          success + " | " + t_goal + " | " + vs + " | " + off + " |\n";
  }
  md += "\n";
  if (any_inexact)
    md += "\\* the table stores, at some nodes, another admissible action (within the spec's admissible_delta or "
          "admissible_holds of the best) "
          "than the artifact's, chosen to compress.\n";
  md += "Data: the encoded table. Decoder: everything `tern::lookup(kView, state)` links in (index math, decoder, "
        "constants), compiled " +
        (r.size_compiler.empty() ? std::string("-Os") : r.size_compiler) +
        " from the header `tern compile` writes, with the table outside the object; nearest, vote in its own column. "
        "Total = data + decoder. ns/lookup: Google Benchmark, CPU time, median of repetitions, one dependent lookup "
        "at a time on random states, view at run time. instr/lookup: callgrind, exact. Success: `tern sim`'s protocol at the "
        "policy's rate, nearest lookup; time to goal: median and p90 over the successful trials, and their ratios to "
        "the packed2 table's (the policy itself).\n";
  bool any_layout = false;
  for (const PolicyRow& p : r.rows)
    if (!p.layout.empty() && p.format != "packed2" && p.format != "base3") {
      if (!any_layout) md += "\nLayouts:\n";
      any_layout = true;
      md += "- " + p.plant + ": " + p.layout + "\n";
    }
  md += "\n";

  // Generated objects
  if (!r.objects.empty()) {
    md += "### Generated object (`size -A`, " + r.size_compiler + ")\n\n";
    md += "The header of `tern compile` (table inside) and one nearest lookup in one object.\n\n";
    md += "| plant | format | form | .text | .rodata | .data | .bss | not loaded | loaded total |\n";
    md += "|---|---|---|---:|---:|---:|---:|---:|---:|\n";
    for (const ObjectSizes& o : r.objects) {
      uint64_t text = 0, rodata = 0, data = 0, bss = 0, other = 0;
      for (const Section& s : o.sections) {
        if (s.name == ".text" || starts_with(s.name, ".text.")) text += s.size;
        else if (starts_with(s.name, ".rodata")) rodata += s.size;
        else if (starts_with(s.name, ".data") || starts_with(s.name, ".sdata")) data += s.size;
        else if (starts_with(s.name, ".bss") || starts_with(s.name, ".sbss")) bss += s.size;
        else other += s.size;
      }
      md += "| " + markdown_cell(o.plant) + " | " + markdown_cell(o.format) + " | " + o.form + " | " +
            with_commas(text) + " | " + with_commas(rodata) + " | " + with_commas(data) + " | " + with_commas(bss) +
            " | " + with_commas(other) + " | " + with_commas(loaded_bytes(o.sections)) + " |\n";
    }
    md += "\n";
  }

  // Runtime alone
  if (!r.runtime.empty()) {
    md += "### Runtime code (grid and table at run time, " + r.size_compiler + ")\n\n";
    md += "| encoding | code bytes (nearest + vote) | largest symbols (`nm -S`) |\n|---|---:|---|\n";
    for (const RuntimeCode& rc : r.runtime) {
      std::string syms;
      for (size_t i = 0; i < rc.symbols.size() && i < 4; ++i)
        syms += (i ? ", " : "") + std::string("`") + rc.symbols[i].name + "` " + std::to_string(rc.symbols[i].size);
      md += "| " + rc.encoding + " | " + with_commas(rc.code_bytes) + " | " + markdown_cell(syms) + " |\n";
    }
    md += "\n";
  }

  // Plant library against built in
  if (!r.plant_libraries.empty()) {
    md += "### Plant library vs built in (transitions, one thread)\n\n";
    md += "| row | grid nodes | state-actions timed | built in, ns/state-action | library, ns/state-action | "
          "library / built in | same end states |\n|---|---:|---:|---:|---:|---:|---|\n";
    for (const PlantLibraryFigures& f : r.plant_libraries)
      md += "| " + markdown_cell(f.what) + " | " + with_commas(f.grid_nodes) + " | " + with_commas(f.state_actions) +
            " | " + fixed(f.ns_builtin, 1) + " | " + fixed(f.ns_library, 1) + " | " + fixed(f.ratio(), 2) + "x | " + (f.identical ? "bit for bit" : "**no**") + " |\n";
    md += "\nThe same model (`tern::plants::Pendulum4`), built into tern and compiled by `tern_add_plant()` into a "
          "plant library loaded with `--plants` (registered as `" +
          r.plant_libraries.front().loaded + "`): `Plant::hold()` over the sampled nodes x 3 actions in batches of " +
          std::to_string(gen::kLanes) + " lanes, the two alternating, the fastest of " +
          std::to_string(r.plant_libraries.front().repetitions) + " passes each; the end states compared bit for bit.\n\n";
  }

  // Embedded
  const std::string emb = embedded_markdown(r.embedded);
  if (!emb.empty()) md += "### Embedded targets (from `" + r.embedded_source + "`)\n\n" + emb + "\n";

  if (!r.notes.empty()) {
    md += "### Notes\n\n";
    for (const std::string& n : r.notes) md += "- " + n + "\n";
    md += "\n";
  }
  return md;
}

}  // namespace tern::bench
