/* tern embedded: Arm MPS2 AN386 (Cortex-M4F), as QEMU's `-M mps2-an386` emulates it.
 *   0x00000000  4 MB  SSRAM1, used as flash (code, read-only data)
 *   0x20000000  4 MB  SSRAM2/3, RAM
 *   0x21000000 16 MB  PSRAM: tables too large for flash (the acrobot's 7.5 MB packed2
 *                     table); read-only ones are loaded with the image, writable ones
 *                     (.psram_bss) are not cleared at reset.
 */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
  PSRAM (rwx) : ORIGIN = 0x21000000, LENGTH = 16M
}
__stack_size = DEFINED(__stack_size) ? __stack_size : 4K;

SECTIONS
{
  /* Listed first, so that these input sections match here and not in .rodata's
   * *(.rodata.*). A table of `tern compile --table-form incbin` lands in PSRAM when
   * its policy's name ends in _psram, or when tern_psram_sections.ld (written by
   * embedded/CMakeLists.txt from TERN_PSRAM_POLICIES, found on the -L path) names
   * its section, .rodata.tern_policy_<name>. */
  .psram_rodata :
  {
    . = ALIGN(16);
    *(.rodata.tern_policy_*_psram*)
    INCLUDE tern_psram_sections.ld
  } > PSRAM
  .psram_bss (NOLOAD) :
  {
    . = ALIGN(16);
    *(.psram_bss .psram_bss.*)
  } > PSRAM
}
INCLUDE common.ld
