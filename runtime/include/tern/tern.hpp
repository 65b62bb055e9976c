// tern runtime, everything: grid index math and the policy lookup.
// Firmware includes this (or just tern/policy.hpp) and one generated policy header.
// Freestanding C++17: only <stdint.h>/<stddef.h>; no heap, exceptions, RTTI or libm.
#pragma once

#include "tern/grid.hpp"
#include "tern/policy.hpp"
