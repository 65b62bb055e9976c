// Coarser grids of a spec: for smoke runs (`tern bench --quick`) that keep the
// grid's contract, so the runtime accepts what they produce.
#include <algorithm>
#include <cmath>
#include <string>

#include "tern/gen/spec.hpp"

namespace tern::gen {
namespace {

std::string with_commas(uint64_t n) {  // 60000 -> "60,000"
  std::string s = std::to_string(n);
  for (int i = static_cast<int>(s.size()) - 3; i > 0; i -= 3) s.insert(static_cast<size_t>(i), ",");
  return s;
}

}  // namespace

ProblemSpec coarsen(const ProblemSpec& spec, uint32_t factor) {
  if (factor < 1) throw SpecError("coarsen: factor must be at least 1");
  ProblemSpec s = spec;
  if (factor == 1) return s;
  for (AxisSpec& a : s.axes) {
    // A periodic axis of one node (one cell of a full turn: a coordinate the plant
    // does not depend on, e.g. the Furuta pendulum's arm angle) has nothing to coarsen.
    if (a.kind == AxisKind::periodic && a.count() == 1) continue;
    const double half = a.degrees ? 180.0 : 3.14159265358979323846;
    const double tol = 1e-9 * std::max(1.0, std::fabs(a.max) + std::fabs(a.min));
    const double step = a.step * factor;
    switch (a.kind) {
      case AxisKind::mirror:
        if (std::fabs(a.min) <= tol) a.min = 0, a.max = half;
        else a.min = step / 2, a.max = half - step / 2;
        break;
      case AxisKind::periodic: {
        const double turn = 2 * half;
        if (std::fabs(a.min) <= tol) a.min = 0;
        else if (std::fabs(a.min - a.step / 2) <= tol) a.min = step / 2;
        a.max = a.min + turn - step;
        break;
      }
      case AxisKind::bounded: {
        const double count = std::floor((a.max - a.min) / step + 1e-9) + 1;
        if (std::fabs(a.min + a.max) <= tol) a.min = -(count - 1) * step / 2, a.max = -a.min;
        else a.max = a.min + (count - 1) * step;
        break;
      }
    }
    a.step = step;
  }
  s.name = spec.name + "-x" + std::to_string(factor);
  validate(s);
  return s;
}

ProblemSpec quick_spec(const ProblemSpec& spec, uint64_t max_nodes) {
  if (node_count(spec) <= max_nodes) return spec;
  for (uint32_t k = 2; k <= 64; ++k) {
    try {
      ProblemSpec s = coarsen(spec, k);
      if (node_count(s) <= max_nodes) {
        s.name = spec.name + "-quick";
        return s;
      }
    } catch (const SpecError&) {
      // this factor does not fit an axis: try the next
    }
  }
  throw SpecError("quick mode: no coarsening of '" + spec.name + "' gets under " + with_commas(max_nodes) + " nodes");
}

}  // namespace tern::gen
