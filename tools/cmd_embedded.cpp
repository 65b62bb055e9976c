// `tern embedded`: the host side of the Cortex-M firmware image (embedded/, tools/embedded.sh).
//
//   tern embedded config ARTIFACT -o FILE [sim options]
//       writes the firmware image's plant and trial protocol (embedded/src/firmware_main.cpp
//       includes it): the plant's parameters, the seeds, the control period, the plant
//       step and everything else `tern sim ARTIFACT <options>` would use, as exact literals.
//   tern embedded check ARTIFACT LOG [--format F] [--lossless] [--table BIN] [sim options]
//       reads the image's output (the @image, @trial and @done lines it prints through
//       semihosting) and runs the host simulation (firmware_sim's Simulator) of the same
//       table, seeds and settings: the outcome of every trial (success, hold, start in
//       goal, height) must agree; the float differences (start state, t_goal, end state
//       in ulps) are listed. Exit 1 when an outcome differs.
//   tern embedded worst ARTIFACT -o FILE [--format F] [--lossless] [--table BIN] [--count N]
//       writes the bench image's worst-case states for the table: the nodes whose blocks
//       lookup reads the most levels, each also mirrored (none for other formats).
//
// The sim options are those of `tern sim` (firmware_sim/host/include/tern/sim/sim_cli.hpp),
// resolved the same way, so the image runs exactly the trials `tern sim` would.
#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "tern/sim/sim.hpp"
#include "tern/sim/sim_cli.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include "tern/gen/encode.hpp"
#include "tern/gen/grid_nodes.hpp"
#include "tern/gen/spec.hpp"
#include "tern/gen/text.hpp"
#include "tern/checksum.hpp"
#include "tern/policy.hpp"

