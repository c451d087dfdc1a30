/* Arm semihosting calls: r0 = operation, r1 = argument block, BKPT 0xAB. */
#include "semihost.h"

#include <string.h>

enum { SYS_OPEN = 0x01, SYS_CLOSE = 0x02, SYS_WRITE0 = 0x04, SYS_WRITE = 0x05, SYS_READ = 0x06,
       SYS_GET_CMDLINE = 0x15, SYS_EXIT = 0x18 };

static int32_t call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return (int32_t)r0;
}

int semi_open(const char *path, int write)
{
    uint32_t a[3] = {(uint32_t)(uintptr_t)path, write ? 5u : 1u, (uint32_t)strlen(path)}; /* 1 "rb", 5 "wb" */
    return call(SYS_OPEN, a);
}

int32_t semi_read(int fd, void *buf, uint32_t n)
{
    uint32_t a[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, n};
    int32_t left = call(SYS_READ, a); /* bytes NOT read */
    return left < 0 || (uint32_t)left > n ? -1 : (int32_t)(n - (uint32_t)left);
}

int semi_write(int fd, const void *buf, uint32_t n)
{
    uint32_t a[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, n};
    return call(SYS_WRITE, a) == 0 ? 0 : -1;
}

void semi_close(int fd)
{
    uint32_t a[1] = {(uint32_t)fd};
    (void)call(SYS_CLOSE, a);
}

void semi_puts(const char *s) { (void)call(SYS_WRITE0, s); }

int semi_cmdline(char *buf, uint32_t cap)
{
    uint32_t a[2] = {(uint32_t)(uintptr_t)buf, cap};
    return call(SYS_GET_CMDLINE, a) == 0 ? 0 : -1;
}

void semi_put_u32(uint32_t v)
{
    char t[11], s[11];
    int n = 0, k = 0;
    do t[n++] = (char)('0' + v % 10u), v /= 10u;
    while (v);
    while (n) s[k++] = t[--n];
    s[k] = 0;
    semi_puts(s);
}

int semi_args(char *buf, uint32_t cap, const char **argv, int max)
{
    int n = 0;
    if (semi_cmdline(buf, cap) != 0) return 0;
    for (char *p = buf; *p && n < max;) {
        while (*p == ' ') *p++ = 0;
        if (!*p) break;
        argv[n++] = p;
        while (*p && *p != ' ') p++;
    }
    return n;
}

void semi_exit(int status)
{
    /* ADP_Stopped_ApplicationExit, or ADP_Stopped_RunTimeErrorUnknown (QEMU exits 1) */
    (void)call(SYS_EXIT, (const void *)(uintptr_t)(status ? 0x20023u : 0x20026u));
    for (;;) {
    }
}
