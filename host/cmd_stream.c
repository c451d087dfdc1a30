/* qtrack info / stream / tare / upload: talking to a device (link.h). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cmd.h"
#include "link.h"
#include "out.h"
#include "qtrack/crc.h"
#include "qtrack/qvol.h"
#include "stream.h"

static volatile sig_atomic_t stop_flag;
static void on_sigint(int s) { (void)s, stop_flag = 1; }

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void host_stream_init(host_stream_t *s, FILE *log)
{
    memset(s, 0, sizeof *s);
    s->log = log;
    if (log) fprintf(log, "t,seq,qw,qx,qy,qz,inside,margin_deg,flags\n");
}

int host_stream_report(host_stream_t *s, const uint8_t *rep, host_sample_cb cb, void *ctx)
{
    qt_proto_samples_t r;
    int e = qt_proto_dec_samples(rep, QT_PROTO_REPORT_LEN, &r);
    if (e) {
        s->bad++;
        return e;
    }
    for (int k = 0; k < r.count; k++) {
        uint16_t seq = (uint16_t)(r.seq + k);
        if (s->n && seq != (uint16_t)(s->last_seq + 1)) s->lost += (uint16_t)(seq - s->last_seq - 1);
        s->last_seq = seq;
        uint32_t t_us = r.t0_us + r.s[k].dt_us;
        if (s->n && t_us < s->last_t_us) s->t_wraps++;
        s->last_t_us = t_us;
        host_sample_t hs;
        hs.t = ((double)s->t_wraps * 4294967296.0 + t_us) * 1e-6;
        hs.seq = seq;
        for (int i = 0; i < 4; i++) hs.q[i] = r.s[k].q[i] / 16384.0;
        hs.inside = r.s[k].flags & QT_PROTO_F_INSIDE ? 1 : 0;
        hs.model = r.s[k].flags & QT_PROTO_F_MODEL ? 1 : 0;
        hs.margin = r.s[k].margin / 64.0;
        hs.flags = r.s[k].flags;
        if (!s->n) s->t_first = hs.t;
        s->n++;
        if (hs.model) s->n_model++, s->n_inside += (unsigned long)hs.inside;
        s->last = hs;
        if (s->log)
            fprintf(s->log, "%.6f,%u,%.5f,%.5f,%.5f,%.5f,%d,%.3f,%u\n", hs.t, hs.seq, hs.q[0], hs.q[1], hs.q[2], hs.q[3],
                    hs.model ? hs.inside : -1, hs.margin, hs.flags);
        if (cb) cb(ctx, &hs);
    }
    if (s->log) fflush(s->log); /* an unplug loses at most what the OS buffered */
    return 0;
}

void host_stream_status(host_stream_t *s, FILE *f)
{
    double now = now_s();
    if (!s->st_wall) s->st_wall = now, s->st_t = s->t_first, s->st_n = s->n ? 1 : 0, s->st_tty = isatty(fileno(f));
    int tty = s->st_tty;
    if (now - s->st_wall < (tty ? 0.25 : 10.0)) return;
    const host_sample_t *h = &s->last;
    double rate = s->n > s->st_n && h->t > s->st_t ? (double)(s->n - s->st_n) / (h->t - s->st_t) : 0;
    fprintf(f, "%s%8.1f s  %6.0f Hz  lost %lu  q %+.3f %+.3f %+.3f %+.3f  %s%s", tty ? "\r" : "", h->t, rate, s->lost,
            h->q[0], h->q[1], h->q[2], h->q[3], !h->model ? "no model" : h->inside ? "inside " : "OUTSIDE",
            tty ? "   " : "\n");
    fflush(f);
    s->st_wall = now, s->st_t = h->t, s->st_n = s->n, s->st_open = tty;
}

void host_stream_status_end(host_stream_t *s, FILE *f)
{
    if (s->st_open) fputc('\n', f);
    s->st_open = 0;
}

