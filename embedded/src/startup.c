/* tern embedded: the startup of a Cortex-M image (M4F and M0+), no vendor code.
 *
 * Vector table (initial SP, reset, the fault handlers, SysTick), then Reset_Handler:
 * copy .data from flash, zero .bss, enable the FPU on a core with one (CPACR), paint
 * the stack with a pattern (tern_stack_peak() reads the high-water mark), run the
 * init arrays, call main and pass its return value to the host as the exit status
 * (semihosting). A fault prints its name and the stacked PC and exits with status 3.
 * The symbols come from the linker scripts in embedded/ld/.
 */
#include <stddef.h>
#include <stdint.h>

#include "tern/emb/semihost.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _sstack[], _estack[];
extern void (*__preinit_array_start[])(void);
extern void (*__preinit_array_end[])(void);
extern void (*__init_array_start[])(void);
extern void (*__init_array_end[])(void);

int main(void);

#define TERN_STACK_PAINT 0xC5A5C5A5u

void Reset_Handler(void);
void Default_Handler(void);
void HardFault_Handler(void);
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void MemManage_Handler(void) __attribute__((weak, alias("Default_Handler")));
void BusFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void UsageFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void DebugMon_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));

typedef void (*vector_t)(void);

/* ARMv7-M and ARMv6-M share the first 16 entries (M0+ leaves 4-6 and 12 reserved:
 * they are never taken there). No external interrupts are used. */
__attribute__((section(".vectors"), used)) const vector_t tern_vectors[16] = {
    (vector_t)_estack, Reset_Handler, NMI_Handler, HardFault_Handler,
    MemManage_Handler, BusFault_Handler, UsageFault_Handler, 0,
    0, 0, 0, SVC_Handler,
    DebugMon_Handler, 0, PendSV_Handler, SysTick_Handler,
};

static inline uint32_t* current_sp(void) {
  uint32_t* sp;
  __asm__ volatile("mov %0, sp" : "=r"(sp));
  return sp;
}

__attribute__((noreturn)) void Reset_Handler(void) {
  for (uint32_t *src = _sidata, *dst = _sdata; dst < _edata;) *dst++ = *src++;
  for (uint32_t* dst = _sbss; dst < _ebss;) *dst++ = 0u;
#if defined(__ARM_FP)
  /* CP10 and CP11 full access, before any floating-point instruction. */
  *(volatile uint32_t*)0xE000ED88u |= 0xFu << 20;
  __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
  /* Paint the stack below this frame; tern_stack_peak() finds the deepest word touched. */
  for (uint32_t *p = _sstack, *end = current_sp() - 16; p < end;) *p++ = TERN_STACK_PAINT;
  for (void (**f)(void) = __preinit_array_start; f < __preinit_array_end; ++f) (*f)();
  for (void (**f)(void) = __init_array_start; f < __init_array_end; ++f) (*f)();
  sh_exit(main());
}

/* Bytes of stack ever used since reset (the painted words overwritten). */
uint32_t tern_stack_peak(void) {
  const uint32_t* p = _sstack;
  while (p < _estack && *p == TERN_STACK_PAINT) ++p;
  return (uint32_t)((uintptr_t)_estack - (uintptr_t)p);
}

/* The stack reserved by the linker script. */
uint32_t tern_stack_size(void) { return (uint32_t)((uintptr_t)_estack - (uintptr_t)_sstack); }

static void fault(const char* what, const uint32_t* frame) {
  sh_flush();
  sh_puts("@fault ");
  sh_puts(what);
  sh_puts(" pc=");
  sh_puthex32(frame ? frame[6] : 0u);
  sh_puts("\n");
  sh_exit(3);
}

void Default_Handler(void) {
  uint32_t ipsr;
  __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
  sh_puts("@fault unexpected exception ");
  sh_putu(ipsr & 0x1FFu);
  sh_puts("\n");
  sh_exit(3);
}

/* The stacked frame (r0-r3, r12, lr, pc, xpsr) is on MSP: no RTOS, no PSP here. */
__attribute__((naked)) void HardFault_Handler(void) {
  __asm__ volatile(
      "mov r0, sp\n\t"
      "b tern_hard_fault\n\t");
}

__attribute__((used)) void tern_hard_fault(const uint32_t* frame) { fault("hard fault", frame); }
