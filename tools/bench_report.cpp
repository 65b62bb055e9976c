// `tern bench`: see bench_report.hpp.
#include "bench_report.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "bench/bench_table.hpp"
#include "tern/fw/sim.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"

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
#ifndef TERN_BENCH_FLAGS
#define TERN_BENCH_FLAGS ""
#endif

namespace tern::bench {

// ============================================================================
// JSON
// ============================================================================

Json Json::boolean(bool b) {
  Json j;
  j.type_ = Type::boolean;
  j.b_ = b;
  return j;
}
Json Json::number(double d) {
  Json j;
  j.type_ = Type::number;
  j.d_ = d;
  return j;
}
Json Json::string(std::string s) {
  Json j;
  j.type_ = Type::string;
  j.s_ = std::move(s);
  return j;
}
Json Json::array() {
  Json j;
  j.type_ = Type::array;
  return j;
}
Json Json::object() {
  Json j;
  j.type_ = Type::object;
  return j;
}

namespace {
[[noreturn]] void type_error(const char* want) { throw std::runtime_error(std::string("JSON: not ") + want); }
}  // namespace

bool Json::as_bool() const {
  if (type_ != Type::boolean) type_error("a boolean");
  return b_;
}
double Json::as_number() const {
  if (type_ != Type::number) type_error("a number");
  return d_;
}
const std::string& Json::as_string() const {
  if (type_ != Type::string) type_error("a string");
  return s_;
}
const std::vector<Json>& Json::items() const {
  if (type_ != Type::array) type_error("an array");
  return a_;
}
const std::vector<std::pair<std::string, Json>>& Json::members() const {
  if (type_ != Type::object) type_error("an object");
  return o_;
}
const Json* Json::find(std::string_view key) const {
  if (type_ != Type::object) return nullptr;
  for (const auto& m : o_)
    if (m.first == key) return &m.second;
  return nullptr;
}
const Json& Json::at(std::string_view key) const {
  const Json* j = find(key);
  if (!j) throw std::runtime_error("JSON: no member \"" + std::string(key) + "\"");
  return *j;
}
void Json::push(Json v) {
  if (type_ != Type::array) type_error("an array");
  a_.push_back(std::move(v));
}
void Json::set(std::string key, Json v) {
  if (type_ != Type::object) type_error("an object");
  for (auto& m : o_)
    if (m.first == key) {
      m.second = std::move(v);
      return;
    }
  o_.emplace_back(std::move(key), std::move(v));
}

namespace {

class Parser {
 public:
  explicit Parser(std::string_view t) : t_(t) {}
  Json document() {
    Json v = value(0);
    space();
    if (p_ != t_.size()) fail("trailing characters");
    return v;
  }

