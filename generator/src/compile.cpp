// The policy compiler: packed2 encoding and the generated header (+ .S for incbin).
//
// Everything here is a pure function of the artifact and the options: no clock,
// no paths, no locale (numbers are formatted by hand or with "C"-locale-free
// snprintf conversions of integers), so the same input gives byte-identical output.

#include "tern/gen/compile.hpp"
#include "tern/gen/text.hpp"
#include "tern/gen/grid_nodes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "tern/checksum.hpp"
#include "tern/grid.hpp"
#include "tern/policy.hpp"

#ifndef TERN_VERSION
#define TERN_VERSION "unknown"
#endif

namespace tern::gen {
namespace {

constexpr size_t kMaxNameLength = 48;
constexpr size_t kArrayBytesPerLine = 16;
constexpr size_t kStringBytesPerLine = 64;

const char* kind_enumerator(AxisKind k) {
  switch (k) {
    case AxisKind::bounded: return "tern::AxisKind::bounded";
    case AxisKind::periodic: return "tern::AxisKind::periodic";
    case AxisKind::mirror: return "tern::AxisKind::mirror";
  }
  throw CompileError("internal error: unknown axis kind");
}

std::string dec(uint64_t v) { return std::to_string(v); }

// A double for comments: up to 10 significant digits, shortest form.
std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// A C string literal of printable ASCII; anything else as a 3-digit octal escape
// (which cannot swallow a following digit the way \x can).
std::string c_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c == '?') {
      out += "\\?";  // no trigraphs in any mode
    } else if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\%03o", c);
      out += buf;
    }
  }
  return out + "\"";
}

// Text made safe for a // comment line: control characters become '?', and a line
// never ends in a backslash (which would splice the next source line into the comment).
std::string comment_safe(const std::string& line) {
  std::string out;
  for (unsigned char c : line) out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
  while (!out.empty() && out.back() == ' ') out.pop_back();
  if (!out.empty() && out.back() == '\\') out += '|';
  return out;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string l = text.substr(start, end - start);
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(std::move(l));
    start = end + 1;
  }
  return lines;
}

const char* unit_of(const AxisSpec& a) {
  if (a.kind == AxisKind::bounded) return a.degrees ? "deg/s" : "rad/s";
  return a.degrees ? "deg" : "rad";
}

