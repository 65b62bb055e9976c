// How `tern bench` writes numbers and text for people: the bench report's Markdown
// and the verb's progress lines.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace tern::bench {

std::string with_commas(uint64_t n);        // 30233088 -> "30,233,088"
std::string seconds_text(double s);         // "50.0 min", "45.0 s", "1.23 s", "4.56 ms", "78.9 µs"
std::string bytes_text(uint64_t b);         // "1.60 GB", "12.3 MB", "5.1 kB", "324 B"
std::string rate_text(double per_second);   // "1.23e+09"
std::string fixed(double v, int digits);    // printf's %.*f
std::string markdown_cell(const std::string& s);  // pipes escaped, newlines as spaces
double median(std::vector<double> v);       // 0 for an empty vector

}  // namespace tern::bench
