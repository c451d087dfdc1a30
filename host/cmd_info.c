/* qtrack list, qtrack info: which devices there are, and what one of them is. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "qtrack/err.h"
#include "qtrack/log.h"
#include "learn.h"
#include "qtrack/crc.h"

static const char list_help[] =
    "usage: qtrack list\n"
    "\n"
    "Lists qtrack devices on USB (VID:PID 1209:0001): URI, hidraw path, board, IMU and firmware.\n"
    "The simulated board is always there as sim:SCENARIO (qtrack sim --list names them).\n";

static const char info_help[] =
    "usage: qtrack info [-d DEVICE]\n"
    "       qtrack info MODEL.qvol\n"
    "\n"
    "With a model file: what it checks (the pose and the columns it was learned from), its\n"
    "kind, size and CRC-32 (the number qtrack upload and the device show), name, training size,\n"
    "share of rotation space, reference and twist axis, and the kind's parameters.\n"
    "\n"
    "With a device: its board, IMU, serial number, firmware and protocol version, its rate and\n"
    "fusion mode, what it streams, its limit model (size and CRC-32, an upload in progress,\n"
    "the reason of the last refused upload), which calibrations it applies, its sample log's\n"
    "use (sessions, samples, blocks and bytes held, hours left at the rate, what it does when\n"
    "full), and its counters\n"
    "(samples, dropped because the loop was late, rejected and saturated readings, limit\n"
    "violations, rejected reports and uploads, loop overruns, uptime).\n"
    "\n" HOST_DEVICE_HELP;

int cmd_list(int argc, char **argv)
{
    const host_opt_t opts[] = {HOST_OPT_END};
    host_cmd_t c = {.cmd = "list", .help = list_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    host_hid_info_t d[16];
    int n = host_hid_list(d, 16);
    if (n < 0) {
        fprintf(stderr, "qtrack list: cannot enumerate USB HID devices (hidapi)\n");
        return 1;
    }
    for (int i = 0; i < n; i++) {
        char uri[96], msg[300];
        uint8_t rep[QT_PROTO_REPORT_LEN];
        qt_proto_info_t in;
        snprintf(uri, sizeof uri, "hid:%04x:%04x:%s", d[i].vid, d[i].pid, d[i].serial);
        host_link_t *l = host_link_open(uri, msg, sizeof msg);
        if (l && host_link_get(l, QT_PROTO_ID_INFO, rep) == 0 && qt_proto_dec_info(rep, sizeof rep, &in) == 0)
            printf("%s  %s  board %s, IMU %s, firmware %u.%u.%u\n", uri, d[i].path, in.board, in.imu, in.fw[0], in.fw[1],
                   in.fw[2]);
        else
            printf("%s  %s  (%s)\n", uri, d[i].path, l ? host_link_error(l) : msg);
        host_link_close(l);
    }
    if (n == 0)
        printf("no qtrack device on USB (plugged in? without permission, install the udev rule: sudo make install);\n"
               "the simulated board: -d sim:shoulder\n");
    return 0;
}

static int model_info(const char *path)
{
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    size_t n;
    qt_qvol_t m;
    int e = host_qvol_read(path, blob, sizeof blob, &n, &m, 0, "qtrack info");
    if (e) return e == QT_EIO ? 1 : 2;
    qt_qvol_meta_t d;
    int has = qt_qvol_meta(&m, &d) == 0;
    printf("%s: %s model, format version %u, %u bytes, CRC-32 %08x (the number qtrack upload and the device show)\n",
           path, host_qvol_kind_name(m.kind), blob[4], m.len, qt_crc32(0, blob, m.len));
    if (has) {
        printf("checks: %s, learned from the columns %s\n", host_qvol_pose_text(&d), d.columns);
        printf("name: %s\n", d.name[0] ? d.name : "(none)");
        printf("learned from %lu poses; accepts %.2f%% of rotation space\n", (unsigned long)d.training, d.share_1e4 / 100.0);
    } else {
        printf("no description (format version 1): it does not say which poses it checks or what it was learned from\n");
    }
    printf("reference: %.6f %.6f %.6f %.6f (w x y z), twist axis %c\n", m.ref.w / 1073741824.0, m.ref.x / 1073741824.0,
           m.ref.y / 1073741824.0, m.ref.z / 1073741824.0, 'x' + m.axis);
    if (m.kind == QT_QVOL_GRID) printf("grid: %u x %u cells a cube face, %u twist bins\n", m.p1, m.p1, m.p2);
    else if (m.kind == QT_QVOL_IMPLICIT) printf("implicit: %u primitives\n", m.p1);
    else if (m.kind == QT_QVOL_FIELD)
        printf("field: swing distance and twist range at the corners of %u x %u cells a cube face (%u corners)\n", m.p1,
               m.p1, 6u * (m.p1 + 1u) * (m.p1 + 1u));
    else printf("cone: swing ellipse and twist range\n");
    return 0;
}

int cmd_info(int argc, char **argv)
{
    const char *dev = NULL, *file[1] = {NULL};
    int np = 0;
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_OPT_END};
    host_cmd_t c = {.cmd = "info", .help = info_help, .opts = opts, .pos = file, .pos_max = 1, .npos = &np};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (file[0] && dev) {
        fprintf(stderr, "qtrack info: a model file or a device (-d), not both\n");
        return 2;
    }
    if (file[0]) return model_info(file[0]);
    int orc;
    host_link_t *l = host_link_open_for("info", dev, &orc);
    if (!l) return orc;
    int rc = 0;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_info_t in;
    if (host_link_get(l, QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &in)) {
        fprintf(stderr, "qtrack info: %s: %s\n", dev ? dev : "the USB device", host_link_error(l));
        rc = 1;
    } else {
        printf("board %s, IMU %s, serial %s, firmware %u.%u.%u, protocol %u\n", in.board, in.imu, in.serial, in.fw[0],
               in.fw[1], in.fw[2], in.proto);
        printf("rate %u Hz (max %u), mode %s, stream%s%s\n", in.rate_hz, in.max_rate_hz,
               host_mode_name(in.mode), in.stream & 1 ? " orientation" : "",
               in.stream & 2 ? " raw" : "");
        qt_proto_model_state_t st;
        if (host_link_get(l, QT_PROTO_ID_MODEL, rep) || qt_proto_dec_model_state(rep, sizeof rep, &st)) {
            fprintf(stderr, "qtrack info: cannot read the model state: %s\n", host_link_error(l));
            rc = 1;
        } else {
            if (st.active_len)
                printf("model %u bytes, CRC %08x", st.active_len, st.active_crc);
            else
                printf("no model");
            if (st.state == QT_PROTO_UP_RECEIVING)
                printf("; an upload is open: %u of %u bytes received", st.received, st.expected);
            if (st.last_error) printf("; last upload refused: %s (error %d)", qt_err_str(st.last_error), st.last_error);
            printf("\n");
        }
        qt_proto_calib_t cal;
        if (host_link_get(l, QT_PROTO_ID_CALIB, rep) == 0 && qt_proto_dec_calib(rep, sizeof rep, &cal) == 0) {
            printf("calibration:%s%s%s%s%s (qtrack config shows the values)\n", cal.parts ? "" : " none",
                   cal.parts & QT_PROTO_CAL_GYRO ? " gyro bias" : "", cal.parts & QT_PROTO_CAL_ACC ? " accelerometer" : "",
                   cal.parts & QT_PROTO_CAL_MAG ? " magnetometer" : "",
                   cal.parts & QT_PROTO_CAL_AXES ? " axes (the gyro's scale and axes)" : "");
        } else {
            printf("calibration: not reported (firmware before the CALIB report)\n");
        }
        qt_proto_record_t rec;
        qt_proto_log_t lg;
        uint8_t lq[QT_PROTO_REPORT_LEN];
        qt_proto_log_req_t q = {QT_PROTO_LOG_INFO, 0, 0, 0, 0};
        qt_proto_enc_log_req(&q, lq);
        int have_log = host_link_set(l, lq) == 0 && host_link_get(l, QT_PROTO_ID_LOG, rep) == 0 &&
                       qt_proto_dec_log(rep, sizeof rep, &lg) == 0 && lg.view == QT_PROTO_LOGV_INFO;
        if (have_log && (lg.flags & QT_PROTO_LOGF_PRESENT)) {
            unsigned sessions = lg.used ? (unsigned)(uint16_t)(lg.last_session - lg.first_session) + 1 : 0;
            char which[48] = "";
            if (sessions) snprintf(which, sizeof which, " (%u..%u)", lg.first_session, lg.last_session);
            printf("sample log: %u session%s%s, %lu samples in %lu of %lu blocks (%.1f of %.1f KiB, %.1f%%); "
                   "%.2f h left at %u Hz%s%s\n",
                   sessions, sessions == 1 ? "" : "s", which, (unsigned long)lg.samples,
                   (unsigned long)lg.used, (unsigned long)lg.nblocks, lg.used * (QT_LOG_BLOCK / 1024.0),
                   lg.nblocks * (QT_LOG_BLOCK / 1024.0), lg.nblocks ? 100.0 * lg.used / lg.nblocks : 0.0,
                   in.rate_hz ? (double)(lg.nblocks - lg.used) * QT_LOG_PER_BLOCK / in.rate_hz / 3600.0 : 0.0, in.rate_hz,
                   lg.flags & QT_PROTO_LOGF_WRAP ? ", wraps when full" : ", stops when full",
                   lg.flags & QT_PROTO_LOGF_RECORDING ? ", recording" : "");
            if (lg.refused || lg.errors)
                printf("sample log: %lu samples refused (full), %lu flash errors\n", (unsigned long)lg.refused,
                       (unsigned long)lg.errors);
        } else if (host_link_get(l, QT_PROTO_ID_RECORD, rep) == 0 && qt_proto_dec_record(rep, sizeof rep, &rec) == 0) {
            if (rec.capacity) /* firmware before the LOG report */
                printf("sample log: %lu samples of %lu (%.1f%%; %.2f h left at %u Hz)%s\n", (unsigned long)rec.stored,
                       (unsigned long)rec.capacity, 100.0 * rec.stored / rec.capacity,
                       in.rate_hz ? (double)(rec.capacity - rec.stored) / in.rate_hz / 3600.0 : 0.0, in.rate_hz,
                       rec.state ? ", recording" : "");
            else
                printf("sample log: none on this board%s\n", rec.state ? " (recording marks the stream only)" : "");
        }
        qt_proto_status_t sc;
        if (host_link_get(l, QT_PROTO_ID_STATUS, rep) == 0 && qt_proto_dec_status(rep, sizeof rep, &sc) == 0) {
            const uint32_t *k = sc.c;
            printf("counters: %lu samples, %lu dropped (the loop was late), %lu rejected sensor values, saturated gyro "
                   "%lu / accelerometer %lu, %lu limit violations, %lu rejected reports, %lu rejected uploads, %lu loop "
                   "overruns, up %.1f s\n",
                   (unsigned long)k[QT_PROTO_ST_SAMPLES], (unsigned long)k[QT_PROTO_ST_DROPPED],
                   (unsigned long)k[QT_PROTO_ST_BADIN], (unsigned long)k[QT_PROTO_ST_GSAT],
                   (unsigned long)k[QT_PROTO_ST_ASAT], (unsigned long)k[QT_PROTO_ST_VIOLATIONS],
                   (unsigned long)k[QT_PROTO_ST_BADREPORT], (unsigned long)k[QT_PROTO_ST_BADUPLOAD],
                   (unsigned long)k[QT_PROTO_ST_OVERRUNS], k[QT_PROTO_ST_UPTIME_MS] / 1000.0);
        }
    }
    host_link_close(l);
    return rc;
}
