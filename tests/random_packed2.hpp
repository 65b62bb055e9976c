// A constexpr packed2 table of pseudo-random codes; every 97th node holds the
// reserved code 11 so that Status::reserved_code is exercised too. Shared by the
// tests of the compiled and the fixed-point lookups.
#pragma once

#include <cstdint>

#include "tern/tern.hpp"

namespace tern::test {

template <uint32_t Nodes>
struct RandomPacked2 {
  uint8_t bytes[(Nodes + 3u) / 4u];
};

template <uint32_t Nodes>
constexpr RandomPacked2<Nodes> random_packed2(uint32_t seed) {
  RandomPacked2<Nodes> t{};
  uint32_t x = seed;
  for (uint32_t i = 0; i < Nodes; ++i) {
    x = x * 1664525u + 1013904223u;
    uint32_t code = (x >> 16) % 3u;
    if (i % 97u == 96u) code = kCodeReserved;
    t.bytes[packed2_byte(i)] = static_cast<uint8_t>(t.bytes[packed2_byte(i)] | (code << packed2_shift(i)));
  }
  return t;
}

}  // namespace tern::test
