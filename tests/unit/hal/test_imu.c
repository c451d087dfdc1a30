/* hal/imu drivers against the register fake fed by the simulator: the configuration they
 * write (checked against the register maps), the conversion of real register layouts
 * (big-endian int16, scale, offsets), saturation, wrong WHO_AM_I and bus errors.
 * Built twice: test_imu hands the drivers the fake's bus directly; test_i2cdev (IMU_VIA_I2CDEV)
 * puts hal/linux/i2cdev.c in between, with a fake I2C adapter behind the i2c-dev system calls,
 * so the same checks run through the Linux board's code path. */
#include <math.h>

#include "check.h"
#include "imu.h"
#include "imu_fake.h"
#ifdef IMU_VIA_I2CDEV
#include "i2cdev.h"
#include "i2cdev_fake.h"
static lx_i2c_t lx_bus;
/* the chip behind i2c-dev at its usual address */
static imu_bus_t make_bus(imu_fake_t *f)
{
    char msg[200];
    i2c_adapter.chip = f, i2c_adapter.addr = f->chip == IMU_LSM6DSO ? 0x6A : 0x68, i2c_adapter.funcs = 0x1u; /* I2C_FUNC_I2C */
    lx_i2c_close(&lx_bus);
    CHECK(lx_i2c_open(&lx_bus, I2CDEV_FAKE_PATH, i2c_adapter.addr, msg, sizeof msg) == 0, "i2c-dev open: %s", msg);
    return lx_i2c_bus(&lx_bus);
}
#else
static imu_bus_t make_bus(imu_fake_t *f) { return imu_fake_bus(f); }
#endif
#include "sim_scenario.h"
#include "sim_sensor.h"
#include "qtrack/err.h"

static void run_chip(imu_chip_t chip)
{
    const char *nm = imu_chip_name(chip);
    imu_fake_t f;
    imu_fake_init(&f, chip);
    imu_bus_t bus = make_bus(&f);
    imu_dev_t d;
    CHECK(imu_init(&d, chip, &bus, 100) == QT_OK, "%s init", nm);
    CHECK(d.rate_hz == (chip == IMU_LSM6DSO ? 104u : 100u), "%s rate %u", nm, (unsigned)d.rate_hz);
    if (chip == IMU_LSM6DSO) {
        CHECK(f.reg[0x10] == 0x44 && f.reg[0x11] == 0x4C, "%s 104 Hz, +-16 g / +-2000 dps: %02x %02x", nm, f.reg[0x10],
              f.reg[0x11]);
        CHECK(f.reg[0x12] & 0x40, "%s block data update", nm);
    } else if (chip == IMU_ICM42688) {
        CHECK(f.reg[0x4E] == 0x0F, "%s gyro and accel in low-noise mode", nm);
        CHECK(f.reg[0x4F] == 0x08 && f.reg[0x50] == 0x08, "%s +-2000 dps / +-16 g at ODR code 8 (100 Hz)", nm);
    } else {
        CHECK(!(f.reg[0x6B] & 0x40) && (f.reg[0x6B] & 7) == 1, "%s awake on the PLL", nm);
        CHECK(f.reg[0x19] == 9 && (f.reg[0x1A] & 7) == 3, "%s 1 kHz / (1 + 9), DLPF on", nm);
        CHECK(((f.reg[0x1B] >> 3) & 3) == 3 && ((f.reg[0x1C] >> 3) & 3) == 3, "%s +-2000 dps / +-16 g", nm);
    }
    double gs, as;
    imu_fake_sens(&f, &gs, &as);

    /* a shoulder session, sampled noise-free: the driver returns what the fake quantized */
    const sim_scenario_info_t *info = sim_scenario_find("shoulder");
    static sim_scenario_t sc;
    double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < info->nparams; i++) memcpy(v[i], info->params[i].def, sizeof v[i]);
    char msg[160];
    CHECK(sim_scenario_build(&sc, info, (const double(*)[3])v, 1, 10, msg, sizeof msg) == 0, "scenario: %s", msg);
    sim_sensor_t sen;
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    sim_sensor_init(&sen, sim_noise_find("ideal"), &env, 100, 1);
    double gerr = 0, aerr = 0;
    for (int k = 0; k <= 1000; k++) {
        double t = k / 100.0;
        sim_reading_t r;
        sim_sensor_sample(&sen, t, sim_scenario_rate(&sc, t), qt_vec3d_make(0, 0, 0), sim_scenario_q(&sc, t),
                          sim_scenario_acc(&sc, t), &r);
        imu_fake_feed(&f, r.g, r.a);
        hal_imu_sample_t s;
        CHECK(imu_read(&d, &s) == QT_OK && s.flags == 0, "%s read at %g", nm, t);
        for (int i = 0; i < 3; i++) {
            gerr = fmax(gerr, fabs(s.g[i] - r.g[i])), aerr = fmax(aerr, fabs(s.a[i] - r.a[i]));
        }
    }
    /* half an LSB of quantization, plus float rounding */
    CHECK(gerr <= 0.5 / gs * 1.001 + 1e-6, "%s gyro error %.3g rad/s (LSB %.3g)", nm, gerr, 1 / gs);
    CHECK(aerr <= 0.5 / as * 1.001 + 1e-5, "%s accel error %.3g m/s^2 (LSB %.3g)", nm, aerr, 1 / as);
    printf("%-12s max error: gyro %.2e rad/s (LSB %.2e), accel %.2e m/s^2 (LSB %.2e)\n", nm, gerr, 1 / gs, aerr, 1 / as);

    /* full scale: flagged */
    double g[3] = {60, 0, -0.1}, a[3] = {0, 200, 9.8}; /* beyond every range: 3438 deg/s, 20 g */
    imu_fake_feed(&f, g, a);
    hal_imu_sample_t s;
    CHECK(imu_read(&d, &s) == QT_OK && (s.flags & HAL_IMU_GSAT) && (s.flags & HAL_IMU_ASAT), "%s saturation flags", nm);
    CHECK(fabs(s.g[0] - 32767 / gs) < 1e-3 && fabs(s.a[1] - 32767 / as) < 1e-3, "%s saturated values", nm);

    /* a bus error: reported, counted */
    f.fail_in = 0;
    CHECK(imu_read(&d, &s) == QT_E_BUS && d.bus_errors == 1, "%s bus error counted", nm);
    f.fail_in = 3;
    imu_fake_init(&f, chip), f.fail_in = 3;
    CHECK(imu_init(&d, chip, &bus, 100) == QT_E_BUS, "%s bus error during init", nm);
}

