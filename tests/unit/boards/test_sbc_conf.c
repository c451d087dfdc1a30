/* boards/sbc/conf.c: the configuration file of qtrack-sbc — the shipped example parses to the
 * documented defaults plus its examples, every key, comments and spacing, and each kind of
 * mistake names its file and line without changing what was parsed before. */
#include "check.h"
#include "conf.h"
#include "imu.h"
#include "qtrack/proto.h"
#include "qtrack/err.h"

static int parse(sbc_conf_t *c, const char *text, char *msg)
{
    sbc_conf_defaults(c);
    return sbc_conf_parse(c, text, "t.conf", msg, 300);
}

int main(int argc, char **argv)
{
    sbc_conf_t c;
    char msg[300] = "";
    sbc_conf_defaults(&c);
    CHECK(!strcmp(c.i2c, "/dev/i2c-1") && c.imu == SBC_IMU_AUTO && c.imu_addr == -1 && c.rate_hz == 200 &&
              c.mode == QT_PROTO_MODE_6D && c.drdy == -1 && c.led == -1 && c.button == -1 && !strcmp(c.hidg, "/dev/hidg0") &&
              !strcmp(c.sensor_hidg, "/dev/hidg1") && c.realtime == 50,
          "defaults");
    /* the example shipped in tools/ */
    if (argc > 1) {
        CHECK(sbc_conf_load(&c, argv[1], 1, msg, sizeof msg) == 0, "tools/qtrack.conf: %s", msg);
        CHECK(c.drdy == 17 && c.led == 27 && c.button == 22 && c.rate_hz == 200 && !strcmp(c.model, "/var/lib/qtrack/model.qvol"),
              "the example's lines: drdy %d led %d button %d", c.drdy, c.led, c.button);
    }
    CHECK(parse(&c, "  # only a comment\n\n i2c=/dev/i2c-3   \nimu = lsm6dso # ST\nimu_addr = 0x6b\nrate=1000\n"
                    "mode = gyro\ngpiochip = gpiochip4\ndrdy = 5\nled=-1\nbutton = 6\nhidg = /dev/hidg2\nsensor_hidg =\n"
                    "model = /tmp/m.qvol\nrealtime = 0",
                msg) == 0,
          "every key: %s", msg);
    CHECK(!strcmp(c.i2c, "/dev/i2c-3") && c.imu == IMU_LSM6DSO && c.imu_addr == 0x6B && c.rate_hz == 1000 &&
              c.mode == QT_PROTO_MODE_GYRO && !strcmp(c.gpiochip, "gpiochip4") && c.drdy == 5 && c.led == -1 &&
              c.button == 6 && !strcmp(c.hidg, "/dev/hidg2") && c.sensor_hidg[0] == 0 && !strcmp(c.model, "/tmp/m.qvol") &&
              c.realtime == 0,
          "values applied");
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"rate = 200\nrat = 100\n", "t.conf:2: unknown key 'rat'"},
        {"rate = 0\n", "t.conf:1: bad value '0' for rate"},
        {"rate = 1001\n", "t.conf:1: bad value '1001' for rate"},
        {"rate = 100Hz\n", "t.conf:1: bad value '100Hz' for rate"},
        {"imu = bmi270\n", "t.conf:1: bad value 'bmi270' for imu"},
        {"imu_addr = 0x80\n", "t.conf:1: bad value '0x80' for imu_addr"},
        {"mode = 9d\n", "t.conf:1: bad value '9d' for mode"},
        {"\n\nled 27\n", "t.conf:3: want key = value"},
        {"drdy = -2\n", "t.conf:1: bad value '-2' for drdy"},
        {"hidg =\n", "t.conf:1: bad value '' for hidg"},
        {"realtime = 100\n", "t.conf:1: bad value '100' for realtime"},
    };
    for (unsigned i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        msg[0] = 0;
        CHECK(parse(&c, bad[i].text, msg) == QT_EINVAL && !strncmp(msg, bad[i].want, strlen(bad[i].want)), "'%s' -> '%s'",
              bad[i].text, msg);
    }
    char longline[700];
    memset(longline, 'x', sizeof longline - 1), longline[sizeof longline - 1] = 0;
    CHECK(parse(&c, longline, msg) == QT_EINVAL && strstr(msg, "too long"), "a long line: %s", msg);
    /* a second IMU on the reference segment, and the joint centre from each (metres -> mm) */
    sbc_conf_defaults(&c);
    CHECK(c.ref_imu == SBC_IMU_NONE && c.ref_imu_addr == -1 && c.joint_mm[0] == 0, "no reference IMU by default");
    CHECK(parse(&c, "ref_imu = mpu6050\nref_imu_addr = 0x69\njoint = 0.18, 0.10,-0.1,-0.15,0,0\n", msg) == 0 &&
              c.ref_imu == IMU_MPU6050 && c.ref_imu_addr == 0x69 && c.joint_mm[0] == 180 && c.joint_mm[1] == 100 &&
              c.joint_mm[2] == -100 && c.joint_mm[3] == -150 && c.joint_mm[5] == 0,
          "ref_imu, ref_imu_addr, joint: %s", msg);
    CHECK(parse(&c, "ref_imu = auto\njoint = off\n", msg) == 0 && c.ref_imu == SBC_IMU_AUTO && c.joint_mm[0] == 0,
          "ref_imu auto, joint off");
    CHECK(parse(&c, "joint = 0.1,0.2\n", msg) == QT_EINVAL && strstr(msg, "bad value"), "joint wants six numbers: %s", msg);
    CHECK(parse(&c, "joint = 0.1,0.2,0.3,0.4,0.5,40\n", msg) == QT_EINVAL, "a lever arm of 40 m refused");
    CHECK(parse(&c, "ref_imu = bmi270\n", msg) == QT_EINVAL && parse(&c, "ref_imu_addr = 0x80\n", msg) == QT_EINVAL,
          "an unknown chip, an address past 0x77 refused");
    CHECK(parse(&c, "imu = none\n", msg) == QT_EINVAL, "none is for the reference IMU only");
    CHECK(sbc_conf_load(&c, "/nonexistent/qtrack.conf", 0, msg, sizeof msg) == 0, "a missing optional file is fine");
    CHECK(sbc_conf_load(&c, "/nonexistent/qtrack.conf", 1, msg, sizeof msg) == QT_EINVAL && strstr(msg, "No such file"),
          "a missing -c file is an error: %s", msg);
    return check_report("test_sbc_conf");
}
