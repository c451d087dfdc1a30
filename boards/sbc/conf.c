/* qtrack-sbc configuration (conf.h). */
#include "conf.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>

#include "imu.h"
#include "qtrack/err.h"
#include "qtrack/proto.h"

void sbc_conf_defaults(sbc_conf_t *c)
{
    memset(c, 0, sizeof *c);
    snprintf(c->i2c, sizeof c->i2c, "/dev/i2c-1");
    c->imu = SBC_IMU_AUTO, c->imu_addr = -1, c->rate_hz = 200, c->mode = QT_PROTO_MODE_6D;
    c->ref_imu = SBC_IMU_NONE, c->ref_imu_addr = -1;
    snprintf(c->gpiochip, sizeof c->gpiochip, "gpiochip0");
    c->drdy = c->led = c->button = -1;
    snprintf(c->hidg, sizeof c->hidg, "/dev/hidg0");
    snprintf(c->sensor_hidg, sizeof c->sensor_hidg, "/dev/hidg1");
    snprintf(c->model, sizeof c->model, "/var/lib/qtrack/model.qvol");
    c->realtime = 50, c->clock_scale = 1;
    snprintf(c->log, sizeof c->log, "/var/lib/qtrack/log.bin");
    c->log_mib = 16;
}

static int num(const char *v, long lo, long hi, long *out)
{
    char *e;
    errno = 0;
    long x = strtol(v, &e, 0);
    if (errno || e == v || *e || x < lo || x > hi) return QT_EINVAL;
    *out = x;
    return 0;
}

static int str(char *dst, size_t cap, const char *v)
{
    if (strlen(v) >= cap) return QT_EINVAL;
    memcpy(dst, v, strlen(v) + 1);
    return 0;
}

/* one "key = value": 0, QT_ENOENT unknown key, QT_EINVAL bad value */
static int apply(sbc_conf_t *c, const char *k, const char *v)
{
    long x;
    if (!strcmp(k, "i2c")) return str(c->i2c, sizeof c->i2c, v) ? QT_EINVAL : 0;
    if (!strcmp(k, "imu") || !strcmp(k, "ref_imu")) {
        static const char *const names[] = {"mpu6050", "mpu6500", "icm42688", "lsm6dso"};
        int *dst = k[0] == 'r' ? &c->ref_imu : &c->imu;
        if (!strcmp(v, "auto")) return *dst = SBC_IMU_AUTO, 0;
        if (k[0] == 'r' && !strcmp(v, "none")) return *dst = SBC_IMU_NONE, 0;
        for (int i = 0; i < 4; i++)
            if (!strcmp(v, names[i])) return *dst = i, 0;
        return QT_EINVAL;
    }
    if (!strcmp(k, "imu_addr") || !strcmp(k, "ref_imu_addr")) {
        int *dst = k[0] == 'r' ? &c->ref_imu_addr : &c->imu_addr;
        if (!strcmp(v, "auto")) return *dst = -1, 0;
        return num(v, 0x08, 0x77, &x) ? QT_EINVAL : (*dst = (int)x, 0);
    }
    if (!strcmp(k, "joint")) { /* six numbers in metres, or off */
        if (!strcmp(v, "off")) return memset(c->joint_mm, 0, sizeof c->joint_mm), 0;
        int mm[6];
        const char *p = v;
        for (int i = 0; i < 6; i++) {
            char *end;
            double d = strtod(p, &end);
            if (end == p || !(d > -32.0 && d < 32.0) || *end != (i < 5 ? ',' : '\0')) return QT_EINVAL;
            mm[i] = (int)lrint(d * 1000), p = end + 1;
        }
        return memcpy(c->joint_mm, mm, sizeof mm), 0;
    }
    if (!strcmp(k, "rate")) return num(v, 1, 1000, &x) ? QT_EINVAL : (c->rate_hz = (int)x, 0);
    if (!strcmp(k, "mode")) {
        if (!strcmp(v, "gyro")) return c->mode = QT_PROTO_MODE_GYRO, 0;
        if (!strcmp(v, "6d")) return c->mode = QT_PROTO_MODE_6D, 0;
        return QT_EINVAL; /* no magnetometer on the supported chips */
    }
    if (!strcmp(k, "gpiochip")) return str(c->gpiochip, sizeof c->gpiochip, v) ? QT_EINVAL : 0;
    int *line = !strcmp(k, "drdy") ? &c->drdy : !strcmp(k, "led") ? &c->led : !strcmp(k, "button") ? &c->button : NULL;
    if (line) return num(v, -1, 511, &x) ? QT_EINVAL : (*line = (int)x, 0);
    if (!strcmp(k, "hidg")) return !*v || str(c->hidg, sizeof c->hidg, v) ? QT_EINVAL : 0;
    if (!strcmp(k, "sensor_hidg")) return str(c->sensor_hidg, sizeof c->sensor_hidg, v) ? QT_EINVAL : 0;
    if (!strcmp(k, "model")) return !*v || str(c->model, sizeof c->model, v) ? QT_EINVAL : 0;
    if (!strcmp(k, "realtime")) return num(v, 0, 99, &x) ? QT_EINVAL : (c->realtime = (int)x, 0);
    if (!strcmp(k, "log")) return str(c->log, sizeof c->log, v) ? QT_EINVAL : 0;
    if (!strcmp(k, "log_mib")) return num(v, 1, 1024, &x) ? QT_EINVAL : (c->log_mib = (int)x, 0);
    if (!strcmp(k, "clock_scale")) return num(v, 1, 100, &x) ? QT_EINVAL : (c->clock_scale = (int)x, 0);
    return QT_ENOENT;
}

