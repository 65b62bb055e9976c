// libFuzzer target: the runtime lookup, in every mode, over arbitrary grids, tables
// and states. It must return a defined action and never touch memory it should not
// (ASan) or hit undefined behaviour (UBSan), whatever check_view says of the view.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "tern/fixed.hpp"
#include "tern/policy.hpp"

namespace {

struct Reader {
  const uint8_t* p;
  size_t n;
  template <class T>
  T take() {
    T v{};
    const size_t k = n < sizeof(T) ? n : sizeof(T);
    std::memcpy(&v, p, k);
    p += k;
    n -= k;
    return v;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Reader r{data, size};
  tern::GridSpec g{};
  g.dims = 1u + r.take<uint8_t>() % 4u;
  for (uint32_t d = 0; d < g.dims; ++d) {
    g.axis[d].min = r.take<float>();
    g.axis[d].step = r.take<float>();
    g.axis[d].count = r.take<uint16_t>();  // small enough to keep tables small
    g.axis[d].kind = static_cast<tern::AxisKind>(r.take<uint8_t>() % 4u);  // 3: not a kind
  }
  const auto encoding = static_cast<tern::Encoding>(r.take<uint8_t>() % 5u);
  const float torque = r.take<float>();
  float state[4];
  for (float& s : state) s = r.take<float>();
  // The rest is the table, copied so that ASan sees its exact end.
  std::vector<uint8_t> table(r.p, r.p + r.n);
  const uint32_t declared = r.n == 0 ? 0u : static_cast<uint32_t>(r.n - (data[0] & 1u));
  const tern::PolicyView v{&g, torque, encoding, table.data(), declared};
  (void)tern::check_view(v);
  for (auto mode : {tern::LookupMode::nearest, tern::LookupMode::vote, static_cast<tern::LookupMode>(7)}) {
    const tern::Action a = tern::lookup(v, state, mode);
    if (a.sign < -1 || a.sign > 1) __builtin_trap();
  }
  // The fixed-point lookup over the same grid, fuzzed units and an integer state (the
  // state's bytes), when its tables stay small enough to build per input.
  const tern::fixed::Units u{static_cast<uint32_t>(data[0]) << (size > 1 ? data[1] % 16u : 0u),
                             size > 2 ? data[2] % 26u : 16u};
  uint32_t need = 0;
  for (uint32_t d = 0; d < g.dims; ++d) need += g.axis[d].count + 2u;
  if (tern::detail::view_usable(v) && need <= 20000u) {
    std::vector<uint32_t> storage(2u * need + 8u);
    tern::fixed::FixedGrid fg{};
    int32_t q[4];
    std::memcpy(q, state, sizeof q);
    if (tern::fixed::build_fixed_grid(g, u, &fg, storage.data(), static_cast<uint32_t>(storage.size()))) {
      const tern::Action a = tern::fixed::lookup(v, fg, q);
      if (a.sign < -1 || a.sign > 1) __builtin_trap();
    }
    (void)tern::fixed::lookup(v, fg, q);  // built or not: defined
  }
  return 0;
}
