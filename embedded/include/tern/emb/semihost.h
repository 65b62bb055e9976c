/* tern embedded: Arm semihosting (bkpt 0xAB) for console output and the exit status.
 *
 * QEMU must run with `-semihosting-config enable=on,target=native`: without it the
 * first call locks the core up. Everything here is freestanding C (no libc): a line
 * is assembled in a small static buffer and written with SYS_WRITE0.
 */
#ifndef TERN_EMB_SEMIHOST_H
#define TERN_EMB_SEMIHOST_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Writes a NUL-terminated string to the host's console. */
void sh_write0(const char* s);
/* Ends the program with an exit status for the host (SYS_EXIT_EXTENDED). Never returns. */
__attribute__((noreturn)) void sh_exit(int status);
/* The command line of the semihosting session (`-semihosting-config ...,arg=A,arg=B`):
 * "A B" without the program name when QEMU passes one; empty when there is none.
 * Returns the length, or -1 when the host gives no command line. */
int sh_cmdline(char* buf, int size);

/* Line assembly: sh_put* append to a static line buffer, sh_flush writes it out
 * (and is called when the buffer fills). */
void sh_puts(const char* s);
void sh_putu(uint32_t v);
void sh_putu64(uint64_t v);
void sh_puti(int32_t v);
void sh_puthex32(uint32_t v);  /* 8 hex digits, no prefix */
void sh_puthex64(uint64_t v);  /* 16 hex digits, no prefix */
/* A double's bits as 16 hex digits (exact, for comparison with the host). */
void sh_putbits(double v);
/* A double in fixed point with `decimals` (0..9) decimals, for reading only (not exact). */
void sh_putfix(double v, int decimals);
void sh_flush(void);

#ifdef __cplusplus
}
#endif

#endif
