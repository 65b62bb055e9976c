// The C++ side of the Python lookup tests: tern::lookup (the runtime's generic lookup,
// as `tern sim` calls it) over the table `tern compile --format FORMAT` would write.
//   tern_lookup_ref ARTIFACT FORMAT nearest|vote STATES OUT
// STATES: float32 rows of dims values; OUT: n int8 signs, n float32 torques, n uint8 statuses.
#include <cstdio>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "tern/gen/artifact.hpp"
#include "tern/gen/encode.hpp"
#include "tern/gen/spec.hpp"
#include "tern/policy.hpp"

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: tern_lookup_ref ARTIFACT FORMAT nearest|vote STATES OUT\n");
    return 2;
  }
  using namespace tern;
  const gen::Artifact a = gen::read_artifact(argv[1]);
  const std::optional<gen::TableFormat> f = gen::parse_table_format(argv[2]);
  if (!f) return 2;
  const LookupMode mode = std::string(argv[3]) == "vote" ? LookupMode::vote : LookupMode::nearest;
  const GridSpec g = gen::grid_of(a.spec);
  const gen::EncodedTable t = gen::encode_table(g, a.policy, gen::action_masks(a.policy, a.admissible, false), *f);
  const PolicyView v{&g, static_cast<float>(a.spec.torque), t.encoding, t.bytes.data(),
                     static_cast<uint32_t>(t.bytes.size())};
  std::ifstream in(argv[4], std::ios::binary);
  const std::vector<char> raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t n = raw.size() / (sizeof(float) * g.dims);
  std::vector<float> states(n * g.dims);
  std::copy(raw.begin(), raw.begin() + static_cast<long>(states.size() * sizeof(float)),
            reinterpret_cast<char*>(states.data()));
  std::vector<int8_t> sign(n);
  std::vector<float> torque(n);
  std::vector<uint8_t> status(n);
  for (size_t i = 0; i < n; ++i) {
    const Action r = lookup(v, states.data() + i * g.dims, mode);
    sign[i] = r.sign, torque[i] = r.torque, status[i] = static_cast<uint8_t>(r.status);
  }
  std::ofstream out(argv[5], std::ios::binary);
  out.write(reinterpret_cast<const char*>(sign.data()), static_cast<long>(n));
  out.write(reinterpret_cast<const char*>(torque.data()), static_cast<long>(n * sizeof(float)));
  out.write(reinterpret_cast<const char*>(status.data()), static_cast<long>(n));
  return out ? 0 : 1;
}
