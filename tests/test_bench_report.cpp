// `tern bench`'s own logic (tools/bench/): its JSON reading and writing, the parsers
// of what the measuring tools print, the bench report's Markdown and JSON from a fixed
// result, embedded numbers, and a quick bench of the pendulum run through every stage.
// Benchmarks are not tests: no time is asserted anywhere.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench/embedded.hpp"
#include "bench/format.hpp"
#include "bench/json.hpp"
#include "bench/report.hpp"
#include "bench/run.hpp"
#include "bench/tool_output.hpp"
#include "tern/gen/compile.hpp"

using namespace tern;
using tern::bench::Json;

namespace {

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// A JSON array's elements, an object's members: a type_error when the value is not one.
const Json::array_t& items(const Json& j) { return j.get_ref<const Json::array_t&>(); }
const Json::object_t& members(const Json& j) { return j.get_ref<const Json::object_t&>(); }

std::string temp_dir() {
  std::string p = (std::filesystem::temp_directory_path() / "tern-test-bench-XXXXXX").string();
  REQUIRE(mkdtemp(p.data()) != nullptr);
  return p;
}

bench::Report fixed_report() {
  bench::Report r;
  r.command = "build/tools/tern bench --quick";
  r.version = "0.1.0";
  r.commit = "abcdef123456";
  r.date = "2026-01-02 03:04 UTC";
  r.machine = {"Test CPU", 2, 24000000000ull, "0.50 0.40 0.30"};
  r.compiler = "g++ 12.2.0";
  r.flags = "(Release: -O3)";
  r.size_compiler = "c++ -Os (host)";
  r.quick = true;
  r.trials = 40;
  bench::SolveFigures s;
  s.preset = "pendulum";
  s.spec = "pendulum";
  s.nodes = 1296;
  s.dynamic_nodes = 1200;
  s.threads = 2;
  s.transitions = 3888;
  s.transitions_seconds = 0.0123;
  s.sweeps = 97;
  s.converged = true;
  s.sweep_seconds = {0.003, 0.001, 0.002};
  s.sweeps_seconds = 0.006;
  s.total_seconds = 0.0183;
  s.updates_per_second = 2.5e8;
  s.peak_rss_bytes = 12300000;
  s.evaluation_sweeps = 8;
  s.sweep_state_actions = 3600;
  s.sweep_streamed_bytes = 2000000;
  s.sweep_gathered_bytes = 8000000;
  r.solves.push_back(s);
  r.stream_bytes_per_second = 1e10;
  bench::PolicyRow p;
  p.plant = "pendulum";
  p.format = "packed2";
  p.layout = "packed2: 4 nodes per byte";
  p.nodes = 1296;
  p.data_bytes = 324;
  p.decoder_bytes = 410;
  p.vote_code_bytes = 700;
  p.ns_per_lookup = 9.87;
  p.ns_per_lookup_vote = 31.2;
  p.instructions_per_lookup = 61.5;
  p.instructions_per_lookup_vote = 222.25;
  p.success_rate = 1.0;
  p.successes = 40;
  p.trials = 40;
  p.t_goal_median = 2.0;
  p.t_goal_p90 = 4.0;
  p.successes_model_error = 37;
  p.t_goal_median_model_error = 2.25;
  r.rows.push_back(p);
  bench::PolicyRow b = p;  // a determinised table, no sizes or timings measured
  b.format = "blocks";
  b.layout = "blocks: 2 levels: 3x6 / 3x12 (leaf)";
  b.exact = false;
  b.data_bytes = 120;
  b.decoder_bytes.reset();
  b.vote_code_bytes.reset();
  b.ns_per_lookup.reset();
  b.ns_per_lookup_vote.reset();
  b.instructions_per_lookup.reset();
  b.instructions_per_lookup_vote.reset();
  b.success_rate = 0.975;
  b.successes = 39;
  b.t_goal_median = 2.5;
  b.t_goal_p90 = 6.0;
  b.successes_model_error.reset();  // a plant without masses and lengths
  b.t_goal_median_model_error.reset();
  r.rows.push_back(b);
  r.objects.push_back({"pendulum", "packed2", "array",
                       {{".text", 0}, {".text.tern_bench_lookup", 300}, {".rodata._ZN4tern_policy6kTableE", 324},
                        {".rodata.cst4", 8}, {".comment", 40}, {".note.GNU-stack", 0}}});
  bench::RuntimeCode rc;
  rc.encoding = "packed2";
  rc.code_bytes = 900;
  rc.symbols = {{"tern_bench_runtime_vote", 600, 'T'}, {"tern_bench_runtime_nearest", 300, 'T'}};
  r.runtime.push_back(rc);
  r.notes.push_back("a note");
  return r;
}

}  // namespace