 private:
  std::string_view t_;
  size_t p_ = 0;

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("JSON: " + what + " at offset " + std::to_string(p_));
  }
  void space() {
    while (p_ < t_.size() && (t_[p_] == ' ' || t_[p_] == '\t' || t_[p_] == '\n' || t_[p_] == '\r')) ++p_;
  }
  bool eat(char c) {
    space();
    if (p_ < t_.size() && t_[p_] == c) {
      ++p_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(std::string("expected '") + c + "'");
  }
  bool word(std::string_view w) {
    if (t_.substr(p_, w.size()) == w) {
      p_ += w.size();
      return true;
    }
    return false;
  }
  static void utf8(std::string& out, uint32_t cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  uint32_t hex4() {
    if (p_ + 4 > t_.size()) fail("truncated \\u escape");
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = t_[p_++];
      v <<= 4;
      if (c >= '0' && c <= '9') v |= static_cast<uint32_t>(c - '0');
      else if (c >= 'a' && c <= 'f') v |= static_cast<uint32_t>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') v |= static_cast<uint32_t>(c - 'A' + 10);
      else fail("bad \\u escape");
    }
    return v;
  }
  std::string string_body() {  // after the opening quote
    std::string out;
    while (true) {
      if (p_ >= t_.size()) fail("unterminated string");
      const char c = t_[p_++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) fail("control character in string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (p_ >= t_.size()) fail("unterminated escape");
      const char e = t_[p_++];
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          uint32_t cp = hex4();
          if (cp >= 0xD800 && cp < 0xDC00 && word("\\u")) {
            const uint32_t lo = hex4();
            if (lo >= 0xDC00 && lo < 0xE000) cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          utf8(out, cp);
          break;
        }
        default: fail("bad escape");
      }
    }
  }
  Json value(int depth) {
    if (depth > 64) fail("nesting too deep");
    space();
    if (p_ >= t_.size()) fail("unexpected end");
    const char c = t_[p_];
    if (c == '{') {
      ++p_;
      Json o = Json::object();
      if (eat('}')) return o;
      do {
        space();
        if (p_ >= t_.size() || t_[p_] != '"') fail("expected a member name");
        ++p_;
        std::string key = string_body();
        expect(':');
        o.set(std::move(key), value(depth + 1));
      } while (eat(','));
      expect('}');
      return o;
    }
    if (c == '[') {
      ++p_;
      Json a = Json::array();
      if (eat(']')) return a;
      do a.push(value(depth + 1));
      while (eat(','));
      expect(']');
      return a;
    }
    if (c == '"') {
      ++p_;
      return Json::string(string_body());
    }
    if (word("true")) return Json::boolean(true);
    if (word("false")) return Json::boolean(false);
    if (word("null")) return Json();
    // A number: JSON's grammar, checked, then converted by strtod.
    const size_t start = p_;
    if (p_ < t_.size() && t_[p_] == '-') ++p_;
    auto digits = [&]() {
      const size_t s = p_;
      while (p_ < t_.size() && t_[p_] >= '0' && t_[p_] <= '9') ++p_;
      return p_ > s;
    };
    if (!digits()) fail("unexpected character");
    if (p_ < t_.size() && t_[p_] == '.') {
      ++p_;
      if (!digits()) fail("bad number");
    }
    if (p_ < t_.size() && (t_[p_] == 'e' || t_[p_] == 'E')) {
      ++p_;
      if (p_ < t_.size() && (t_[p_] == '+' || t_[p_] == '-')) ++p_;
      if (!digits()) fail("bad number");
    }
    const std::string text(t_.substr(start, p_ - start));
    return Json::number(std::strtod(text.c_str(), nullptr));
  }
};

std::string number_text(double d) {
  if (!std::isfinite(d)) return "null";
  char b[40];
  if (d == std::floor(d) && std::fabs(d) < 9007199254740992.0) {
    std::snprintf(b, sizeof b, "%.0f", d);
    return b;
  }
  std::snprintf(b, sizeof b, "%.15g", d);
  if (std::strtod(b, nullptr) != d) std::snprintf(b, sizeof b, "%.17g", d);
  return b;
}

bool scalar(const Json& v) { return !v.is_array() && !v.is_object(); }

void write_json(std::string& out, const Json& v, int indent) {
  const std::string pad(static_cast<size_t>(indent), ' ');
  switch (v.type()) {
    case Json::Type::null: out += "null"; return;
    case Json::Type::boolean: out += v.as_bool() ? "true" : "false"; return;
    case Json::Type::number: out += number_text(v.as_number()); return;
    case Json::Type::string: out += json_quote(v.as_string()); return;
    case Json::Type::array: {
      const auto& items = v.items();
      if (items.empty()) {
        out += "[]";
        return;
      }
      if (std::all_of(items.begin(), items.end(), scalar)) {  // inline: [1, 2, 3]
        out += '[';
        for (size_t i = 0; i < items.size(); ++i) {
          if (i) out += ", ";
          write_json(out, items[i], indent);
        }
        out += ']';
        return;
      }
      out += "[\n";
      for (size_t i = 0; i < items.size(); ++i) {
        out += pad + "  ";
        write_json(out, items[i], indent + 2);
        out += i + 1 < items.size() ? ",\n" : "\n";
      }
      out += pad + "]";
      return;
    }
    case Json::Type::object: {
      const auto& m = v.members();
      if (m.empty()) {
        out += "{}";
        return;
      }
      out += "{\n";
      for (size_t i = 0; i < m.size(); ++i) {
        out += pad + "  " + json_quote(m[i].first) + ": ";
        write_json(out, m[i].second, indent + 2);
        out += i + 1 < m.size() ? ",\n" : "\n";
      }
      out += pad + "}";
      return;
    }
  }
}

}  // namespace

Json parse_json(std::string_view text) { return Parser(text).document(); }

std::string to_json_text(const Json& v, int indent) {
  std::string out;
  write_json(out, v, indent);
  return out;
}

std::string json_quote(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          out += b;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

// ============================================================================
// Parsers of the tools' outputs
// ============================================================================

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double SolveFigures::median_sweep_seconds() const { return median(sweep_seconds); }

namespace {
double num_or(const Json& o, std::string_view key, double fallback) {
  const Json* j = o.find(key);
  return j && j->is_number() ? j->as_number() : fallback;
}
}  // namespace

SolveFigures parse_solve_json(std::string_view text) {
  const Json j = parse_json(text);
  if (!j.is_object()) throw std::runtime_error("tern solve --json: not a JSON object");
  SolveFigures f;
  f.spec = j.at("spec").as_string();
  f.nodes = static_cast<uint64_t>(j.at("nodes").as_number());
  f.dynamic_nodes = static_cast<uint64_t>(num_or(j, "dynamic_nodes", 0));
  f.threads = static_cast<int>(j.at("threads").as_number());
  f.transitions = static_cast<uint64_t>(num_or(j, "transitions", 0));
  f.transitions_seconds = j.at("transitions_seconds").as_number();
  f.sweeps = static_cast<uint32_t>(j.at("sweeps").as_number());
  f.converged = j.at("converged").as_bool();
  f.sweeps_seconds = num_or(j, "sweeps_seconds", 0);
  f.updates_per_second = num_or(j, "updates_per_second", 0);
  f.total_seconds = j.at("total_seconds").as_number();
  f.last_max_delta = num_or(j, "last_max_delta", 0);
  f.peak_rss_bytes = static_cast<uint64_t>(num_or(j, "peak_rss_bytes", 0));
  for (const Json& s : j.at("sweep_seconds").items()) f.sweep_seconds.push_back(s.as_number());
  return f;
}

namespace {
std::vector<std::string> lines_of(std::string_view text) {
  std::vector<std::string> out;
  size_t p = 0;
  while (p <= text.size()) {
    const size_t nl = text.find('\n', p);
    const size_t end = nl == std::string_view::npos ? text.size() : nl;
    out.emplace_back(text.substr(p, end - p));
    if (nl == std::string_view::npos) break;
    p = nl + 1;
  }
  return out;
}
std::vector<std::string> fields_of(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> f;
  for (std::string w; in >> w;) f.push_back(w);
  return f;
}
bool starts_with(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }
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
  for (const Json& b : j.at("benchmarks").items()) {
    const Json* rn = b.find("run_name");
    const std::string name = strip_benchmark_settings(rn ? rn->as_string() : b.at("name").as_string());
    const Json* unit = b.find("time_unit");
    const double ns = to_ns(b.at(field).as_number(), unit ? unit->as_string() : "ns");
    const Json* type = b.find("run_type");
    if (type && type->as_string() == "aggregate") {
      const Json* agg = b.find("aggregate_name");
      if (agg && agg->as_string() == "median") medians[name] = ns;
    } else {
      runs[name].push_back(ns);
    }
  }
  for (const auto& r : runs)
    if (!medians.count(r.first)) medians[r.first] = median(r.second);
  return medians;
}

// ============================================================================
// Formatting
// ============================================================================

std::string with_commas(uint64_t n) {
  std::string s = std::to_string(n);
  for (int i = static_cast<int>(s.size()) - 3; i > 0; i -= 3) s.insert(static_cast<size_t>(i), ",");
  return s;
}

std::string seconds_text(double s) {
  char b[32];
  if (s >= 600) std::snprintf(b, sizeof b, "%.1f min", s / 60);
  else if (s >= 100) std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s >= 10) std::snprintf(b, sizeof b, "%.1f s", s);
  else if (s >= 1) std::snprintf(b, sizeof b, "%.2f s", s);
  else if (s >= 1e-3) std::snprintf(b, sizeof b, "%.3g ms", s * 1e3);
  else std::snprintf(b, sizeof b, "%.3g µs", s * 1e6);
  return b;
}

std::string bytes_text(uint64_t n) {
  char b[32];
  const double d = static_cast<double>(n);
  if (d >= 1e9) std::snprintf(b, sizeof b, "%.2f GB", d / 1e9);
  else if (d >= 1e6) std::snprintf(b, sizeof b, "%.1f MB", d / 1e6);
  else if (d >= 1e3) std::snprintf(b, sizeof b, "%.1f kB", d / 1e3);
  else std::snprintf(b, sizeof b, "%llu B", static_cast<unsigned long long>(n));
  return b;
}

std::string rate_text(double r) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", r);
  return b;
}

