/* tern embedded: Arm semihosting calls and a line-buffered printer (see semihost.h). */
#include "tern/emb/semihost.h"

#include <string.h>

enum {
  SYS_WRITE0 = 0x04,
  SYS_GET_CMDLINE = 0x15,
  SYS_EXIT = 0x18,
  SYS_EXIT_EXTENDED = 0x20,
  ADP_Stopped_ApplicationExit = 0x20026,
};

static inline uintptr_t semihost_call(uintptr_t op, uintptr_t arg) {
  register uintptr_t r0 __asm__("r0") = op;
  register uintptr_t r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

void sh_write0(const char* s) { semihost_call(SYS_WRITE0, (uintptr_t)s); }

void sh_exit(int status) {
  sh_flush();
  uintptr_t block[2] = {ADP_Stopped_ApplicationExit, (uintptr_t)(intptr_t)status};
  semihost_call(SYS_EXIT_EXTENDED, (uintptr_t)block);
  /* A host without SYS_EXIT_EXTENDED: plain exit (status 0 or 1 only). */
  semihost_call(SYS_EXIT, status == 0 ? ADP_Stopped_ApplicationExit : 0x20023 /* RunTimeErrorUnknown */);
  for (;;) __asm__ volatile("wfi");
}

int sh_cmdline(char* buf, int size) {
  if (size < 2) return -1;
  uintptr_t block[2] = {(uintptr_t)buf, (uintptr_t)(size - 1)};
  buf[0] = 0;
  if (semihost_call(SYS_GET_CMDLINE, (uintptr_t)block) != 0) return -1;
  const int n = (int)block[1];
  buf[n < size ? n : size - 1] = 0;
  return n;
}

static char g_line[256];
static unsigned g_len;

void sh_flush(void) {
  if (g_len == 0) return;
  g_line[g_len] = 0;
  sh_write0(g_line);
  g_len = 0;
}

static void put_char(char c) {
  if (g_len + 1 >= sizeof g_line) sh_flush();
  g_line[g_len++] = c;
  if (c == '\n') sh_flush();
}

void sh_puts(const char* s) {
  while (*s) put_char(*s++);
}

void sh_putu64(uint64_t v) {
  char d[21];
  int n = 0;
  do {
    /* 64-bit division without __aeabi_uldivmod: split off 10^9 chunks by hand. */
    uint32_t hi = (uint32_t)(v >> 32), lo = (uint32_t)v;
    uint32_t rem = 0;
    /* long division of (hi:lo) by 10, 16 bits at a time (32-bit operations only) */
    uint32_t parts[4] = {hi >> 16, hi & 0xFFFFu, lo >> 16, lo & 0xFFFFu};
    for (int i = 0; i < 4; ++i) {
      const uint32_t cur = (rem << 16) | parts[i];
      parts[i] = cur / 10u;
      rem = cur % 10u;
    }
    v = ((uint64_t)((parts[0] << 16) | parts[1]) << 32) | ((parts[2] << 16) | parts[3]);
    d[n++] = (char)('0' + rem);
  } while (v != 0);
  while (n > 0) put_char(d[--n]);
}

void sh_putu(uint32_t v) { sh_putu64(v); }

void sh_puti(int32_t v) {
  if (v < 0) {
    put_char('-');
    sh_putu64((uint64_t)(-(int64_t)v));
  } else {
    sh_putu64((uint64_t)v);
  }
}

void sh_puthex32(uint32_t v) {
  for (int s = 28; s >= 0; s -= 4) put_char("0123456789abcdef"[(v >> s) & 0xFu]);
}

void sh_puthex64(uint64_t v) {
  sh_puthex32((uint32_t)(v >> 32));
  sh_puthex32((uint32_t)v);
}

void sh_putbits(double v) {
  uint64_t b;
  memcpy(&b, &v, sizeof b);
  sh_puthex64(b);
}

void sh_putfix(double v, int decimals) {
  if (!(v == v)) {
    sh_puts("nan");
    return;
  }
  if (v < 0) {
    put_char('-');
    v = -v;
  }
  if (v > 4.0e9) {
    sh_puts("big");
    return;
  }
  uint32_t scale = 1;
  for (int i = 0; i < decimals; ++i) scale *= 10u;
  uint32_t ip = (uint32_t)v;  /* 32-bit arithmetic only (no 64-bit division helpers) */
  uint32_t fp = (uint32_t)((v - (double)ip) * (double)scale + 0.5);
  if (fp >= scale) ++ip, fp -= scale;
  sh_putu(ip);
  if (decimals > 0) {
    put_char('.');
    char d[10];
    uint32_t f = fp;
    for (int i = decimals - 1; i >= 0; --i) {
      d[i] = (char)('0' + f % 10u);
      f /= 10u;
    }
    for (int i = 0; i < decimals; ++i) put_char(d[i]);
  }
}