TEST_CASE("JSON: values print and parse back") {
  const std::string text =
      R"({"a": [1, -2.5, 3e2, 12345678901], "s": "q\"uote\\ tab\t nl\n \u00e9 \ud83d\ude00", "t": true, "f": false,)"
      R"( "n": null, "o": {"x": {}, "y": []}})";
  const Json j = bench::parse_json(text);
  REQUIRE(j.is_object());
  CHECK(items(j.at("a")).size() == 4);
  CHECK(j.at("a")[1].get<double>() == -2.5);
  CHECK(j.at("a")[2].get<double>() == 300);
  CHECK(j.at("a")[3].get<double>() == 12345678901.0);
  CHECK(j.at("s").get<std::string>() == "q\"uote\\ tab\t nl\n \xc3\xa9 \xf0\x9f\x98\x80");
  CHECK(j.at("t").get<bool>());
  CHECK_FALSE(j.at("f").get<bool>());
  CHECK(j.at("n").is_null());
  CHECK(members(j.at("o").at("x")).empty());
  CHECK(bench::member(j, "missing") == nullptr);
  // Printing and parsing again gives the same values (numbers round-trip exactly).
  Json k = Json::object();
  k["pi"] = 3.141592653589793;
  k["third"] = 1.0 / 3.0;
  k["s"] = j.at("s");
  k["nested"] = j;
  const Json back = bench::parse_json(bench::to_json_text(k));
  CHECK(back.at("pi").get<double>() == 3.141592653589793);
  CHECK(back.at("third").get<double>() == 1.0 / 3.0);
  CHECK(back.at("s").get<std::string>() == j.at("s").get<std::string>());
  CHECK(back.at("nested").at("a")[3].get<double>() == 12345678901.0);
}

TEST_CASE("JSON: malformed text is refused with an offset") {
  for (const char* bad : {"", "{", "[1,]", "\"abc", "tru", "{} x", "{\"a\" 1}", "[1 2]", "-", "1.", "\"\\x\""}) {
    CAPTURE(bad);
    CHECK_THROWS_WITH_AS(bench::parse_json(bad), doctest::Contains("offset"), std::runtime_error);
  }
  CHECK_THROWS_AS(bench::parse_json("[1]").at("x"), Json::type_error);
  CHECK_THROWS_AS(bench::parse_json("\"s\"").get<double>(), Json::type_error);
}

TEST_CASE("tern solve --json is read") {
  const std::string text = R"({
  "spec": "pendulum",
  "nodes": 1296,
  "dynamic_nodes": 1250,
  "threads": 2,
  "transitions": 3888,
  "transitions_seconds": 0.012,
  "sweeps": 4,
  "evaluation_sweeps": 12,
  "converged": true,
  "sweeps_seconds": 0.010,
  "updates_per_second": 1.5552e+06,
  "total_seconds": 0.022,
  "last_max_delta": 0.0009,
  "peak_rss_bytes": 10485760,
  "sweep_state_actions": 3750,
  "sweep_streamed_bytes": 123456,
  "sweep_gathered_bytes": 654321,
  "sweep_seconds": [0.004, 0.001, 0.002, 0.003]
})";
  const bench::SolveFigures f = bench::parse_solve_json(text);
  CHECK(f.spec == "pendulum");
  CHECK(f.nodes == 1296);
  CHECK(f.dynamic_nodes == 1250);
  CHECK(f.threads == 2);
  CHECK(f.transitions == 3888);
  CHECK(f.sweeps == 4);
  CHECK(f.evaluation_sweeps == 12);
  CHECK(f.converged);
  CHECK(f.peak_rss_bytes == 10485760);
  CHECK(f.sweep_state_actions == 3750);
  CHECK(f.sweep_streamed_bytes == 123456);
  CHECK(f.sweep_gathered_bytes == 654321);
  REQUIRE(f.sweep_seconds.size() == 4);
  CHECK(f.median_sweep_seconds() == doctest::Approx(0.0025));  // median of four: the mean of the middle two
  CHECK_THROWS_AS(bench::parse_solve_json("{\"spec\": \"x\"}"), std::runtime_error);
}