namespace {

std::string fixed(double v, int digits) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}
template <class T, class F>
std::string opt_text(const std::optional<T>& v, F f) {
  return v ? f(*v) : std::string("–");
}
Json opt_json(const std::optional<double>& v) { return v ? Json::number(*v) : Json(); }
Json opt_json(const std::optional<uint64_t>& v) { return v ? Json::number(static_cast<double>(*v)) : Json(); }
Json num(double v) { return Json::number(v); }
Json num(uint64_t v) { return Json::number(static_cast<double>(v)); }
std::string cell(const std::string& s) {  // a Markdown table cell: no pipes, no newlines
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : (c == '\n' ? std::string(" ") : std::string(1, c));
  return out;
}

}  // namespace

std::optional<uint64_t> PolicyRow::total_bytes() const {
  if (!decoder_bytes) return std::nullopt;
  return data_bytes + *decoder_bytes;
}

// ============================================================================
// The report as JSON and Markdown
// ============================================================================

std::string to_json(const Report& r) {
  Json j = Json::object();
  j.set("tern_bench", num(uint64_t{1}));
  j.set("command", Json::string(r.command));
  j.set("version", Json::string(r.version));
  j.set("commit", Json::string(r.commit));
  j.set("date", Json::string(r.date));
  Json m = Json::object();
  m.set("cpu", Json::string(r.machine.cpu));
  m.set("cores", num(uint64_t{r.machine.cores}));
  m.set("memory_bytes", num(r.machine.memory_bytes));
  m.set("load", Json::string(r.machine.load));
  j.set("machine", m);
  j.set("compiler", Json::string(r.compiler));
  j.set("flags", Json::string(r.flags));
  j.set("size_compiler", Json::string(r.size_compiler));
  j.set("quick", Json::boolean(r.quick));
  j.set("trials", num(uint64_t{r.trials}));

  Json solver = Json::array();
  for (const SolveFigures& s : r.solves) {
    Json o = Json::object();
    o.set("preset", Json::string(s.preset));
    o.set("spec", Json::string(s.spec));
    o.set("nodes", num(s.nodes));
    o.set("dynamic_nodes", num(s.dynamic_nodes));
    o.set("threads", num(static_cast<double>(s.threads)));
    o.set("transitions", num(s.transitions));
    o.set("transitions_seconds", num(s.transitions_seconds));
    o.set("sweeps", num(uint64_t{s.sweeps}));
    o.set("converged", Json::boolean(s.converged));
    o.set("seconds_per_sweep_median", num(s.median_sweep_seconds()));
    o.set("sweeps_seconds", num(s.sweeps_seconds));
    o.set("total_seconds", num(s.total_seconds));
    o.set("updates_per_second", num(s.updates_per_second));
    o.set("peak_rss_bytes", num(s.peak_rss_bytes));
    o.set("wall_seconds", num(s.wall_seconds));
    Json sw = Json::array();
    for (double t : s.sweep_seconds) sw.push(num(t));
    o.set("sweep_seconds", sw);
    solver.push(o);
  }
  j.set("solver", solver);
  const ReferenceFigures ref;
  Json rf = Json::object();
  rf.set("what", Json::string(ref.what));
  rf.set("nodes", num(ref.nodes));
  rf.set("sweeps", num(uint64_t{ref.sweeps}));
  rf.set("seconds_per_sweep", num(ref.seconds_per_sweep));
  rf.set("total_seconds", num(ref.total_seconds));
  j.set("reference", rf);

  Json rows = Json::array();
  for (const PolicyRow& p : r.rows) {
    Json o = Json::object();
    o.set("plant", Json::string(p.plant));
    o.set("format", Json::string(p.format));
    o.set("nodes", num(p.nodes));
    o.set("exact", Json::boolean(p.exact));
    o.set("data_bytes", num(p.data_bytes));
    o.set("decoder_bytes", opt_json(p.decoder_bytes));
    o.set("total_bytes", opt_json(p.total_bytes()));
    o.set("decoder_bytes_vote", opt_json(p.vote_code_bytes));
    o.set("ns_per_lookup", opt_json(p.ns_per_lookup));
    o.set("ns_per_lookup_vote", opt_json(p.ns_per_lookup_vote));
    o.set("instructions_per_lookup", opt_json(p.instructions_per_lookup));
    o.set("instructions_per_lookup_vote", opt_json(p.instructions_per_lookup_vote));
    o.set("success_rate", opt_json(p.success_rate));
    o.set("successes", num(uint64_t{p.successes}));
    o.set("trials", num(uint64_t{p.trials}));
    o.set("layout", Json::string(p.layout));
    rows.push(o);
  }
  j.set("policies", rows);

  Json objects = Json::array();
  for (const ObjectSizes& ob : r.objects) {
    Json o = Json::object();
    o.set("plant", Json::string(ob.plant));
    o.set("format", Json::string(ob.format));
    o.set("form", Json::string(ob.form));
    Json secs = Json::object();
    for (const Section& s : ob.sections) secs.set(s.name, num(s.size));
    o.set("sections", secs);
    o.set("loaded_bytes", num(loaded_bytes(ob.sections)));
    objects.push(o);
  }
  j.set("objects", objects);

  Json runtime = Json::array();
  for (const RuntimeCode& rc : r.runtime) {
    Json o = Json::object();
    o.set("encoding", Json::string(rc.encoding));
    o.set("code_bytes", num(rc.code_bytes));
    Json syms = Json::array();
    for (const Symbol& s : rc.symbols) {
      Json so = Json::object();
      so.set("name", Json::string(s.name));
      so.set("size", num(s.size));
      so.set("type", Json::string(std::string(1, s.type)));
      syms.push(so);
    }
    o.set("symbols", syms);
    runtime.push(o);
  }
  j.set("runtime", runtime);
  j.set("embedded_source", r.embedded_source.empty() ? Json() : Json::string(r.embedded_source));
  j.set("embedded", r.embedded);
  Json notes = Json::array();
  for (const std::string& n : r.notes) notes.push(Json::string(n));
  j.set("notes", notes);
  return to_json_text(j) + "\n";
}

