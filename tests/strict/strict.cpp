// Strict-flag check of the runtime and of generated policy headers (all three table
// forms: array, string literal, incbin). tests/CMakeLists.txt compiles this file
// as the OBJECT library tern_runtime_strict with firmware flags: -ffreestanding
// -nostdinc++ (no C++ standard headers reachable), -fno-exceptions -fno-rtti
// -fno-threadsafe-statics, -Wall -Wextra -Wconversion -Wsign-conversion
// -Wdouble-promotion -Wshadow -Wpedantic ... -Werror. tests/test_generated_header_guards
// then reads the object with nm and fails on heap, exception, guard or libm symbols.
//
// The static_asserts below also prove that lookup() is a constant expression and,
// for the golden grid, that it returns the table's action at every node of both
// halves (the mirrored node with the action negated), at compile time.
#include "tern/fw/controller.hpp"
#include "tern/fw/model_bank.hpp"
#include "tern/fw/predictor.hpp"
#include "tern/tern.hpp"

#include "tiny.hpp"
#include "tiny_incbin.hpp"
#include "tiny_string.hpp"

namespace {

constexpr int8_t stored(const tern::PolicyView& v, uint32_t node) {
  const uint32_t code = (static_cast<uint32_t>(v.table[tern::packed2_byte(node)]) >> tern::packed2_shift(node)) & 3u;
  return code == tern::kCodePos ? int8_t{1} : (code == tern::kCodeNeg ? int8_t{-1} : int8_t{0});
}

constexpr bool every_node_matches(const tern::PolicyView& v) {
  const tern::GridSpec& g = *v.grid;
  for (uint32_t i = 0; i < tern::grid_size(g); ++i) {
    float x[tern::kMaxAxes] = {0.0f, 0.0f, 0.0f, 0.0f};
    float mx[tern::kMaxAxes] = {0.0f, 0.0f, 0.0f, 0.0f};
    uint32_t rest = i;
    for (uint32_t k = 0; k < g.dims; ++k) {
      const uint32_t d = g.dims - 1u - k;
      x[d] = g.axis[d].min + g.axis[d].step * static_cast<float>(rest % g.axis[d].count);
      mx[d] = -x[d];  // M: x -> -x; lookup wraps the negative angles
      rest /= g.axis[d].count;
    }
    const int8_t want = stored(v, i);
    const tern::LookupMode modes[2] = {tern::LookupMode::nearest, tern::LookupMode::vote};
    for (tern::LookupMode mode : modes) {
      const tern::Action a = tern::lookup(v, x, mode), b = tern::lookup(v, mx, mode);
      if (a.sign != want || a.status != tern::Status::ok) return false;
      if (b.sign != -want || b.status != tern::Status::ok) return false;
    }
  }
  return true;
}

static_assert(every_node_matches(tern_policy_tiny::kView), "lookup disagrees with the table at a node");

// The fixed-point lookup (tern/fixed.hpp) at every node's integer state, both halves, at
// compile time: the same Action as the float lookup of the state's float twin.
constexpr bool fixed_matches_float(uint32_t counts, uint32_t bits) {
  const tern::GridSpec& g = tern_policy_tiny::kGrid;
  for (uint32_t i = 0; i < tern::grid_size(g); ++i)
    for (int half = 0; half < 2; ++half) {
      int32_t s[2] = {0, 0};
      float x[2] = {0.0f, 0.0f};
      const uint32_t idx[2] = {i / g.axis[1].count, i % g.axis[1].count};
      for (uint32_t d = 0; d < 2; ++d) {
        const double v = static_cast<double>(g.axis[d].min + g.axis[d].step * static_cast<float>(idx[d])) * (half ? -1.0 : 1.0);
        const bool bounded = g.axis[d].kind == tern::AxisKind::bounded;
        const double u = bounded ? v * static_cast<double>(1u << bits) : v * counts / 6.283185307179586;
        s[d] = static_cast<int32_t>(u < 0.0 ? u - 0.5 : u + 0.5);
        x[d] = bounded ? tern::fixed::rate_of_q(s[d], bits) : tern::fixed::angle_of_counts(s[d], counts);
      }
      const tern::Action a = tern::fixed::lookup<tern_policy_tiny::kView, 4096u, 16u>(s);
      const tern::Action b = tern::lookup<tern_policy_tiny::kView>(x);
      if (a.sign != b.sign || a.status != b.status || !(a.torque == b.torque)) return false;
    }
  return true;
}
static_assert(fixed_matches_float(4096u, 16u), "the fixed-point lookup disagrees with the float one at a node");
static_assert(every_node_matches(tern_policy_tiny_string::kView), "lookup disagrees with the table at a node");
static_assert(tern::check_view(tern_policy_tiny_incbin::kView) == tern::Status::ok, "incbin view unusable");

constexpr float kNan = __builtin_nanf("");
constexpr float kInf = __builtin_inff();
constexpr float kBadState[2] = {kNan, 0.0f};
constexpr float kInfState[2] = {0.0f, -kInf};
constexpr float kFastState[2] = {1.0f, 3.0e38f};
static_assert(tern::lookup(tern_policy_tiny::kView, kBadState).status == tern::Status::invalid, "");
static_assert(tern::lookup(tern_policy_tiny::kView, kBadState).sign == 0, "");
static_assert(tern::lookup(tern_policy_tiny::kView, kInfState, tern::LookupMode::vote).status == tern::Status::invalid, "");
static_assert(tern::lookup(tern_policy_tiny::kView, kFastState).status == tern::Status::clamped, "");
static_assert(tern::lookup(tern_policy_tiny::kView, nullptr).status == tern::Status::invalid, "");
constexpr tern::PolicyView kNoTable{&tern_policy_tiny::kGrid, 1.0f, tern::Encoding::packed2, nullptr, 0u};
static_assert(tern::check_view(kNoTable) == tern::Status::bad_table, "");
static_assert(tern::lookup(kNoTable, kFastState).status == tern::Status::invalid, "");

}  // namespace

