// FNV-1a checksums, freestanding and constexpr: the generator's artifact and checkpoint
// sections (64-bit) and a firmware's check that the table it carries is the one the
// host simulates (32-bit). Not a cryptographic hash: it catches corruption, not tampering.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace tern {

inline constexpr uint64_t fnv1a64(const uint8_t* p, size_t n) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

inline constexpr uint32_t fnv1a32(const uint8_t* p, size_t n) {
  uint32_t h = 2166136261u;
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 16777619u;
  return h;
}

}  // namespace tern
