// tern embedded: instructions per lookup and stack use, measured on the target.
//
// Built per compiled policy (TERN_POLICY_HEADER / TERN_POLICY_NS) with the runtime
// and the firmware controller only: -ffreestanding, no libc, no libm. Run under QEMU
// with -icount shift=0: one instruction is one nanosecond of virtual time, so the
// free-running SysTick (TERN_SYSTICK_HZ) counts instructions (40 per count on the
// AN386). Per state, the measured function runs K times between two SysTick readings,
// and so does an empty function of the same signature; the difference over K is the
// function's instruction count, exact after rounding (the two readings are each off
// by less than one count, so the error is below 2 counts / K = 0.16 instructions).
//
//   instructions per lookup = instructions executed inside the measured function,
//   first instruction to return, storing the tern::Action included (the call itself
//   and its argument set-up are the caller's and cancel against the empty function).
//
// The measured functions, each one real call with the policy compiled in:
//   nearest   tern::lookup(kView, state, LookupMode::nearest)
//   vote      tern::lookup(kView, state, LookupMode::vote)
//   step      tern::fw::Controller::step of Controller::compiled<kView>() (the compiled nearest
//             lookup through a function pointer + the controller's counters)
//   nearest_inlined, vote_inlined   the same lookups flattened into the caller (all
//             inlined, the constexpr view visible to the optimiser)
//   compiled, compiled_vote   tern::lookup<kView>(state, mode), the compiled lookup
//   fixed     tern::fixed::lookup<kView, counts, bits>(int state): the integer lookup, the
//             same states rounded to encoder counts (TERN_FIXED_COUNTS per turn, 4096) and
//             Q-format rates (TERN_FIXED_FRAC_BITS, 16), checked first against the float
//             lookup of their float twins (every state, both sides of every rounding edge)
// over kStates seeded states spread over the grid and a step beyond it on the bounded
// axes (so some are clamped), angles over two turns either side of 0 (wrap, mirror).
//
// Stack: the region below the caller's stack pointer is painted, the function runs
// over every state, the deepest overwritten word gives its stack use.
//
// With the semihosting argument "trace" (qemu ... -semihosting-config ...,arg=trace)
// the image instead calls each function once for states 0..kTraceStates-1 between
// tern_mark_begin() and tern_mark_end(), for counting with
// `qemu -singlestep -d exec,nochain` (tools/embedded.sh cross-checks both ways);
// the synthetic acrobot table is then neither filled nor traced.
//
// Optional TERN_BENCH_PREDICT (one image per core, with newlib's libm): what a firmware's
// model prediction costs (tern::fw::DelayPredictor over a delay, each model of a bank of
// policies per tick): one RK4 step of the acrobot's model (tern/plants/dynamics.hpp,
// tern::plants::rk4) in float (the M4F's FPU) with libm's and with tern/plants/fastmath.hpp's
// sine and cosine, and in double (soft-float on the M4F), on seeded 4-D states; "predict" records.
//
// Optional TERN_BENCH_SYNTHETIC_ACROBOT: a second policy with the acrobot's grid
// (18 x 36 x 144 x 324 nodes) and a random packed2 table (7.5 MB) in PSRAM, filled at
// start-up, for the instruction counts at the acrobot's geometry when no solved
// acrobot artifact is at hand.
#include <stddef.h>
#include <stdint.h>

#include TERN_POLICY_HEADER
#include "tern/emb/board.hpp"
#include "tern/emb/semihost.h"
#include "tern/checksum.hpp"
#include "tern/fixed.hpp"
#include "tern/fw/controller.hpp"
#include "tern/tern.hpp"

namespace policy = TERN_POLICY_NS;

#ifdef TERN_BENCH_PREDICT
#include <math.h>

#include "tern/plants/dynamics.hpp"
#include "tern/plants/fastmath.hpp"
#endif

// The table's deepest lookup paths (`tern embedded worst`), when tools/embedded.sh wrote them.
#ifdef TERN_BENCH_WORST_HEADER
#include TERN_BENCH_WORST_HEADER
#endif

static_assert(policy::kFormatVersion == tern::kFormatVersion, "policy header and runtime disagree on the format");
// check_view() reads a blocks table's header: for a table outside the header (incbin)
// that is not a constant expression, so main() checks the view at run time (the
// generated header itself static_asserts what it can).
static_assert(tern::detail::grid_consistent(policy::kGrid), "the compiled-in grid breaks the mirror contract");

#ifndef TERN_BENCH_REPEAT
#define TERN_BENCH_REPEAT 512
#endif
// The fixed-point lookup's integer units: encoder counts per turn, rate fraction bits.
#ifndef TERN_FIXED_COUNTS
#define TERN_FIXED_COUNTS 4096
#endif
#ifndef TERN_FIXED_FRAC_BITS
#define TERN_FIXED_FRAC_BITS 16
#endif

