/* The IMU register fake (imu_fake.h). */
#include "imu_fake.h"

#include <math.h>
#include <string.h>

static const double PI = 3.14159265358979323846, G0 = 9.80665;

static int is_mpu(const imu_fake_t *f) { return f->chip == IMU_MPU6050 || f->chip == IMU_MPU6500; }
static int is_lsm(const imu_fake_t *f) { return f->chip == IMU_LSM6DSO; }

static void reset(imu_fake_t *f)
{
    memset(f->reg, 0, sizeof f->reg);
    if (is_lsm(f)) {
        f->reg[0x0F] = 0x6C, f->reg[0x12] = 0x04; /* CTRL1_XL = CTRL2_G = 0: power-down; IF_INC */
    } else if (is_mpu(f)) {
        f->reg[0x6B] = 0x40; /* PWR_MGMT_1: SLEEP after reset */
        f->reg[0x75] = f->chip == IMU_MPU6050 ? 0x68 : 0x70;
    } else {
        f->reg[0x4F] = 0x06, f->reg[0x50] = 0x06; /* +-2000 deg/s, +-16 g, 1 kHz */
        f->reg[0x75] = 0x47;                      /* PWR_MGMT0 = 0: sensors off */
    }
}

void imu_fake_init(imu_fake_t *f, imu_chip_t chip)
{
    memset(f, 0, sizeof *f);
    f->chip = chip, f->fail_in = -1;
    reset(f);
}

static int failed(imu_fake_t *f)
{
    if (f->fail_in < 0) return 0;
    if (f->fail_in == 0) return 1;
    f->fail_in--;
    return 0;
}

static int bus_read(void *ctx, uint8_t r, uint8_t *b, uint32_t n)
{
    imu_fake_t *f = ctx;
    if (failed(f) || r + n > sizeof f->reg) return -1;
    memcpy(b, f->reg + r, n);
    return 0;
}

static int bus_write(void *ctx, uint8_t r, uint8_t v)
{
    imu_fake_t *f = ctx;
    if (failed(f) || r >= sizeof f->reg) return -1;
    f->writes++;
    if (r == (is_lsm(f) ? 0x0F : 0x75)) return 0; /* read-only */
    if (is_lsm(f) && r == 0x12 && (v & 0x01)) return reset(f), 0;
    if (is_mpu(f) && r == 0x6B && (v & 0x80)) return reset(f), 0;
    if (!is_mpu(f) && r == 0x11 && (v & 0x01)) return reset(f), 0;
    f->reg[r] = v;
    return 0;
}

imu_bus_t imu_fake_bus(imu_fake_t *f)
{
    imu_bus_t b = {bus_read, bus_write, f};
    return b;
}

void imu_fake_sens(const imu_fake_t *f, double *g_lsb, double *a_lsb)
{
    /* LSB per deg/s and per g, by full-scale field (register maps) */
    static const double mpu_g[4] = {131, 65.5, 32.8, 16.4}, mpu_a[4] = {16384, 8192, 4096, 2048};
    static const double icm_g[8] = {16.4, 32.8, 65.5, 131, 262, 524.3, 1048.6, 2097.2};
    static const double icm_a[4] = {2048, 4096, 8192, 16384};
    double gd, ag;
    /* LSM6DSO: mdps/LSB by FS_G and mg/LSB by FS_XL (00 2 g, 01 16 g, 10 4 g, 11 8 g) */
    static const double lsm_g[4] = {8.75, 17.5, 35, 70}, lsm_a[4] = {0.061, 0.488, 0.122, 0.244};
    if (is_lsm(f))
        gd = (f->reg[0x11] & 2) ? 1000 / 4.375 : 1000 / lsm_g[(f->reg[0x11] >> 2) & 3],
        ag = 1000 / lsm_a[(f->reg[0x10] >> 2) & 3];
    else if (is_mpu(f)) gd = mpu_g[(f->reg[0x1B] >> 3) & 3], ag = mpu_a[(f->reg[0x1C] >> 3) & 3];
    else gd = icm_g[(f->reg[0x4F] >> 5) & 7], ag = icm_a[(f->reg[0x50] >> 5) & 3];
    *g_lsb = gd * 180.0 / PI, *a_lsb = ag / G0;
}

static void put(uint8_t *p, double v)
{
    long c = lround(v);
    c = c > 32767 ? 32767 : c < -32768 ? -32768 : c;
    uint16_t u = (uint16_t)(int16_t)c;
    p[0] = (uint8_t)(u >> 8), p[1] = (uint8_t)u;
}

void imu_fake_feed(imu_fake_t *f, const double g[3], const double a[3])
{
    double gs, as;
    imu_fake_sens(f, &gs, &as);
    if (is_lsm(f)) { /* little-endian; a powered-down sensor keeps 0 */
        int gon = (f->reg[0x11] >> 4) != 0, aon = (f->reg[0x10] >> 4) != 0;
        for (int i = 0; i < 3; i++) {
            uint8_t t[2];
            put(t, gon ? g[i] * gs : 0), f->reg[0x22 + 2 * i] = t[1], f->reg[0x23 + 2 * i] = t[0];
            put(t, aon ? a[i] * as : 0), f->reg[0x28 + 2 * i] = t[1], f->reg[0x29 + 2 * i] = t[0];
        }
    } else if (is_mpu(f)) {
        int on = !(f->reg[0x6B] & 0x40);
        for (int i = 0; i < 3; i++) put(f->reg + 0x3B + 2 * i, on ? a[i] * as : 0), put(f->reg + 0x43 + 2 * i, on ? g[i] * gs : 0);
        put(f->reg + 0x41, 0);
    } else {
        int gon = ((f->reg[0x4E] >> 2) & 3) != 0, aon = (f->reg[0x4E] & 3) != 0; /* off: -32768 */
        for (int i = 0; i < 3; i++)
            put(f->reg + 0x1F + 2 * i, aon ? a[i] * as : -32768), put(f->reg + 0x25 + 2 * i, gon ? g[i] * gs : -32768);
        put(f->reg + 0x1D, 0);
    }
}
