// tern embedded: the smallest program that uses the runtime, for its code size.
//
// tern_runtime_lookup() is tern::lookup over one compiled-in policy (the generated
// header TERN_POLICY_HEADER), in the lookup mode TERN_RUNTIME_MODE fixes at compile
// time (0 nearest, 1 vote) or chosen at run time (2: both modes linked), or the
// compiled lookup tern::lookup<kView> in nearest mode (3, what firmware calls), or the
// fixed-point tern::fixed::lookup<kView, 4096, 16> over an integer state (4: no float
// operation, so no soft-float helper may link: tools/embedded.sh checks with nm); with
// TERN_RUNTIME_INLINE=1 all of it is inlined into tern_runtime_lookup (flatten). With
// TERN_RUNTIME_BASELINE the program is the same without the lookup: the difference
// of the two images, symbol by symbol (tools/embedded.sh, arm-none-eabi-nm), is what
// the runtime costs in flash: its code, the libgcc helpers it calls, the grid and
// the table. Built -ffreestanding, -nostdlib, --gc-sections.
#include <stdint.h>

#include "tern/fixed.hpp"
#include "tern/tern.hpp"
#ifndef TERN_RUNTIME_BASELINE
#include TERN_POLICY_HEADER
namespace policy = TERN_POLICY_NS;
#endif

volatile float g_state[4];
volatile int32_t g_istate[4];
volatile uint8_t g_mode;
volatile int8_t g_sign;
volatile float g_torque;
volatile uint8_t g_status;

#ifndef TERN_RUNTIME_BASELINE
// TERN_RUNTIME_INLINE: everything inlined into this one function (flatten).
#if TERN_RUNTIME_INLINE
#define TERN_RUNTIME_ATTRS noinline, used, flatten
#else
#define TERN_RUNTIME_ATTRS noinline, used
#endif
extern "C" __attribute__((TERN_RUNTIME_ATTRS)) void tern_runtime_lookup(const float* s, uint8_t mode, tern::Action* out) {
#if TERN_RUNTIME_MODE == 0
  (void)mode;
  *out = tern::lookup(policy::kView, s, tern::LookupMode::nearest);
#elif TERN_RUNTIME_MODE == 1
  (void)mode;
  *out = tern::lookup(policy::kView, s, tern::LookupMode::vote);
#elif TERN_RUNTIME_MODE == 3
  (void)mode;
  *out = tern::lookup<policy::kView>(s, tern::LookupMode::nearest);
#elif TERN_RUNTIME_MODE == 4
  (void)mode;
  (void)s;
  int32_t q[4];
  for (int d = 0; d < 4; ++d) q[d] = g_istate[d];
  *out = tern::fixed::lookup<policy::kView, 4096u, 16u>(q);
#else
  *out = tern::lookup(policy::kView, s, static_cast<tern::LookupMode>(mode));
#endif
}
#endif

int main() {
  float s[4];
  for (int d = 0; d < 4; ++d) s[d] = g_state[d];
  tern::Action a{0, 0.0f, tern::Status::ok};
#ifndef TERN_RUNTIME_BASELINE
  tern_runtime_lookup(s, g_mode, &a);
#else
  a.sign = static_cast<int8_t>(g_mode);  // no floating point: no libgcc helper in the baseline
  (void)s;
#endif
  g_sign = a.sign;
  g_torque = a.torque;
  g_status = static_cast<uint8_t>(a.status);
  return 0;
}