std::string pad(std::string s, size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

const char kHexDigits[] = "0123456789abcdef";

const char* encoding_enumerator(Encoding e) {
  const char* n = encoding_name(e);
  if (std::string_view(n) == "unknown") throw CompileError("internal error: unknown encoding");
  return n;
}

std::string table_comment(Encoding e) {
  switch (e) {
    case Encoding::packed2: return "// packed2: node i in byte i/4, bits 2*(i%4) (LSB first); 00 = 0, 01 = +1, 10 = -1.\n";
    case Encoding::base3: return "// base3: node i is base-3 digit i%5 (least significant first) of byte i/5; 0 = 0, 1 = +1, 2 = -1.\n";
    case Encoding::blocks:
      return "// blocks: header, level descriptors, then each level's entries (tern/formats.hpp); entries\n"
             "// 0 = 0, 1 = +1, 2 = -1 for a uniform sub-box, 3 + k for record k of the next level.\n";
    case Encoding::runs:
      return "// runs: header, row offsets, then per row along the last axis its first code (0 = 0, 1 = +1,\n"
             "// 2 = -1) and each later run's start and turn (tern/formats.hpp).\n";
  }
  throw CompileError("internal error: unknown encoding");
}

void verify(const Artifact& a, const GridSpec& g, uint64_t nodes, const std::string& name) {
  const std::string who = "artifact '" + a.spec.name + "'";
  if (nodes == 0 || nodes > std::numeric_limits<uint32_t>::max())
    throw CompileError(who + ": the grid has " + dec(nodes) +
                       " nodes; a compiled policy holds 1 to 4294967295 nodes; coarsen the grid and solve again");
  if (a.policy.size() != nodes)
    throw CompileError(who + ": the policy has " + dec(a.policy.size()) + " actions but the grid has " + dec(nodes) +
                       " nodes; the artifact is inconsistent: solve it again");
  size_t bad = 0, first = 0;
  for (size_t i = 0; i < a.policy.size(); ++i)
    if (a.policy[i] < -1 || a.policy[i] > 1) {
      if (bad++ == 0) first = i;
    }
  if (bad)
    throw CompileError(who + ": the policy holds " + dec(bad) + " action(s) outside -1, 0, +1 (the first at node " +
                       dec(first) + ": " + std::to_string(static_cast<int>(a.policy[first])) +
                       "); a ternary policy cannot encode them: solve the artifact again");
  for (const auto& [i, m] : mirror_pairs(g)) {
    if (a.policy[m] != -a.policy[i])
      throw CompileError(who + ": the policy breaks the mirror contract u(Mx) = -u(x): node " + dec(i) + " has " +
                         std::to_string(static_cast<int>(a.policy[i])) + " and its reflection, node " +
                         dec(static_cast<uint64_t>(m)) + ", has " +
                         std::to_string(static_cast<int>(a.policy[static_cast<size_t>(m)])) +
                         "; the lookup would steer differently on either side of the seam: solve it again");
  }
  const float torque = static_cast<float>(a.spec.torque);
  if (!(std::isfinite(torque) && torque > 0.0f))
    throw CompileError(who + ": torque " + num(a.spec.torque) + " is not a positive finite float; fix the spec");
  // The runtime's own check, on a view of a dummy table of the right size.
  std::vector<uint8_t> dummy(static_cast<size_t>(table_bytes_for(Encoding::packed2, nodes)), 0);
  const PolicyView v{&g, torque, Encoding::packed2, dummy.data(), static_cast<uint32_t>(dummy.size())};
  if (check_view(v) != Status::ok)
    throw CompileError(who + ": the grid fails the runtime's check_view (an axis outside the runtime's limits or "
                             "breaking the mirror contract of tern/grid.hpp), so policy '" +
                       name + "' could not be looked up; fix the spec's axes");
}

std::string banner_and_guard(const Artifact& a, const CompiledPolicy& c, const GridSpec& g, uint64_t hash) {
  const std::string ns = "tern_policy_" + c.name;
  std::string h;
  h += "// " + ns + ": the ternary policy " + comment_safe(c_string(a.spec.name)) + ", generated by tern " +
       TERN_VERSION + " (`tern compile`).\n";
  h += "// DO NOT EDIT: regenerate it from its artifact instead (tern compile ARTIFACT -o HEADER --name " + c.name +
       ").\n";
  h += "//\n";
  h += "// Policy format " + std::to_string(TERN_FORMAT_VERSION) + ", encoding " + table_format_name(c.format) +
       ", spec hash " + "0x" + hex64(hash) + ",\n";
  h += "// solved by tern " + comment_safe(a.generator_version) + " (" + dec(a.sweeps) + " sweeps, " +
       (a.converged ? "converged" : "NOT converged") + ").\n";
  std::string shape;
  for (uint32_t d = 0; d < g.dims; ++d) shape += (d ? " x " : "") + dec(g.axis[d].count);
  h += "// Grid: " + dec(c.nodes) + " nodes (" + shape + "), last axis fastest";
  h += mirror_axis(g) >= 0 ? "; the mirror axis is stored over [0, pi]\n// only, the other half is its reflection x -> -x with the action negated.\n"
                           : ".\n";
  size_t width = 4;
  for (const AxisSpec& ax : a.spec.axes) width = std::max(width, comment_safe(ax.name).size());
  for (size_t d = 0; d < a.spec.axes.size(); ++d) {
    const AxisSpec& ax = a.spec.axes[d];
    const char* u = unit_of(ax);
    h += "//   axis " + dec(d) + "  " + pad(comment_safe(ax.name), width) + "  " + pad(axis_kind_name(ax.kind), 8) + "  " +
         num(ax.min) + " .. " + num(ax.max) + " " + u + ", step " + num(ax.step) + " " + u + " (" +
         dec(ax.count()) + " nodes)\n";
  }
  h += "// Actions: -torque, 0, +torque with torque = " + num(a.spec.torque) + ". Table: " + dec(c.table.size()) +
       " bytes (" + table_storage_name(c.storage) + " form).\n";
  if (c.format != TableFormat::packed2) {
    h += "// Encoding: " + comment_safe(c.layout) + " (see tern/formats.hpp).\n";
    h += c.exact ? "// Every node decodes to the artifact's own action.\n"
         : a.spec.admissible_holds
             ? "// Every node decodes to one of its admissible actions (at most admissible_holds slower than the best),\n"
               "// chosen to compress; `tern compile --lossless` keeps the artifact's own actions.\n"
             : "// Every node decodes to one of its admissible actions (Q within admissible_delta of the best),\n"
               "// chosen to compress; `tern compile --lossless` keeps the artifact's own actions.\n";
    if (!c.exact && !a.spec.care.empty())
      h += "// Care region ([care]): those margins hold where the nominal closed loop goes from the plant's start\n"
           "// box; elsewhere a node may decode to any action. Started or pushed far from there, the table is not\n"
           "// the policy.\n";
  }
  h += "//\n";
  h += "// Use:  const tern::Action a = " + ns + "::lookup(state);  // = tern::lookup<" + ns + "::kView>(state)\n";
  h += "//   state[i] is axis i in rad (angles) or rad/s (velocities); a.sign is -1, 0 or +1, a.torque is\n";
  h += "//   a.sign * torque, a.status says ok, clamped or invalid (see tern/policy.hpp for edge inputs).\n";
  h += "//   The compiled lookup: the view checked once at compile time, the axis loops unrolled; the same\n";
  h += "//   result, bit for bit, as the generic tern::lookup(" + ns + "::kView, state).\n";
  if (c.storage == TableStorage::incbin) {
    h += "// The table is not in this header: " + c.incbin_file + " holds it and the assembly file beside this\n";
    h += "// header puts it in .rodata. Add that .S to the build with this folder on the include path (-I).\n";
  }
  h += "//\n";
  h += "// The spec (canonical TOML):\n";
  for (const std::string& l : split_lines(a.spec_toml.empty() ? to_toml(a.spec) : a.spec_toml))
    h += comment_safe("//   " + l) + "\n";
  h += "\n";
  const std::string guard = "TERN_POLICY_" + c.name + "_HPP";
  h += "#ifndef " + guard + "\n#define " + guard + "\n\n";
  h += "#include \"tern/policy.hpp\"\n\n";
  const std::string v = std::to_string(TERN_FORMAT_VERSION);
  h += "#ifndef TERN_FORMAT_VERSION\n";
  h += "#error \"" + ns + ": tern/policy.hpp did not define TERN_FORMAT_VERSION; this header needs the tern runtime " +
       "of tern " + TERN_VERSION + " (policy format " + v + ")\"\n";
  h += "#endif\n";
  h += "static_assert(TERN_FORMAT_VERSION == " + v + ",\n";
  h += "              \"" + ns + " was generated for tern policy format " + v +
       ", but the tern runtime it is compiled against reads \"\n";
  h += "              \"a different format. Regenerate this header with the tern tool that matches the runtime \"\n";
  h += "              \"(tern compile ARTIFACT -o HEADER), or build against the runtime of tern " TERN_VERSION ".\");\n";
  h += "#if TERN_FORMAT_VERSION == " + v + "\n\n";
  return h;
}

// A blocks table's level descriptors as a tern::fmt::BlocksPlan literal (what the
// runtime's fmt::blocks_plan() reads from the table): the compiled lookup folds it in,
// also when the table itself is outside the header (incbin).
std::string blocks_plan_source(const std::vector<uint8_t>& t, const GridSpec& g) {
  const fmt::BlocksPlan p = fmt::blocks_plan(t.data(), t.size(), g.dims, axis_counts(g).n);
  if (p.levels == 0u) throw CompileError("internal error: the blocks table has no valid plan");
  auto hex = [](uint32_t v) {
    char b[16];
    std::snprintf(b, sizeof b, "0x%xu", v);
    return std::string(b);
  };
  std::string h;
  h += "// The table's level descriptors, parsed (tern::fmt::BlocksPlan, tern/formats.hpp): the compiled\n";
  h += "// lookup folds them into constants. Per level: split bits per axis (nibbles), entry or record-number\n";
  h += "// width, kind (0 plain, 1 tagged), records, array offset and bytes; tagged: each class's first record\n";
  h += "// and first bit. check_view(kView) holds it to the table's own descriptors.\n";
  h += "inline constexpr tern::fmt::BlocksPlan kBlocksPlan = {" + dec(p.levels) + "u, " + hex(p.axis_bits) + ", {\n";
  for (uint32_t l = 0; l < p.levels; ++l) {
    const fmt::BlocksLevelPlan& v = p.level[l];
    h += "    {" + hex(v.shifts) + ", " + dec(v.width) + "u, " + dec(v.kind) + "u, " + dec(v.records) + "u, " + dec(v.base) +
         "u, " + dec(v.bytes) + "u";
    if (v.kind == fmt::kBlocksTagged) {
      const uint32_t classes = (1u << fmt::detail::fanout_bits_of(v.shifts)) + 1u;
      std::string first, bit;
      for (uint32_t k = 0; k < classes; ++k) {
        first += (k ? ", " : "") + dec(v.class_first[k]) + "u";
        bit += (k ? ", " : "") + dec(v.class_bit[k]) + "u";
      }
      h += ",\n     {" + first + "},\n     {" + bit + "}";
    }
    h += "},\n";
  }
  h += "}};\n";
  return h;
}

std::string body(const Artifact& a, const CompiledPolicy& c, const GridSpec& g, uint64_t hash) {
  const std::string ns = "tern_policy_" + c.name;
  std::string h;
  h += "namespace " + ns + " {\n\n";
  h += "inline constexpr uint32_t kFormatVersion = " + std::to_string(TERN_FORMAT_VERSION) + "u;\n";
  h += "inline constexpr char kName[] = " + c_string(c.name) + ";\n";
  h += "inline constexpr char kGeneratorVersion[] = " + c_string(TERN_VERSION) + ";\n";
  h += "inline constexpr uint64_t kSpecHash = 0x" + hex64(hash) + "ull;\n\n";
  h += "inline constexpr uint32_t kDims = " + dec(g.dims) + "u;\n";
  h += "inline constexpr const char* kAxisNames[kDims] = {";
  for (uint32_t d = 0; d < g.dims; ++d) h += (d ? ", " : "") + c_string(a.spec.axes[d].name);
  h += "};\n";
  h += "// Per axis: min, step (rad or rad/s, exact floats), node count, kind; unused axes are zero.\n";
  h += "inline constexpr tern::GridSpec kGrid = {" + dec(g.dims) + "u, {\n";
  for (uint32_t d = 0; d < static_cast<uint32_t>(kMaxAxes); ++d) {
    if (d < g.dims) {
      const Axis& x = g.axis[d];
      const AxisSpec& ax = a.spec.axes[d];
      std::string row = "    {" + hex_float_literal(x.min) + ", " + hex_float_literal(x.step) + ", " + dec(x.count) +
                        "u, " + kind_enumerator(x.kind) + "},";
      h += pad(row, 72) + "  // " + comment_safe(ax.name) + ": min " + num(ax.min) + " " + unit_of(ax) + ", step " +
           num(ax.step) + " " + unit_of(ax) + "\n";
    } else {
      h += pad("    {0x0p+0f, 0x0p+0f, 0u, tern::AxisKind::bounded},", 72) + "  // unused\n";
    }
  }
  h += "}};\n";
  h += "inline constexpr float kTorque = " + hex_float_literal(static_cast<float>(a.spec.torque)) + ";  // " +
       num(a.spec.torque) + "\n";
  h += std::string("inline constexpr tern::Encoding kEncoding = tern::Encoding::") + encoding_enumerator(c.encoding) + ";\n";
  h += "inline constexpr uint32_t kNodes = " + dec(c.nodes) + "u;\n";
  h += "inline constexpr uint32_t kTableBytes = " + dec(c.table.size()) + "u;\n";
  if (c.worst_compiled > 0u) {  // only with --embedded-results: other headers stay byte-identical
    h += "// Worst case on the Cortex-M4F, measured (QEMU instruction counts, tools/embedded.sh; this very table):\n"
         "// tern::lookup<kView> (compiled nearest) takes at most " + dec(c.worst_compiled) + " instructions over " +
         dec(c.worst_states) + " states (" + c.worst_records + ").\n";
    if (c.worst_fixed > 0u)
      h += "// The fixed-point lookup (tern/fixed.hpp): at most " + dec(c.worst_fixed) + " instructions.\n";
    h += "// Cycles add flash wait states and the FPU's divide latency to these counts (docs/embedded.md).\n";
    h += "inline constexpr uint32_t kWorstInstructionsM4F = " + dec(c.worst_compiled) + "u;\n";
  }
  if (a.spec.robust.delay > 0)  // only then: headers of specs without [robust] delay stay byte-identical
    h += "// The actuation delay this policy was made for ([robust] delay): look the action up at the state\n"
         "// predicted over it (tern::fw::DelayPredictor, tern/fw/predictor.hpp).\n"
         "inline constexpr uint64_t kActuationDelayNs = " +
         std::to_string(static_cast<uint64_t>(std::llround(a.spec.robust.delay * 1e9))) + "u;\n";
  h += "\n";

  const std::vector<uint8_t>& t = c.table;
  switch (c.storage) {
    case TableStorage::array: {
      h += table_comment(c.encoding);
      h += "alignas(16) inline constexpr uint8_t kTable[kTableBytes] = {\n";
      std::string line;
      for (size_t i = 0; i < t.size(); ++i) {
        if (i % kArrayBytesPerLine == 0) line = "   ";
        line += " 0x";
        line += kHexDigits[t[i] >> 4];
        line += kHexDigits[t[i] & 15];
        line += ',';
        if (i % kArrayBytesPerLine == kArrayBytesPerLine - 1 || i + 1 == t.size()) h += line + "\n";
      }
      h += "};\n";
      break;
    }
    case TableStorage::string: {
      h += table_comment(c.encoding);
      h += "// One string literal (read-only data, fast to compile); the array holds one more byte than\n";
      h += "// kTableBytes, the literal's terminating NUL.\n";
      h += "alignas(16) inline constexpr uint8_t kTable[kTableBytes + 1u] =\n";
      std::string line;
      for (size_t i = 0; i < t.size(); ++i) {
        if (i % kStringBytesPerLine == 0) line = "    \"";
        line += "\\x";
        line += kHexDigits[t[i] >> 4];
        line += kHexDigits[t[i] & 15];
        if (i % kStringBytesPerLine == kStringBytesPerLine - 1 || i + 1 == t.size()) h += line + "\"\n";
      }
      h += "    ;\n";
      break;
    }
    case TableStorage::incbin: {
      const std::string sym = ns + "_table";
      h += "// Defined by the assembly file generated beside this header (.incbin of " + c.incbin_file + ").\n";
      h += "extern \"C\" const uint8_t " + sym + "[kTableBytes];\n";
      h += "inline constexpr const uint8_t (&kTable)[kTableBytes] = " + sym + ";\n";
      break;
    }
    case TableStorage::automatic: throw CompileError("internal error: unresolved table form");
  }
  h += "\n";
  if (c.encoding == Encoding::blocks) {
    h += blocks_plan_source(t, g);
    h += "inline constexpr tern::PolicyView kView = {&kGrid, kTorque, kEncoding, kTable, kTableBytes, &kBlocksPlan};\n\n";
  } else {
    h += "inline constexpr tern::PolicyView kView = {&kGrid, kTorque, kEncoding, kTable, kTableBytes};\n\n";
  }
  h += "static_assert(tern::grid_size(kGrid) == kNodes, \"" + ns + ": kGrid and kNodes disagree; regenerate this header\");\n";
  // A blocks or runs table declares its size in its own header, which a static_assert
  // can read only when the table is in this header (not incbin).
  const bool reads_table = c.encoding == Encoding::blocks || c.encoding == Encoding::runs;
  if (!reads_table) {
    h += "static_assert(tern::table_bytes_for(kEncoding, kNodes) == kTableBytes,\n";
    h += "              \"" + ns + ": kTableBytes does not fit kNodes; regenerate this header\");\n";
  } else if (c.storage != TableStorage::incbin) {
    h += "static_assert(tern::encoded_table_bytes(kView) == kTableBytes,\n";
    h += "              \"" + ns + ": the table's own header disagrees with kTableBytes; regenerate this header\");\n";
  }
  if (c.storage == TableStorage::string)
    h += "static_assert(sizeof(kTable) == kTableBytes + 1u, \"" + ns + ": the table literal has the wrong length; regenerate this header\");\n";
  if (!reads_table || c.storage != TableStorage::incbin) {
    h += "static_assert(tern::check_view(kView) == tern::Status::ok,\n";
    h += "              \"" + ns + ": the runtime cannot use this policy (tern::check_view); regenerate this header\");\n\n";
  } else {
    h += "// The table is outside this header, so its own header cannot be checked at compile time:\n";
    h += "// call tern::check_view(kView) once at start-up (Status::ok, or do not use the policy).\n\n";
  }
  h += "// The action for a state: tern::lookup<kView>, the compiled lookup (see tern/policy.hpp);\n";
  h += "// always inlined, so that a constant mode links only that mode's code.\n";
  h += "TERN_ALWAYS_INLINE constexpr tern::Action lookup(const float* state,\n";
  h += "                                                 tern::LookupMode mode = tern::LookupMode::nearest) noexcept {\n";
  h += "  return tern::lookup<kView>(state, mode);\n";
  h += "}\n\n";
  h += "}  // namespace " + ns + "\n\n";
  h += "#endif  // TERN_FORMAT_VERSION == " + std::to_string(TERN_FORMAT_VERSION) + "\n";
  h += "#endif  // TERN_POLICY_" + c.name + "_HPP\n";
  return h;
}

std::string assembly(const Artifact& a, const CompiledPolicy& c, uint64_t hash) {
  const std::string ns = "tern_policy_" + c.name;
  const std::string sym = ns + "_table";
  const std::string n = dec(c.table.size());
  std::string s;
  s += "/* " + sym + ": the table of the ternary policy " + comment_safe(c_string(a.spec.name)) + ",\n";
  s += "   generated by tern " TERN_VERSION " (`tern compile --table-form incbin`). DO NOT EDIT.\n";
  s += "   Policy format " + std::to_string(TERN_FORMAT_VERSION) + ", encoding " + table_format_name(c.format) + ", spec hash " +
       "0x" + hex64(hash) + ", " + n + " bytes.\n";
  s += "   Assemble with the folder of " + c.incbin_file + " on the include path (-I DIR); the table\n";
  s += "   lands in a read-only section (flash), aligned to 16 bytes. */\n";
  s += "\t.section .rodata." + ns + ",\"a\",%progbits\n";
  s += "\t.balign 16\n";
  s += "\t.global " + sym + "\n";
  s += "\t.type " + sym + ", %object\n";
  s += "\t.size " + sym + ", " + n + "\n";
  s += sym + ":\n";
  s += "\t.incbin \"" + c.incbin_file + "\"\n";
  s += "\t.if . - " + sym + " - " + n + "\n";
  s += "\t.error \"" + c.incbin_file + " is not the " + n + "-byte table of " + ns +
       ": regenerate the header, .S and .bin together\"\n";
  s += "\t.endif\n";
  s += "#if defined(__ELF__)\n";
  s += "\t.section .note.GNU-stack,\"\",%progbits\n";
  s += "#endif\n";
  return s;
}

}  // namespace

