/* tern embedded: a Cortex-M0+ part with micro:bit-like memory (nRF51822: 256 KB flash,
 * 16 KB RAM). QEMU's `-M microbit` (a Cortex-M0) runs these ARMv6-M images too, so
 * the Cortex-M0+ build is measured there; the instruction counts are those of an M0+
 * (same instruction set), its cycles are not.
 */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}
__stack_size = DEFINED(__stack_size) ? __stack_size : 4K;
INCLUDE common.ld
