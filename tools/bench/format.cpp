#include "bench/format.hpp"

#include <algorithm>
#include <cstdio>

namespace tern::bench {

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

std::string fixed(double v, int digits) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

std::string markdown_cell(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : (c == '\n' ? std::string(" ") : std::string(1, c));
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace tern::bench
