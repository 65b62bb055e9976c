#include "bench/embedded.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "bench/format.hpp"
#include "bench/lines.hpp"
#include "bench/process.hpp"

namespace tern::bench {
namespace {

// A cell's text: numbers with thousands separators when whole, else 3 digits.
std::string value_text(const Json* v) {
  if (!v || v->is_null()) return "";
  if (v->is_string()) return v->get<std::string>();
  if (v->is_number()) {
    const double d = v->get<double>();
    std::string t = d == std::floor(d) && std::fabs(d) < 1e15 ? with_commas(static_cast<uint64_t>(std::fabs(d)))
                                                               : rate_text(d);
    return d < 0 ? "-" + t : t;
  }
  return v->dump();
}

std::string embedded_table(const Json& e) {
  const Json* rows = e.is_array() ? &e : member(e, "rows");
  if (!rows || !rows->is_array() || rows->empty()) return "";
  std::vector<std::string> keys;  // every scalar column, in first-seen order
  for (const Json& row : *rows) {
    if (!row.is_object()) return "";
    for (const auto& m : row.items())
      if (!m.value().is_structured() && std::find(keys.begin(), keys.end(), m.key()) == keys.end())
        keys.push_back(m.key());
  }
  std::string md;
  for (const char* k : {"title", "command", "note"}) {
    const Json* v = member(e, k);
    if (!v || !v->is_string()) continue;
    const std::string key = k, text = v->get<std::string>();
    md += (key == "title" ? "**" + text + "**" : key == "command" ? "`" + text + "`" : text) + "\n\n";
  }
  md += "|";
  for (const std::string& k : keys) md += " " + markdown_cell(k) + " |";
  md += "\n|";
  for (size_t i = 0; i < keys.size(); ++i) md += "---|";
  md += "\n";
  for (const Json& row : *rows) {
    md += "|";
    for (const std::string& k : keys) md += " " + markdown_cell(value_text(member(row, k))) + " |";
    md += "\n";
  }
  return md;
}

}  // namespace

std::string embedded_markdown(const Json& e) {
  const Json* tables = member(e, "tables");
  if (!tables || !tables->is_array()) return embedded_table(e);
  std::string md;
  for (const Json& t : *tables) {
    const std::string one = embedded_table(t);
    if (!one.empty()) md += (md.empty() ? "" : "\n") + one;
  }
  return md;
}

Json parse_result_lines(std::string_view text) {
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
      // Whole numbers stay integers in the JSON ("9120", not "9120.0").
      if (!numeric) row[key] = value;
      else if (d == std::floor(d) && std::fabs(d) < 9007199254740992.0) row[key] = static_cast<int64_t>(d);
      else row[key] = d;
    }
    const auto k = std::find(kinds.begin(), kinds.end(), f[0]);
    if (k == kinds.end()) {
      kinds.push_back(f[0]);
      rows.push_back(Json::array({row}));
    } else {
      rows[static_cast<size_t>(k - kinds.begin())].push_back(row);
    }
  }
  Json tables = Json::array();
  for (size_t i = 0; i < kinds.size(); ++i) tables.push_back(Json::object({{"title", kinds[i]}, {"rows", rows[i]}}));
  return Json::object({{"tables", tables}});
}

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

}  // namespace tern::bench