int host_upload(host_link_t *l, const uint8_t *blob, uint32_t len, char *msg, size_t msglen)
{
    qt_proto_model_t m;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    uint32_t crc = qt_crc32(0, blob, len);
    memset(&m, 0, sizeof m);
    m.op = QT_PROTO_MODEL_BEGIN, m.total = len, m.crc32 = crc;
    qt_proto_enc_model(&m, rep);
    if (host_link_set(l, rep) != 0) {
        snprintf(msg, msglen, "the device refused the upload (BEGIN): %s", host_link_error(l));
        return -1;
    }
    for (uint32_t off = 0; off < len; off += QT_PROTO_CHUNK_MAX) {
        m.op = QT_PROTO_MODEL_CHUNK, m.offset = off;
        m.len = (uint8_t)(len - off < QT_PROTO_CHUNK_MAX ? len - off : QT_PROTO_CHUNK_MAX);
        memcpy(m.data, blob + off, m.len);
        qt_proto_enc_model(&m, rep);
        if (host_link_set(l, rep) != 0) {
            snprintf(msg, msglen, "chunk at %u refused", off);
            return -1;
        }
    }
    m.op = QT_PROTO_MODEL_COMMIT;
    qt_proto_enc_model(&m, rep);
    int rc = host_link_set(l, rep);
    qt_proto_model_state_t st;
    if (host_link_get(l, QT_PROTO_ID_MODEL, rep) || qt_proto_dec_model_state(rep, sizeof rep, &st)) {
        snprintf(msg, msglen, "cannot read the model state back: %s", host_link_error(l));
        return -1;
    }
    if (rc != 0 || st.active_crc != crc || st.active_len != len) {
        snprintf(msg, msglen, "the device did not take the model (error %d); its active model: %u bytes, CRC %08x",
                 st.last_error, st.active_len, st.active_crc);
        return -1;
    }
    snprintf(msg, msglen, "%u bytes, CRC %08x read back", len, crc);
    return 0;
}

static const char stream_help[] =
    "usage: qtrack stream [-d DEVICE] [--duration S] [-o LOG.csv]\n"
    "       qtrack info [-d DEVICE]\n"
    "       qtrack tare [-d DEVICE] [--clear]\n"
    "       qtrack upload MODEL.qvol [-d DEVICE]\n"
    "       qtrack record -o POSES.csv [-d DEVICE] [--duration S]\n"
    "\n"
    "DEVICE: hid:VID:PID[:SERIAL] (USB; default: the first qtrack device found),\n"
    "sim:SCENARIO[,--option=value...] (the simulated board),\n"
    "serial:PATH (a UART, or the pty of a QEMU board: -serial pty). --duration S stops\n"
    "after S seconds of device time from the first sample. stream shows a live status line (rate,\n"
    "samples lost by sequence gaps, pose, limit state); Ctrl-C ends it and closes the log,\n"
    "t,seq,qw,qx,qy,qz,inside,margin_deg,flags (inside -1: no model loaded).\n"
    "record streams like stream with the device recording (RECORD start, stop at the end)\n"
    "and writes the training poses for `qtrack learn`: t,qw,qx,qy,qz, one row a sample\n"
    "(samples whose reading was refused, flag 0x20, are left out).\n";

/* record: the poses for learn */
static void pose_row(void *ctx, const host_sample_t *p)
{
    if (p->flags & QT_PROTO_F_BADIN) return; /* a held estimate is not a pose */
    fprintf((FILE *)ctx, "%.6f,%.7f,%.7f,%.7f,%.7f\n", p->t, p->q[0], p->q[1], p->q[2], p->q[3]);
}

static int set_record(host_link_t *l, uint8_t op)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_record_t r = {op, 0, 0, 0};
    qt_proto_enc_record(&r, rep);
    return host_link_set(l, rep);
}