TEST_CASE("size -A, nm -S, callgrind and Google Benchmark outputs are read") {
  const std::string size_a =
      "policy.o  :\n"
      "section                      size   addr\n"
      ".text                           0      0\n"
      ".data                           0      0\n"
      ".bss                            0      0\n"
      ".text.tern_bench_lookup       312      0\n"
      ".rodata._ZN4tern6kTableE      324      0\n"
      ".comment                       32      0\n"
      ".note.GNU-stack                 0      0\n"
      "Total                         668\n\n\n";
  const std::vector<bench::Section> s = bench::parse_size_sections(size_a);
  REQUIRE(s.size() == 7);
  CHECK(s[3].name == ".text.tern_bench_lookup");
  CHECK(s[3].size == 312);
  CHECK(bench::code_bytes(s) == 312);
  CHECK(bench::loaded_bytes(s) == 636);  // .comment and notes are not loaded

  const std::string nm =
      "0000000000000000 0000000000000010 T tern_bench_runtime_nearest\n"
      "0000000000000000 00000000000001a0 W tern::lookup(tern::PolicyView const&, float const*, tern::LookupMode)\n"
      "                 U memcpy\n";
  const std::vector<bench::Symbol> sym = bench::parse_nm_sizes(nm);
  REQUIRE(sym.size() == 2);
  CHECK(sym[0].size == 0x1a0);  // largest first
  CHECK(sym[0].type == 'W');
  CHECK(sym[0].name == "tern::lookup(tern::PolicyView const&, float const*, tern::LookupMode)");
  CHECK(sym[1].name == "tern_bench_runtime_nearest");

  const std::string callgrind =
      "==123== Callgrind, a call-graph generating cache profiler\n==123== \n==123== Events    : Ir\n"
      "==123== Collected : 245761\n==123== \n==123== I   refs:      245,761\n";
  CHECK(bench::parse_callgrind_collected(callgrind) == 245761u);
  CHECK_FALSE(bench::parse_callgrind_collected("no such line").has_value());

  const std::string gb = R"({
  "context": {"num_cpus": 2, "mhz_per_cpu": 2450, "cpu_scaling_enabled": false},
  "benchmarks": [
    {"name": "p/packed2/nearest/min_time:0.050/repeats:3_mean", "run_name": "p/packed2/nearest/min_time:0.050/repeats:3",
     "run_type": "aggregate", "aggregate_name": "mean", "real_time": 11.0, "cpu_time": 10.0, "time_unit": "ns"},
    {"name": "p/packed2/nearest/min_time:0.050/repeats:3_median", "run_name": "p/packed2/nearest/min_time:0.050/repeats:3",
     "run_type": "aggregate", "aggregate_name": "median", "real_time": 10.5, "cpu_time": 9.5, "time_unit": "ns"},
    {"name": "p/base3/vote/min_time:0.050", "run_name": "p/base3/vote/min_time:0.050", "run_type": "iteration",
     "real_time": 0.03, "cpu_time": 0.02, "time_unit": "us"}
  ]
})";
  const std::map<std::string, double> ns = bench::parse_benchmark_json(gb);  // CPU time by default
  REQUIRE(ns.count("p/packed2/nearest"));
  CHECK(ns.at("p/packed2/nearest") == 9.5);  // the median, not the mean
  REQUIRE(ns.count("p/base3/vote"));
  CHECK(ns.at("p/base3/vote") == doctest::Approx(20.0));
  const std::map<std::string, double> wall = bench::parse_benchmark_json(gb, "real_time");
  CHECK(wall.at("p/packed2/nearest") == 10.5);
  CHECK(wall.at("p/base3/vote") == doctest::Approx(30.0));
}

