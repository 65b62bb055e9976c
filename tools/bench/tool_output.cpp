#include "bench/tool_output.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "bench/format.hpp"
#include "bench/json.hpp"
#include "bench/lines.hpp"

namespace tern::bench {

double SolveFigures::median_sweep_seconds() const { return median(sweep_seconds); }
double SolveFigures::streamed_bytes_per_second() const {
  const double t = median_sweep_seconds();
  return t > 0 ? static_cast<double>(sweep_streamed_bytes) / t : 0.0;
}

namespace {

double num_or(const Json& o, const std::string& key, double fallback) {
  const Json* j = member(o, key);
  return j && j->is_number() ? j->get<double>() : fallback;
}

const Json& array_at(const Json& o, const std::string& key) {
  const Json& a = o.at(key);
  if (!a.is_array()) throw std::runtime_error("\"" + key + "\" is not an array");
  return a;
}

}  // namespace

SolveFigures parse_solve_json(std::string_view text) {
  const Json j = parse_json(text);
  if (!j.is_object()) throw std::runtime_error("tern solve --json: not a JSON object");
  try {
    SolveFigures f;
    f.spec = j.at("spec").get<std::string>();
    f.nodes = static_cast<uint64_t>(j.at("nodes").get<double>());
    f.dynamic_nodes = static_cast<uint64_t>(num_or(j, "dynamic_nodes", 0));
    f.threads = static_cast<int>(j.at("threads").get<double>());
    f.transitions = static_cast<uint64_t>(num_or(j, "transitions", 0));
    f.transitions_seconds = j.at("transitions_seconds").get<double>();
    f.sweeps = static_cast<uint32_t>(j.at("sweeps").get<double>());
    f.evaluation_sweeps = static_cast<uint32_t>(num_or(j, "evaluation_sweeps", 0));
    f.converged = j.at("converged").get<bool>();
    f.sweeps_seconds = num_or(j, "sweeps_seconds", 0);
    f.updates_per_second = num_or(j, "updates_per_second", 0);
    f.total_seconds = j.at("total_seconds").get<double>();
    f.last_max_delta = num_or(j, "last_max_delta", 0);
    f.peak_rss_bytes = static_cast<uint64_t>(num_or(j, "peak_rss_bytes", 0));
    f.sweep_state_actions = static_cast<uint64_t>(num_or(j, "sweep_state_actions", 0));
    f.sweep_streamed_bytes = static_cast<uint64_t>(num_or(j, "sweep_streamed_bytes", 0));
    f.sweep_gathered_bytes = static_cast<uint64_t>(num_or(j, "sweep_gathered_bytes", 0));
    for (const Json& s : array_at(j, "sweep_seconds")) f.sweep_seconds.push_back(s.get<double>());
    f.ranks = static_cast<int>(num_or(j, "ranks", 1));
    if (f.ranks > 1) {
      f.peak_rss_bytes = 0;
      for (const Json& q : array_at(j, "per_rank")) {
        f.bytes_per_sweep = std::max(f.bytes_per_sweep, static_cast<uint64_t>(num_or(q, "bytes_per_sweep", 0)));
        f.exchange_share = std::max(f.exchange_share, num_or(q, "exchange_share", 0));
        f.peak_rss_bytes = std::max(f.peak_rss_bytes, static_cast<uint64_t>(num_or(q, "peak_rss_bytes", 0)));
      }
    }
    return f;
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error("tern solve --json: " + json_error_text(e));
  }
}

namespace {
bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}
}  // namespace

std::vector<Section> parse_size_sections(std::string_view text) {
  std::vector<Section> out;
  bool in_table = false;
  for (const std::string& l : lines_of(text)) {
    const std::vector<std::string> f = fields_of(l);
    if (f.size() >= 2 && f[0] == "section" && f[1] == "size") {
      in_table = true;
      continue;
    }
    if (!in_table || f.empty()) continue;
    if (f[0] == "Total") {
      in_table = false;
      continue;
    }
    if (f.size() >= 2 && all_digits(f[1])) out.push_back({f[0], std::strtoull(f[1].c_str(), nullptr, 10)});
  }
  return out;
}

