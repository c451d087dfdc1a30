/* IMU drivers (imu.h). Register numbers and fields from the chips' register maps. */
#include "imu.h"

#include <stddef.h>
#include "qtrack/quat.h"
#include "qtrack/le.h"
#include "qtrack/err.h"

#define G0 9.80665f

/* ---- MPU-6050 / MPU-6500 ---- */
enum {
    MPU_SMPLRT_DIV = 0x19, /* rate = 1 kHz / (1 + div) with the DLPF on */
    MPU_CONFIG = 0x1A,     /* DLPF_CFG [2:0] */
    MPU_GYRO_CONFIG = 0x1B,  /* FS_SEL [4:3]: 3 = +-2000 deg/s */
    MPU_ACCEL_CONFIG = 0x1C, /* AFS_SEL [4:3]: 3 = +-16 g */
    MPU_ACCEL_XOUT_H = 0x3B, /* ax ay az temp gx gy gz, big-endian int16 */
    MPU_PWR_MGMT_1 = 0x6B,   /* bit 7 reset; CLKSEL [2:0] = 1: PLL on the X gyro */
    MPU_WHO_AM_I = 0x75,
};

/* ---- ICM-42688-P, user bank 0 ---- */
enum {
    ICM_DEVICE_CONFIG = 0x11, /* bit 0: soft reset */
    ICM_TEMP_DATA1 = 0x1D,    /* temp ax ay az gx gy gz, big-endian int16 */
    ICM_PWR_MGMT0 = 0x4E,     /* GYRO_MODE [3:2], ACCEL_MODE [1:0]: 3 = low noise */
    ICM_GYRO_CONFIG0 = 0x4F,  /* GYRO_FS_SEL [7:5] (0 = +-2000 deg/s), GYRO_ODR [3:0] */
    ICM_ACCEL_CONFIG0 = 0x50, /* ACCEL_FS_SEL [7:5] (0 = +-16 g), ACCEL_ODR [3:0] */
    ICM_WHO_AM_I = 0x75,
    ICM_REG_BANK_SEL = 0x76,
};

/* ---- LSM6DSO ---- */
enum {
    LSM_WHO_AM_I = 0x0F,
    LSM_CTRL1_XL = 0x10, /* ODR_XL [7:4], FS_XL [3:2]: 01 = +-16 g */
    LSM_CTRL2_G = 0x11,  /* ODR_G [7:4], FS_G [3:2]: 11 = +-2000 deg/s */
    LSM_CTRL3_C = 0x12,  /* BDU bit 6, IF_INC bit 2, SW_RESET bit 0 */
    LSM_OUTX_L_G = 0x22, /* gx gy gz ax ay az, little-endian int16 */
};

static const struct { uint16_t hz; uint8_t code; } lsm_odr[] = {
    {13, 1}, {26, 2}, {52, 3}, {104, 4}, {208, 5}, {416, 6}, {833, 7}, {1666, 8}, /* 12.5 Hz as 13 */
};

static const struct { uint16_t hz; uint8_t code; } icm_odr[] = {
    {13, 11}, {25, 10}, {50, 9}, {100, 8}, {200, 7}, {500, 15}, {1000, 6}, /* 12.5 Hz as 13 */
};

const imu_candidate_t imu_candidates[] = {{IMU_ICM42688, 0x68}, {IMU_MPU6500, 0x68}, {IMU_MPU6050, 0x68},
                                          {IMU_LSM6DSO, 0x6A},  {IMU_LSM6DSO, 0x6B}, {IMU_ICM42688, 0x69},
                                          {IMU_MPU6500, 0x69},  {IMU_MPU6050, 0x69}};
const unsigned imu_ncandidates = sizeof imu_candidates / sizeof imu_candidates[0];

const char *imu_chip_name(imu_chip_t c)
{
    return c == IMU_MPU6050    ? "MPU-6050"
           : c == IMU_MPU6500  ? "MPU-6500"
           : c == IMU_ICM42688 ? "ICM-42688-P"
           : c == IMU_LSM6DSO  ? "LSM6DSO"
                               : "?";
}

static int wr(imu_dev_t *d, uint8_t reg, uint8_t v)
{
    if (d->bus->write(d->bus->ctx, reg, v) < 0) return d->bus_errors++, -1;
    return 0;
}

static int rd(imu_dev_t *d, uint8_t reg, uint8_t *b, uint32_t n)
{
    if (d->bus->read(d->bus->ctx, reg, b, n) < 0) return d->bus_errors++, -1;
    return 0;
}

