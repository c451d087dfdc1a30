/* qtrack config: a device's settings (rate, fusion mode, mount matrix) and the calibration
 * it applies, read and written. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib.h"
#include "cmd.h"
#include "link.h"
#include "magcal.h"
#include "opt.h"
#include "qtrack/err.h"
#include "stream.h"

static const char config_help[] =
    "usage: qtrack config [-d DEVICE] [--rate HZ] [--mode gyro|6d|9d] [--mount AXES]\n"
    "                     [--calib SETTINGS.txt] [--clear-calib] [--log-full stop|wrap]\n"
    "                     [--log-powerup on|off] [--ref on|off] [--ref-mount AXES]\n"
    "                     [--joint RX,RY,RZ,MX,MY,MZ | --joint off] [--sensor moving|ref]\n"
    "\n"
    "Shows the device's settings and calibration; with options, changes them first. The device\n"
    "keeps them across power-off where it has storage (flash, a file; the simulated and QEMU\n"
    "boards until they stop), beside its limit model.\n"
    "  --rate HZ      sample rate (1..4000; the IMU takes the nearest it has)\n"
    "  --mode M       fusion: gyro (integration only), 6d (+ accelerometer), 9d (+ magnetometer)\n"
    "  --mount AXES   how the sensor sits on the board: the chip axis each body axis is, e.g.\n"
    "                 x,y,z (as it is), -y,x,z (turned 90 deg about z), x,-y,-z (upside down);\n"
    "                 a rotation (no mirror). Raw logs and the fusion use the body axes\n"
    "  --calib FILE   upload the calibration in a settings file (gyro_bias, acc_offset, acc_scale,\n"
    "                 acc_cross, gyro_matrix, mag_hard, mag_soft, as qtrack calibrate-gyro, calibrate-acc and\n"
    "                 calibrate-mag write them); parts the file does not hold stay as they are\n"
    "  --clear-calib  forget the calibration (the gyro bias is then learned at rest and in motion)\n"
    "  --log-full W   when the sample log is full: stop (refuse new samples, counted; the default)\n"
    "                 or wrap (erase the oldest sector for the newest)\n"
    "  --log-powerup on|off  start recording into the log at power-up (a session without a\n"
    "                 host: qtrack download reads it later)\n"
    "  --ref on|off   a board with two IMUs (the second on the reference segment: the thorax, a\n"
    "                 stick's base): report and check the moving segment relative to it; a model\n"
    "                 of the other pose is then refused (docs/protocol.md, \"Two sensors\")\n"
    "  --ref-mount AXES  how the reference IMU sits on its segment (as --mount)\n"
    "  --joint R      the joint centre from each sensor in its own axes, metres: the reference's\n"
    "                 x,y,z then the moving one's (e.g. 0.18,0.10,-0.10,-0.15,0,0 for a sternum\n"
    "                 and an upper-arm sensor): the relative heading kept by the joint in 6D\n"
    "                 (docs/joint.md); off forgets it\n"
    "  --sensor S     which sensor --calib and --clear-calib are for: moving (the default, and\n"
    "                 the only one of a one-IMU board) or ref\n"
    "\n" HOST_DEVICE_HELP;

/* "x,-y,z": body axis i is chip axis |a_i| with its sign */
static int parse_mount(const char *s, int8_t m[9])
{
    memset(m, 0, 9);
    const char *p = s;
    for (int i = 0; i < 3; i++) {
        int sg = 1;
        if (*p == '-' || *p == '+') sg = *p++ == '-' ? -1 : 1;
        if (*p < 'x' || *p > 'z') return -1;
        m[3 * i + (*p++ - 'x')] = (int8_t)sg;
        if (i < 2 && *p++ != ',') return -1;
    }
    return *p || !qt_proto_mount_ok(m) ? -1 : 0;
}

