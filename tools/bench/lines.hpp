// Splitting a tool's output into lines and whitespace-separated fields.
#pragma once

#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace tern::bench {

// Every line, without its '\n' (a last line without one included).
inline std::vector<std::string> lines_of(std::string_view text) {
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

inline std::vector<std::string> fields_of(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> f;
  for (std::string w; in >> w;) f.push_back(w);
  return f;
}

inline bool starts_with(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }

}  // namespace tern::bench
