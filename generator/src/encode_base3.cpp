// The base3 encoder: 5 nodes per byte, node i is base-3 digit i % 5 (least
// significant first) of byte i / 5; digits are the packed2 codes 0 (0), 1 (+1), 2 (-1).
#include <stdexcept>
#include <string>
#include <vector>

#include "tern/formats.hpp"
#include "tern/gen/encode.hpp"

namespace tern::gen {

std::vector<uint8_t> encode_base3(const std::vector<int8_t>& policy) {
  std::vector<uint8_t> t(static_cast<size_t>(fmt::base3_bytes(policy.size())), 0);
  static constexpr uint8_t kPow[5] = {1, 3, 9, 27, 81};
  for (size_t i = 0; i < policy.size(); ++i) {
    const int8_t p = policy[i];
    if (p < -1 || p > 1)
      throw std::invalid_argument("encode_base3: action " + std::to_string(static_cast<int>(p)) + " at node " +
                                  std::to_string(i) + " is not -1, 0 or +1");
    t[i / 5] = static_cast<uint8_t>(t[i / 5] + packed2_code(p) * kPow[i % 5]);
  }
  return t;
}

}  // namespace tern::gen