namespace {
std::string embedded_table(const Json& e) {
  const Json* rows = e.is_array() ? &e : e.find("rows");
  if (!rows || !rows->is_array() || rows->items().empty()) return "";
  std::vector<std::string> keys;
  for (const Json& row : rows->items()) {
    if (!row.is_object()) return "";
    for (const auto& m : row.members())
      if (scalar(m.second) && std::find(keys.begin(), keys.end(), m.first) == keys.end()) keys.push_back(m.first);
  }
  std::string md;
  for (const char* k : {"title", "command", "note"}) {
    const Json* v = e.find(k);
    if (!v || !v->is_string()) continue;
    const std::string key = k;
    md += (key == "title" ? "**" + v->as_string() + "**" : key == "command" ? "`" + v->as_string() + "`" : v->as_string()) +
          "\n\n";
  }
  md += "|";
  for (const std::string& k : keys) md += " " + cell(k) + " |";
  md += "\n|";
  for (size_t i = 0; i < keys.size(); ++i) md += "---|";
  md += "\n";
  for (const Json& row : rows->items()) {
    md += "|";
    for (const std::string& k : keys) {
      const Json* v = row.find(k);
      std::string t;
      if (!v || v->is_null()) t = "";
      else if (v->is_string()) t = v->as_string();
      else if (v->is_number()) {
        const double d = v->as_number();
        t = d == std::floor(d) && std::fabs(d) < 1e15 ? with_commas(static_cast<uint64_t>(std::fabs(d))) : rate_text(d);
        if (d < 0) t = "-" + t;
      } else t = to_json_text(*v);
      md += " " + cell(t) + " |";
    }
    md += "\n";
  }
  return md;
}
}  // namespace

