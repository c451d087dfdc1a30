/* The fake I2C adapter (i2cdev_fake.h). */
#include "i2cdev_fake.h"

#include <errno.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <string.h>

i2c_adapter_fake_t i2c_adapter;
#define FD 7

static int f_open(const char *p, int flags)
{
    (void)flags;
    if (strcmp(p, I2CDEV_FAKE_PATH)) return errno = ENOENT, -1;
    i2c_adapter.open_fds++;
    return FD;
}

static int f_close(int fd)
{
    if (fd != FD) return errno = EBADF, -1;
    i2c_adapter.open_fds--;
    return 0;
}

static int f_ioctl(int fd, unsigned long req, void *arg)
{
    if (fd != FD) return errno = EBADF, -1;
    if (req == I2C_FUNCS) return *(unsigned long *)arg = i2c_adapter.funcs, 0;
    if (req != I2C_RDWR) return errno = ENOTTY, -1;
    const struct i2c_rdwr_ioctl_data *x = arg;
    i2c_adapter.transactions++;
    imu_bus_t bus = imu_fake_bus(i2c_adapter.chip);
    for (uint32_t i = 0; i < x->nmsgs; i++)
        if (x->msgs[i].addr != i2c_adapter.addr) return i2c_adapter.nacks++, errno = ENXIO, -1;
    if (x->nmsgs == 2 && !(x->msgs[0].flags & I2C_M_RD) && x->msgs[0].len == 1 && (x->msgs[1].flags & I2C_M_RD)) {
        i2c_adapter.reads++;
        if (bus.read(bus.ctx, x->msgs[0].buf[0], x->msgs[1].buf, x->msgs[1].len)) return errno = EIO, -1;
        return 2;
    }
    if (x->nmsgs == 1 && !(x->msgs[0].flags & I2C_M_RD) && x->msgs[0].len == 2) {
        i2c_adapter.writes++;
        if (bus.write(bus.ctx, x->msgs[0].buf[0], x->msgs[0].buf[1])) return errno = EIO, -1;
        return 1;
    }
    i2c_adapter.bad_shape++;
    return errno = EINVAL, -1;
}

static ssize_t f_read(int fd, void *b, size_t n) { return (void)fd, (void)b, (void)n, errno = EINVAL, -1; }
static ssize_t f_write(int fd, const void *b, size_t n) { return (void)fd, (void)b, (void)n, errno = EINVAL, -1; }

const lx_sys_t i2cdev_fake_sys = {f_open, f_close, f_ioctl, f_read, f_write};
