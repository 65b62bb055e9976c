/* tern embedded: memcpy, memmove, memset and memcmp for -nostdlib images.
 *
 * GCC emits calls to these even in freestanding code (struct copies, zeroing). The
 * attribute keeps the compiler from recognising the loops as the very functions
 * being defined (which would turn them into infinite recursion). Byte loops: the
 * images copy a few hundred bytes at most, so speed does not matter and code stays small.
 */
#include <stddef.h>
#include <stdint.h>

#define TERN_NO_BUILTIN __attribute__((optimize("no-tree-loop-distribute-patterns"), used))

TERN_NO_BUILTIN void* memcpy(void* restrict dst, const void* restrict src, size_t n) {
  unsigned char* d = (unsigned char*)dst;
  const unsigned char* s = (const unsigned char*)src;
  while (n--) *d++ = *s++;
  return dst;
}

TERN_NO_BUILTIN void* memmove(void* dst, const void* src, size_t n) {
  unsigned char* d = (unsigned char*)dst;
  const unsigned char* s = (const unsigned char*)src;
  if (d < s) {
    while (n--) *d++ = *s++;
  } else {
    while (n--) d[n] = s[n];
  }
  return dst;
}

TERN_NO_BUILTIN void* memset(void* dst, int c, size_t n) {
  unsigned char* d = (unsigned char*)dst;
  while (n--) *d++ = (unsigned char)c;
  return dst;
}

TERN_NO_BUILTIN int memcmp(const void* a, const void* b, size_t n) {
  const unsigned char *x = (const unsigned char*)a, *y = (const unsigned char*)b;
  for (; n; --n, ++x, ++y)
    if (*x != *y) return *x < *y ? -1 : 1;
  return 0;
}
