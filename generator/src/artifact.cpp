// The .tern artifact (in the container of container.hpp), .npy export and atomic file writes.
//
// Sections:
//   meta        text, one "key=value\n" line per key in this order:
//               generator_version (printable ASCII), sweeps (decimal u32),
//               converged (true|false), spec_hash (16 lowercase hex digits)
//   spec        text, the canonical TOML of the spec (to_toml)
//   values      f32 per node (IEEE-754 bits, little-endian)
//   policy      i8 per node, in {-1, 0, +1}
//   admissible  u8 per node, kAdmit* bits; present only when non-empty
//   log         SweepRecord per sweep: u32 sweep, f32 max_delta, u32 changed (12 bytes)

#include "tern/gen/artifact.hpp"
#include "tern/gen/container.hpp"
#include "tern/gen/text.hpp"
#include "tern/checksum.hpp"


#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>
#include <string_view>

namespace tern::gen {
namespace {

constexpr const char* kRegenerate = "regenerate it with `tern solve`";

// Indices into kSections.
enum Kind : size_t { kMeta, kSpec, kValues, kPolicy, kAdmissible, kLog };
// The values take zstd level 3: the acrobot's 121 MB compress to 35.13 MB at level 3 and
// 35.11 MB at 9 (acrobot-small's: 0.5% more at 3) in a third of the time; grids with long
// runs of equal values lose more in ratio and little in bytes (pendulum-4d's 62 KB against
// 32 KB). The policy and admissible sets keep level 9 (at 3 the acrobot's policy is 28%
// larger), and are compressed beside the values (write_container).
constexpr SectionKind kSections[] = {
    {"meta", Dtype::kText, true},        {"spec", Dtype::kText, true},
    {"values", Dtype::kF32, true, 3},    {"policy", Dtype::kI8, true},
    {"admissible", Dtype::kU8, false},   {"log", Dtype::kSweepRecords, true},
};

std::string explain(const std::string& origin, Flaw flaw, const std::string& detail) {
  switch (flaw) {
    case Flaw::kForeign:
      return origin + ": not a tern artifact (" + detail + "); expected a .tern file written by `tern solve`";
    case Flaw::kTooLarge:
      return origin + ": " + detail + ", not a plausible tern artifact";
    case Flaw::kTruncated:
      return origin + ": " + detail +
             "; the file was cut short (interrupted write or copy?): copy it again or " + kRegenerate;
    case Flaw::kVersion:
      return origin + ": " + detail + "; " + kRegenerate + " from its spec";
    case Flaw::kCorrupt:
      break;
  }
  return origin + ": " + detail + "; " + kRegenerate;
}

// The \x1a and \n of the magic catch text-mode mangling. zstd level 9 (the values: 3,
// above): an artifact is written once and shipped, so size beats speed.
constexpr ContainerFormat kFormat = {
    {'T', 'E', 'R', 'N', 0x1a, '\n', 0, 0}, kArtifactVersion, "artifact",
    kSections, sizeof kSections / sizeof kSections[0], 9, explain};

// grid_size(grid_of(spec)), computed without uint32 overflow; 0 if the grid is unusable.
uint64_t grid_nodes(const ProblemSpec& spec) {
  const GridSpec g = grid_of(spec);
  if (g.dims < 1 || g.dims != spec.axes.size()) return 0;
  uint64_t n = 1;
  for (uint32_t d = 0; d < g.dims; ++d) {
    n *= g.axis[d].count;
    if (n == 0 || n > std::numeric_limits<uint32_t>::max()) return 0;
  }
  return n;
}

// The writer refuses anything the reader would reject, so that a bug in a caller
// shows up when the artifact is made, not when it is loaded onto a device.
uint64_t check_writable(const Artifact& a, const std::string& toml, uint64_t hash) {
  auto bad = [](const std::string& what) {
    throw std::invalid_argument("cannot serialize artifact: " + what);
  };
  if (a.generator_version.empty() || !printable_ascii(a.generator_version) ||
      a.generator_version.size() > 256)
    bad("generator_version must be 1..256 printable ASCII characters");
  if (!a.spec_toml.empty() && a.spec_toml != toml)
    bad("spec_toml is not to_toml(spec); leave it empty or set it from the spec");
  if (a.spec_hash != 0 && a.spec_hash != hash)
    bad("spec_hash is not spec_hash(spec); leave it 0 or set it from the spec");
  if (toml.size() > kMaxTextSection) bad("spec TOML is larger than 1 MiB");
  const uint64_t n = grid_nodes(a.spec);
  if (n == 0) bad("the spec's grid is empty or larger than 2^32 nodes");
  if (a.values.size() != n)
    bad("values has " + std::to_string(a.values.size()) + " entries, the grid has " +
        std::to_string(n) + " nodes");
  if (a.policy.size() != n)
    bad("policy has " + std::to_string(a.policy.size()) + " entries, the grid has " +
        std::to_string(n) + " nodes");
  if (!a.admissible.empty() && a.admissible.size() != n)
    bad("admissible has " + std::to_string(a.admissible.size()) +
        " entries, the grid has " + std::to_string(n) + " nodes (or leave it empty)");
  for (size_t i = 0; i < a.values.size(); ++i)
    if (!std::isfinite(a.values[i])) bad("value at node " + std::to_string(i) + " is not finite");
  for (size_t i = 0; i < a.policy.size(); ++i)
    if (a.policy[i] < -1 || a.policy[i] > 1)
      bad("policy at node " + std::to_string(i) + " is " + std::to_string(a.policy[i]) +
          ", not -1, 0 or +1");
  for (size_t i = 0; i < a.admissible.size(); ++i)
    if (a.admissible[i] > (kAdmitNeg | kAdmitZero | kAdmitPos))
      bad("admissible bits at node " + std::to_string(i) + " are " +
          std::to_string(a.admissible[i]) + ", more than kAdmit* allows");
  return n;
}

std::string meta_text(const Artifact& a, uint64_t hash) {
  return "generator_version=" + a.generator_version + "\n" +
         "sweeps=" + std::to_string(a.sweeps) + "\n" +
         "converged=" + (a.converged ? "true" : "false") + "\n" +
         "spec_hash=" + hex64(hash) + "\n";
}

}  // namespace

// ---------------------------------------------------------------------------

std::vector<uint8_t> serialize_artifact(const Artifact& a) {
  const std::string toml = to_toml(a.spec);
  const uint64_t hash = spec_hash(a.spec);
  check_writable(a, toml, hash);

  const std::string meta = meta_text(a, hash);
  std::vector<SectionData> secs;
  secs.push_back({kMeta, {meta.begin(), meta.end()}});
  secs.push_back({kSpec, {toml.begin(), toml.end()}});
  secs.push_back(f32_section(kValues, a.values));
  secs.push_back(byte_section(kPolicy, a.policy));
  if (!a.admissible.empty()) secs.push_back(byte_section(kAdmissible, a.admissible));
  secs.push_back({kLog, sweep_record_bytes(a.log)});
  return write_container(kFormat, secs);
}

Artifact parse_artifact(const std::vector<uint8_t>& bytes, const std::string& origin) {
  const ContainerReader file(kFormat, bytes, origin);

  // Meta and spec first: the spec fixes the sizes of the large sections, which are
  // checked before those are decompressed.
  Artifact a;
  uint64_t meta_hash = 0;
  read_meta_text(file, file.decompress(kMeta),
                 {"generator_version", "sweeps", "converged", "spec_hash"},
                 [&](size_t key, std::string_view value) {
                   switch (key) {
                     case 0: a.generator_version = std::string(value); return !value.empty();
                     case 1: return parse_u32(value, &a.sweeps);
                     case 2: a.converged = value == "true"; return value == "true" || value == "false";
                     default: return parse_hex64(value, &meta_hash);
                   }
                 });
  {
    const std::vector<uint8_t> raw = file.decompress(kSpec);
    a.spec_toml.assign(raw.begin(), raw.end());
  }
  try {
    a.spec = parse_spec(a.spec_toml, origin + " (embedded spec)");
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    file.fail(std::string("the embedded spec does not parse: ") + e.what());
  }
  // The hash is that of the stored text (spec_hash = FNV-1a of to_toml at write time),
  // not of today's canonical form: an artifact stays readable when a later tern adds
  // a spec key (with a default) and so prints the canonical TOML differently.
  a.spec_hash = fnv1a64(reinterpret_cast<const uint8_t*>(a.spec_toml.data()), a.spec_toml.size());
  if (a.spec_hash != meta_hash)
    file.fail("spec hash in meta (" + hex64(meta_hash) + ") does not match the embedded spec (" +
              hex64(a.spec_hash) + "; file corrupted or edited)");
  const uint64_t n = grid_nodes(a.spec);
  if (n == 0) file.fail("the embedded spec's grid is empty or larger than 2^32 nodes");

  auto check_entries = [&](Kind k, uint64_t entry_size) {
    const uint64_t size = file.raw_size(k);
    if (size != n * entry_size)
      file.fail(std::string("section '") + kSections[k].name + "' holds " +
                std::to_string(size / entry_size) + " entries (" + std::to_string(size) +
                " bytes) but the spec's grid has " + std::to_string(n) + " nodes");
  };

  check_entries(kValues, 4);
  a.values = f32_values(file.decompress(kValues));
  for (size_t i = 0; i < a.values.size(); ++i)
    if (!std::isfinite(a.values[i])) file.fail("value at node " + std::to_string(i) + " is not finite");
  check_entries(kPolicy, 1);
  {
    const std::vector<uint8_t> raw = file.decompress(kPolicy);
    a.policy.resize(raw.size());
    for (size_t i = 0; i < a.policy.size(); ++i) {
      const int8_t p = static_cast<int8_t>(raw[i]);
      if (p < -1 || p > 1)
        file.fail("policy entry at node " + std::to_string(i) + " is " + std::to_string(p) +
                  ", not -1, 0 or +1");
      a.policy[i] = p;
    }
  }
  if (file.has(kAdmissible)) {
    check_entries(kAdmissible, 1);
    a.admissible = file.decompress(kAdmissible);
    for (size_t i = 0; i < a.admissible.size(); ++i)
      if (a.admissible[i] > (kAdmitNeg | kAdmitZero | kAdmitPos))
        file.fail("admissible bits at node " + std::to_string(i) + " are " +
                  std::to_string(a.admissible[i]) + ", beyond the three actions");
    // An empty admissible section is never written (absent means "none").
    if (a.admissible.empty()) file.fail("admissible section is present but empty");
  }
  if (file.raw_size(kLog) % kSweepRecordSize != 0)
    file.fail("log section size " + std::to_string(file.raw_size(kLog)) +
              " is not a whole number of 12-byte sweep records");
  a.log = sweep_records(file.decompress(kLog));
  return a;
}

Artifact make_artifact(const ProblemSpec& spec, SolveResult&& result) {
  Artifact a;
  a.generator_version = TERN_VERSION;
  a.spec = spec;
  a.spec_toml = to_toml(spec);
  a.spec_hash = spec_hash(spec);
  a.sweeps = result.sweeps;
  a.converged = result.converged;
  a.values = std::move(result.values);
  a.policy = std::move(result.policy);
  a.admissible = std::move(result.admissible);
  a.log = std::move(result.log);
  return a;
}

void write_artifact(const Artifact& a, const std::string& path) {
  const std::vector<uint8_t> bytes = serialize_artifact(a);
  write_file_atomic(path, bytes.data(), bytes.size());
}

Artifact read_artifact(const std::string& path) {
  return parse_artifact(read_container_file(kFormat, path), path);
}

void write_npy(const std::string& path, const std::vector<float>& data,
               const std::vector<uint32_t>& shape) {
  uint64_t n = 1;
  std::string dims;
  for (uint32_t d : shape) {
    n *= d;
    if (n > (uint64_t{1} << 40)) throw std::invalid_argument("write_npy: shape too large");
    dims += std::to_string(d) + ", ";
  }
  if (n != data.size())
    throw std::invalid_argument("write_npy: shape holds " + std::to_string(n) +
                                " elements, data has " + std::to_string(data.size()));
  // Python tuple syntax: "()", "(5,)", "(18, 72)".
  if (shape.size() == 1) dims.pop_back();                   // "5,"
  else if (shape.size() > 1) dims.resize(dims.size() - 2);  // "18, 72"
  std::string header =
      "{'descr': '<f4', 'fortran_order': False, 'shape': (" + dims + "), }";
  // npy v1.0: magic(6) + version(2) + u16 header length, then the header padded with
  // spaces and ended by '\n' so that the data starts on a multiple of 64 bytes.
  const size_t prefix = 10;
  size_t total = prefix + header.size() + 1;
  total = (total + 63) / 64 * 64;
  header.append(total - prefix - header.size() - 1, ' ');
  header.push_back('\n');
  if (header.size() > 0xffff) throw std::invalid_argument("write_npy: header too long");

  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  out.push_back(static_cast<uint8_t>(header.size() & 0xff));
  out.push_back(static_cast<uint8_t>(header.size() >> 8));
  out.insert(out.end(), header.begin(), header.end());
  out.reserve(out.size() + data.size() * 4);
  for (float v : data) put_u32(out, float_bits(v));
  write_file_atomic(path, out.data(), out.size());
}

}  // namespace tern::gen
