// libFuzzer target: any bytes given to the artifact reader are either a valid
// artifact or an ArtifactError.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "tern/gen/artifact.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<uint8_t> bytes(data, data + size);
  try {
    const tern::gen::Artifact a = tern::gen::parse_artifact(bytes, "fuzz.tern");
    // What parses must serialize back to the same bytes (the format has one spelling),
    // unless it was written when the canonical spec text was different (older tern).
    if (a.spec_toml == tern::gen::to_toml(a.spec) && tern::gen::serialize_artifact(a) != bytes) __builtin_trap();
  } catch (const tern::gen::ArtifactError&) {
  }
  return 0;
}
