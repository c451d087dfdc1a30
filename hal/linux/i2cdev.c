/* i2c-dev register bus (i2cdev.h), after the kernel's Documentation/i2c/dev-interface.rst. */
#include "i2cdev.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <stdio.h>
#include <string.h>

#include "lx_sys.h"
#include "qtrack/err.h"

static int rd(void *ctx, uint8_t reg, uint8_t *buf, uint32_t n)
{
    lx_i2c_t *b = ctx;
    if (n > 0xFFFFu) return QT_EINVAL;
    struct i2c_msg m[2] = {{b->addr, 0, 1, &reg}, {b->addr, I2C_M_RD, (uint16_t)n, buf}};
    struct i2c_rdwr_ioctl_data x = {m, 2};
    if (lx_sys->ioctl(b->fd, I2C_RDWR, &x) != 2) return b->errors++, -1;
    return 0;
}

static int wr(void *ctx, uint8_t reg, uint8_t v)
{
    lx_i2c_t *b = ctx;
    uint8_t d[2] = {reg, v};
    struct i2c_msg m = {b->addr, 0, 2, d};
    struct i2c_rdwr_ioctl_data x = {&m, 1};
    if (lx_sys->ioctl(b->fd, I2C_RDWR, &x) != 1) return b->errors++, -1;
    return 0;
}

int lx_i2c_open(lx_i2c_t *b, const char *path, uint8_t addr, char *msg, size_t msglen)
{
    memset(b, 0, sizeof *b);
    b->fd = -1, b->addr = addr;
    int fd = lx_sys->open(path, O_RDWR);
    if (fd < 0) {
        int e = errno;
        snprintf(msg, msglen, "%s: %s%s", path, strerror(e),
                 e == ENOENT ? " (enable I2C: dtparam=i2c_arm=on in config.txt, or modprobe i2c-dev)"
                 : e == EACCES ? " (add the user to the i2c group)" : "");
        return QT_EIO;
    }
    unsigned long funcs = 0;
    if (lx_sys->ioctl(fd, I2C_FUNCS, &funcs) < 0 || !(funcs & I2C_FUNC_I2C)) {
        snprintf(msg, msglen, "%s: the adapter cannot do plain I2C transfers (I2C_FUNC_I2C)", path);
        lx_sys->close(fd);
        return QT_EIO;
    }
    b->fd = fd;
    return 0;
}

imu_bus_t lx_i2c_bus(lx_i2c_t *b)
{
    imu_bus_t bus = {rd, wr, b};
    return bus;
}

void lx_i2c_close(lx_i2c_t *b)
{
    if (b->fd >= 0) lx_sys->close(b->fd);
    b->fd = -1;
}
