// libFuzzer target: any text given to the spec parser is either a valid spec or a
// SpecError; nothing else (no crash, no other exception, no sanitizer report).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "tern/gen/spec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const tern::gen::ProblemSpec s = tern::gen::parse_spec(text, "fuzz.toml");
    // A spec that parses must print and re-parse to itself.
    const std::string t = tern::gen::to_toml(s);
    if (tern::gen::to_toml(tern::gen::parse_spec(t, "canonical")) != t) __builtin_trap();
  } catch (const tern::gen::SpecError&) {
  }
  return 0;
}