const char* table_storage_name(TableStorage f) {
  switch (f) {
    case TableStorage::automatic: return "auto";
    case TableStorage::array: return "array";
    case TableStorage::string: return "string";
    case TableStorage::incbin: return "incbin";
  }
  return "unknown";
}

std::optional<TableStorage> parse_table_storage(std::string_view text) {
  for (TableStorage f : {TableStorage::automatic, TableStorage::array, TableStorage::string, TableStorage::incbin})
    if (text == table_storage_name(f)) return f;
  return std::nullopt;
}

TableStorage resolve_table_storage(TableStorage requested, size_t table_bytes) {
  if (requested != TableStorage::automatic) return requested;
  return table_bytes <= kArrayStorageMaxBytes ? TableStorage::array : TableStorage::string;
}

std::string default_policy_name(const ProblemSpec& spec) {
  std::string out;
  for (unsigned char c : spec.name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (ok) out += static_cast<char>(c);
    else if (!out.empty() && out.back() != '_') out += '_';
  }
  while (!out.empty() && out.back() == '_') out.pop_back();
  if (out.empty()) return "policy";
  if (out[0] >= '0' && out[0] <= '9') out = "p_" + out;
  if (out.size() > kMaxNameLength) {
    out.resize(kMaxNameLength);
    while (out.back() == '_') out.pop_back();
  }
  return out;
}

