// Header-built vs in-memory: the controller compiled against a header written by
// `tern compile` (at build time, from an artifact written by `tern solve`) gives the
// same per-trial results as `tern sim`'s path, which views the packed bytes of the
// artifact's policy in memory.
//
// The build defines TERN_FWSIM_POLICY_HEADER (the header), TERN_FWSIM_POLICY_NS (its
// namespace) and TERN_FWSIM_ARTIFACT (the artifact it was compiled from).
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "tern/sim/sim.hpp"
#include "tern/gen/artifact.hpp"
#include "tern/gen/compile.hpp"
#include TERN_FWSIM_POLICY_HEADER

using namespace tern;
namespace compiled = TERN_FWSIM_POLICY_NS;

namespace {

const gen::Artifact& artifact() {
  static const gen::Artifact a = gen::read_artifact(TERN_FWSIM_ARTIFACT);
  return a;
}

}  // namespace

TEST_CASE("the header carries the artifact's grid, torque and packed bytes") {
  const gen::Artifact& a = artifact();
  CHECK(compiled::kSpecHash == gen::spec_hash(a.spec));
  const sim::PolicyImage image = sim::make_policy_image(a.spec, a.policy);
  REQUIRE(compiled::kTableBytes == image.table.size());
  CHECK(std::memcmp(compiled::kTable, image.table.data(), image.table.size()) == 0);
  CHECK(compiled::kTorque == image.torque);
  REQUIRE(compiled::kGrid.dims == image.grid.dims);
  for (uint32_t d = 0; d < compiled::kGrid.dims; ++d) {
    CHECK(compiled::kGrid.axis[d].min == image.grid.axis[d].min);
    CHECK(compiled::kGrid.axis[d].step == image.grid.axis[d].step);
    CHECK(compiled::kGrid.axis[d].count == image.grid.axis[d].count);
    CHECK(compiled::kGrid.axis[d].kind == image.grid.axis[d].kind);
  }
}

TEST_CASE("header-built and in-memory controllers give identical per-trial results") {
  const gen::Artifact& a = artifact();
  const sim::PolicyImage image = sim::make_policy_image(a.spec, a.policy);
  const sim::Simulator sim(a.spec);
  struct Case {
    const char* what;
    double hz;
    LookupMode mode;
    double noise_deg, noise_degps;
    uint32_t encoder, delay;
  };
  const Case cases[] = {
      {"report protocol, 5 Hz nearest", 5.0, LookupMode::nearest, 0, 0, 0, 0},
      {"5 Hz vote", 5.0, LookupMode::vote, 0, 0, 0, 0},
      {"50 Hz nearest, noise, encoder, delay", 50.0, LookupMode::nearest, 0.5, 2.0, 4096, 1},
      {"100 Hz vote, noise", 100.0, LookupMode::vote, 1.0, 5.0, 0, 0},
  };
  for (const Case& c : cases) {
    CAPTURE(c.what);
    sim::SimSettings s = sim::default_settings(a.spec);
    s.trials = 120;
    s.seed = 11;
    s.rate_hz = c.hz;
    s.lookup = c.mode;
    s.noise_angle = c.noise_deg * M_PI / 180;
    s.noise_velocity = c.noise_degps * M_PI / 180;
    s.encoder_counts = c.encoder;
    s.delay_ticks = c.delay;
    const sim::RunResult header = sim.run(compiled::kView, s);
    const sim::RunResult memory = sim.run(image.view(), s);
    REQUIRE(header.trials.size() == memory.trials.size());
    size_t same = 0;
    for (size_t i = 0; i < header.trials.size(); ++i) same += sim::same_outcome(header.trials[i], memory.trials[i]);
    CHECK(same == header.trials.size());
    CHECK(sim::trials_csv(a.spec, {&header}) == sim::trials_csv(a.spec, {&memory}));
    CHECK(header.summary.successes == memory.summary.successes);
    MESSAGE(c.what << ": " << header.summary.successes << "/" << header.summary.trials << " both ways");
  }
}

TEST_CASE("the header's view and the in-memory view answer every probe alike") {
  const gen::Artifact& a = artifact();
  const sim::PolicyImage image = sim::make_policy_image(a.spec, a.policy);
  const PolicyView mem = image.view();
  fw::Controller ch(compiled::kView), cm(mem), vh(compiled::kView, LookupMode::vote), vm(mem, LookupMode::vote);
  uint64_t s = 7;
  for (int i = 0; i < 100000; ++i) {
    float y[4] = {0, 0, 0, 0};
    for (uint32_t d = 0; d < compiled::kGrid.dims; ++d) {
      s = s * 6364136223846793005ull + 1442695040888963407ull;
      y[d] = static_cast<float>(static_cast<double>(s >> 11) * 0x1.0p-53 * 30.0 - 15.0);
    }
    REQUIRE(ch.step(y) == cm.step(y));
    REQUIRE(vh.step(y) == vm.step(y));
  }
}
