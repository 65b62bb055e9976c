// The care region of a policy (`[care]`, CareSpec): the nodes its nominal closed loop
// looks up from the plant's start box, widened by a few cells. Compressed tables need
// to hold the policy there only; everywhere else any action will do.
#pragma once

#include <cstdint>
#include <vector>

#include "tern/gen/solution.hpp"
#include "tern/gen/spec.hpp"

namespace tern::gen {

// `tern sim`'s start box, in model units (radians): axes the plant names start there;
// the others at 0 (bounded) or anywhere on the circle (angles); a plant that names none
// starts anywhere on the grid. lo == hi: that axis starts at lo.
void start_box(const ProblemSpec& spec, double lo[kMaxAxes], double hi[kMaxAxes]);

// Per node: kCareCore when the nominal closed loop of `policy` (the solver's, one action
// per node) looked it up, kCareShell when it is within care.dilation cells of such a
// lookup, else kCareOutside (every node is core when spec.care is empty). Each of
// care.trials starts (a Halton set over the start box) is run at each of care.rates with
// the nominal model (RK4 in double, steps of at most 1 ms, the torque held between
// ticks, the ideal state read at each tick and looked up at its nearest node as
// tern::lookup does) until it reaches the goal or the plant's trial time ends; each
// looked-up state marks the nearest nodes of the states care.dilation grid steps or less
// away along each axis. The same for any thread count.
inline constexpr uint8_t kCareOutside = 0, kCareShell = 1, kCareCore = 2;
std::vector<uint8_t> care_mask(const ProblemSpec& spec, const std::vector<int8_t>& policy, int threads = 0,
                               CareStats* stats = nullptr);

// The nearest node (nearest_node's, bit for bit) of every state y + o * step, with o
// from -radius to radius along each axis, into out (cleared first): one entry per valid
// state, duplicates kept. nearest_node takes the axes one at a time and reflects in
// index space, so the box is found from 2 * radius + 1 lookups per axis.
void dilation_nodes(const GridSpec& g, const float* y, uint32_t radius, std::vector<uint32_t>& out);

// Marks every node outside the care region admissible for all three actions and gives
// the shell the sets of `shell_admissible` (the solver's with care.shell_holds; null:
// the shell keeps its own). Nothing to do (and every node in the region) when spec.care
// is empty.
CareStats apply_care_region(const ProblemSpec& spec, const std::vector<int8_t>& policy,
                            std::vector<uint8_t>& admissible, const std::vector<uint8_t>* shell_admissible = nullptr,
                            int threads = 0);

}  // namespace tern::gen
