/* qtrack-sbc's configuration file (/etc/qtrack.conf, tools/qtrack.conf): "key = value" lines,
 * '#' comments. Unknown keys and bad values are errors naming file:line, so that a typo does
 * not silently fall back to a default. Prefix sbc_. */
#ifndef QTRACK_SBC_CONF_H
#define QTRACK_SBC_CONF_H

#include <stddef.h>

#define SBC_IMU_AUTO (-1)
#define SBC_IMU_NONE (-2)

typedef struct {
    char i2c[64];         /* /dev/i2c-1 */
    int imu;              /* imu_chip_t, or SBC_IMU_AUTO: probe */
    int imu_addr;         /* 7-bit, or -1: the chip's usual ones */
    int ref_imu;          /* a second IMU on the reference segment (thorax, a stick's base):
                             imu_chip_t, SBC_IMU_AUTO, or SBC_IMU_NONE (the default) */
    int ref_imu_addr;     /* 7-bit, or -1: the moving IMU's other address (0x68 <-> 0x69 by AD0,
                             0x6A <-> 0x6B by SA0) */
    int joint_mm[6];      /* the joint centre from the reference and from the moving IMU, mm
                             (docs/joint.md; 0: the joint constraint off) */
    int rate_hz;          /* 1..1000 */
    int mode;             /* QT_PROTO_MODE_GYRO / _6D */
    char gpiochip[64];    /* gpiochip0 */
    int drdy, led, button; /* line offsets on gpiochip, -1 not wired */
    char hidg[64], sensor_hidg[64]; /* /dev/hidg0, /dev/hidg1 ("" none) */
    char model[256];      /* the stored limit model */
    int realtime;         /* SCHED_FIFO priority, 0 off */
    char log[256];        /* the sample log file ("" none) */
    int log_mib;          /* its size, MiB */
    int clock_scale;      /* 1: the device clock is CLOCK_MONOTONIC; N: runs N times faster, for
                             emulated rigs that compress device time (tests/kernel) */
} sbc_conf_t;

void sbc_conf_defaults(sbc_conf_t *c);
/* Applies the lines of text (the file's contents) named `name`; 0, or -1 with msg. */
int sbc_conf_parse(sbc_conf_t *c, const char *text, const char *name, char *msg, size_t msglen);
/* Reads and parses a file; a missing file is an error only if `required`. */
int sbc_conf_load(sbc_conf_t *c, const char *path, int required, char *msg, size_t msglen);

#endif
