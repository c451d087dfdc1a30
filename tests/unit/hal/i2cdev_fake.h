/* A fake Linux I2C adapter behind the i2c-dev system calls (lx_sys_t): open of its device
 * path, I2C_FUNCS, and I2C_RDWR transactions to an IMU register fake (imu_fake.h) at one
 * address. It accepts what a register device takes — [reg] then a read (repeated start), or
 * [reg, value] — NACKs other addresses (ENXIO) and counts any other message shape. */
#ifndef QTRACK_I2CDEV_FAKE_H
#define QTRACK_I2CDEV_FAKE_H

#include <stdint.h>

#include "imu_fake.h"
#include "lx_sys.h"

typedef struct {
    imu_fake_t *chip;
    uint8_t addr;
    unsigned long funcs;  /* what I2C_FUNCS reports */
    int open_fds;
    uint32_t transactions, reads, writes, bad_shape, nacks;
} i2c_adapter_fake_t;

extern i2c_adapter_fake_t i2c_adapter;
extern const lx_sys_t i2cdev_fake_sys;
#define I2CDEV_FAKE_PATH "/dev/i2c-fake"

#endif
