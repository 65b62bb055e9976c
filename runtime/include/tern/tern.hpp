// tern runtime, everything: grid index math, the policy lookup and its fixed-point form.
// Firmware includes this (or just tern/policy.hpp) and one generated policy header.
// Freestanding C++17: only <stdint.h>/<stddef.h>; no heap, exceptions, RTTI or libm.
#pragma once

#include "tern/fixed.hpp"
#include "tern/grid.hpp"
#include "tern/policy.hpp"