// External entry points, so the object holds real code for every path (the symbol
// check in tests/test_generated_header_guards.cpp reads this object).
extern "C" int8_t tern_strict_lookup(const float* state, uint8_t mode) {
  return tern::lookup(tern_policy_tiny::kView, state, static_cast<tern::LookupMode>(mode)).sign;
}
extern "C" float tern_strict_torque_string(const float* state) {
  return tern::lookup(tern_policy_tiny_string::kView, state, tern::LookupMode::vote).torque;
}
extern "C" uint8_t tern_strict_status_incbin(const float* state) {
  return static_cast<uint8_t>(tern::lookup(tern_policy_tiny_incbin::kView, state).status);
}
extern "C" uint8_t tern_strict_check(const tern::PolicyView* view) {
  return static_cast<uint8_t>(tern::check_view(*view));
}
// A dynamically initialised function-local static: with -fno-threadsafe-statics it
// must not pull in __cxa_guard_acquire/release.
extern "C" float tern_strict_first_torque(const float* state) {
  static const float first = tern::lookup(tern_policy_tiny::kView, state).torque;
  return first;
}
// The delay predictor in single precision, as a Cortex-M4F runs it (the step here a
// double integrator: the predictor's own code is what the flags check).
extern "C" float tern_strict_predict(uint64_t now_ns, float command, float x0, float v0) {
  static tern::fw::DelayPredictor<8> predictor(20000000u, 5000000u);
  predictor.issued(now_ns, command);
  float s[2] = {x0, v0};
  predictor.predict(now_ns, s, [](float* x, float u, float h) {
    x[0] += x[1] * h + 0.5f * u * h * h;
    x[1] += u * h;
  });
  return s[0];
}
// The model selector of a bank of policies, as a firmware runs it: errors in, the
// policy to use out; with the controller switching to it.
extern "C" float tern_strict_bank(const float* errors, const float* state) {
  static tern::fw::ModelSelector<4> selector(2u, 0.98f);
  static tern::fw::Controller controller(tern_policy_tiny::kView);
  const tern::PolicyView views[2] = {tern_policy_tiny::kView, tern_policy_tiny::kView};
  controller.use_policy(views[selector.update(errors)]);
  return controller.step(state);
}
