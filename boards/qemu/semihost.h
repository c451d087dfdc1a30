/* Arm semihosting (the debugger or QEMU performs file I/O for the target): what the QEMU
 * boards use to read recorded sensor input and the host's frames, and to exit with a
 * status. Prefix semi_. Calls trap with BKPT 0xAB (Armv6-M/v7-M). */
#ifndef QTRACK_SEMIHOST_H
#define QTRACK_SEMIHOST_H

#include <stdint.h>

/* mode "rb" / "wb"; a handle >= 0, or -1 */
int semi_open(const char *path, int write);
/* bytes read (0 at the end), or -1 */
int32_t semi_read(int fd, void *buf, uint32_t n);
/* 0, or -1 when not everything was written */
int semi_write(int fd, const void *buf, uint32_t n);
void semi_close(int fd);
/* writes a NUL-terminated string to the debug console (QEMU's stderr/stdout) */
void semi_puts(const char *s);
/* the command line ("prog arg1 arg2 ..."), NUL-terminated; 0, or -1 */
int semi_cmdline(char *buf, uint32_t cap);
/* writes v in decimal to the debug console */
void semi_put_u32(uint32_t v);
/* the command line split at spaces into argv (at most max words, in buf); the count */
int semi_args(char *buf, uint32_t cap, const char **argv, int max);
/* ends the simulation: status 0 success, else failure */
__attribute__((noreturn)) void semi_exit(int status);

#endif
