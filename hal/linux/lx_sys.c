/* The real system calls behind lx_sys (lx_sys.h). */
#include "lx_sys.h"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

static int r_open(const char *p, int f) { return open(p, f); }
static int r_ioctl(int fd, unsigned long req, void *arg) { return ioctl(fd, req, arg); }

const lx_sys_t lx_sys_real = {r_open, close, r_ioctl, read, write};
const lx_sys_t *lx_sys = &lx_sys_real;