qt_err_t imu_init(imu_dev_t *d, imu_chip_t chip, const imu_bus_t *bus, uint32_t rate_hz)
{
    d->bus = bus, d->chip = chip, d->bus_errors = 0, d->rate_hz = 0;
    d->g_per_lsb = ((float)QT_RAD_PER_DEG) / 16.4f, d->a_per_lsb = G0 / 2048.0f;
    uint8_t id;
    if (chip == IMU_MPU6050 || chip == IMU_MPU6500) {
        if (rate_hz < 4 || rate_hz > 1000) return QT_E_RATE;
        if (rd(d, MPU_WHO_AM_I, &id, 1)) return QT_E_BUS;
        if (id != (chip == IMU_MPU6050 ? 0x68 : 0x70)) return QT_E_CHIPID;
        uint32_t div = 1000u / rate_hz - 1u;
        if (wr(d, MPU_PWR_MGMT_1, 0x80) || wr(d, MPU_PWR_MGMT_1, 0x01) || wr(d, MPU_CONFIG, 0x03) ||
            wr(d, MPU_SMPLRT_DIV, (uint8_t)div) || wr(d, MPU_GYRO_CONFIG, 3u << 3) || wr(d, MPU_ACCEL_CONFIG, 3u << 3))
            return QT_E_BUS;
        d->rate_hz = 1000u / (1u + div);
        return QT_OK;
    }
    if (chip == IMU_LSM6DSO) {
        d->g_per_lsb = 0.070f * ((float)QT_RAD_PER_DEG), d->a_per_lsb = 0.488e-3f * G0;
        size_t k = 0;
        while (k < sizeof lsm_odr / sizeof lsm_odr[0] && lsm_odr[k].hz < rate_hz) k++;
        if (rate_hz == 0 || k == sizeof lsm_odr / sizeof lsm_odr[0]) return QT_E_RATE;
        if (rd(d, LSM_WHO_AM_I, &id, 1)) return QT_E_BUS;
        if (id != 0x6C) return QT_E_CHIPID;
        if (wr(d, LSM_CTRL3_C, 0x01) || wr(d, LSM_CTRL3_C, 0x44) || /* reset; then BDU + auto-increment */
            wr(d, LSM_CTRL1_XL, (uint8_t)(lsm_odr[k].code << 4 | 1u << 2)) ||
            wr(d, LSM_CTRL2_G, (uint8_t)(lsm_odr[k].code << 4 | 3u << 2)))
            return QT_E_BUS;
        d->rate_hz = lsm_odr[k].hz;
        return QT_OK;
    }
    if (chip != IMU_ICM42688) return QT_E_CHIPID;
    size_t k = 0;
    while (k < sizeof icm_odr / sizeof icm_odr[0] && icm_odr[k].hz < rate_hz) k++;
    if (rate_hz == 0 || k == sizeof icm_odr / sizeof icm_odr[0]) return QT_E_RATE;
    if (wr(d, ICM_REG_BANK_SEL, 0) || rd(d, ICM_WHO_AM_I, &id, 1)) return QT_E_BUS;
    if (id != 0x47) return QT_E_CHIPID;
    if (wr(d, ICM_DEVICE_CONFIG, 0x01) || wr(d, ICM_REG_BANK_SEL, 0) || wr(d, ICM_GYRO_CONFIG0, icm_odr[k].code) ||
        wr(d, ICM_ACCEL_CONFIG0, icm_odr[k].code) || wr(d, ICM_PWR_MGMT0, 0x0F))
        return QT_E_BUS;
    d->rate_hz = icm_odr[k].hz;
    return QT_OK;
}

static int16_t be16(const uint8_t *p) { return (int16_t)(uint16_t)((uint16_t)p[0] << 8 | p[1]); }

qt_err_t imu_read(imu_dev_t *d, hal_imu_sample_t *s)
{
    uint8_t b[14];
    int lsm = d->chip == IMU_LSM6DSO, icm = d->chip == IMU_ICM42688;
    if (rd(d, lsm ? LSM_OUTX_L_G : icm ? ICM_TEMP_DATA1 : MPU_ACCEL_XOUT_H, b, lsm ? 12u : 14u)) return QT_E_BUS;
    /* offsets of accel and gyro in the burst */
    const uint8_t *pa = lsm ? b + 6 : icm ? b + 2 : b, *pg = lsm ? b : b + 8;
    s->flags = 0;
    for (int i = 0; i < 3; i++) {
        int16_t ra = lsm ? (int16_t)qt_le_get16(pa + 2 * i) : be16(pa + 2 * i), rg = lsm ? (int16_t)qt_le_get16(pg + 2 * i) : be16(pg + 2 * i);
        if (ra == 32767 || ra == -32768) s->flags |= HAL_IMU_ASAT;
        if (rg == 32767 || rg == -32768) s->flags |= HAL_IMU_GSAT;
        s->a[i] = (float)ra * d->a_per_lsb, s->g[i] = (float)rg * d->g_per_lsb, s->m[i] = 0;
    }
    return QT_OK;
}