TEST_CASE("the bench report states the solver's targets against a full run's figures") {
  bench::Report r = fixed_report();
  r.quick = false;
  bench::SolveFigures s = r.solves.at(0);
  s.preset = s.spec = s.problem = "pendulum-4d";
  s.total_seconds = 0.9;
  r.solves = {s};
  bench::SolveFigures ranks = s;  // a distributed solve is not judged against the targets
  ranks.ranks = 2;
  ranks.total_seconds = 0.5;
  r.solves.push_back(ranks);
  s.preset = s.spec = s.problem = "acrobot-small";
  s.total_seconds = 25;
  s.peak_rss_bytes = 900000000;
  r.solves.push_back(s);
  s.preset = s.spec = "pendulum-4d-slabs";  // a spec file posing the preset's problem
  s.problem = "pendulum-4d";
  s.total_seconds = 1.5;
  r.solves.push_back(s);
  s.preset = s.spec = "my-acrobot";  // and one posing none
  s.problem = "";
  r.solves.push_back(s);
  const std::string md = bench::to_markdown(r);
  CHECK(contains(md, "| pendulum-4d | whole solve | 2.81 s | <= 1.00 s | 0.90 s | met |"));
  CHECK(contains(md, "| pendulum-4d (spec pendulum-4d-slabs) | whole solve | 2.81 s | <= 1.00 s | 1.50 s | not met |"));
  CHECK(!contains(md, "0.50 s | met"));
  CHECK(contains(md, "| acrobot-small | whole solve | 48.00 s | <= 20.00 s | 25.00 s | not met |"));
  CHECK(contains(md, "| acrobot-small | peak memory | 1.88 GB | <= 1.00 GB | 0.90 GB | met |"));
  CHECK(!contains(md, "| acrobot | whole solve"));  // not solved in this run
  CHECK(!contains(md, "my-acrobot) |"));
  const bench::Json j = bench::parse_json(bench::to_json(r));
  REQUIRE(j.at("solver_targets").size() == 4);
  CHECK(j.at("solver_targets")[0].at("met").get<bool>());
  CHECK(j.at("solver_targets")[1].at("solve").get<std::string>() == "pendulum-4d-slabs");
  CHECK(j.at("solver").at(3).at("problem").get<std::string>() == "pendulum-4d");
  CHECK(!j.at("solver_targets")[1].at("met").get<bool>());
  CHECK(!j.at("solver_targets")[2].at("met").get<bool>());
}