std::string embedded_markdown(const Json& e) {
  const Json* tables = e.find("tables");
  if (!tables || !tables->is_array()) return embedded_table(e);
  std::string md;
  for (const Json& t : tables->items()) {
    const std::string one = embedded_table(t);
    if (!one.empty()) md += (md.empty() ? "" : "\n") + one;
  }
  return md;
}

Json parse_result_lines(std::string_view text) {
  Json tables = Json::array();
  std::vector<std::string> kinds;
  std::vector<Json> rows;
  for (const std::string& l : lines_of(text)) {
    std::vector<std::string> f = fields_of(l);
    if (!f.empty() && f[0] == "@result") f.erase(f.begin());
    // A record: a kind (a word), then key=value fields only (other lines are prose).
    if (f.size() < 2 || f[0].find('=') != std::string::npos || !std::isalpha(static_cast<unsigned char>(f[0][0])))
      continue;
    if (!std::all_of(f.begin() + 1, f.end(), [](const std::string& w) { return w.find('=') != std::string::npos && w[0] != '='; }))
      continue;
    Json row = Json::object();
    for (size_t i = 1; i < f.size(); ++i) {
      const size_t eq = f[i].find('=');
      const std::string key = f[i].substr(0, eq), value = f[i].substr(eq + 1);
      char* end = nullptr;
      const double d = std::strtod(value.c_str(), &end);
      const bool numeric = !value.empty() && end == value.c_str() + value.size() && std::isfinite(d);
      row.set(key, numeric ? Json::number(d) : Json::string(value));
    }
    const auto k = std::find(kinds.begin(), kinds.end(), f[0]);
    if (k == kinds.end()) {
      kinds.push_back(f[0]);
      rows.push_back(Json::array());
      rows.back().push(row);
    } else {
      rows[static_cast<size_t>(k - kinds.begin())].push(row);
    }
  }
  for (size_t i = 0; i < kinds.size(); ++i) {
    Json t = Json::object();
    t.set("title", Json::string(kinds[i]));
    t.set("rows", rows[i]);
    tables.push(t);
  }
  Json out = Json::object();
  out.set("tables", tables);
  return out;
}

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
  md += "| preset | nodes | swept | threads | transitions | sweeps to ε | per sweep (median) | total | state-action "
        "updates/s | peak memory |\n";
  md += "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const SolveFigures& s : r.solves) {
    const std::string name = s.preset == s.spec || s.spec.empty() ? s.preset : s.preset + " (" + s.spec + ")";
    md += "| " + cell(name) + " | " + with_commas(s.nodes) + " | " + with_commas(s.dynamic_nodes) + " | " +
          std::to_string(s.threads) + " | " + seconds_text(s.transitions_seconds) + " | " + std::to_string(s.sweeps) +
          (s.converged ? "" : " (not converged)") + " | " + seconds_text(s.median_sweep_seconds()) + " | " +
          seconds_text(s.total_seconds) + " | " + rate_text(s.updates_per_second) + " | " +
          (s.peak_rss_bytes ? bytes_text(s.peak_rss_bytes) : std::string("–")) + " |\n";
  }
  const ReferenceFigures ref;
  md += std::string("| ") + ref.what + " | " + with_commas(ref.nodes) + " | | 1 | | " + std::to_string(ref.sweeps) +
        " | " + seconds_text(ref.seconds_per_sweep) + " | ~" + seconds_text(ref.total_seconds) + " | | |\n\n";

  // Policies
  md += "### Policies: size, lookup, closed loop\n\n";
  md += "| plant | format | data bytes | decoder bytes | total bytes | ns/lookup | ns/lookup (vote) | instr/lookup | "
        "instr/lookup (vote) | decoder bytes (vote) | success |\n";
  md += "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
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
    md += "| " + cell(p.plant) + " | " + cell(p.format) + (p.exact ? "" : "*") + " | " + with_commas(p.data_bytes) +
          " | " + opt_text(p.decoder_bytes, bytes) + " | " + opt_text(p.total_bytes(), bytes) + " | " +
          opt_text(p.ns_per_lookup, ns) + " | " + opt_text(p.ns_per_lookup_vote, ns) + " | " +
          opt_text(p.instructions_per_lookup, ins) + " | " + opt_text(p.instructions_per_lookup_vote, ins) + " | " +
          opt_text(p.vote_code_bytes, bytes) + " | " + success + " |\n";
  }
  md += "\n";
  if (any_inexact)
    md += "\\* the table stores, at some nodes, another admissible action (Q within admissible_delta of the best) "
          "than the artifact's, chosen to compress.\n";
  md += "Data: the encoded table. Decoder: everything `tern::lookup(kView, state)` links in (index math, decoder, "
        "constants), compiled " +
        (r.size_compiler.empty() ? std::string("-Os") : r.size_compiler) +
        " from the header `tern compile` writes, with the table outside the object; nearest, vote in its own column. "
        "Total = data + decoder. ns/lookup: Google Benchmark, CPU time, median of repetitions, one dependent lookup "
        "at a time on random states, view at run time. instr/lookup: callgrind, exact. Success: `tern sim`'s protocol at the "
        "policy's rate, nearest lookup.\n";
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
      md += "| " + cell(o.plant) + " | " + cell(o.format) + " | " + o.form + " | " + with_commas(text) + " | " +
            with_commas(rodata) + " | " + with_commas(data) + " | " + with_commas(bss) + " | " + with_commas(other) +
            " | " + with_commas(loaded_bytes(o.sections)) + " |\n";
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
      md += "| " + rc.encoding + " | " + with_commas(rc.code_bytes) + " | " + cell(syms) + " |\n";
    }
    md += "\n";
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

