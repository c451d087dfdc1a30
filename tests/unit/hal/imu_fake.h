/* A register-level fake of the IMU chips (MPU-6050, MPU-6500, ICM-42688-P, LSM6DSO) for the driver
 * tests: a register file with each chip's reset values and behaviour (WHO_AM_I, soft reset,
 * sleep / sensors off after reset, full-scale fields read back), fed with SI values that it
 * quantizes with the datasheet's sensitivity for the range the driver selected. Bus errors
 * can be injected. Written from the register maps, independently of hal/imu. */
#ifndef QTRACK_IMU_FAKE_H
#define QTRACK_IMU_FAKE_H

#include <stdint.h>

#include "imu.h"

typedef struct {
    imu_chip_t chip;
    uint8_t reg[128];
    int fail_in;       /* > 0: the bus transfer after this many fails (-1 never) */
    uint32_t writes;
} imu_fake_t;

void imu_fake_init(imu_fake_t *f, imu_chip_t chip);
imu_bus_t imu_fake_bus(imu_fake_t *f);
/* Latches a sample: rad/s and m/s^2, quantized and saturated as the chip would. */
void imu_fake_feed(imu_fake_t *f, const double g[3], const double a[3]);
/* The sensitivities the fake applies now (LSB per rad/s, LSB per m/s^2). */
void imu_fake_sens(const imu_fake_t *f, double *g_lsb, double *a_lsb);

#endif