TEST_CASE("the bench report's Markdown and JSON from a fixed result") {
  const bench::Report r = fixed_report();
  const std::string md = bench::to_markdown(r);
  CHECK(contains(md, "Produced by `build/tools/tern bench --quick`"));
  CHECK(contains(md, "**quick**"));
  // Streamed per sweep over the median sweep (2 ms): 1 GB/s, 10% of the STREAM triad's 10 GB/s.
  CHECK(contains(md, "| pendulum | 1,296 | 1,200 | 2 | 12.3 ms | 97 (+8 held) | 2 ms | 18.3 ms | 2.5e+08 | 2.0 MB | 1.00 | 10% | "
                     "8.0 MB | 12.3 MB |"));
  CHECK(contains(md, "STREAM triad with the solves' threads: 10.00 GB/s"));
  CHECK(!contains(md, "Solver targets"));  // a quick run's coarsened grids are not the targets' grids
  CHECK(contains(md, "| seed report's code, -O3, 1 core (acrobot) | 30,233,088 | | 1 | | 68 | 45.0 s | ~50.0 min | | |"));
  CHECK(contains(md, "| pendulum | packed2 | 324 | 410 | 734 | 9.9 | 31.2 | 61.5 | 222.2 | 700 | 40/40 (100.0%) | "
                     "2.00 / 4.00 s | 1.00x / 1.00x | 37/40, 2.25 s |"));
  CHECK(contains(md, "| pendulum | blocks* | 120 | – | – | – | – | – | – | – | 39/40 (97.5%) | 2.50 / 6.00 s | "
                     "1.25x / 1.50x | – |"));
  CHECK(contains(md, "\\* the table stores"));
  CHECK(contains(md, "- pendulum: blocks: 2 levels"));
  CHECK(contains(md, "| pendulum | packed2 | array | 300 | 332 | 0 | 0 | 40 | 632 |"));
  CHECK(contains(md, "| packed2 | 900 | `tern_bench_runtime_vote` 600, `tern_bench_runtime_nearest` 300 |"));
  CHECK(contains(md, "- a note"));
  CHECK_FALSE(contains(md, "Embedded targets"));

  const Json j = bench::parse_json(bench::to_json(r));
  CHECK(j.at("command").get<std::string>() == r.command);
  CHECK(j.at("quick").get<bool>());
  CHECK(j.at("machine").at("cores").get<double>() == 2);
  const Json& solve = j.at("solver").at(0);
  CHECK(solve.at("nodes").get<double>() == 1296);
  CHECK(solve.at("seconds_per_sweep_median").get<double>() == 0.002);
  CHECK(items(solve.at("sweep_seconds")).size() == 3);
  CHECK(j.at("reference").at("seconds_per_sweep").get<double>() == 45);
  const Json::array_t& rows = items(j.at("policies"));
  REQUIRE(rows.size() == 2);
  for (const char* key : {"plant", "format", "data_bytes", "decoder_bytes", "total_bytes", "ns_per_lookup",
                          "success_rate"}) {
    CAPTURE(key);
    CHECK(bench::member(rows[0], key) != nullptr);
  }
  CHECK(rows[0].at("total_bytes").get<double>() == 734);
  CHECK(rows[0].at("instructions_per_lookup_vote").get<double>() == 222.25);
  CHECK(rows[1].at("exact").get<bool>() == false);
  CHECK(rows[1].at("decoder_bytes").is_null());
  CHECK(rows[1].at("total_bytes").is_null());
  CHECK(rows[1].at("success_rate").get<double>() == 0.975);
  CHECK(rows[1].at("t_goal_median_s").get<double>() == 2.5);
  CHECK(rows[1].at("t_goal_p90_s").get<double>() == 6.0);
  CHECK(rows[1].at("t_goal_median_vs_packed2").get<double>() == 1.25);
  CHECK(rows[1].at("t_goal_p90_vs_packed2").get<double>() == 1.5);
  CHECK(rows[0].at("t_goal_p90_vs_packed2").get<double>() == 1.0);
  CHECK(rows[0].at("successes_param_error_10_at_50hz").get<double>() == 37);
  CHECK(rows[0].at("t_goal_median_param_error_10_at_50hz_s").get<double>() == 2.25);
  CHECK(rows[1].at("successes_param_error_10_at_50hz").is_null());
  CHECK(j.at("objects").at(0).at("sections").at(".text.tern_bench_lookup").get<double>() == 300);
  CHECK(j.at("objects").at(0).at("loaded_bytes").get<double>() == 632);
  CHECK(items(j.at("runtime").at(0).at("symbols")).size() == 2);
  CHECK(j.at("embedded").is_null());
}

TEST_CASE("formatting helpers") {
  CHECK(bench::with_commas(0) == "0");
  CHECK(bench::with_commas(999) == "999");
  CHECK(bench::with_commas(1000) == "1,000");
  CHECK(bench::with_commas(30233088) == "30,233,088");
  CHECK(bench::seconds_text(3000) == "50.0 min");
  CHECK(bench::seconds_text(45) == "45.0 s");
  CHECK(bench::seconds_text(1.234) == "1.23 s");
  CHECK(bench::seconds_text(0.0123) == "12.3 ms");
  CHECK(bench::seconds_text(0.0000456) == "45.6 µs");
  CHECK(bench::bytes_text(1600000000) == "1.60 GB");
  CHECK(bench::bytes_text(7558272) == "7.6 MB");
  CHECK(bench::bytes_text(324) == "324 B");
  CHECK(bench::median({}) == 0);
  CHECK(bench::median({3, 1, 2}) == 2);
}

