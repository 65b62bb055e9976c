// Coarser grids of a spec (gen::coarsen, gen::quick_spec: `tern bench --quick`'s
// grids): every preset brought under a node budget into a grid the runtime accepts.
#include <doctest/doctest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "tern/gen/spec.hpp"
#include "tern/policy.hpp"

using namespace tern;

TEST_CASE("quick mode: the presets coarsened into grids the runtime accepts") {
  for (const std::string& name : gen::preset_names()) {
    CAPTURE(name);
    const gen::ProblemSpec full = gen::preset(name);
    const gen::ProblemSpec q = gen::quick_spec(full, 60000);
    CHECK(gen::node_count(q) <= 60000);
    CHECK_NOTHROW(gen::validate(q));
    CHECK(q.axes.size() == full.axes.size());
    CHECK(q.samples_per_cell == full.samples_per_cell);
    // The runtime's own contract check (mirror layout, periodic turns, symmetric ranges).
    const GridSpec g = gen::grid_of(q);
    const std::vector<uint8_t> table(table_bytes_for(Encoding::packed2, grid_size(g)), 0);
    const PolicyView v{&g, 1.0f, Encoding::packed2, table.data(), static_cast<uint32_t>(table.size())};
    CHECK(check_view(v) == Status::ok);
    if (gen::node_count(full) <= 60000) CHECK(q.name == full.name);  // small enough: unchanged
  }
  const gen::ProblemSpec acro = gen::preset("acrobot");
  const gen::ProblemSpec x2 = gen::coarsen(acro, 2);
  CHECK(x2.axes[0].min == 10);   // mirror: nodes at step/2 again
  CHECK(x2.axes[0].max == 170);
  CHECK(x2.axes[1].max == 350);  // periodic: one turn
  CHECK(x2.axes[2].min == -x2.axes[2].max);
  CHECK_THROWS_AS(gen::coarsen(acro, 4), gen::SpecError);  // 18 mirror nodes do not split by 4
  // A periodic axis of one node (the Furuta pendulum's arm angle) stays one node.
  const gen::ProblemSpec furuta = gen::coarsen(gen::preset("furuta"), 2);
  CHECK(furuta.axes[0].count() == 1);
  CHECK(furuta.axes[0].step == 360);
  CHECK(furuta.axes[1].step == 10);
}
