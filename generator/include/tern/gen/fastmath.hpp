// The generator's elementary functions for plant models: the branch-free float sine and
// cosine of tern/plants/fastmath.hpp (which GCC vectorises inside `omp simd` loops), and
// for double the <cmath> ones (the simulator).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "tern/plants/fastmath.hpp"

namespace tern::gen {

using plants::sincos_fast;  // tern/plants/fastmath.hpp: freestanding, shared with firmware

inline float sin_t(float x) { float s, c; sincos_fast(x, s, c); return s; }
inline float cos_t(float x) { float s, c; sincos_fast(x, s, c); return c; }
inline double sin_t(double x) { return std::sin(x); }
inline double cos_t(double x) { return std::cos(x); }
inline void sincos_t(float x, float& s, float& c) { sincos_fast(x, s, c); }
inline void sincos_t(double x, double& s, double& c) { s = std::sin(x); c = std::cos(x); }

}  // namespace tern::gen