TEST_CASE("embedded numbers: JSON rows and @result lines") {
  const Json rows = bench::parse_json(
      R"({"title": "Cortex-M images", "rows": [{"target": "cortex-m4", "flash_bytes": 9000, "ram_bytes": 512},)"
      R"( {"target": "cortex-m0plus", "flash_bytes": 8800, "instructions_per_lookup": 95.5}]})");
  const std::string md = bench::embedded_markdown(rows);
  CHECK(contains(md, "**Cortex-M images**"));
  CHECK(contains(md, "| target | flash_bytes | ram_bytes | instructions_per_lookup |"));
  CHECK(contains(md, "| cortex-m4 | 9,000 | 512 |  |"));
  CHECK(contains(md, "| cortex-m0plus | 8,800 |  | 95.5 |"));
  CHECK(bench::embedded_markdown(Json()).empty());
  CHECK(bench::embedded_markdown(bench::parse_json("{\"rows\": []}")).empty());

  const std::string results =  // tools/embedded.sh's records; "@result " as the images print them
      "some log line with = in it\n"
      "size board=mps2-an386 cpu=cortex-m4 flash=9120 ram=600\n"
      "trials board=mps2-an386 policy=pendulum agree=400 trials=400\n"
      "@result size board=microbit cpu=cortex-m0 flash=8900 ram=580\n"
      "== results: out/results.txt\n";
  const Json parsed = bench::parse_result_lines(results);
  const Json::array_t& tables = items(parsed.at("tables"));
  REQUIRE(tables.size() == 2);
  CHECK(tables[0].at("title").get<std::string>() == "size");
  CHECK(items(tables[0].at("rows")).size() == 2);
  CHECK(tables[0].at("rows")[1].at("flash").get<double>() == 8900);
  CHECK(tables[0].at("rows")[1].at("cpu").get<std::string>() == "cortex-m0");
  const std::string md2 = bench::embedded_markdown(parsed);
  CHECK(contains(md2, "| board | cpu | flash | ram |"));
  CHECK(contains(md2, "| mps2-an386 | pendulum | 400 | 400 |"));

  // A folder: bench.json first, else results.txt; nothing there: null.
  const std::string dir = temp_dir();
  std::string source = "x";
  CHECK(bench::read_embedded(dir, &source).is_null());
  CHECK(source.empty());
  std::ofstream(dir + "/results.txt") << results;
  CHECK(items(bench::read_embedded(dir, &source).at("tables")).size() == 2);
  CHECK(source == dir + "/results.txt");
  std::ofstream(dir + "/bench.json") << R"([{"a": 1}])";
  CHECK(bench::read_embedded(dir, &source).is_array());
  CHECK(source == dir + "/bench.json");
  std::filesystem::remove_all(dir);
}

#ifdef TERN_BENCH_TEST_TERN
// A quick bench with this build's tools: short benchmarks, 8 trials, one thread, no embedded numbers.
bench::Options quick_test_options() {
  bench::Options o = bench::default_options(TERN_BENCH_TEST_TERN);
#ifdef TERN_BENCH_TEST_LOOKUP_BENCH
  o.lookup_bench = TERN_BENCH_TEST_LOOKUP_BENCH;
#endif
  o.lookup_count = TERN_BENCH_TEST_LOOKUP_COUNT;
  o.quick = true;
  o.trials = 8;
  o.min_time = 0.01;
  o.repetitions = 1;
  o.threads = 1;
  o.embedded.clear();
  o.command = "test_bench_report";
  return o;
}

TEST_CASE("a quick bench of a spec that solves a preset with slabs: judged as the preset, no 2-rank solve") {
  const std::string dir = std::filesystem::temp_directory_path() / "tern_bench_slabs_spec";
  std::filesystem::create_directories(dir);
  gen::ProblemSpec spec = gen::preset("pendulum");
  spec.name = "pendulum-slabs";
  spec.sweep_order = gen::SweepOrder::slabs;
  const std::string file = dir + "/pendulum-slabs.toml";
  std::ofstream(file) << gen::to_toml(spec);
  bench::Options o = quick_test_options();
  o.presets.clear();
  o.spec_files = {file};
  o.formats = {"packed2"};
  o.valgrind.clear();
  const bench::Report r = bench::run(o);
  REQUIRE(r.solves.size() == 2);
  CHECK(r.solves[0].preset == "pendulum-slabs");
  CHECK(r.solves[0].problem == "pendulum");
  CHECK(r.solves[0].converged);
  CHECK(r.solves[1].ranks == 2);
  // Said, not attempted (mpirun's own failure would start with the command it ran).
  CHECK(r.solves[1].not_run.rfind("sweep_order = \"slabs\" solves in one process", 0) == 0);
  std::filesystem::remove_all(dir);
}

