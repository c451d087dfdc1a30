/* IMU chip drivers, written against a register bus (I2C or SPI): configure full scale and
 * rate, read one sample and convert it to SI (hal_imu_sample_t). Prefix imu_.
 * Chips: MPU-6050 / MPU-6500 (TDK InvenSense, registers 0x19-0x75 of their register maps)
 * ICM-42688-P (DS-000347, user bank 0) and ST LSM6DSO (little-endian outputs). All run at
 * +-2000 deg/s and +-16 g, the widest ranges, since a strapped-on arm moves fast: 16.4
 * LSB/(deg/s) and 2048 LSB/g (TDK), 70 mdps/LSB and 0.488 mg/LSB (ST). */
#ifndef QTRACK_IMU_H
#define QTRACK_IMU_H

#include <stdint.h>

#include "qtrack/err.h"
#include "qtrack/hal.h"

/* A register bus: a burst read from reg, a one-register write; 0, or < 0 on a bus error.
 * The SPI flavour sets the read bit (0x80) itself; drivers see plain register numbers. */
typedef struct {
    int (*read)(void *ctx, uint8_t reg, uint8_t *buf, uint32_t n);
    int (*write)(void *ctx, uint8_t reg, uint8_t v);
    void *ctx;
} imu_bus_t;

typedef enum { IMU_MPU6050 = 0, IMU_MPU6500, IMU_ICM42688, IMU_LSM6DSO } imu_chip_t;

/* Errors: QT_E_BUS, QT_E_CHIPID, QT_E_RATE (qtrack/err.h). */

typedef struct {
    const imu_bus_t *bus;
    imu_chip_t chip;
    uint32_t rate_hz;   /* output data rate set */
    float g_per_lsb;    /* rad/s per LSB */
    float a_per_lsb;    /* m/s^2 per LSB */
    uint32_t bus_errors;
} imu_dev_t;

/* Resets and configures the chip for rate_hz (MPU: 1000/(1+div); ICM: 12.5 Hz..1 kHz,
 * LSM: 12.5 Hz..1.66 kHz, in steps, the nearest at or above). */
qt_err_t imu_init(imu_dev_t *d, imu_chip_t chip, const imu_bus_t *bus, uint32_t rate_hz);
/* Reads the current sample into s (g, a; no magnetometer; t_us left to the caller);
 * flags HAL_IMU_GSAT / HAL_IMU_ASAT when an axis sits at full scale. */
qt_err_t imu_read(imu_dev_t *d, hal_imu_sample_t *s);
const char *imu_chip_name(imu_chip_t c);

/* Where each chip answers on I2C (7-bit; TDK 0x68/0x69 by AD0, ST 0x6A/0x6B by SA0), in the
 * order boards probe them: the chips with the most specific WHO_AM_I first. */
typedef struct {
    imu_chip_t chip;
    uint8_t addr;
} imu_candidate_t;
extern const imu_candidate_t imu_candidates[];
extern const unsigned imu_ncandidates;

#endif