namespace tern::cli {
namespace {

constexpr double kDeg = M_PI / 180.0;  // as generator/src/plants.cpp

struct EmbeddedArgs {
  std::string artifact, output, log, table, format = "packed2";
  bool lossless = false;
  int count = 64;  // worst: states written
  sim::SimCliOptions sim;
};

sim::SimSettings settings_for(const EmbeddedArgs& args, const gen::ProblemSpec& spec) {
  sim::SimSettings s;
  try {
    s = sim::resolve_sim_options(args.sim, spec);
    sim::check_settings(s, spec);
  } catch (const std::invalid_argument& e) {
    throw CommandError{kUsage, e.what()};
  }
  if (s.disturbance_rate > 0 || s.param_error > 0)
    throw CommandError{kUsage,
                       "the firmware image models the nominal plant only: --disturbance-* and --param-error are not "
                       "supported there"};
  return s;
}


// ---- config ----

// The settings' derived quantities, computed as Simulator::trial does.
struct Timing {
  uint64_t period_ns, per_tick, steps;
  double h;
};
Timing timing_of(const sim::SimSettings& s) {
  Timing t{};
  t.period_ns = fw::period_ns_from_hz(s.rate_hz);
  const double period = static_cast<double>(t.period_ns) * 1e-9;
  t.per_tick = static_cast<uint64_t>(std::max(1.0, std::ceil(period / s.plant_step - 1e-9)));
  t.h = period / static_cast<double>(t.per_tick);
  t.steps = static_cast<uint64_t>(std::llround(std::ceil(s.duration / t.h - 1e-9)));
  return t;
}

std::string image_config(const gen::Artifact& a, const std::string& artifact_path, const sim::SimSettings& s) {
  const gen::ProblemSpec& spec = a.spec;
  const size_t dims = spec.axes.size();
  const gen::PlantInfo* info = gen::find_plant(spec.plant);
  const gen::PlantVariant* variant = info ? info->variant(dims) : nullptr;
  if (!variant) throw CommandError{kBadInput, "the firmware image has no model of the plant '" + spec.plant + "'"};
  // The image builds the plant from the model's own declaration (plants::configure()),
  // with the spec's values: the registry's model, no copy of it.
  std::string plant = "using Plant = " + variant->image_type + "<tern::emb::ImageMath>;\n";
  const std::vector<double> values = gen::model_values(spec);
  std::string names;
  for (const auto& kv : spec.plant_params) names += (names.empty() ? "" : ", ") + kv.first;
  for (const auto& kv : spec.goal_params) names += (names.empty() ? "" : ", ") + kv.first;
  plant += "inline constexpr double kPlantValues[] = {";
  for (size_t i = 0; i < values.size(); ++i) plant += (i ? ", " : "") + gen::hex_float(values[i]);
  if (values.empty()) plant += "0.0";  // no zero-length arrays
  plant += "};  // " + (names.empty() ? std::string("none") : names) + " (spec units)\n";
  plant += "inline constexpr uint32_t kPlantValueCount = " + std::to_string(values.size()) + "u;\n";
  if (s.noise_angle > 0 || s.noise_velocity > 0)
    std::fprintf(stderr,
                 "tern embedded: note: the image draws sensor noise through newlib's log and cos, which may round "
                 "differently from the host's libm\n");
  const Timing t = timing_of(s);
  char hash[32];
  std::snprintf(hash, sizeof hash, "0x%016" PRIx64 "ull", a.spec_hash);
  auto angles = [&] {
    std::string o = "{";
    for (size_t d = 0; d < 4; ++d)
      o += std::string(d ? ", " : "") + (d < dims && spec.axes[d].kind != AxisKind::bounded ? "true" : "false");
    return o + "}";
  };
  auto arr4 = [&](const double* v) {
    std::string o = "{";
    for (size_t d = 0; d < 4; ++d) o += std::string(d ? ", " : "") + gen::hex_float(d < dims ? v[d] : 0.0);
    return o + "}";
  };
  std::string settings = sim::settings_line(spec, s, t.h);
  while (!settings.empty() && settings.back() == '\n') settings.pop_back();
  for (size_t p = 0; (p = settings.find('\n', p)) != std::string::npos; p += 4) settings.replace(p, 1, "\n// ");
  const bool has_height = spec.has_goal_param("height");
  std::string h;
  h += "// tern firmware image configuration: the plant and the trial protocol of\n";
  h += "//   tern sim " + artifact_path + " --trials " + std::to_string(s.trials) + " --seed " + std::to_string(s.seed) +
       " --lookup " + sim::lookup_name(s.lookup) + " ...\n";
  h += "// for embedded/src/firmware_main.cpp. Written by `tern embedded config`. DO NOT EDIT.\n";
  h += "// " + settings + "\n";
  h += "#pragma once\n\n#include <stdint.h>\n\n#include \"tern/emb/plants.hpp\"\n#include \"tern/policy.hpp\"\n#include \"" +
       info->header + "\"\n\n";
  if (s.rate_frac_bits >= 0)
    h += "// The fixed-point lookup (tern/fixed.hpp): angles as kEncoderCounts counts per turn, rates as\n"
         "// rad/s * 2^" + std::to_string(s.rate_frac_bits) + " (int32).\n#include \"tern/fixed.hpp\"\n#define TERN_IMAGE_FIXED_POINT " +
         std::to_string(s.rate_frac_bits) + "\n\n";
  h += "namespace tern_image {\n\n";
  h += "inline constexpr char kSpecName[] = \"" + spec.name + "\";\n";
  h += "inline constexpr uint64_t kSpecHash = " + std::string(hash) + ";\n";
  h += "inline constexpr uint32_t kDims = " + std::to_string(dims) + "u;\n";
  h += "inline constexpr bool kAngle[4] = " + angles() + ";\n";
  h += plant;
  h += "inline constexpr uint32_t kTrials = " + std::to_string(s.trials) + "u;\n";
  h += "inline constexpr uint64_t kSeed = " + std::to_string(s.seed) + "ull;\n";
  h += "inline constexpr tern::LookupMode kLookup = tern::LookupMode::" + std::string(sim::lookup_name(s.lookup)) + ";\n";
  h += "inline constexpr uint64_t kPeriodNs = " + std::to_string(t.period_ns) + "ull;  // " + gen::hex_float(s.rate_hz) + " Hz\n";
  h += "inline constexpr uint64_t kPerTick = " + std::to_string(t.per_tick) + "ull;  // plant steps per control period\n";
  h += "inline constexpr double kH = " + gen::hex_float(t.h) + ";  // plant step [s]\n";
  h += "inline constexpr uint64_t kSteps = " + std::to_string(t.steps) + "ull;  // plant steps per trial (" +
       gen::hex_float(s.duration) + " s)\n";
  h += "inline constexpr double kInitLo[4] = " + arr4(s.init_lo) + ";\n";
  h += "inline constexpr double kInitHi[4] = " + arr4(s.init_hi) + ";\n";
  h += "inline constexpr double kNoiseAngle = " + gen::hex_float(s.noise_angle) + ";  // [rad]\n";
  h += "inline constexpr double kNoiseVelocity = " + gen::hex_float(s.noise_velocity) + ";  // [rad/s]\n";
  h += "inline constexpr uint32_t kEncoderCounts = " + std::to_string(s.encoder_counts) + "u;\n";
  h += "inline constexpr uint32_t kDelayTicks = " + std::to_string(s.delay_ticks) + "u;\n";
  h += "inline constexpr uint32_t kMaxDelayTicks = " + std::to_string(sim::kMaxDelayTicks) + "u;\n";
  h += "inline constexpr double kBudgetS = " + gen::hex_float(s.budget) + ";\n";
  h += "inline constexpr double kHoldAngle = " + gen::hex_float(s.hold_angle) + ";\n";
  h += std::string("inline constexpr bool kHasHold = ") + (info->hold_axis >= 0 ? "true" : "false") + ";\n";
  h += "inline constexpr uint32_t kHoldAxis = " + std::to_string(std::max(0, info->hold_axis)) + "u;\n";
  double clip_lo[4] = {0, 0, 0, 0}, clip_hi[4] = {0, 0, 0, 0};
  std::string sat = "{";
  for (size_t d = 0; d < 4; ++d) {
    const bool on = d < dims && spec.axes[d].kind == AxisKind::bounded && spec.axes[d].saturate;
    sat += std::string(d ? ", " : "") + (on ? "true" : "false");
    if (on) clip_lo[d] = spec.axes[d].min_rad(), clip_hi[d] = spec.axes[d].max_rad();
  }
  h += "inline constexpr bool kSaturate[4] = " + sat + "};  // axes clipped to their range\n";
  h += "inline constexpr double kClipLo[4] = " + arr4(clip_lo) + ";\n";
  h += "inline constexpr double kClipHi[4] = " + arr4(clip_hi) + ";\n";
  h += std::string("inline constexpr bool kHasHeight = ") + (has_height ? "true" : "false") + ";\n";
  h += "inline constexpr double kHeight = " + gen::hex_float(has_height ? spec.goal_param("height") : 0.0) + ";\n";
  h += "\n}  // namespace tern_image\n";
  return h;
}

void run_config(const EmbeddedArgs& args) {
  const gen::Artifact a = load_artifact(args.artifact);
  const sim::SimSettings s = settings_for(args, a.spec);
  const std::string text = image_config(a, args.artifact, s);
  try {
    gen::write_file_atomic(args.output, text.data(), text.size());
  } catch (const std::exception& e) {
    throw CommandError{kIoError, e.what()};
  }
  std::fprintf(stderr, "%s: firmware image configuration for %s (%u trials, seed %" PRIu64 ", %s, %g Hz)\n",
               args.output.c_str(), args.artifact.c_str(), s.trials, s.seed, sim::lookup_name(s.lookup), s.rate_hz);
}

// ---- check ----

struct ImageTrial {
  uint32_t i = 0;
  std::vector<double> x0, end;
  bool success = false, height = false, hold = false, start = false;
  double t_goal = -1, t_height = -1;
  uint32_t steps = 0, clamped = 0, invalid = 0, reserved = 0;
};

double from_bits(const std::string& hex) {
  if (hex == "-") return -1;
  const uint64_t b = std::stoull(hex, nullptr, 16);
  double v;
  std::memcpy(&v, &b, sizeof v);
  return v;
}

uint64_t bits_of(double v) {
  uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

uint64_t ulps(double a, double b) {
  if (bits_of(a) == bits_of(b)) return 0;
  const uint64_t x = bits_of(a), y = bits_of(b);
  if ((x >> 63) != (y >> 63)) return UINT64_MAX;
  return x > y ? x - y : y - x;
}

std::string ulps_text(uint64_t u) { return u == UINT64_MAX ? "sign" : std::to_string(u); }  // "sign": signs differ

std::vector<double> list_of(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(from_bits(item));
  return out;
}

std::map<std::string, std::string> fields_of(const std::string& line) {
  std::map<std::string, std::string> f;
  std::stringstream ss(line.substr(0, line.find(" #")));
  std::string tok;
  ss >> tok;  // the record's name
  while (ss >> tok) {
    const size_t eq = tok.find('=');
    if (eq != std::string::npos) f[tok.substr(0, eq)] = tok.substr(eq + 1);
  }
  return f;
}

// The table the image carries: the .bin `tern compile --table-form incbin` wrote
// (--table), or compiled again here exactly as `tern compile --format F` does.
std::vector<uint8_t> image_table(const EmbeddedArgs& args, const gen::Artifact& a, gen::TableFormat format) {
  std::vector<uint8_t> bytes;
  if (!args.table.empty()) {
    std::ifstream t(args.table, std::ios::binary);
    if (!t) throw CommandError{kIoError, "cannot read " + args.table};
    bytes.assign(std::istreambuf_iterator<char>(t), std::istreambuf_iterator<char>());
    return bytes;
  }
  gen::CompileOptions opt;
  opt.name = "check";
  opt.table_storage = gen::TableStorage::incbin;  // no table text to generate
  opt.incbin_file = "check.bin";
  opt.format = format;
  opt.lossless = args.lossless;
  try {
    return gen::compile_policy(a, opt).table;
  } catch (const std::exception& e) {
    throw CommandError{kBadInput, std::string("cannot compile the table: ") + e.what()};
  }
}

gen::TableFormat concrete_format(const EmbeddedArgs& args) {
  const std::optional<gen::TableFormat> format = gen::parse_table_format(args.format);
  if (!format || *format == gen::TableFormat::automatic)
    throw CommandError{kUsage, "--format: the concrete format the image was built with (packed2, base3, blocks, ...)"};
  return *format;
}

void run_check(const EmbeddedArgs& args) {
  const gen::Artifact a = load_artifact(args.artifact);
  const sim::SimSettings s = settings_for(args, a.spec);
  const gen::TableFormat format = concrete_format(args);
  const GridSpec grid = gen::grid_of(a.spec);
  std::vector<uint8_t> bytes = image_table(args, a, format);
  const PolicyView view{&grid, static_cast<float>(a.spec.torque), gen::encoding_of(format), bytes.data(),
                        static_cast<uint32_t>(bytes.size())};
  if (check_view(view) != Status::ok) throw CommandError{kBadInput, "the runtime cannot use this table (check_view)"};

  std::ifstream in(args.log);
  if (!in) throw CommandError{kIoError, "cannot read " + args.log};
  std::map<std::string, std::string> image;
  std::vector<ImageTrial> trials;
  std::string line;
  bool done = false;
  while (std::getline(in, line)) {
    if (line.rfind("@image ", 0) == 0) image = fields_of(line);
    if (line.rfind("@done", 0) == 0) done = true;
    if (line.rfind("@trial ", 0) != 0) continue;
    const auto f = fields_of(line);
    ImageTrial t;
    try {
      t.i = static_cast<uint32_t>(std::stoul(f.at("i")));
      t.x0 = list_of(f.at("x0"));
      t.end = list_of(f.at("end"));
      t.success = f.at("success") == "1";
      t.height = f.at("height") == "1";
      t.hold = f.at("hold") == "1";
      t.start = f.at("start") == "1";
      t.t_goal = from_bits(f.at("t_goal"));
      t.t_height = from_bits(f.at("t_height"));
      t.steps = static_cast<uint32_t>(std::stoul(f.at("steps")));
      t.clamped = static_cast<uint32_t>(std::stoul(f.at("clamped")));
      t.invalid = static_cast<uint32_t>(std::stoul(f.at("invalid")));
      t.reserved = static_cast<uint32_t>(std::stoul(f.at("reserved")));
    } catch (const std::exception&) {
      throw CommandError{kBadInput, args.log + ": a malformed @trial line: " + line};
    }
    trials.push_back(t);
  }
  if (image.empty()) throw CommandError{kBadInput, args.log + ": no @image line (not a firmware image's output?)"};

  std::vector<std::string> problems;
  char hash[20], sum[12];
  std::snprintf(hash, sizeof hash, "%016" PRIx64, a.spec_hash);
  std::snprintf(sum, sizeof sum, "%08x", tern::fnv1a32(bytes.data(), bytes.size()));
  if (image["spec_hash"] != hash) problems.push_back("spec hash " + image["spec_hash"] + " is not the artifact's " + hash);
  if (image["seed"] != std::to_string(s.seed)) problems.push_back("the image ran seed " + image["seed"]);
  if (image["lookup"] != sim::lookup_name(s.lookup)) problems.push_back("the image ran lookup " + image["lookup"]);
  if (image["trials"] != std::to_string(s.trials)) problems.push_back("the image ran " + image["trials"] + " trials");
  if (image["table_fnv1a"] != sum)
    problems.push_back("the image's table (" + image["table_bytes"] + " bytes, FNV-1a " + image["table_fnv1a"] +
                       ") is not the " + args.format + " table of the artifact (" +
                       std::to_string(bytes.size()) + " bytes, " + sum + ")");
  if (!done) problems.push_back("the image did not finish (no @done line)");
  if (trials.size() != s.trials)
    problems.push_back(std::to_string(trials.size()) + " @trial lines for " + std::to_string(s.trials) + " trials");

  const sim::Simulator sim(a.spec);
  const size_t dims = a.spec.axes.size();
  uint32_t agree = 0, x0_same = 0, tgoal_same = 0, steps_same = 0, end_same = 0;
  double end_max_abs = 0;
  uint64_t end_max_ulps = 0;
  std::printf("firmware image (%s, %s, policy %s) vs host firmware_sim: %s, format %s, %u trials, seed %" PRIu64
              ", %s, %g Hz\n",
              image["board"].c_str(), image["cpu"].c_str(), image["policy"].c_str(), args.artifact.c_str(),
              args.format.c_str(), s.trials, s.seed, sim::lookup_name(s.lookup), s.rate_hz);
  std::printf("trial  success host/image  hold  start  t_goal host / image        steps  end state: max |diff|, ulps\n");
  for (const ImageTrial& t : trials) {
    if (t.i >= s.trials) {
      problems.push_back("trial index " + std::to_string(t.i) + " out of range");
      continue;
    }
    const sim::TrialResult h = sim.trial(view, s, t.i);
    const bool outcome =
        h.success == t.success && h.hold == t.hold && h.start_in_goal == t.start && h.height_only == t.height;
    bool x0 = t.x0.size() == dims, end = t.end.size() == dims;
    double dmax = 0;
    uint64_t umax = 0;
    for (size_t d = 0; d < dims; ++d) {
      if (x0 && bits_of(t.x0[d]) != bits_of(h.x0[d])) x0 = false;
      if (d < t.end.size()) {
        dmax = std::max(dmax, std::fabs(t.end[d] - h.x_end[d]));
        umax = std::max(umax, ulps(t.end[d], h.x_end[d]));
        if (bits_of(t.end[d]) != bits_of(h.x_end[d])) end = false;
      }
    }
    const bool times = bits_of(t.t_goal) == bits_of(h.t_goal) && bits_of(t.t_height) == bits_of(h.t_height);
    const bool counters = t.steps == h.ticks && t.clamped == h.clamped && t.invalid == h.invalid && t.reserved == h.reserved;
    agree += outcome;
    x0_same += x0;
    tgoal_same += times;
    steps_same += counters;
    end_same += end;
    end_max_abs = std::max(end_max_abs, dmax);
    end_max_ulps = std::max(end_max_ulps, umax);
    const std::string steps = std::to_string(t.steps) + (t.steps == h.ticks ? "" : " (host " + std::to_string(h.ticks) + ")");
    std::printf("%5u  %d / %d %-10s    %d/%d   %d/%d    %-9.6g / %-9.6g %s  %5s  %.3g, %s%s%s\n", t.i, h.success,
                t.success, outcome ? "" : "DIFFERS", h.hold, t.hold, h.start_in_goal, t.start, h.t_goal, t.t_goal,
                times ? "=" : "~", steps.c_str(), dmax, ulps_text(umax).c_str(), end ? " (identical)" : "",
                x0 ? "" : "  x0 DIFFERS");
    if (!x0) problems.push_back("trial " + std::to_string(t.i) + ": the start state differs (seeded generator)");
    if (!outcome) problems.push_back("trial " + std::to_string(t.i) + ": the outcome differs");
  }
  const size_t n = trials.size();
  std::printf("outcome (success, hold, start, height) agrees in %u/%zu trials; start state bit-identical %u/%zu; "
              "t_goal identical %u/%zu; control steps and lookup counters identical %u/%zu; end state bit-identical "
              "%u/%zu (max |diff| %.3g, %s ulps)\n",
              agree, n, x0_same, n, tgoal_same, n, steps_same, n, end_same, n, end_max_abs,
              ulps_text(end_max_ulps).c_str());
  std::printf("@result trials board=%s cpu=%s policy=%s format=%s lookup=%s rate_hz=%g trials=%zu agree=%u "
              "x0_identical=%u t_goal_identical=%u steps_identical=%u end_identical=%u end_max_abs_diff=%.3g "
              "end_max_ulps=%s\n",
              image["board"].c_str(), image["cpu"].c_str(), image["policy"].c_str(), args.format.c_str(),
              sim::lookup_name(s.lookup), s.rate_hz, n, agree, x0_same, tgoal_same, steps_same, end_same, end_max_abs,
              ulps_text(end_max_ulps).c_str());
  std::fflush(stdout);
  for (const std::string& p : problems) std::fprintf(stderr, "tern embedded check: %s\n", p.c_str());
  if (!problems.empty()) throw CommandError{kFailure, "the firmware image's trials disagree with the host (see above)"};
}

// The deepest paths of a blocks table (the node states whose lookup reads the most levels)
// or of a runs table (the most run entries), spread over them, each also mirrored (-x: the
// reflected half's branch), for the bench image's worst-case set. Other formats decode
// every node alike: no states.
std::string spec_hash_text(uint64_t h) {
  char b[24];
  std::snprintf(b, sizeof b, "0x%016" PRIx64, h);
  return b;
}

void run_worst(const EmbeddedArgs& args) {
  const gen::Artifact a = load_artifact(args.artifact);
  const gen::TableFormat format = concrete_format(args);
  if (args.count < 1 || args.count > 1024) throw CommandError{kUsage, "--count: 1 to 1024 states"};
  const GridSpec grid = gen::grid_of(a.spec);
  const std::vector<uint8_t> bytes = image_table(args, a, format);
  const PolicyView view{&grid, static_cast<float>(a.spec.torque), gen::encoding_of(format), bytes.data(),
                        static_cast<uint32_t>(bytes.size())};
  if (check_view(view) != Status::ok) throw CommandError{kBadInput, "the runtime cannot use this table (check_view)"};
  std::vector<uint32_t> deepest;
  uint32_t levels = 0;
  // Per node, what its lookup reads: blocks levels or runs entries (other formats: none).
  std::vector<uint32_t> reads;
  if (view.encoding == Encoding::blocks) {
    const std::vector<uint8_t> depth = gen::blocks_path_lengths(grid, bytes);
    reads.assign(depth.begin(), depth.end());
  } else if (view.encoding == Encoding::runs) {
    reads = gen::runs_entries_read(grid, bytes);
  }
  if (!reads.empty()) levels = *std::max_element(reads.begin(), reads.end());
  for (uint32_t i = 0; i < reads.size(); ++i)
    if (reads[i] == levels) deepest.push_back(i);
  const bool mirror = mirror_axis(grid) >= 0;
  const size_t per = mirror ? static_cast<size_t>(args.count) / 2u : static_cast<size_t>(args.count);
  const size_t take = std::min(deepest.size(), std::max<size_t>(per, 1u));
  std::string rows;
  size_t n = 0;
  for (size_t k = 0; k < take; ++k) {
    const uint32_t node = deepest[k * deepest.size() / take];  // spread over the deepest nodes
    float x[kMaxAxes] = {0.0f, 0.0f, 0.0f, 0.0f};
    gen::node_state(grid, node, x);
    for (int side = 0; side < (mirror ? 2 : 1); ++side) {
      rows += "    {";
      for (uint32_t d = 0; d < kMaxAxes; ++d)
        rows += gen::hex_float_literal(d < grid.dims && side ? -x[d] : x[d]) + (d + 1 < kMaxAxes ? ", " : "");
      rows += "},  // node " + std::to_string(node) + (side ? ", mirrored" : "") + "\n";
      ++n;
    }
  }
  std::string h = "// The worst-case lookup states of a table (`tern embedded worst`, tools/embedded.sh): generated,\n"
                  "// do not edit. Spec hash " + spec_hash_text(a.spec_hash) + ", format " + args.format +
                  (args.lossless ? " --lossless" : "") + ", " + std::to_string(bytes.size()) + " table bytes.\n";
  if (view.encoding == Encoding::blocks || view.encoding == Encoding::runs)
    h += std::string("// The nodes whose ") +
         (view.encoding == Encoding::blocks ? "blocks lookup reads the most levels (" : "runs lookup reads the most run entries (") +
         std::to_string(levels) + "; " + std::to_string(deepest.size()) + " such nodes), " + std::to_string(take) +
         " of them spread evenly" + (mirror ? ", each also mirrored" : "") + ".\n";
  else
    h += "// Not a blocks or runs table: every node decodes alike, so no states (the edge set covers the index math).\n";
  h += "#pragma once\nnamespace tern_bench_worst {\n";
  h += "inline constexpr unsigned kLevels = " + std::to_string(levels) + "u;\n";
  h += "inline constexpr unsigned kCount = " + std::to_string(n) + "u;\n";
  h += "inline constexpr float kStates[" + std::to_string(std::max<size_t>(n, 1u)) + "][4] = {\n" +
       (n ? rows : "    {0.0f, 0.0f, 0.0f, 0.0f},\n") + "};\n}  // namespace tern_bench_worst\n";
  gen::write_file_atomic(args.output, h.data(), h.size());
  std::printf("%s: %zu worst-case states (%u levels deep) for %s\n", args.output.c_str(), n, levels, args.format.c_str());
}

}  // namespace

void add_embedded(CLI::App& app) {
  auto args = std::make_shared<EmbeddedArgs>();
  CLI::App* e = app.add_subcommand(
      "embedded", "Host side of the Cortex-M firmware image: its trial configuration, and its trials checked (tools/embedded.sh)");
  e->require_subcommand(1);
  CLI::App* c = e->add_subcommand("config", "Write the firmware image's plant and trial protocol header for ARTIFACT");
  c->add_option("ARTIFACT", args->artifact, "The .tern artifact the image's policy was compiled from")->required();
  c->add_option("-o,--output", args->output, "Header to write (embedded/src/firmware_main.cpp includes it)")->required();
  sim::add_sim_options(c, args->sim);
  c->callback([args] { run_config(*args); });
  CLI::App* k = e->add_subcommand(
      "check", "Compare a firmware image's trials (its QEMU output) with the host simulation of the same table and seeds");
  k->add_option("ARTIFACT", args->artifact, "The .tern artifact the image's policy was compiled from")->required();
  k->add_option("LOG", args->log, "The image's output (@image, @trial, @done lines)")->required();
  k->add_option("--format", args->format, "The table format the image was built with (tern compile --format)")
      ->capture_default_str();
  k->add_flag("--lossless", args->lossless, "The image's table was compiled with --lossless");
  k->add_option("--table", args->table,
                "The table file itself (the .bin of --table-form incbin) instead of compiling the artifact again");
  sim::add_sim_options(k, args->sim);
  k->callback([args] { run_check(*args); });
  CLI::App* w = e->add_subcommand(
      "worst", "Write the bench image's worst-case states for a table: the nodes of its deepest lookup paths");
  w->add_option("ARTIFACT", args->artifact, "The .tern artifact the table was compiled from")->required();
  w->add_option("-o,--output", args->output, "Header to write (embedded/src/bench_main.cpp includes it)")->required();
  w->add_option("--format", args->format, "The table's format (tern compile --format)")->capture_default_str();
  w->add_flag("--lossless", args->lossless, "The table was compiled with --lossless");
  w->add_option("--table", args->table, "The table file itself (the .bin of --table-form incbin)");
  w->add_option("--count", args->count, "States to write, mirrored ones included (1 to 1024)")->capture_default_str();
  w->callback([args] { run_worst(*args); });
  e->footer(
      "The sim options are tern sim's, resolved the same way: the image runs the trials `tern sim` would.\n"
      "check: exit 0 when every trial's outcome (success, hold, start in goal, height) agrees, 1 otherwise;\n"
      "float differences (libm, fused multiply-adds) are listed, not judged. See docs/embedded.md.");
}

}  // namespace tern::cli
