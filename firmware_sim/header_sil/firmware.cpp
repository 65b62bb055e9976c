// The firmware translation unit: the controller compiled against a policy header
// written by `tern compile`, as a user's firmware includes it. Built with the
// embedded flags (-ffreestanding -fno-exceptions -fno-rtti, -Wconversion -Werror):
// it includes nothing but the runtime, the controller and the generated header.
//
// TERN_POLICY_HEADER names the header ("pendulum_policy.hpp"), TERN_POLICY_NS its
// namespace (tern_policy_pendulum); tern_add_firmware_sim() defines both.
#include <stdint.h>

#include TERN_POLICY_HEADER
#include "firmware_image.hpp"
#include "tern/fw/controller.hpp"

namespace {

namespace compiled = TERN_POLICY_NS;

// What the firmware can check at compile time about the policy it links against.
static_assert(compiled::kFormatVersion == tern::kFormatVersion, "policy header and runtime disagree on the format");
static_assert(tern::check_view(compiled::kView) == tern::Status::ok, "the compiled-in policy cannot be used");
static_assert(compiled::kGrid.dims >= 1u && compiled::kGrid.dims <= 4u, "1 to 4 state dimensions");

// Static memory only: the controller is a few words in .bss/.data.
// The compiled lookup, tern::lookup<kView>: what a firmware calls.
tern::fw::Controller g_controller = tern::fw::Controller::compiled<compiled::kView>();

}  // namespace

namespace tern_fw_image {

const tern::PolicyView& policy() noexcept { return compiled::kView; }
uint64_t spec_hash() noexcept { return compiled::kSpecHash; }
const char* policy_name() noexcept { return compiled::kName; }
uint32_t dims() noexcept { return compiled::kDims; }
float control_step(const float* measured) noexcept { return g_controller.step(measured); }
uint32_t control_steps() noexcept { return g_controller.steps(); }

}  // namespace tern_fw_image