TEST_CASE("a quick bench of the pendulum runs through every stage") {
  bench::Options o = quick_test_options();
  o.presets = {"pendulum"};
  const bench::Report r = bench::run(o);

  REQUIRE(r.solves.size() == 2);  // the solve, and the distributed row (mpirun -np 2), n/a without MPI
  const bench::SolveFigures& d = r.solves[1];
  CHECK(d.ranks == 2);
  CHECK(d.preset == "pendulum");
  if (d.not_run.empty()) {
    CHECK(d.nodes == 1296);
    REQUIRE(d.identical.has_value());
    CHECK(*d.identical);
  }
  const bench::SolveFigures& s = r.solves[0];
  CHECK(s.preset == "pendulum");
  CHECK(s.nodes == 1296);
  CHECK(s.threads == 1);
  CHECK(s.converged);
  CHECK(s.sweeps > 0);
  CHECK(s.sweep_seconds.size() == s.sweeps);
  CHECK(s.peak_rss_bytes > 0);

  const std::vector<gen::TableFormat> formats = gen::concrete_table_formats();
  REQUIRE(r.rows.size() == formats.size());  // one row per format tern compile offers
#ifdef TERN_SANITIZED
  const bool valgrind = false;  // callgrind cannot run ASan-instrumented programs
#else
  const bool valgrind = std::system("valgrind --version > /dev/null 2>&1") == 0;
#endif
  for (size_t i = 0; i < r.rows.size(); ++i) {
    const bench::PolicyRow& p = r.rows[i];
    CAPTURE(p.format);
    CHECK(p.plant == "pendulum");
    CHECK(p.format == gen::table_format_name(formats[i]));
    CHECK(p.nodes == 1296);
    CHECK(p.data_bytes > 0);
    REQUIRE(p.success_rate.has_value());
    CHECK(p.trials == 8);
    CHECK(p.successes <= p.trials);
    CHECK(*p.success_rate >= 0.0);
    CHECK(*p.success_rate <= 1.0);
    CHECK(p.t_goal_median.has_value() == (p.successes > 0));  // tern sim's summary, over the successes
    if (p.t_goal_median) CHECK(*p.t_goal_median <= *p.t_goal_p90);
    CHECK(p.decoder_bytes.has_value());
    CHECK(p.vote_code_bytes.has_value());
#ifdef TERN_BENCH_TEST_LOOKUP_BENCH
    CHECK(p.ns_per_lookup.has_value());  // measured; its value is not judged
    CHECK(p.ns_per_lookup_vote.has_value());
#endif
    if (valgrind) {
      REQUIRE(p.instructions_per_lookup.has_value());
      CHECK(*p.instructions_per_lookup > 1.0);
      REQUIRE(p.instructions_per_lookup_vote.has_value());
      CHECK(*p.instructions_per_lookup_vote > *p.instructions_per_lookup);  // 4 corners against one node
    }
  }
  CHECK(r.rows[0].format == "packed2");
  CHECK(r.rows[0].data_bytes == 324);  // 1296 nodes at 2 bits
  CHECK(r.rows[0].exact);
  CHECK(r.objects.size() == formats.size());
  for (const bench::ObjectSizes& ob : r.objects) CHECK(bench::code_bytes(ob.sections) > 0);
  CHECK_FALSE(r.runtime.empty());
  for (const bench::RuntimeCode& rc : r.runtime) {
    CHECK(rc.code_bytes > 0);
    CHECK_FALSE(rc.symbols.empty());
  }

  const Json j = bench::parse_json(bench::to_json(r));
  CHECK(items(j.at("policies")).size() == formats.size());
  CHECK(j.at("solver").at(0).at("preset").get<std::string>() == "pendulum");
  const std::string md = bench::to_markdown(r);
  CHECK(contains(md, "| pendulum | packed2 | 324 | "));
  CHECK(contains(md, "### Solver"));
}
#endif
