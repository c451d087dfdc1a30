/* The system calls of the Linux HAL (hal/linux), through one table so that the tests can put
 * fakes behind the same calls: an I2C adapter with an IMU behind i2c-dev, a HID gadget behind
 * /dev/hidgN. lx_sys points at the real ones. Prefix lx_. */
#ifndef QTRACK_LX_SYS_H
#define QTRACK_LX_SYS_H

#include <stddef.h>
#include <sys/types.h>

typedef struct {
    int (*open)(const char *path, int flags);
    int (*close)(int fd);
    int (*ioctl)(int fd, unsigned long req, void *arg);
    ssize_t (*read)(int fd, void *buf, size_t n);
    ssize_t (*write)(int fd, const void *buf, size_t n);
} lx_sys_t;

extern const lx_sys_t *lx_sys;
extern const lx_sys_t lx_sys_real;

#endif