// ============================================================================
// Running it
// ============================================================================

namespace {

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_file(const std::string& path, const std::string& data) { gen::write_file_atomic(path, data.data(), data.size()); }

bool executable(const std::string& path) { return !path.empty() && access(path.c_str(), X_OK) == 0; }

// A path, or a name looked up on PATH; "" when not found.
std::string find_program(const std::string& name) {
  if (name.empty()) return "";
  if (name.find('/') != std::string::npos) return executable(name) ? name : "";
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= p.size()) {
    const size_t colon = p.find(':', start);
    const std::string dir = p.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
    const std::string full = (dir.empty() ? "." : dir) + "/" + name;
    if (executable(full)) return full;
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return "";
}

struct Process {
  int exit_code = -1;  // -1: did not exit normally (signal) or could not start
  double wall_seconds = 0;
  uint64_t max_rss_bytes = 0;
  std::string out, err;
  bool ok() const { return exit_code == 0; }
};

std::string tail(const std::string& s, size_t n = 600) { return s.size() <= n ? s : "..." + s.substr(s.size() - n); }

std::string joined(const std::vector<std::string>& argv) {
  std::string s;
  for (const std::string& a : argv) s += (s.empty() ? "" : " ") + a;
  return s;
}

// Runs argv (argv[0] a path or a name on PATH), its output captured through files in
// `dir`, and waits for it; its own rusage (wait4) gives its peak memory.
Process run_process(const std::vector<std::string>& argv, const std::string& dir) {
  static int serial = 0;
  const std::string base = dir + "/.proc" + std::to_string(getpid()) + "_" + std::to_string(serial++);
  const std::string out_path = base + ".out", err_path = base + ".err";
  std::vector<char*> cargv;
  for (const std::string& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  const int out_fd = open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  const int err_fd = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (out_fd < 0 || err_fd < 0) throw std::runtime_error("cannot create " + base + ".*: " + std::strerror(errno));
  std::fflush(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    const int in_fd = open("/dev/null", O_RDONLY);
    if (in_fd >= 0) dup2(in_fd, 0);
    dup2(out_fd, 1);
    dup2(err_fd, 2);
    execvp(cargv[0], cargv.data());
    const char msg[] = "exec failed\n";
    (void)!write(2, msg, sizeof msg - 1);
    _exit(127);
  }
  close(out_fd);
  close(err_fd);
  int status = 0;
  struct rusage ru {};
  while (wait4(pid, &status, 0, &ru) < 0) {
    if (errno != EINTR) throw std::runtime_error(std::string("wait4: ") + std::strerror(errno));
  }
  Process p;
  p.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  p.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  p.max_rss_bytes = static_cast<uint64_t>(ru.ru_maxrss) * 1024u;  // Linux: kilobytes
  p.out = read_file(out_path);
  p.err = read_file(err_path);
  std::remove(out_path.c_str());
  std::remove(err_path.c_str());
  return p;
}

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

std::string encoding_name(Encoding e) {
  switch (e) {
    case Encoding::packed2: return "packed2";
    case Encoding::base3: return "base3";
    case Encoding::blocks: return "blocks";
  }
  return "encoding " + std::to_string(static_cast<unsigned>(e));
}

MachineInfo machine_info() {
  MachineInfo m;
  std::ifstream cpu("/proc/cpuinfo");
  for (std::string l; std::getline(cpu, l);)
    if (starts_with(l, "model name")) {
      const size_t c = l.find(':');
      if (c != std::string::npos) m.cpu = l.substr(l.find_first_not_of(' ', c + 1));
      break;
    }
  if (m.cpu.empty()) m.cpu = "unknown CPU";
  const long n = sysconf(_SC_NPROCESSORS_ONLN), pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  m.cores = n > 0 ? static_cast<unsigned>(n) : 0;
  m.memory_bytes = pages > 0 && page > 0 ? static_cast<uint64_t>(pages) * static_cast<uint64_t>(page) : 0;
  std::ifstream load("/proc/loadavg");
  std::string a, b, c;
  if (load >> a >> b >> c) m.load = a + " " + b + " " + c;
  return m;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%d %H:%M UTC", &tm);
  return b;
}

std::string compiler_text() {
#if defined(__clang__)
  return std::string("clang++ ") + __clang_version__;
#elif defined(__GNUC__)
  return std::string("g++ ") + __VERSION__;
#else
  return "unknown compiler";
#endif
}

// The flags of the size objects: what a firmware build uses, minus the target.
const std::vector<std::string> kSizeFlags = {"-std=c++17", "-Os", "-ffreestanding", "-fno-exceptions", "-fno-rtti",
                                             "-fno-threadsafe-statics", "-fno-use-cxa-atexit",
                                             "-fno-asynchronous-unwind-tables", "-ffunction-sections",
                                             "-fdata-sections"};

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

struct Tools {
  std::string cxx, size, nm, valgrind;
};

// Compiles `source` (written to dir/stem.cpp) -Os into dir/stem.o and reads its
// sections (and symbols when asked). std::nullopt (and a note) on failure.
std::optional<std::vector<Section>> compile_object(const Tools& t, const Options& o, const std::string& dir,
                                                   const std::string& stem, const std::string& source,
                                                   std::vector<std::string> extra, std::vector<Symbol>* symbols,
                                                   std::vector<std::string>& notes) {
  const std::string cpp = dir + "/" + stem + ".cpp", obj = dir + "/" + stem + ".o";
  write_file(cpp, source);
  std::vector<std::string> argv = {t.cxx};
  argv.insert(argv.end(), kSizeFlags.begin(), kSizeFlags.end());
  argv.insert(argv.end(), extra.begin(), extra.end());
  argv.insert(argv.end(), {"-I", o.runtime_include, "-I", dir, "-c", cpp, "-o", obj});
  const Process c = run_process(argv, dir);
  if (!c.ok()) {
    notes.push_back("size object " + stem + " did not compile: " + tail(c.err, 300));
    return std::nullopt;
  }
  const Process s = run_process({t.size, "-A", obj}, dir);
  if (!s.ok()) {
    notes.push_back("size -A " + stem + ".o failed: " + tail(s.err, 200));
    return std::nullopt;
  }
  if (symbols && !t.nm.empty()) {
    const Process n = run_process({t.nm, "--size-sort", "-S", "-C", "--defined-only", obj}, dir);
    if (n.ok()) *symbols = parse_nm_sizes(n.out);
  }
  return parse_size_sections(s.out);
}

std::string lookup_tu(const std::string& header, const std::string& ns, const char* mode) {
  return "// tern bench: one lookup through the generated header " + header +
         "\n#include \"" + header + "\"\n"
         "extern \"C\" float tern_bench_lookup(const float* state) {\n"
         "  return tern::lookup(" + ns + "::kView, state, tern::LookupMode::" + mode + ").torque;\n}\n";
}

std::string runtime_tu(Encoding e) {
  const std::string enc = std::to_string(static_cast<unsigned>(e));
  return "// tern bench: the runtime alone, grid and table at run time, encoding " + encoding_name(e) +
         "\n#include \"tern/policy.hpp\"\n"
         "extern \"C\" float tern_bench_runtime_nearest(const tern::GridSpec* g, const uint8_t* table, uint32_t bytes,\n"
         "                                              float torque, const float* state) {\n"
         "  const tern::PolicyView v{g, torque, static_cast<tern::Encoding>(" + enc + "), table, bytes};\n"
         "  return tern::lookup(v, state, tern::LookupMode::nearest).torque;\n}\n"
         "extern \"C\" float tern_bench_runtime_vote(const tern::GridSpec* g, const uint8_t* table, uint32_t bytes,\n"
         "                                           float torque, const float* state) {\n"
         "  const tern::PolicyView v{g, torque, static_cast<tern::Encoding>(" + enc + "), table, bytes};\n"
         "  return tern::lookup(v, state, tern::LookupMode::vote).torque;\n}\n";
}

std::string git_commit(const std::string& dir, const std::string& work) {
  const std::string git = find_program("git");
  if (git.empty() || dir.empty()) return "";
  try {
    const Process h = run_process({git, "-C", dir, "rev-parse", "--short=12", "HEAD"}, work);
    if (!h.ok()) return "";
    std::string c = h.out.substr(0, h.out.find('\n'));
    const Process s = run_process({git, "-C", dir, "status", "--porcelain", "--untracked-files=no"}, work);
    if (s.ok() && !s.out.empty()) c += "+changes";
    return c;
  } catch (const std::exception&) {
    return "";
  }
}

struct TableJob {
  size_t row;
  std::string path, name;  // name: "<plant>/<format>", as in the table file
};

}  // namespace

Json read_embedded(const std::string& path, std::string* source) {
  if (source) source->clear();
  struct stat st {};
  if (path.empty() || stat(path.c_str(), &st) != 0) return Json();
  std::string file = path;
  if (S_ISDIR(st.st_mode)) {
    file.clear();
    for (const char* name : {"bench.json", "results.txt"}) {
      const std::string p = path + "/" + name;
      if (access(p.c_str(), R_OK) == 0) {
        file = p;
        break;
      }
    }
    if (file.empty()) return Json();
  }
  const std::string text = read_file(file);
  if (source) *source = file;
  const bool json = file.size() >= 5 && file.compare(file.size() - 5, 5, ".json") == 0;
  return json ? parse_json(text) : parse_result_lines(text);
}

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
  if (o.presets.empty()) o.presets = gen::preset_names();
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