int sbc_conf_parse(sbc_conf_t *c, const char *text, const char *name, char *msg, size_t msglen)
{
    int ln = 0;
    for (const char *p = text; *p;) {
        const char *eol = strchr(p, '\n');
        size_t n = eol ? (size_t)(eol - p) : strlen(p);
        char line[512];
        ln++;
        if (n >= sizeof line) {
            snprintf(msg, msglen, "%s:%d: line too long", name, ln);
            return QT_EINVAL;
        }
        memcpy(line, p, n), line[n] = '\0';
        p += n + (eol ? 1 : 0);
        char *hash = strchr(line, '#');
        if (hash) *hash = '\0';
        char *k = line;
        while (isspace((unsigned char)*k)) k++;
        if (!*k) continue;
        char *eq = strchr(k, '=');
        if (!eq) {
            snprintf(msg, msglen, "%s:%d: want key = value", name, ln);
            return QT_EINVAL;
        }
        char *ke = eq, *v = eq + 1;
        while (ke > k && isspace((unsigned char)ke[-1])) ke--;
        *ke = '\0';
        while (isspace((unsigned char)*v)) v++;
        char *ve = v + strlen(v);
        while (ve > v && isspace((unsigned char)ve[-1])) ve--;
        *ve = '\0';
        int r = apply(c, k, v);
        if (r == QT_ENOENT) {
            snprintf(msg, msglen, "%s:%d: unknown key '%s' (i2c, imu, imu_addr, ref_imu, ref_imu_addr, joint, rate, mode, "
                                  "gpiochip, drdy, led, button, hidg, sensor_hidg, model, log, log_mib, realtime, "
                                  "clock_scale)", name, ln, k);
            return QT_EINVAL;
        }
        if (r == QT_EINVAL) {
            snprintf(msg, msglen, "%s:%d: bad value '%s' for %s", name, ln, v, k);
            return QT_EINVAL;
        }
    }
    return 0;
}

int sbc_conf_load(sbc_conf_t *c, const char *path, int required, char *msg, size_t msglen)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        if (!required && errno == ENOENT) return 0;
        snprintf(msg, msglen, "%s: %s", path, strerror(errno));
        return QT_EINVAL;
    }
    static char text[65536];
    size_t n = fread(text, 1, sizeof text - 1, f);
    int big = !feof(f);
    fclose(f);
    if (big) {
        snprintf(msg, msglen, "%s: larger than 64 KiB", path);
        return QT_EINVAL;
    }
    text[n] = '\0';
    if (memchr(text, '\0', n)) {
        snprintf(msg, msglen, "%s: not a text file", path);
        return QT_EINVAL;
    }
    return sbc_conf_parse(c, text, path, msg, msglen);
}
