// libFuzzer target: the runtime lookup, in every mode, over arbitrary grids, tables
// and states. It must return a defined action and never touch memory it should not
// (ASan) or hit undefined behaviour (UBSan), whatever check_view says of the view.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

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
  return 0;
}