int cmd_list(int argc, char **argv)
{
    if (argc > 1 && (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help"))) {
        printf("usage: qtrack list\n\nLists qtrack devices on USB (VID:PID %04x:%04x): path, serial, board and firmware.\n"
               "The simulated board is always there as sim:SCENARIO.\n", QT_PROTO_USB_VID, QT_PROTO_USB_PID);
        return 0;
    }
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

int cmd_device(int argc, char **argv)
{
    const char *cmd = argv[0], *dev = NULL, *out = NULL, *file = NULL;
    double duration = 0;
    int clear = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-h") || !strcmp(argv[i], "--help")) {
            fputs(stream_help, stdout);
            return 0;
        } else if (!strcmp(argv[i], "-d") && i + 1 < argc) dev = argv[++i];
        else if (!strcmp(argv[i], "-o") && i + 1 < argc) out = argv[++i];
        else if (!strcmp(argv[i], "--duration") && i + 1 < argc) duration = atof(argv[++i]);
        else if (!strcmp(argv[i], "--clear")) clear = 1;
        else if (argv[i][0] != '-' && !file) file = argv[i];
        else {
            fprintf(stderr, "qtrack %s: unexpected '%s'\n\n%s", cmd, argv[i], stream_help);
            return 2;
        }
    }
    if (!strcmp(cmd, "record") && !out) {
        fprintf(stderr, "qtrack record: where to? (-o POSES.csv)\n\n%s", stream_help);
        return 2;
    }
    if (!strcmp(cmd, "upload") && !file) {
        fprintf(stderr, "qtrack upload: which model?\n\n%s", stream_help);
        return 2;
    }
    char msg[300];
    host_link_t *l = host_link_open(dev, msg, sizeof msg);
    if (!l) {
        fprintf(stderr, "qtrack %s: %s\n", cmd, msg);
        return 1;
    }
    int rc = 0;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    if (!strcmp(cmd, "info")) {
        qt_proto_info_t in;
        if (host_link_get(l, QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &in)) {
            fprintf(stderr, "qtrack info: %s: %s\n", dev ? dev : "the USB device", host_link_error(l));
            rc = 1;
        } else {
            printf("board %s, IMU %s, serial %s, firmware %u.%u.%u, protocol %u\n", in.board, in.imu, in.serial, in.fw[0],
                   in.fw[1], in.fw[2], in.proto);
            printf("rate %u Hz (max %u), mode %s, stream%s%s\n", in.rate_hz, in.max_rate_hz,
                   in.mode == 0 ? "gyro" : in.mode == 1 ? "6D" : "9D", in.stream & 1 ? " orientation" : "",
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
                if (st.last_error) printf("; last upload error %d", st.last_error);
                printf("\n");
            }
        }
    } else if (!strcmp(cmd, "tare")) {
        qt_proto_tare_t t = {clear ? QT_PROTO_TARE_CLEAR : QT_PROTO_TARE_NOW, {0, 0, 0, 0}};
        qt_proto_enc_tare(&t, rep);
        rc = host_link_set(l, rep) == 0 ? 0 : 1;
        if (rc) fprintf(stderr, "qtrack tare: %s\n", host_link_error(l));
        else printf("%s\n", clear ? "tare cleared" : "tared: the current pose is the reference");
    } else if (!strcmp(cmd, "upload")) {
        static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
        FILE *f = fopen(file, "rb");
        size_t n = f ? fread(blob, 1, sizeof blob, f) : 0;
        if (f) fclose(f);
        qt_qvol_t m;
        if (!f || qt_qvol_load(&m, blob, n) != QT_OK) {
            fprintf(stderr, "qtrack upload: %s: not a valid model (check it with qtrack eval-limits)\n", file);
            rc = 2;
        } else if (host_upload(l, blob, (uint32_t)n, msg, sizeof msg)) {
            fprintf(stderr, "qtrack upload: %s\n", msg);
            rc = 1;
        } else {
            printf("uploaded %s: %s\n", file, msg);
        }
    } else { /* stream, record */
        int rec = !strcmp(cmd, "record");
        host_out_t o = {0};
        if (out && host_out_open(&o, out)) {
            host_link_close(l);
            return 1;
        }
        if (rec) {
            fputs("t,qw,qx,qy,qz\n", o.f);
            if (set_record(l, QT_PROTO_REC_START)) {
                fprintf(stderr, "qtrack record: %s\n", host_link_error(l));
                host_out_abort(&o);
                host_link_close(l);
                return 1;
            }
        }
        qt_proto_info_t in; /* also wakes a board that waits for its host (the QEMU boards' serial link) */
        if (host_link_get(l, QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &in)) {
            fprintf(stderr, "qtrack %s: %s does not answer (%s): is it a qtrack device?\n", cmd,
                    dev ? dev : "the USB device", host_link_error(l));
            if (out) host_out_abort(&o);
            host_link_close(l);
            return 1;
        }
        fprintf(stderr, "qtrack %s: %s, IMU %s, %u Hz, %s\n", cmd, in.board, in.imu, in.rate_hz,
                in.mode == 0 ? "gyro" : in.mode == 1 ? "6D" : "9D");
        host_stream_t s;
        host_stream_init(&s, out && !rec ? o.f : NULL);
        signal(SIGINT, on_sigint);
        int gone = 0;
        while (!stop_flag) {
            int r = host_link_input(l, rep, 500);
            if (r < 0) {
                gone = 1;
                break;
            }
            if (r == 1) host_stream_report(&s, rep, rec ? pose_row : NULL, rec ? o.f : NULL);
            host_stream_status(&s, stderr);
            if (duration > 0 && s.n && s.last.t - s.t_first >= duration) break; /* S seconds of device time */
        }
        if (rec && !gone) (void)set_record(l, QT_PROTO_REC_STOP);
        host_stream_status_end(&s, stderr);
        fprintf(stderr, "%lu samples, %lu lost, %lu rejected reports\n", s.n, s.lost, s.bad + host_link_dropped(l));
        if (gone) { /* unplugged, reset or ended: what arrived is kept */
            fprintf(stderr, "qtrack %s: %s: the device went away (%s)%s%s\n", cmd, dev ? dev : "the USB device",
                    host_link_error(l), out ? "; the log holds every sample received: " : "", out ? out : "");
            rc = 1;
        }
        if (out && host_out_commit(&o)) rc = 1;
    }
    host_link_close(l);
    return rc;
}
