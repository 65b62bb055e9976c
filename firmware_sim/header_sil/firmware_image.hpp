// The interface of a firmware image built by tern_add_firmware_sim: what the
// firmware translation unit (firmware.cpp, compiled against a generated policy
// header with the embedded flags) exports to the host simulator that drives it.
#pragma once

#include <stdint.h>

#include "tern/policy.hpp"

namespace tern_fw_image {

// The compiled-in policy: the generated header's kView (its constexpr table).
const tern::PolicyView& policy() noexcept;
uint64_t spec_hash() noexcept;  // the header's kSpecHash
const char* policy_name() noexcept;  // the header's kName
uint32_t dims() noexcept;

// The firmware's own controller instance (static storage): one step, as the
// fixed-rate task would call it.
float control_step(const float* measured) noexcept;
uint32_t control_steps() noexcept;

}  // namespace tern_fw_image