static void print_mount(const int8_t m[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            if (m[3 * i + j]) printf("%s%s%c", i ? "," : "", m[3 * i + j] < 0 ? "-" : "", "xyz"[j]);
}

int cmd_config(int argc, char **argv)
{
    const char *dev = NULL, *mode = NULL, *mount = NULL, *calib = NULL, *full = NULL, *powerup = NULL;
    const char *ref = NULL, *ref_mount = NULL, *joint = NULL, *sensor = NULL;
    double rate = 0;
    int clear = 0;
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_NUM("--rate", &rate, 1, QT_PROTO_MAX_RATE_HZ),
                               HOST_STR("--mode", NULL, &mode), HOST_STR("--mount", NULL, &mount),
                               HOST_STR("--calib", NULL, &calib), HOST_FLAG("--clear-calib", NULL, &clear),
                               HOST_STR("--log-full", NULL, &full), HOST_STR("--log-powerup", NULL, &powerup),
                               HOST_STR("--ref", NULL, &ref), HOST_STR("--ref-mount", NULL, &ref_mount),
                               HOST_STR("--joint", NULL, &joint), HOST_STR("--sensor", NULL, &sensor), HOST_OPT_END};
    host_cmd_t c = {.cmd = "config", .help = config_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    int8_t mnt[9];
    int md = -1;
    if (mode) {
        md = host_parse_mode(mode);
        if (md < 0) {
            fprintf(stderr, "qtrack config: --mode %s: want gyro, 6d or 9d\n", mode);
            return 2;
        }
    }
    if (mount && parse_mount(mount, mnt)) {
        fprintf(stderr, "qtrack config: --mount %s: want three signed axes naming a rotation, e.g. -y,x,z "
                        "(each of x, y, z once; a mirror such as -x,y,z is no mounting)\n", mount);
        return 2;
    }
    if ((full && strcmp(full, "stop") && strcmp(full, "wrap")) || (powerup && strcmp(powerup, "on") && strcmp(powerup, "off"))) {
        fprintf(stderr, "qtrack config: %s: want %s\n", full && strcmp(full, "stop") && strcmp(full, "wrap") ? "--log-full" : "--log-powerup",
                full && strcmp(full, "stop") && strcmp(full, "wrap") ? "stop or wrap" : "on or off");
        return 2;
    }
    int8_t rmnt[9];
    if (ref_mount && parse_mount(ref_mount, rmnt)) {
        fprintf(stderr, "qtrack config: --ref-mount %s: want three signed axes naming a rotation, e.g. -y,x,z\n", ref_mount);
        return 2;
    }
    if ((ref && strcmp(ref, "on") && strcmp(ref, "off")) || (sensor && strcmp(sensor, "moving") && strcmp(sensor, "ref"))) {
        fprintf(stderr, "qtrack config: %s\n", ref && strcmp(ref, "on") && strcmp(ref, "off") ? "--ref: want on or off"
                                                                                          : "--sensor: want moving or ref");
        return 2;
    }
    double jv[6] = {0};
    if (joint && strcmp(joint, "off")) {
        int nj = 0;
        char *end = NULL;
        for (const char *p = joint; nj < 6; p = end + 1) {
            jv[nj] = strtod(p, &end);
            if (end == p || !(jv[nj] > -32.7 && jv[nj] < 32.7)) break;
            nj++;
            if (*end != ',') break;
        }
        if (nj != 6 || *end) {
            fprintf(stderr, "qtrack config: --joint %s: want six numbers in metres (the reference's x,y,z, the moving"
                            " sensor's x,y,z), or off\n", joint);
            return 2;
        }
    }
    if (calib && clear) {
        fprintf(stderr, "qtrack config: --calib and --clear-calib: one or the other\n");
        return 2;
    }
    qt_fusion_settings_t set;
    unsigned found = 0;
    if (calib) { /* read before the device is touched: a bad file changes nothing */
        char msg[300];
        qt_fusion_defaults(&set);
        if (host_settings_read(calib, &set, &found, msg, sizeof msg)) {
            fprintf(stderr, "qtrack config: %s\n", msg);
            return 2;
        }
        if (!found) {
            fprintf(stderr, "qtrack config: %s holds no calibration (gyro_bias, acc_offset, acc_scale, acc_cross, gyro_matrix, mag_hard, "
                            "mag_soft)\n", calib);
            return 2;
        }
        qt_proto_calib_t probe; /* the file's own parts in range, before the device is touched */
        if (host_calib_record(&set, found, NULL, &probe, msg, sizeof msg)) {
            fprintf(stderr, "qtrack config: %s: %s\n", calib, msg);
            return 2;
        }
    }
    int orc;
    host_link_t *l = host_link_open_for("config", dev, &orc);
    if (!l) return orc;
    int rc = 0;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_config_t cf;
    qt_proto_calib_t cal;
    if (host_device_settings(l, "config", &cf, &cal)) {
        host_link_close(l);
        return 1;
    }
    if (rate > 0 || md >= 0 || mount || full || powerup || ref || ref_mount || joint) {
        if (ref) cf.ref = !strcmp(ref, "on");
        if (ref_mount) memcpy(cf.ref_mount, rmnt, 9);
        if (cf.ref && !qt_proto_mount_ok(cf.ref_mount)) memset(cf.ref_mount, 0, 9), cf.ref_mount[0] = cf.ref_mount[4] = cf.ref_mount[8] = 1;
        for (int i = 0; i < 6 && joint; i++) cf.joint_mm[i] = (int16_t)lrint(jv[i] * 1000);
        if (full) cf.log = (uint8_t)(!strcmp(full, "wrap") ? cf.log | QT_PROTO_LOG_WRAP : cf.log & ~QT_PROTO_LOG_WRAP);
        if (powerup)
            cf.log = (uint8_t)(!strcmp(powerup, "on") ? cf.log | QT_PROTO_LOG_POWERUP : cf.log & ~QT_PROTO_LOG_POWERUP);
        if (rate > 0) cf.rate_hz = (uint16_t)rate;
        if (md >= 0) cf.mode = (uint8_t)md;
        if (mount) memcpy(cf.mount, mnt, 9);
        qt_proto_enc_config(&cf, rep);
        int r = host_link_set(l, rep);
        if (r) {
            fprintf(stderr, "qtrack config: %s\n", r < 0 ? host_link_error(l) : "the device refused the settings (a "
                                                                                "rate its IMU cannot run? --ref on a "
                                                                                "board with one IMU?)");
            rc = 1;
        }
    }
    if (rc == 0 && (calib || clear)) {
        qt_proto_calib_t nc;
        char msg[300];
        int to_ref = sensor && !strcmp(sensor, "ref");
        /* the device's settings are the moving sensor's: the reference's parts the file lacks are none */
        if (to_ref) cal = (qt_proto_calib_t){QT_PROTO_CALIB_VERSION, 0, {0}, {0}, {0}, {0}, {0}, 0, 1, {0}, {0}, {0}};
        if (clear) memset(&nc, 0, sizeof nc), nc.version = QT_PROTO_CALIB_VERSION;
        else if (host_calib_record(&set, found, &cal, &nc, msg, sizeof msg)) {
            fprintf(stderr, "qtrack config: %s: %s\n", calib, msg);
            host_link_close(l);
            return 2;
        }
        nc.sensor = sensor && !strcmp(sensor, "ref") ? 1 : 0;
        if (host_calib_set(l, &nc, msg, sizeof msg)) {
            fprintf(stderr, "qtrack config: %s\n", msg);
            rc = 1;
        }
    }
    if (host_device_settings(l, "config", &cf, &cal)) {
        rc = 1;
    } else {
        printf("rate %u Hz, mode %s, mount ", cf.rate_hz, host_mode_name(cf.mode));
        print_mount(cf.mount);
        printf(", sample log: %s when full, recording at power-up %s\n", cf.log & QT_PROTO_LOG_WRAP ? "wraps" : "stops",
               cf.log & QT_PROTO_LOG_POWERUP ? "on" : "off");
        if (cf.ref) {
            printf("two sensors: the pose is the moving segment's relative to the reference; reference mount ");
            print_mount(cf.ref_mount);
            int jon = 0;
            for (int i = 0; i < 6; i++) jon |= cf.joint_mm[i] != 0;
            if (jon)
                printf(", joint centre from the reference %.3f,%.3f,%.3f m, from the moving sensor %.3f,%.3f,%.3f m\n",
                       cf.joint_mm[0] * 1e-3, cf.joint_mm[1] * 1e-3, cf.joint_mm[2] * 1e-3, cf.joint_mm[3] * 1e-3,
                       cf.joint_mm[4] * 1e-3, cf.joint_mm[5] * 1e-3);
            else
                printf(", no joint centre (6D: the relative heading is set by qtrack tare --heading)\n");
        }
        if (cal.sensor) printf("calibration of the reference sensor:\n");
        host_calib_print(stdout, &cal, "");
    }
    host_link_close(l);
    return rc;
}