namespace {

constexpr uint32_t kStates = 256;
constexpr uint32_t kTraceStates = 4;
constexpr uint32_t kRepeat = TERN_BENCH_REPEAT;
constexpr double kTwoPiD = 6.283185307179586476925286766559;

template <uint32_t N>
struct FloatSet {
  static constexpr uint32_t kSize = N;
  float v[N][4];
};
// The same states in the fixed lookup's integer units (rounded to the nearest count / Q value).
template <uint32_t N>
struct IntSet {
  static constexpr uint32_t kSize = N;
  int32_t v[N][4];
};
using StateSet = FloatSet<kStates>;
using IntStateSet = IntSet<kStates>;
constexpr uint32_t kCounts = TERN_FIXED_COUNTS, kFracBits = TERN_FIXED_FRAC_BITS;

// Saturating: the edge set's huge and non-finite inputs become the integer extremes.
constexpr int32_t round_to_int(double x) {
  if (!(x == x)) return 0x7FFFFFFF;  // NaN
  if (x >= 2147483647.0) return 0x7FFFFFFF;
  if (x <= -2147483647.0) return -0x7FFFFFFF;
  return static_cast<int32_t>(x < 0.0 ? x - 0.5 : x + 0.5);
}

template <uint32_t N>
constexpr IntSet<N> to_ints(const tern::GridSpec& g, const FloatSet<N>& s) {
  IntSet<N> r{};
  for (uint32_t i = 0; i < N; ++i)
    for (uint32_t d = 0; d < g.dims; ++d) {
      const bool bounded = g.axis[d].kind == tern::AxisKind::bounded;
      const double x = static_cast<double>(s.v[i][d]);
      r.v[i][d] = round_to_int(bounded ? x * static_cast<double>(1u << kFracBits) : x * kCounts / kTwoPiD);
    }
  return r;
}

// Seeded states, generated at compile time (no floating point at run time here).
constexpr StateSet make_states(const tern::GridSpec& g, uint64_t seed) {
  StateSet s{};
  uint64_t x = seed;
  for (uint32_t i = 0; i < kStates; ++i)
    for (uint32_t d = 0; d < g.dims; ++d) {
      x = x * 6364136223846793005ull + 1442695040888963407ull;
      const double u = static_cast<double>(x >> 11) * (1.0 / 9007199254740992.0);
      const tern::Axis& a = g.axis[d];
      const bool bounded = a.kind == tern::AxisKind::bounded;
      const double lo = bounded ? static_cast<double>(a.min) - static_cast<double>(a.step) : -2.0 * kTwoPiD;
      const double span = bounded ? static_cast<double>(a.step) * static_cast<double>(a.count + 1u) : 4.0 * kTwoPiD;
      s.v[i][d] = static_cast<float>(lo + span * u);
    }
  return s;
}

// Adversarial states for the index math: per axis, drawn from the node centres, both
// sides of a rounding edge (a node's half step, 1e-5 of a step either way), the ends
// (half a step beyond either end, 1e38 either way on bounded axes; angles at 0, pi, 2 pi,
// -pi, and 1e5 rad, the largest accepted) and, in the last 16 states, NaN or infinity
// in one coordinate (Status::invalid).
constexpr StateSet make_edge_states(const tern::GridSpec& g, uint64_t seed) {
  StateSet s{};
  uint64_t x = seed;
  auto next = [&x]() {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<uint32_t>(x >> 33);
  };
  constexpr double kPiD = kTwoPiD / 2.0;
  for (uint32_t i = 0; i < kStates; ++i) {
    for (uint32_t d = 0; d < g.dims; ++d) {
      const tern::Axis& a = g.axis[d];
      const bool bounded = a.kind == tern::AxisKind::bounded;
      const double lo = static_cast<double>(a.min), step = static_cast<double>(a.step);
      const uint32_t node = next() % a.count, kind = next() % 8u;
      double v = lo + step * node;
      if (kind == 1u || kind == 2u) v += step * (0.5 + (kind == 1u ? -1e-5 : 1e-5));
      if (kind == 3u) v = bounded ? lo - 0.5 * step - 1e-5 * step : 0.0;
      if (kind == 4u) v = bounded ? lo + step * (a.count - 0.5) + 1e-5 * step : kPiD;
      if (kind == 5u) v = bounded ? 1e38 : kTwoPiD;
      if (kind == 6u) v = bounded ? -1e38 : -kPiD;
      if (kind == 7u && !bounded) v = (next() & 1u) ? 1e5 : -1e5;
      s.v[i][d] = static_cast<float>(v);
    }
    if (i + 16u >= kStates) {
      const uint32_t d = next() % g.dims, k = i % 3u;
      s.v[i][d] = k == 0u ? __builtin_nanf("") : (k == 1u ? __builtin_inff() : -__builtin_inff());
    }
  }
  return s;
}

using BenchFn = void (*)(const float*, void*);

inline uint32_t* stack_pointer() {
  uint32_t* sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

}  // namespace

// ---- The measured functions (extern "C": easy to find with nm and in QEMU's log) ----
extern "C" {

__attribute__((noinline, used)) void tern_bench_empty(const float*, void*) { __asm__ volatile(""); }

__attribute__((noinline, used)) void tern_bench_nearest(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup(policy::kView, s, tern::LookupMode::nearest);
}

__attribute__((noinline, used)) void tern_bench_vote(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup(policy::kView, s, tern::LookupMode::vote);
}

// The same lookups with everything inlined into the caller (flatten): what a firmware
// calling tern::lookup(kView, ...) directly gets when the compiler inlines it, the
// constexpr view's grid then folded in where the compiler manages to.
__attribute__((noinline, used, flatten)) void tern_bench_nearest_inlined(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup(policy::kView, s, tern::LookupMode::nearest);
}

__attribute__((noinline, used, flatten)) void tern_bench_vote_inlined(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup(policy::kView, s, tern::LookupMode::vote);
}

// The compiled lookup, tern::lookup<kView>(state): the view checked at compile time,
// the axis loops unrolled over the constant grid. The form firmware should call.
__attribute__((noinline, used)) void tern_bench_compiled(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup<policy::kView>(s, tern::LookupMode::nearest);
}

__attribute__((noinline, used)) void tern_bench_compiled_vote(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup<policy::kView>(s, tern::LookupMode::vote);
}

// The fixed-point lookup (tern/fixed.hpp): integer state, integer index math. The state
// arrives through the float* of BenchFn: it points to int32_t objects (IntStateSet).
__attribute__((noinline, used)) void tern_bench_fixed(const float* s, void* out) {
  *static_cast<tern::Action*>(out) =
      tern::fixed::lookup<policy::kView, kCounts, kFracBits>(reinterpret_cast<const int32_t*>(s));
}

tern::fw::Controller g_bench_controller = tern::fw::Controller::compiled<policy::kView>();

__attribute__((noinline, used)) void tern_bench_step(const float* s, void* out) {
  *static_cast<float*>(out) = g_bench_controller.step(s);
}

#ifdef TERN_BENCH_PREDICT
}  // extern "C"
namespace predict {
// newlib's libm, float and double overloads (the model's Math policy).
struct LibmMath {
  static float sin(float x) { return ::sinf(x); }
  static double sin(double x) { return ::sin(x); }
  static float cos(float x) { return ::cosf(x); }
  static double cos(double x) { return ::cos(x); }
  static void sincos(float x, float& s, float& c) { s = ::sinf(x), c = ::cosf(x); }
  static void sincos(double x, double& s, double& c) { s = ::sin(x), c = ::cos(x); }
  static float fabs(float x) { return ::fabsf(x); }
  static double fabs(double x) { return ::fabs(x); }
  static float floor(float x) { return ::floorf(x); }
  static double floor(double x) { return ::floor(x); }
  template <class T>
  static T fnma(T a, T b, T c) { return c - a * b; }
};
// Float only, no libm: tern/plants/fastmath.hpp's sine and cosine (the solver's).
struct FastMath {
  static float sin(float x) { float s = 0, c = 0; tern::plants::sincos_fast(x, s, c); return s; }
  static float cos(float x) { float s = 0, c = 0; tern::plants::sincos_fast(x, s, c); return c; }
  static void sincos(float x, float& s, float& c) { tern::plants::sincos_fast(x, s, c); }
  static float fabs(float x) { return __builtin_fabsf(x); }
  static float floor(float x) { return __builtin_floorf(x); }
  template <class T>
  static T fnma(T a, T b, T c) { return c - a * b; }
};
// The acrobot preset's parameters (tern spec show acrobot), friction 0.
constexpr tern::plants::Acrobot<LibmMath> kAcrobot{1.0, 1.0, 0.5, 1.0, 2.0, 1.0, 9.8, 0.0, 0.0, 0.0, 0.0, 2.0, 10.0};
constexpr tern::plants::Acrobot<FastMath> kAcrobotFast{1.0, 1.0, 0.5, 1.0, 2.0, 1.0, 9.8, 0.0, 0.0, 0.0, 0.0, 2.0, 10.0};
constexpr float kStep = 0.01f;  // 10 ms, the simulator's bank step
// Seeded states over the acrobot preset's ranges (angles over two turns either side of 0).
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr tern::GridSpec kGrid = {4u, {
    {static_cast<float>(5 * kDeg), static_cast<float>(10 * kDeg), 18u, tern::AxisKind::mirror},
    {static_cast<float>(5 * kDeg), static_cast<float>(10 * kDeg), 36u, tern::AxisKind::periodic},
    {static_cast<float>(-715 * kDeg), static_cast<float>(10 * kDeg), 144u, tern::AxisKind::bounded},
    {static_cast<float>(-1615 * kDeg), static_cast<float>(10 * kDeg), 324u, tern::AxisKind::bounded},
}};

template <class T, class P>
void step(const P& p, const float* s, void* out) {
  T x[4] = {static_cast<T>(s[0]), static_cast<T>(s[1]), static_cast<T>(s[2]), static_cast<T>(s[3])};
  tern::plants::rk4([&](const T* y, T* k) { p.deriv(y, T(5), k); }, 4u, x, static_cast<T>(kStep));
  for (uint32_t d = 0; d < 4u; ++d) static_cast<T*>(out)[d] = x[d];
}
}  // namespace predict
extern "C" {
__attribute__((noinline, used)) void tern_bench_predict_acrobot_float(const float* s, void* out) {
  predict::step<float>(predict::kAcrobot, s, out);
}
__attribute__((noinline, used)) void tern_bench_predict_acrobot_float_fast(const float* s, void* out) {
  predict::step<float>(predict::kAcrobotFast, s, out);
}
__attribute__((noinline, used)) void tern_bench_predict_acrobot_double(const float* s, void* out) {
  predict::step<double>(predict::kAcrobot, s, out);
}
#endif

__attribute__((noinline, used)) void tern_mark_begin(uint32_t id) { __asm__ volatile("" ::"r"(id)); }
__attribute__((noinline, used)) void tern_mark_end(void) { __asm__ volatile(""); }

}  // extern "C"

#ifdef TERN_BENCH_SYNTHETIC_ACROBOT
namespace synthetic {
// The acrobot preset's grid (theta1 mirror 5..175 deg, theta2 periodic 5..355 deg,
// theta1_dot -715..715 deg/s, theta2_dot -1615..1615 deg/s, all in steps of 10):
// the generator's floats, deg * (pi / 180) rounded to float.
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr float rad(double deg) { return static_cast<float>(deg * kDeg); }
constexpr tern::GridSpec kGrid = {4u, {
    {rad(5), rad(10), 18u, tern::AxisKind::mirror},
    {rad(5), rad(10), 36u, tern::AxisKind::periodic},
    {rad(-715), rad(10), 144u, tern::AxisKind::bounded},
    {rad(-1615), rad(10), 324u, tern::AxisKind::bounded},
}};
constexpr uint32_t kNodes = 18u * 36u * 144u * 324u;
constexpr uint32_t kBytes = (kNodes + 3u) / 4u;
__attribute__((section(".psram_bss"), aligned(16))) uint8_t g_table[kBytes];
constexpr tern::PolicyView kView = {&kGrid, 5.0f, tern::Encoding::packed2, g_table, kBytes};
static_assert(tern::grid_size(kGrid) == kNodes, "");
// check_view cannot run at compile time on a table in writable memory; the grid's part can.
static_assert(tern::detail::grid_consistent(kGrid), "synthetic acrobot grid breaks the mirror contract");

void fill() {  // random codes 0, 1, 2 (no reserved code), xorshift32
  uint32_t x = 0x2545F491u;
  for (uint32_t i = 0; i < kBytes; ++i) {
    uint32_t b = 0;
    for (uint32_t k = 0; k < 4; ++k) {
      x ^= x << 13;
      x ^= x >> 17;
      x ^= x << 5;
      uint32_t c = (x >> 8) & 3u;
      if (c == 3u) c = (x >> 16) % 3u;
      b |= c << (2u * k);
    }
    g_table[i] = static_cast<uint8_t>(b);
  }
}
}  // namespace synthetic

extern "C" {
__attribute__((noinline, used)) void tern_bench_acrobot_nearest(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup(synthetic::kView, s, tern::LookupMode::nearest);
}
__attribute__((noinline, used)) void tern_bench_acrobot_vote(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup(synthetic::kView, s, tern::LookupMode::vote);
}
__attribute__((noinline, used)) void tern_bench_acrobot_compiled(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup<synthetic::kView>(s, tern::LookupMode::nearest);
}
__attribute__((noinline, used)) void tern_bench_acrobot_compiled_vote(const float* s, void* out) {
  *static_cast<tern::Action*>(out) = tern::lookup<synthetic::kView>(s, tern::LookupMode::vote);
}
__attribute__((noinline, used)) void tern_bench_acrobot_fixed(const float* s, void* out) {
  *static_cast<tern::Action*>(out) =
      tern::fixed::lookup<synthetic::kView, kCounts, kFracBits>(reinterpret_cast<const int32_t*>(s));
}
}
#endif

namespace {

constexpr StateSet kPolicyStates = make_states(policy::kGrid, 0x7E57AB1Eull);
#ifdef TERN_BENCH_SYNTHETIC_ACROBOT
constexpr StateSet kAcrobotStates = make_states(synthetic::kGrid, 0x7E57AB1Eull);
constexpr IntStateSet kAcrobotInts = to_ints(synthetic::kGrid, kAcrobotStates);
#endif
constexpr IntStateSet kPolicyInts = to_ints(policy::kGrid, kPolicyStates);
constexpr StateSet kEdgeStates = make_edge_states(policy::kGrid, 0xED6E5EEDull);
constexpr IntStateSet kEdgeInts = to_ints(policy::kGrid, kEdgeStates);
// Every node of both halves, on grids of up to kMaxNodeSet nodes: each node's centre and its
// mirror image -x (the reflected half's branch).
constexpr uint32_t kMaxNodeSet = 2048;
constexpr uint32_t kNodeSetSize =
    tern::grid_size(policy::kGrid) <= kMaxNodeSet ? 2u * tern::grid_size(policy::kGrid) : 1u;
constexpr FloatSet<kNodeSetSize> make_node_states(const tern::GridSpec& g) {
  FloatSet<kNodeSetSize> s{};
  if (kNodeSetSize < 2u) return s;
  for (uint32_t i = 0; i < kNodeSetSize / 2u; ++i) {
    uint32_t rest = i;
    for (uint32_t k = 0; k < g.dims; ++k) {
      const uint32_t d = g.dims - 1u - k;  // last axis fastest
      const tern::Axis& a = g.axis[d];
      const float x = static_cast<float>(static_cast<double>(a.min) + static_cast<double>(a.step) * (rest % a.count));
      s.v[2u * i][d] = x;
      s.v[2u * i + 1u][d] = -x;
      rest /= a.count;
    }
  }
  return s;
}
constexpr FloatSet<kNodeSetSize> kNodeStates = make_node_states(policy::kGrid);
constexpr IntSet<kNodeSetSize> kNodeInts = to_ints(policy::kGrid, kNodeStates);

#ifdef TERN_BENCH_WORST_HEADER
// The worst-case states (one placeholder when there are none: the set is then not measured).
constexpr uint32_t kWorstSize = tern_bench_worst::kCount > 0u ? tern_bench_worst::kCount : 1u;
constexpr FloatSet<kWorstSize> worst_states() {
  FloatSet<kWorstSize> s{};
  for (uint32_t i = 0; i < tern_bench_worst::kCount; ++i)
    for (uint32_t d = 0; d < 4u; ++d) s.v[i][d] = tern_bench_worst::kStates[i][d];
  return s;
}
constexpr FloatSet<kWorstSize> kWorstStates = worst_states();
constexpr IntSet<kWorstSize> kWorstInts = to_ints(policy::kGrid, kWorstStates);
#endif

// A state set's i-th state as BenchFn's argument.
template <uint32_t N>
inline const float* arg_of(const FloatSet<N>& s, uint32_t i) { return s.v[i]; }
template <uint32_t N>
inline const float* arg_of(const IntSet<N>& s, uint32_t i) { return reinterpret_cast<const float*>(s.v[i]); }

// SysTick counts for K calls of fn on one state. noipa: one body for every fn (no
// clones specialised per function), so the loop's own instructions are the same.
__attribute__((noinline, noipa)) uint32_t counts_for(BenchFn fn, const float* state) {
  alignas(8) uint8_t out[32];  // the largest output: 4 doubles (predict)
  const uint32_t t0 = tern::emb::systick->cvr;
  for (uint32_t k = 0; k < kRepeat; ++k) fn(state, out);
  const uint32_t t1 = tern::emb::systick->cvr;
  return tern::emb::systick_elapsed(t0, t1);
}

// Instructions of one call of fn beyond those of the empty function (+1: its return).
uint32_t instructions(BenchFn fn, const float* state) {
  const uint32_t f = counts_for(fn, state), e = counts_for(tern_bench_empty, state);
  // (f - e) counts * (1e9 / SYSTICK_HZ) ns per count / K calls, in 32-bit arithmetic:
  // the numerator stays below 2^32 for (f - e) < 2^32 / 125.
  constexpr uint32_t kNum = 1000000000u / (TERN_SYSTICK_HZ / 1000u);  // ns per 1000 counts: 40000 or 62500
  const uint32_t diff = f > e ? f - e : 0u;
  const uint32_t per_call_milli = (diff * (kNum / 125u) + (kRepeat / 2u)) / kRepeat;  // instructions * 8
  return (per_call_milli + 4u) / 8u + 1u;
}

// Bytes of stack fn uses below this frame, over every state.
template <typename States>
__attribute__((noinline)) uint32_t stack_use(BenchFn fn, const States& states, uint32_t dims) {
  constexpr uint32_t kWords = 512;  // 2 KiB probed below the stack pointer
  constexpr uint32_t kPaint = 0xDEC0ADDEu;
  alignas(8) uint8_t out[32];  // the largest output: 4 doubles (predict)
  volatile uint32_t* sp = stack_pointer();
  volatile uint32_t* lo = sp - kWords;
  for (volatile uint32_t* p = lo; p < sp - 8; ++p) *p = kPaint;  // below the frame, above what painting uses
  for (uint32_t i = 0; i < States::kSize; ++i) fn(arg_of(states, i), out);
  volatile uint32_t* p = lo;
  while (p < sp && *p == kPaint) ++p;
  (void)dims;
  return static_cast<uint32_t>(reinterpret_cast<uintptr_t>(sp) - reinterpret_cast<uintptr_t>(p));
}

template <typename States>
void report(const char* record, const char* pname, const tern::PolicyView& view, const char* mode, BenchFn fn,
            const States& states) {
  uint32_t lo = 0xFFFFFFFFu, hi = 0, sum = 0;
  uint32_t first[kTraceStates] = {0, 0, 0, 0};
  constexpr uint32_t count = States::kSize;
  for (uint32_t i = 0; i < count; ++i) {
    const uint32_t n = instructions(fn, arg_of(states, i));
    if (i < kTraceStates) first[i] = n;
    lo = n < lo ? n : lo;
    hi = n > hi ? n : hi;
    sum += n;
  }
  const uint32_t stack = stack_use(fn, states, view.grid->dims);
  sh_puts("@result ");
  sh_puts(record);
  sh_puts(" board=" TERN_BOARD_NAME " cpu=" TERN_CPU_NAME " policy=");
  sh_puts(pname);
  sh_puts(" encoding=");
  sh_putu(static_cast<uint32_t>(view.encoding));
  sh_puts(" nodes=");
  sh_putu(tern::grid_size(*view.grid));
  sh_puts(" table_bytes=");
  sh_putu(view.table_bytes);
  sh_puts(" table_fnv1a=0x");  // tern compile --embedded-results matches the records to their table by it
  sh_puthex32(tern::fnv1a32(view.table, view.table_bytes));
  sh_puts(" mode=");
  sh_puts(mode);
  sh_puts(" states=");
  sh_putu(count);
  sh_puts(" instr_min=");
  sh_putu(lo);
  sh_puts(" instr_mean=");
  sh_putu(sum / count);
  sh_puts(".");
  const uint32_t frac = ((sum % count) * 100u + count / 2u) / count;
  if (frac < 10u) sh_puts("0");
  sh_putu(frac >= 100u ? 99u : frac);
  sh_puts(" instr_max=");
  sh_putu(hi);
  sh_puts(" stack=");
  sh_putu(stack);
  sh_puts("\n");
  sh_puts("@first fn=");
  sh_puts(record);
  sh_puts(":");
  sh_puts(mode);
  sh_puts(" policy=");
  sh_puts(pname);
  sh_puts(" instr=");
  for (uint32_t i = 0; i < kTraceStates; ++i) {
    if (i) sh_puts(",");
    sh_putu(first[i]);
  }
  sh_puts("\n");
}

#ifdef TERN_BENCH_PREDICT
// A "predict" record: one model step's instructions over the states, and its stack.
void report_predict(const char* model, const char* scalar, BenchFn fn, const StateSet& states) {
  uint32_t lo = 0xFFFFFFFFu, hi = 0, sum = 0;
  for (uint32_t i = 0; i < StateSet::kSize; ++i) {
    const uint32_t n = instructions(fn, states.v[i]);
    lo = n < lo ? n : lo;
    hi = n > hi ? n : hi;
    sum += n;
  }
  const uint32_t stack = stack_use(fn, states, 4u);
  sh_puts("@result predict board=" TERN_BOARD_NAME " cpu=" TERN_CPU_NAME " model=");
  sh_puts(model);
  sh_puts(" scalar=");
  sh_puts(scalar);
  sh_puts(" step=rk4 h_ms=10 states=");
  sh_putu(StateSet::kSize);
  sh_puts(" instr_min=");
  sh_putu(lo);
  sh_puts(" instr_mean=");
  sh_putu(sum / StateSet::kSize);
  sh_puts(" instr_max=");
  sh_putu(hi);
  sh_puts(" stack=");
  sh_putu(stack);
  sh_puts("\n");
}
constexpr StateSet kPredictStates = make_states(predict::kGrid, 0x9E3779B9ull);
#endif

__attribute__((noinline, noipa)) void trace(BenchFn fn, const StateSet& states, uint32_t id) {
  alignas(8) uint8_t out[32];  // the largest output: 4 doubles (predict)
  for (uint32_t i = 0; i < kTraceStates; ++i) {
    tern_mark_begin(id * 16u + i);
    fn(states.v[i], out);
    tern_mark_end();
  }
}

// The compiled lookup against the generic one on the target itself (its compiler, its
// FPU, its contractions): sign, torque bits and status, both modes, over the bench
// states, every node of both halves of a grid of up to 100,000 nodes (centre, and half
// a step up on every axis), and the edge inputs on every axis (everywhere = false: the
// states alone). Returns the mismatches.
template <const tern::PolicyView& V, uint32_t N>
uint32_t compiled_mismatches(const FloatSet<N>& states, uint32_t* compared, bool everywhere = true) {
  uint32_t bad = 0;
  auto same = [&](const float* x) {
    const tern::LookupMode modes[2] = {tern::LookupMode::nearest, tern::LookupMode::vote};
    for (tern::LookupMode m : modes) {
      const tern::Action c = tern::lookup<V>(x, m), g = tern::lookup(V, x, m);
      uint32_t cb = 0, gb = 0;
      __builtin_memcpy(&cb, &c.torque, 4);
      __builtin_memcpy(&gb, &g.torque, 4);
      if (c.sign != g.sign || cb != gb || c.status != g.status) ++bad;
      ++*compared;
    }
  };
  for (uint32_t i = 0; i < N; ++i) same(states.v[i]);
  if (!everywhere) return bad;
  const tern::GridSpec& g = *V.grid;
  const uint32_t nodes = tern::grid_size(g);
  if (nodes <= 100000u) {
    for (uint32_t n = 0; n < nodes; ++n) {
      uint32_t idx[4] = {0, 0, 0, 0};
      tern::detail::unflatten(g, n, idx);
      const float halves[2] = {0.0f, 0.5f};
      for (float half : halves) {
        float x[4] = {0, 0, 0, 0}, y[4] = {0, 0, 0, 0};
        for (uint32_t d = 0; d < g.dims; ++d) {
          x[d] = g.axis[d].min + g.axis[d].step * (static_cast<float>(idx[d]) + half);
          y[d] = -x[d];
        }
        same(x);
        same(y);
      }
    }
  }
  const float inf = __builtin_inff(), nan = __builtin_nanf("");
  const float special[] = {nan, inf, -inf, 1e38f, -1e38f, 1e5f, -1e5f, 1.00001e5f, 0.0f, -0.0f};
  for (uint32_t d = 0; d < g.dims; ++d)
    for (float v : special) {
      float x[4] = {states.v[0][0], states.v[0][1], states.v[0][2], states.v[0][3]};
      x[d] = v;
      same(x);
    }
  return bad;
}

// The fixed-point lookup against the float one of the state's float twin, on the target
// (its float arithmetic: the FPU, or soft-float on the M0+): sign, torque bits, status.
template <const tern::PolicyView& V>
void fixed_same(const int32_t* s, uint32_t* bad, uint32_t* compared) {
  const tern::GridSpec& g = *V.grid;
  float x[4] = {0, 0, 0, 0};
  for (uint32_t d = 0; d < g.dims; ++d)
    x[d] = g.axis[d].kind == tern::AxisKind::bounded ? tern::fixed::rate_of_q(s[d], kFracBits)
                                                     : tern::fixed::angle_of_counts(s[d], kCounts);
  const tern::Action a = tern::fixed::lookup<V, kCounts, kFracBits>(s), b = tern::lookup<V>(x);
  uint32_t ab = 0, bb = 0;
  __builtin_memcpy(&ab, &a.torque, 4);
  __builtin_memcpy(&bb, &b.torque, 4);
  if (a.sign != b.sign || ab != bb || a.status != b.status) ++*bad;
  ++*compared;
}

// Both sides of every step of axis D's staircase (every rounding edge in integer units),
// the other axes from base.
template <const tern::PolicyView& V, uint32_t D>
void fixed_edges(const int32_t* base, uint32_t* bad, uint32_t* compared) {
  constexpr const tern::GridSpec& g = *V.grid;
  if constexpr (D < g.dims && D < 4u) {
    using T = tern::fixed::detail::AxisTable<*V.grid, D, kCounts, kFracBits>;
    constexpr tern::fixed::FixedAxis f = T::kData.f;
    auto at = [&](int64_t v) {
      if (v < -2147483647 - 1 || v > 2147483647) return;
      int32_t s[4] = {base[0], base[1], base[2], base[3]};
      s[D] = static_cast<int32_t>(v);
      fixed_same<V>(s, bad, compared);
    };
    const int64_t origin = f.kind == tern::AxisKind::bounded ? f.first : 0;
    for (uint32_t k = 0; k < f.m; ++k) at(origin + T::kData.b[k] - 1), at(origin + T::kData.b[k]);
    const int64_t ends[] = {f.lo_clamp, f.first, f.last, f.hi_clamp, 0, -1, kCounts, -2147483647 - 1, 2147483647};
    for (int64_t e : ends) at(e - 1), at(e);
    fixed_edges<V, D + 1u>(base, bad, compared);
  }
}

template <const tern::PolicyView& V>
uint32_t fixed_mismatches(const IntStateSet& states, uint32_t* compared) {
  uint32_t bad = 0;
  for (uint32_t i = 0; i < kStates; ++i) fixed_same<V>(states.v[i], &bad, compared);
  for (uint32_t i = 0; i < 2u; ++i) fixed_edges<V, 0u>(states.v[i], &bad, compared);
  return bad;
}

bool trace_mode() {
  char cmd[64];
  if (sh_cmdline(cmd, sizeof cmd) < 0) return false;
  for (const char* p = cmd; *p; ++p)
    if (p[0] == 't' && p[1] == 'r' && p[2] == 'a' && p[3] == 'c' && p[4] == 'e') return true;
  return false;
}

}  // namespace

int main() {
  if (tern::check_view(policy::kView) != tern::Status::ok) {
    sh_puts("@fault the compiled-in policy fails tern::check_view\n");
    return 2;
  }
  if (trace_mode()) {
    // The compiled-in policy only (filling the synthetic table would swamp the log).
    // Order and ids: tools/embedded.sh's log counter expects these.
    trace(tern_bench_empty, kPolicyStates, 0);
    trace(tern_bench_nearest, kPolicyStates, 1);
    trace(tern_bench_vote, kPolicyStates, 2);
    trace(tern_bench_step, kPolicyStates, 3);
    sh_puts("@done trace\n");
    return 0;
  }
#ifdef TERN_BENCH_SYNTHETIC_ACROBOT
  synthetic::fill();
#endif
  uint32_t compared = 0;
  uint32_t mismatches = compiled_mismatches<policy::kView>(kPolicyStates, &compared);
  mismatches += compiled_mismatches<policy::kView>(kEdgeStates, &compared, false);
#ifdef TERN_BENCH_WORST_HEADER
  if (tern_bench_worst::kCount > 0u) mismatches += compiled_mismatches<policy::kView>(kWorstStates, &compared, false);
#endif
#ifdef TERN_BENCH_SYNTHETIC_ACROBOT
  mismatches += compiled_mismatches<synthetic::kView>(kAcrobotStates, &compared);
#endif
  uint32_t fixed_compared = 0;
  uint32_t fixed_bad = fixed_mismatches<policy::kView>(kPolicyInts, &fixed_compared);
#ifdef TERN_BENCH_SYNTHETIC_ACROBOT
  fixed_bad += fixed_mismatches<synthetic::kView>(kAcrobotInts, &fixed_compared);
#endif
  sh_puts("@check fixed_vs_float lookups=");
  sh_putu(fixed_compared);
  sh_puts(" mismatches=");
  sh_putu(fixed_bad);
  sh_puts("\n");
  if (fixed_bad != 0) {
    sh_puts("@fault the fixed-point lookup differs from the float one\n");
    return 5;
  }
  sh_puts("@check compiled_vs_generic lookups=");
  sh_putu(compared);
  sh_puts(" mismatches=");
  sh_putu(mismatches);
  sh_puts("\n");
  if (mismatches != 0) {
    sh_puts("@fault the compiled lookup differs from the generic one\n");
    return 4;
  }
  tern::emb::systick_free_run();
  report("lookup", policy::kName, policy::kView, "nearest", tern_bench_nearest, kPolicyStates);
  report("lookup", policy::kName, policy::kView, "vote", tern_bench_vote, kPolicyStates);
  report("lookup", policy::kName, policy::kView, "nearest_inlined", tern_bench_nearest_inlined, kPolicyStates);
  report("lookup", policy::kName, policy::kView, "vote_inlined", tern_bench_vote_inlined, kPolicyStates);
  report("lookup", policy::kName, policy::kView, "compiled", tern_bench_compiled, kPolicyStates);
  report("lookup", policy::kName, policy::kView, "compiled_vote", tern_bench_compiled_vote, kPolicyStates);
  report("lookup", policy::kName, policy::kView, "fixed", tern_bench_fixed, kPolicyInts);
  report("step", policy::kName, policy::kView, "nearest", tern_bench_step, kPolicyStates);
  // The adversarial sets: every node (small grids), the index math's edges, the table's deepest paths.
  if (kNodeSetSize > 1u) {
    report("lookup_nodes", policy::kName, policy::kView, "compiled", tern_bench_compiled, kNodeStates);
    report("lookup_nodes", policy::kName, policy::kView, "fixed", tern_bench_fixed, kNodeInts);
  }
  report("lookup_edges", policy::kName, policy::kView, "nearest", tern_bench_nearest, kEdgeStates);
  report("lookup_edges", policy::kName, policy::kView, "compiled", tern_bench_compiled, kEdgeStates);
  report("lookup_edges", policy::kName, policy::kView, "compiled_vote", tern_bench_compiled_vote, kEdgeStates);
  report("lookup_edges", policy::kName, policy::kView, "fixed", tern_bench_fixed, kEdgeInts);
#ifdef TERN_BENCH_WORST_HEADER
  if (tern_bench_worst::kCount > 0u) {
    report("lookup_worst", policy::kName, policy::kView, "nearest", tern_bench_nearest, kWorstStates);
    report("lookup_worst", policy::kName, policy::kView, "compiled", tern_bench_compiled, kWorstStates);
    report("lookup_worst", policy::kName, policy::kView, "compiled_vote", tern_bench_compiled_vote, kWorstStates);
    report("lookup_worst", policy::kName, policy::kView, "fixed", tern_bench_fixed, kWorstInts);
  }
#endif
#ifdef TERN_BENCH_PREDICT
  report_predict("acrobot", "float", tern_bench_predict_acrobot_float, kPredictStates);
  report_predict("acrobot", "float_fastmath", tern_bench_predict_acrobot_float_fast, kPredictStates);
  report_predict("acrobot", "double", tern_bench_predict_acrobot_double, kPredictStates);
#endif
#ifdef TERN_BENCH_SYNTHETIC_ACROBOT
  report("lookup", "synthetic_acrobot_packed2", synthetic::kView, "nearest", tern_bench_acrobot_nearest, kAcrobotStates);
  report("lookup", "synthetic_acrobot_packed2", synthetic::kView, "vote", tern_bench_acrobot_vote, kAcrobotStates);
  report("lookup", "synthetic_acrobot_packed2", synthetic::kView, "compiled", tern_bench_acrobot_compiled, kAcrobotStates);
  report("lookup", "synthetic_acrobot_packed2", synthetic::kView, "compiled_vote", tern_bench_acrobot_compiled_vote,
         kAcrobotStates);
  report("lookup", "synthetic_acrobot_packed2", synthetic::kView, "fixed", tern_bench_acrobot_fixed, kAcrobotInts);
#endif
  sh_puts("@done bench\n");
  return 0;
}