void validate_policy_name(const std::string& name) {
  const std::string hint = " (got \"" + name + "\"); e.g. --name acrobot or --name pendulum_v2";
  if (name.empty()) throw CompileError("the policy name is empty; give a C identifier" + hint);
  if (name.size() > kMaxNameLength)
    throw CompileError("the policy name is longer than " + dec(kMaxNameLength) + " characters" + hint);
  const char c0 = name[0];
  if (!((c0 >= 'a' && c0 <= 'z') || (c0 >= 'A' && c0 <= 'Z')))
    throw CompileError("the policy name must start with a letter" + hint);
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
    if (!ok)
      throw CompileError("the policy name may only hold letters, digits and '_' (it names namespace tern_policy_<name>)" +
                         hint);
  }
  if (name.find("__") != std::string::npos)
    throw CompileError("the policy name must not contain \"__\" (such identifiers are reserved in C++)" + hint);
}

std::vector<uint8_t> encode_packed2(const std::vector<int8_t>& policy) {
  std::vector<uint8_t> t(static_cast<size_t>(table_bytes_for(Encoding::packed2, policy.size())), 0);
  for (size_t i = 0; i < policy.size(); ++i) {
    const int8_t p = policy[i];
    if (p < -1 || p > 1)
      throw std::invalid_argument("encode_packed2: action " + std::to_string(static_cast<int>(p)) + " at node " +
                                  dec(i) + " is not -1, 0 or +1");
    const uint32_t node = static_cast<uint32_t>(i);
    t[packed2_byte(node)] |= static_cast<uint8_t>(packed2_code(p) << packed2_shift(node));
  }
  return t;
}

