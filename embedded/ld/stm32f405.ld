/* tern embedded: an STM32F405/407 (Cortex-M4F: 1 MB flash at 0x08000000, 128 KB SRAM at
 * 0x20000000; its 64 KB CCM RAM at 0x10000000 is left unused). A real part's memory map
 * beside the two emulated boards: tern_fw_stm32f4_<policy>.elf is linked here and
 * size-checked (the link fails if it does not fit), not run.
 */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
__stack_size = DEFINED(__stack_size) ? __stack_size : 4K;
INCLUDE common.ld