  Tools tools{find_program(o.cxx), find_program(o.size), find_program(o.nm), find_program(o.valgrind)};
  const bool sizes = !tools.cxx.empty() && !tools.size.empty() && !o.runtime_include.empty();
  if (sizes) r.size_compiler = std::filesystem::path(tools.cxx).filename().string() + " -Os (host)";
  else r.notes.push_back("sizes skipped: no compiler, `size` or runtime include folder found");
  if (o.quick)
    r.notes.push_back("quick mode: presets coarsened to at most " + with_commas(o.quick_max_nodes) + " nodes, " +
                      std::to_string(o.trials) + " trials, lookup benchmarks " + fixed(o.min_time, 2) + " s x " +
                      std::to_string(o.repetitions));

  std::vector<TableJob> tables;
  bool objects_done = false;
  for (const std::string& preset : o.presets) {
    gen::ProblemSpec spec = gen::preset(preset);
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
    const Process p = run_process(argv, dir);
    if (!p.ok() && !(p.exit_code == 1 && access(json.c_str(), R_OK) == 0))  // 1: written, not converged
      throw std::runtime_error("`" + joined(argv) + "` failed (exit " + std::to_string(p.exit_code) +
                               "): " + tail(p.err));
    SolveFigures f = parse_solve_json(read_file(json));
    f.preset = preset;
    f.peak_rss_bytes = p.max_rss_bytes;
    f.wall_seconds = p.wall_seconds;
    r.solves.push_back(f);
    say("  " + seconds_text(f.total_seconds) + ", " + std::to_string(f.sweeps) + " sweeps, peak " +
        bytes_text(f.peak_rss_bytes));

    // 2. Per format: table, sizes, closed loop.
    const gen::Artifact a = gen::read_artifact(artifact);
    const GridSpec grid = gen::grid_of(a.spec);
    const fw::Simulator sim(a.spec);
    fw::SimSettings settings = fw::default_settings(a.spec);
    settings.trials = o.trials;
    for (const gen::TableFormat format : formats) {
      const std::string fname = gen::table_format_name(format);
      const std::string name = "bench_" + ident(preset + "_" + fname);
      gen::CompileOptions copt;
      copt.name = name;
      copt.format = format;
      copt.table_form = gen::TableForm::incbin;  // the table outside the object: the decoder alone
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
        std::vector<std::string> none;
        std::vector<Symbol> syms;
        auto near = compile_object(tools, o, dir, c.name + "_nearest", lookup_tu(header, ns, "nearest"), none, &syms,
                                   r.notes);
        if (near && c.encoding == Encoding::packed2 && r.rows.empty()) {  // once: what a packed2 lookup drags in
          std::string other;
          uint64_t other_bytes = 0;
          for (const Symbol& y : syms)
            if (y.name.find("blocks_") != std::string::npos || y.name.find("base3") != std::string::npos ||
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
        auto vote = compile_object(tools, o, dir, c.name + "_vote", lookup_tu(header, ns, "vote"), none, nullptr, r.notes);
        if (near) row.decoder_bytes = loaded_bytes(*near);
        if (vote) row.vote_code_bytes = loaded_bytes(*vote);
      }

      say("  " + row.format + ": closed loop, " + std::to_string(o.trials) + " trials");
      const PolicyView view{&grid, static_cast<float>(a.spec.torque), c.encoding, c.table.data(),
                            static_cast<uint32_t>(c.table.size())};
      if (check_view(view) == Status::ok) {
        const fw::RunResult res = sim.run(view, settings);
        row.successes = res.summary.successes;
        row.trials = res.summary.trials;
        row.success_rate = res.summary.success_rate();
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
          auto secs = compile_object(tools, o, dir, c.name, lookup_tu(header, "tern_policy_" + c.name, "nearest"), {},
                                     nullptr, r.notes);
          if (secs) r.objects.push_back({preset, gen::table_format_name(c.format), gen::table_form_name(c.form), *secs});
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
      say("runtime code, " + encoding_name(e));
      RuntimeCode rc;
      rc.encoding = encoding_name(e);
      auto secs = compile_object(tools, o, dir, "runtime_" + rc.encoding, runtime_tu(e), {}, &rc.symbols, r.notes);
      if (!secs) continue;
      rc.code_bytes = code_bytes(*secs);
      r.runtime.push_back(rc);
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
        if (const Json* ctx = j.find("context")) {
          const Json* mhz = ctx->find("mhz_per_cpu");
          const Json* scaling = ctx->find("cpu_scaling_enabled");
          std::string note = "lookup_bench: Google Benchmark";
          if (mhz && mhz->is_number()) note += ", " + std::to_string(static_cast<int>(mhz->as_number())) + " MHz";
          if (scaling && scaling->type() == Json::Type::boolean && scaling->as_bool()) note += ", CPU scaling on";
          r.notes.push_back(note + "; " + std::to_string(o.repetitions) + " repetitions of at least " +
                            fixed(o.min_time, 2) + " s, median of the CPU time per lookup (not wall time, which "
                            "counts the time a shared machine runs other work)");
        }
      } catch (const std::exception&) {
      }
    }
  }

  // 6. Instructions per lookup: callgrind, N and 2N lookups, the difference over N.
  if (tools.valgrind.empty()) {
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
          const Process p = run_process({tools.valgrind, "--tool=callgrind", "--callgrind-out-file=/dev/null",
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
      if (r.embedded_source.empty())
        r.notes.push_back("no embedded numbers: neither " + o.embedded + "/bench.json nor " + o.embedded +
                          "/results.txt (nor the file " + o.embedded + ") exists");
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