int main(void)
{
#ifdef IMU_VIA_I2CDEV
    lx_sys = &i2cdev_fake_sys;
#endif
    run_chip(IMU_MPU6050);
    run_chip(IMU_MPU6500);
    run_chip(IMU_ICM42688);
    run_chip(IMU_LSM6DSO);

    /* the wrong chip, rates out of range, the nearest ODR at or above */
    imu_fake_t f;
    imu_fake_init(&f, IMU_MPU6500);
    imu_bus_t bus = make_bus(&f);
    imu_dev_t d;
    CHECK(imu_init(&d, IMU_ICM42688, &bus, 100) == QT_E_CHIPID, "ICM driver on an MPU-6500: wrong WHO_AM_I");
    CHECK(imu_init(&d, IMU_MPU6050, &bus, 100) == QT_E_CHIPID, "MPU-6050 driver on an MPU-6500");
    CHECK(imu_init(&d, IMU_MPU6500, &bus, 2000) == QT_E_RATE, "MPU above 1 kHz");
    CHECK(imu_init(&d, IMU_MPU6500, &bus, 300) == QT_OK && d.rate_hz == 333 && f.reg[0x19] == 2, "MPU 300 -> 333 Hz");
    imu_fake_init(&f, IMU_ICM42688);
    CHECK(imu_init(&d, IMU_ICM42688, &bus, 286) == QT_OK && d.rate_hz == 500 && (f.reg[0x4F] & 15) == 15,
          "ICM 286 -> 500 Hz");
    CHECK(imu_init(&d, IMU_ICM42688, &bus, 5000) == QT_E_RATE, "ICM above 1 kHz");
    CHECK(imu_init(&d, IMU_LSM6DSO, &bus, 100) == QT_E_CHIPID, "LSM driver on an ICM");
    imu_fake_init(&f, IMU_LSM6DSO);
    CHECK(imu_init(&d, IMU_LSM6DSO, &bus, 400) == QT_OK && d.rate_hz == 416 && (f.reg[0x11] >> 4) == 6, "LSM 400 -> 416 Hz");
#ifdef IMU_VIA_I2CDEV
    /* i2c-dev itself: every transfer one register-device shape, a NACK is a bus error, the
     * adapter and the path are checked at open */
    CHECK(i2c_adapter.bad_shape == 0 && i2c_adapter.reads > 4000 && i2c_adapter.writes > 20,
          "%u reads (reg + repeated-start read), %u writes (reg, value), %u of another shape", i2c_adapter.reads,
          i2c_adapter.writes, i2c_adapter.bad_shape);
    lx_bus.addr = 0x69; /* AD0 high on the breakout, the config says 0x68 */
    uint32_t nacks = i2c_adapter.nacks;
    CHECK(imu_init(&d, IMU_LSM6DSO, &bus, 100) == QT_E_BUS && i2c_adapter.nacks == nacks + 1 && lx_bus.errors >= 1,
          "a NACK at the wrong address is a bus error, counted");
    lx_i2c_close(&lx_bus);
    CHECK(i2c_adapter.open_fds == 0, "the device file closed (%d open)", i2c_adapter.open_fds);
    char msg[200];
    lx_i2c_t b2;
    i2c_adapter.funcs = 0;
    CHECK(lx_i2c_open(&b2, I2CDEV_FAKE_PATH, 0x68, msg, sizeof msg) == QT_EIO && strstr(msg, "I2C_FUNC_I2C") &&
              i2c_adapter.open_fds == 0,
          "an SMBus-only adapter is refused and closed: %s", msg);
    CHECK(lx_i2c_open(&b2, "/dev/i2c-9", 0x68, msg, sizeof msg) == QT_EIO && strstr(msg, "/dev/i2c-9") &&
              strstr(msg, "i2c-dev"),
          "a missing bus says how to enable it: %s", msg);
    printf("through i2c-dev: %u transactions, %u NACKs\n", i2c_adapter.transactions, i2c_adapter.nacks);
    return check_report("test_i2cdev");
#else
    return check_report("test_imu");
#endif
}
