// The table file `tern bench` hands to its lookup executables (lookup_bench,
// lookup_count): one encoded policy table with its grid, so that they need neither
// the artifact nor the encoders (and start fast under valgrind).
//
//   tern-bench-table 1
//   name <text>                  e.g. acrobot/packed2
//   encoding <n>                 tern::Encoding value
//   torque <hex float>
//   dims <d>
//   axis <min> <step> <count> <kind>   (d lines; floats as %a hex literals, exact)
//   bytes <n>
//   <n raw bytes>
//
// Header-only, the C++ standard library and the runtime only.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "tern/policy.hpp"

namespace tern::bench {

struct TableFile {
  std::string name;
  GridSpec grid{};
  float torque = 1.0f;
  Encoding encoding = Encoding::packed2;
  std::vector<uint8_t> bytes;
  PolicyView view() const {
    return PolicyView{&grid, torque, encoding, bytes.data(), static_cast<uint32_t>(bytes.size())};
  }
};

inline std::string hex_float(float f) {
  char b[64];
  std::snprintf(b, sizeof b, "%a", static_cast<double>(f));
  return b;
}

inline std::string serialize_table_file(const TableFile& t) {
  std::string s = "tern-bench-table 1\nname " + t.name + "\nencoding " +
                  std::to_string(static_cast<unsigned>(t.encoding)) + "\ntorque " + hex_float(t.torque) +
                  "\ndims " + std::to_string(t.grid.dims) + "\n";
  for (uint32_t d = 0; d < t.grid.dims; ++d) {
    const Axis& a = t.grid.axis[d];
    s += "axis " + hex_float(a.min) + " " + hex_float(a.step) + " " + std::to_string(a.count) + " " +
         std::to_string(static_cast<unsigned>(a.kind)) + "\n";
  }
  s += "bytes " + std::to_string(t.bytes.size()) + "\n";
  s.append(reinterpret_cast<const char*>(t.bytes.data()), t.bytes.size());
  return s;
}

// Throws std::runtime_error naming `origin` and what is wrong.
inline TableFile parse_table_file(const std::string& data, const std::string& origin) {
  TableFile t;
  size_t pos = 0;
  auto line = [&]() {
    const size_t nl = data.find('\n', pos);
    if (nl == std::string::npos) throw std::runtime_error(origin + ": truncated table file header");
    std::string l = data.substr(pos, nl - pos);
    pos = nl + 1;
    return l;
  };
  auto field = [&](const char* key) {
    const std::string l = line();
    const std::string k = std::string(key) + " ";
    if (l.compare(0, k.size(), k) != 0) throw std::runtime_error(origin + ": expected '" + key + " ...', got '" + l + "'");
    return l.substr(k.size());
  };
  if (line() != "tern-bench-table 1") throw std::runtime_error(origin + ": not a tern bench table file (version 1)");
  t.name = field("name");
  t.encoding = static_cast<Encoding>(std::strtoul(field("encoding").c_str(), nullptr, 10));
  t.torque = std::strtof(field("torque").c_str(), nullptr);
  t.grid.dims = static_cast<uint32_t>(std::strtoul(field("dims").c_str(), nullptr, 10));
  if (t.grid.dims < 1 || t.grid.dims > static_cast<uint32_t>(kMaxAxes))
    throw std::runtime_error(origin + ": dims must be 1.." + std::to_string(kMaxAxes));
  for (uint32_t d = 0; d < t.grid.dims; ++d) {
    std::istringstream in(field("axis"));
    std::string min, step;
    unsigned long count = 0, kind = 0;
    if (!(in >> min >> step >> count >> kind)) throw std::runtime_error(origin + ": bad axis line");
    t.grid.axis[d] = Axis{std::strtof(min.c_str(), nullptr), std::strtof(step.c_str(), nullptr),
                          static_cast<uint32_t>(count), static_cast<AxisKind>(kind)};
  }
  const unsigned long long n = std::strtoull(field("bytes").c_str(), nullptr, 10);
  if (data.size() - pos != n)
    throw std::runtime_error(origin + ": declares " + std::to_string(n) + " table bytes, holds " +
                             std::to_string(data.size() - pos));
  t.bytes.assign(data.begin() + static_cast<std::ptrdiff_t>(pos), data.end());
  if (check_view(t.view()) != Status::ok) throw std::runtime_error(origin + ": the table fails tern::check_view");
  return t;
}

inline TableFile read_table_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw std::runtime_error("cannot read " + path);
  std::string data(static_cast<size_t>(f.tellg()), '\0');
  f.seekg(0);
  if (!f.read(&data[0], static_cast<std::streamsize>(data.size()))) throw std::runtime_error("cannot read " + path);
  return parse_table_file(data, path);
}

// `count` random states over the grid, seeded (splitmix64): angles (mirror and
// periodic axes) uniform over a full turn [0, 2pi), so both mirror halves are hit;
// velocities uniform over [min, max] of their axis. count * dims floats.
inline std::vector<float> random_states(const GridSpec& g, size_t count, uint64_t seed) {
  uint64_t s = seed;
  auto next = [&s]() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  std::vector<float> x(count * g.dims);
  for (size_t i = 0; i < count; ++i)
    for (uint32_t d = 0; d < g.dims; ++d) {
      const double u = static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0);  // [0, 1)
      const Axis& a = g.axis[d];
      const double lo = a.kind == AxisKind::bounded ? a.min : 0.0;
      const double hi = a.kind == AxisKind::bounded ? a.min + a.step * (a.count - 1.0) : 6.283185307179586;
      x[i * g.dims + d] = static_cast<float>(lo + u * (hi - lo));
    }
  return x;
}

inline constexpr uint64_t kStatesSeed = 20240601;
inline constexpr size_t kStatesPool = 4096;  // a power of two

}  // namespace tern::bench