namespace {
bool loaded_section(const std::string& n) {
  for (const char* p : {".text", ".rodata", ".data", ".bss", ".sdata", ".sbss", ".ldata", ".lrodata", ".lbss"})
    if (n == p || starts_with(n, std::string(p) + ".")) return true;
  return false;
}
}  // namespace

uint64_t loaded_bytes(const std::vector<Section>& sections) {
  uint64_t n = 0;
  for (const Section& s : sections)
    if (loaded_section(s.name)) n += s.size;
  return n;
}

uint64_t code_bytes(const std::vector<Section>& sections) {
  uint64_t n = 0;
  for (const Section& s : sections)
    if (s.name == ".text" || starts_with(s.name, ".text.")) n += s.size;
  return n;
}

std::vector<Symbol> parse_nm_sizes(std::string_view text) {
  std::vector<Symbol> out;
  for (const std::string& l : lines_of(text)) {
    // "<value> <size> <type> <name...>" (the name may hold spaces when demangled)
    std::istringstream in(l);
    std::string value, size, type;
    if (!(in >> value >> size >> type) || type.size() != 1) continue;
    std::string name;
    std::getline(in, name);
    const size_t b = name.find_first_not_of(' ');
    if (b == std::string::npos) continue;
    char* end = nullptr;
    const unsigned long long s = std::strtoull(size.c_str(), &end, 16);
    if (end == size.c_str() || *end != '\0') continue;
    out.push_back({name.substr(b), static_cast<uint64_t>(s), type[0]});
  }
  std::stable_sort(out.begin(), out.end(), [](const Symbol& a, const Symbol& b) { return a.size > b.size; });
  return out;
}

std::optional<uint64_t> parse_callgrind_collected(std::string_view text) {
  for (const std::string& l : lines_of(text)) {
    const size_t p = l.find("Collected :");
    if (p == std::string::npos) continue;
    const std::string rest = l.substr(p + std::strlen("Collected :"));
    char* end = nullptr;
    const unsigned long long v = std::strtoull(rest.c_str(), &end, 10);
    if (end != rest.c_str()) return static_cast<uint64_t>(v);
  }
  return std::nullopt;
}

namespace {
// "a/b/nearest/min_time:0.050/repeats:3" -> "a/b/nearest": Google Benchmark appends
// the settings given per benchmark to its name.
std::string strip_benchmark_settings(std::string name) {
  while (true) {
    const size_t slash = name.find_last_of('/');
    if (slash == std::string::npos) return name;
    const std::string tail = name.substr(slash + 1);
    if (tail.find(':') == std::string::npos && tail != "real_time" && tail != "manual_time" && tail != "process_time")
      return name;
    name.erase(slash);
  }
}
double to_ns(double t, const std::string& unit) {
  if (unit == "us") return t * 1e3;
  if (unit == "ms") return t * 1e6;
  if (unit == "s") return t * 1e9;
  return t;
}
}  // namespace

std::map<std::string, double> parse_benchmark_json(std::string_view text, const std::string& field) {
  const Json j = parse_json(text);
  std::map<std::string, double> medians;
  std::map<std::string, std::vector<double>> runs;
  try {
    for (const Json& b : array_at(j, "benchmarks")) {
      const Json* rn = member(b, "run_name");
      const std::string name = strip_benchmark_settings(rn ? rn->get<std::string>() : b.at("name").get<std::string>());
      const Json* unit = member(b, "time_unit");
      const double ns = to_ns(b.at(field).get<double>(), unit ? unit->get<std::string>() : "ns");
      const Json* type = member(b, "run_type");
      if (type && type->get<std::string>() == "aggregate") {
        const Json* agg = member(b, "aggregate_name");
        if (agg && agg->get<std::string>() == "median") medians[name] = ns;
      } else {
        runs[name].push_back(ns);
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error("Google Benchmark JSON: " + json_error_text(e));
  }
  for (const auto& r : runs)
    if (!medians.count(r.first)) medians[r.first] = median(r.second);
  return medians;
}

}  // namespace tern::bench
