// The simulation's seeded random numbers, freestanding: one definition for the host
// simulator (`tern sim`) and the firmware image under QEMU (embedded/).
//
// splitmix64 seeds xoshiro256** from (seed, trial, stream); uniform() is the top 53
// bits scaled to [0, 1). Only integer operations and one exact multiplication, so both
// sides draw bit for bit the same trial starts. The standard library's distributions
// are implementation-defined, hence no <random>.
// normal() (Box-Muller, for sensor noise) needs sqrt, log and cos: it is a template
// over a Math type that provides them, so only callers that add noise need libm.
#pragma once

#include <stdint.h>

namespace tern::fw {

inline constexpr uint64_t splitmix64(uint64_t& s) {
  uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

class Rng {
 public:
  constexpr Rng(uint64_t seed, uint64_t trial, uint64_t stream) {
    uint64_t s = seed;
    const uint64_t a = splitmix64(s);
    s = a ^ (trial * 0xD1B54A32D192ED03ull);
    const uint64_t b = splitmix64(s);
    s = b ^ (stream * 0x8CB92BA72F3D8DD7ull + 0x632BE59BD9B4E019ull);
    for (auto& w : st_) w = splitmix64(s);
  }
  constexpr uint64_t next() {
    const uint64_t r = rotl(st_[1] * 5, 7) * 9;
    const uint64_t t = st_[1] << 17;
    st_[2] ^= st_[0];
    st_[3] ^= st_[1];
    st_[1] ^= st_[2];
    st_[0] ^= st_[3];
    st_[2] ^= t;
    st_[3] = rotl(st_[3], 45);
    return r;
  }
  constexpr double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)

  // Box-Muller, one value per call; Math provides sqrt, log, cos (double).
  template <class Math>
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return Math::sqrt(-2.0 * Math::log(u1)) * Math::cos(2.0 * 3.14159265358979323846 * u2);
  }

 private:
  static constexpr uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t st_[4] = {0, 0, 0, 0};
};

}  // namespace tern::fw
