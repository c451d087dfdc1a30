/* The IMU drivers' register bus (hal/imu imu_bus_t) on Linux i2c-dev (/dev/i2c-N): a register
 * read is one I2C_RDWR transaction (write the register number, repeated start, read n bytes),
 * a register write one 2-byte message; a NACK or adapter error returns -1 and is counted.
 * Needs the adapter to do plain I2C (I2C_FUNC_I2C, checked at open). Prefix lx_. */
#ifndef QTRACK_LX_I2CDEV_H
#define QTRACK_LX_I2CDEV_H

#include <stddef.h>
#include <stdint.h>

#include "imu.h"

typedef struct {
    int fd;
    uint8_t addr;     /* 7-bit */
    uint32_t errors;
} lx_i2c_t;

/* 0, or -1 with msg saying what is wrong (no such bus, permission, not plain I2C). */
int lx_i2c_open(lx_i2c_t *b, const char *path, uint8_t addr, char *msg, size_t msglen);
imu_bus_t lx_i2c_bus(lx_i2c_t *b);
void lx_i2c_close(lx_i2c_t *b);

#endif