std::vector<int8_t> decode_packed2(const std::vector<uint8_t>& table, size_t nodes) {
  if (table_bytes_for(Encoding::packed2, nodes) > table.size())
    throw std::invalid_argument("decode_packed2: a table of " + dec(table.size()) + " bytes cannot hold " + dec(nodes) +
                                " nodes");
  std::vector<int8_t> out(nodes);
  for (size_t i = 0; i < nodes; ++i) {
    const uint32_t node = static_cast<uint32_t>(i);
    const uint32_t code = (static_cast<uint32_t>(table[packed2_byte(node)]) >> packed2_shift(node)) & 3u;
    out[i] = code == kCodePos ? 1 : code == kCodeNeg ? -1 : 0;
  }
  return out;
}

// The Cortex-M4F worst cases of the measured records of c's own table (same size and
// FNV-1a: measurements of another table, or of this one before it changed, never count).
// The same table may be measured by several images (its array, string and incbin forms):
// the worst over all of them, the states counted once per state set (record kind).
void take_worst_case(const std::vector<MeasuredLookup>& measured, CompiledPolicy* c) {
  const uint32_t fnv = fnv1a32(c->table.data(), c->table.size());
  std::vector<std::pair<std::string, uint32_t>> sets;  // record kind -> states, in first-seen order
  for (const MeasuredLookup& m : measured) {
    if (m.cpu != "cortex-m4f" || m.table_bytes != c->table.size() || m.table_fnv1a != fnv) continue;
    if (m.mode == "compiled") {
      c->worst_compiled = std::max(c->worst_compiled, m.instr_max);
      auto s = std::find_if(sets.begin(), sets.end(), [&](const auto& e) { return e.first == m.record; });
      if (s == sets.end()) sets.emplace_back(m.record, m.states);
      else s->second = std::max(s->second, m.states);
    } else if (m.mode == "fixed") {
      c->worst_fixed = std::max(c->worst_fixed, m.instr_max);
    }
  }
  for (const auto& [record, states] : sets) {
    c->worst_states += states;
    c->worst_records += (c->worst_records.empty() ? "" : ", ") + record;
  }
  if (c->worst_compiled == 0u) {
    char sum[16];
    std::snprintf(sum, sizeof sum, "%08x", fnv);
    throw CompileError("the embedded results hold no Cortex-M4F measurement of the compiled lookup of this table (" +
                       dec(c->table.size()) + " bytes, FNV-1a " + sum +
                       "): build and run the bench image with this very table (tools/embedded.sh), then compile again");
  }
}

