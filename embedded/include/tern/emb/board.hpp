// tern embedded: the few core registers the images use (SysTick, ICSR, SHPR3), and
// the board's SysTick clock. Freestanding C++17.
//
// The board is chosen at build time (embedded/CMakeLists.txt):
//   TERN_BOARD_MPS2_AN386  Cortex-M4F, SysTick from the 25 MHz system clock
//   TERN_BOARD_MICROBIT    nRF51 (Cortex-M0; runs the Cortex-M0+ build), 16 MHz
// Under QEMU with -icount shift=0, 1 instruction = 1 ns of virtual time, so one
// SysTick count is 1e9 / TERN_SYSTICK_HZ instructions (40 on the AN386).
#pragma once

#include <stdint.h>

#if defined(TERN_BOARD_MPS2_AN386)
#define TERN_SYSTICK_HZ 25000000u
#define TERN_BOARD_NAME "mps2-an386"
#define TERN_CPU_NAME "cortex-m4f"
#elif defined(TERN_BOARD_MICROBIT)
#define TERN_SYSTICK_HZ 16000000u
#define TERN_BOARD_NAME "microbit"
#define TERN_CPU_NAME "cortex-m0plus"
#else
#error "define TERN_BOARD_MPS2_AN386 or TERN_BOARD_MICROBIT"
#endif

namespace tern::emb {

struct SysTickRegs {
  volatile uint32_t csr, rvr, cvr, calib;
};
inline SysTickRegs* const systick = reinterpret_cast<SysTickRegs*>(0xE000E010u);
inline volatile uint32_t* const icsr = reinterpret_cast<volatile uint32_t*>(0xE000ED04u);
inline volatile uint32_t* const shpr3 = reinterpret_cast<volatile uint32_t*>(0xE000ED20u);

inline constexpr uint32_t kSysTickEnable = 1u << 0, kSysTickInt = 1u << 1, kSysTickCoreClock = 1u << 2;
inline constexpr uint32_t kIcsrPendStSet = 1u << 26;
inline constexpr uint32_t kSysTickMax = 0x00FFFFFFu;  // 24-bit counter

// Free-running SysTick, no interrupt: counts down from kSysTickMax at the core clock.
inline void systick_free_run() {
  systick->csr = 0u;
  systick->rvr = kSysTickMax;
  systick->cvr = 0u;
  systick->csr = kSysTickEnable | kSysTickCoreClock;
}

// Counts elapsed between two readings of the down-counter (mod 2^24).
inline uint32_t systick_elapsed(uint32_t before, uint32_t after) { return (before - after) & kSysTickMax; }

inline void wait_for_interrupt() { __asm__ volatile("wfi" ::: "memory"); }
inline void irq_disable() { __asm__ volatile("cpsid i" ::: "memory"); }
inline void irq_enable() { __asm__ volatile("cpsie i" ::: "memory"); }

}  // namespace tern::emb
