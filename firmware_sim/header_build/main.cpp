// The host side of a firmware simulator built against a generated policy header
// (tern_add_firmware_sim): the same plant, sensors and Monte Carlo as `tern sim`,
// driving the controller over the table compiled into firmware.cpp.
//
//   tern_fw_sim_pendulum out/pendulum.tern --csv header.csv
//   tern sim out/pendulum.tern --csv memory.csv        # cmp: identical
//
// The artifact supplies the plant (its spec); the policy comes from the header only.
// The spec hash of the two must match.
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "firmware_image.hpp"
#include "tern/fw/sim.hpp"
#include "tern/fw/sim_cli.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/encode.hpp"

namespace {

struct Args {
  std::string artifact, csv, json;
  tern::fw::SimCliOptions sim;
};

bool write_text(const std::string& path, const std::string& text) {
  try {
    tern::gen::write_file_atomic(path, text.data(), text.size());
    return true;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return false;
  }
}

// The firmware's own static controller and a host-side Controller over the same
// view must agree; checked on seeded states across the whole range.
bool self_test(const tern::PolicyView& view) {
  tern::fw::Controller host(view);
  const uint32_t dims = view.grid->dims;
  uint64_t s = 0x1234567ull;
  for (int i = 0; i < 20000; ++i) {
    float y[4] = {0, 0, 0, 0};
    for (uint32_t d = 0; d < dims; ++d) {
      s = s * 6364136223846793005ull + 1442695040888963407ull;
      const double u = static_cast<double>(s >> 11) * 0x1.0p-53;
      const tern::Axis& a = view.grid->axis[d];
      const double span = a.kind == tern::AxisKind::bounded ? a.step * (a.count + 1) : 2 * 6.283185307179586;
      const double lo = a.kind == tern::AxisKind::bounded ? a.min - a.step : -6.283185307179586;
      y[d] = static_cast<float>(lo + span * u);
    }
    const float a = tern_fw_image::control_step(y), b = host.step(y);
    if (std::memcmp(&a, &b, sizeof a) != 0) return false;
  }
  return true;
}

int run(const Args& args) {
  tern::gen::Artifact art;
  try {
    art = tern::gen::read_artifact(args.artifact);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 3;
  }
  const uint64_t hash = tern::gen::spec_hash(art.spec);
  if (hash != tern_fw_image::spec_hash()) {
    std::fprintf(stderr,
                 "error: %s has spec hash %016" PRIx64 " but the compiled-in policy '%s' was generated from spec hash "
                 "%016" PRIx64 "; pass the artifact the header was compiled from\n",
                 args.artifact.c_str(), hash, tern_fw_image::policy_name(), tern_fw_image::spec_hash());
    return 3;
  }
  const tern::PolicyView& view = tern_fw_image::policy();
  const std::vector<uint8_t> expect = tern::gen::encode_packed2(art.policy);
  const bool same_table =
      expect.size() == view.table_bytes && std::memcmp(expect.data(), view.table, expect.size()) == 0;
  if (!same_table) {
    std::fprintf(stderr, "error: the compiled-in table differs from the artifact's packed2 encoding\n");
    return 3;
  }
  if (!self_test(view)) {
    std::fprintf(stderr, "error: the firmware's controller and a host controller disagree on the same view\n");
    return 1;
  }
  tern::fw::SimSettings s;
  try {
    s = tern::fw::resolve_sim_options(args.sim, art.spec);
    tern::fw::check_settings(s, art.spec);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  tern::fw::Simulator sim(art.spec);
  const tern::fw::RunResult r = sim.run(view, s);
  const std::vector<const tern::fw::RunResult*> runs = {&r};
  std::printf("firmware simulator for policy tern_policy_%s (compiled-in table, %u bytes, %u firmware self-test "
              "steps agree)\n",
              tern_fw_image::policy_name(), view.table_bytes, tern_fw_image::control_steps());
  std::printf("%s\n%s", tern::fw::settings_line(art.spec, s, r.plant_step_used).c_str(),
              tern::fw::summary_table(art.spec, runs).c_str());
  if (!args.csv.empty() && !write_text(args.csv, tern::fw::trials_csv(art.spec, runs))) return 4;
  if (!args.json.empty() && !write_text(args.json, tern::fw::summary_json(art.spec, args.artifact, runs))) return 4;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  CLI::App app{std::string("Simulates the firmware controller with the policy compiled in from tern_policy_") +
               tern_fw_image::policy_name() + " (the same protocol and outputs as `tern sim`)."};
  app.add_option("ARTIFACT", args.artifact, "The .tern artifact the header was compiled from (for the plant)")
      ->required();
  tern::fw::add_sim_options(&app, args.sim);
  app.add_option("--csv", args.csv, "Per-trial CSV (same format as `tern sim --csv`)");
  app.add_option("--json", args.json, "Metrics JSON (same format as `tern sim --json`)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return run(args);
}