CompiledPolicy compile_policy(const Artifact& a, const CompileOptions& options) {
  CompiledPolicy c;
  c.name = options.name.empty() ? default_policy_name(a.spec) : options.name;
  validate_policy_name(c.name);
  validate(a.spec);  // throws SpecError for a spec that could not have been solved
  const GridSpec g = grid_of(a.spec);
  const uint64_t nodes = node_count(a.spec);
  verify(a, g, nodes, c.name);
  c.nodes = static_cast<uint32_t>(nodes);
  if (options.format == TableFormat::packed2) {
    c.table = encode_packed2(a.policy);  // the reference path, as before
  } else {
    std::vector<uint8_t> masks;
    try {
      masks = action_masks(a.policy, a.admissible, options.lossless);
    } catch (const std::invalid_argument& e) {
      throw CompileError("artifact '" + a.spec.name + "': " + e.what());
    }
    EncodedTable t = encode_table(g, a.policy, masks, options.format);
    c.format = t.format;
    c.encoding = t.encoding;
    c.exact = t.exact;
    c.layout = t.layout;
    c.table = std::move(t.bytes);
  }
  c.storage = resolve_table_storage(options.table_storage, c.table.size());
  if (c.storage == TableStorage::incbin) {
    c.incbin_file = options.incbin_file.empty() ? "policy_" + c.name + ".bin" : options.incbin_file;
    for (char ch : c.incbin_file)
      if (ch == '"' || ch == '\\' || ch == '\n' || static_cast<unsigned char>(ch) < 0x20)
        throw CompileError("the incbin file name \"" + c.incbin_file +
                           "\" holds a quote, backslash or control character; pick a plain file name");
  }
  if (!options.measured.empty()) take_worst_case(options.measured, &c);
  const uint64_t hash = a.spec_hash ? a.spec_hash : spec_hash(a.spec);
  c.header = banner_and_guard(a, c, g, hash) + body(a, c, g, hash);
  if (c.storage == TableStorage::incbin) c.assembly = assembly(a, c, hash);
  return c;
}

std::string generate_header(const Artifact& a, const CompileOptions& options) {
  return compile_policy(a, options).header;
}

}  // namespace tern::gen
