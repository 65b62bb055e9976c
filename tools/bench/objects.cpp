#include "bench/objects.hpp"

#include <algorithm>

#include "bench/process.hpp"

namespace tern::bench {
namespace {

// What a firmware build uses (cmake/TernFirmwareFlags.cmake), minus the target.
std::vector<std::string> size_flags() {
  std::vector<std::string> f = {"-std=c++17", "-Os", "-ffreestanding"};
  const std::string text = TERN_BENCH_FIRMWARE_FLAGS;
  for (size_t p = 0; p < text.size();) {
    const size_t q = std::min(text.find(' ', p), text.size());
    if (q > p) f.push_back(text.substr(p, q - p));
    p = q + 1;
  }
  f.insert(f.end(), {"-fno-asynchronous-unwind-tables", "-ffunction-sections", "-fdata-sections"});
  return f;
}
const std::vector<std::string> kSizeFlags = size_flags();

}  // namespace

std::optional<std::vector<Section>> compile_object(const Tools& t, const std::string& dir, const std::string& stem,
                                                   const std::string& source, std::vector<Symbol>* symbols,
                                                   std::vector<std::string>& notes) {
  const std::string cpp = dir + "/" + stem + ".cpp", obj = dir + "/" + stem + ".o";
  write_file(cpp, source);
  std::vector<std::string> argv = {t.cxx};
  argv.insert(argv.end(), kSizeFlags.begin(), kSizeFlags.end());
  argv.insert(argv.end(), {"-I", t.runtime_include, "-I", dir, "-c", cpp, "-o", obj});
  const Process c = run_process(argv, dir);
  if (!c.ok()) {
    notes.push_back("size object " + stem + " did not compile: " + tail(c.err, 300));
    return std::nullopt;
  }
  const Process s = run_process({t.size, "-A", obj}, dir);
  if (!s.ok()) {
    notes.push_back("size -A " + stem + ".o failed: " + tail(s.err, 200));
    return std::nullopt;
  }
  if (symbols && !t.nm.empty()) {
    const Process n = run_process({t.nm, "--size-sort", "-S", "-C", "--defined-only", obj}, dir);
    if (n.ok()) *symbols = parse_nm_sizes(n.out);
  }
  return parse_size_sections(s.out);
}

std::string lookup_tu(const std::string& header, const std::string& ns, const char* mode) {
  return "// tern bench: one lookup through the generated header " + header +
         "\n#include \"" + header + "\"\n"
         "extern \"C\" float tern_bench_lookup(const float* state) {\n"
         "  return tern::lookup(" + ns + "::kView, state, tern::LookupMode::" + mode + ").torque;\n}\n";
}

std::string runtime_tu(Encoding e) {
  const std::string enc = std::to_string(static_cast<unsigned>(e));
  return "// tern bench: the runtime alone, grid and table at run time, encoding " + std::string(encoding_name(e)) +
         "\n#include \"tern/policy.hpp\"\n"
         "extern \"C\" float tern_bench_runtime_nearest(const tern::GridSpec* g, const uint8_t* table, uint32_t bytes,\n"
         "                                              float torque, const float* state) {\n"
         "  const tern::PolicyView v{g, torque, static_cast<tern::Encoding>(" + enc + "), table, bytes};\n"
         "  return tern::lookup(v, state, tern::LookupMode::nearest).torque;\n}\n"
         "extern \"C\" float tern_bench_runtime_vote(const tern::GridSpec* g, const uint8_t* table, uint32_t bytes,\n"
         "                                           float torque, const float* state) {\n"
         "  const tern::PolicyView v{g, torque, static_cast<tern::Encoding>(" + enc + "), table, bytes};\n"
         "  return tern::lookup(v, state, tern::LookupMode::vote).torque;\n}\n";
}

}  // namespace tern::bench
