/* qtrack stream, qtrack record: samples from a device, to a log or to training poses. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "out.h"
#include "qtrack/err.h"
#include "stream.h"

static volatile sig_atomic_t stop_flag;
static void on_sigint(int s) { (void)s, stop_flag = 1; }

static const char stream_help[] =
    "usage: qtrack stream [-d DEVICE] [--raw] [--duration S] [-o LOG.csv]\n"
    "\n"
    "Streams orientations from a device with a live status line (rate, samples lost by sequence\n"
    "gaps, pose, limit state). Ctrl-C ends it and closes the log, one row a sample:\n"
    "t,seq,qw,qx,qy,qz,inside,margin_deg,flags (inside -1: no model loaded).\n"
    "  --raw          the sensor readings too, in columns gx,gy,gz,ax,ay,az,mx,my,mz after seq\n"
    "                 (rad/s, m/s^2, uT; the board's axes after its mount matrix, calibration\n"
    "                 not applied; at the raw report's resolution, docs/protocol.md): the log\n"
    "                 feeds qtrack fuse, integrate, calibrate-acc and calibrate-mag\n"
    "  --duration S   stop after S seconds of device time from the first sample\n"
    "  --stall S      end with an error when no report comes for S seconds (default: 10, or\n"
    "                 eight reports' time at a slow rate); Ctrl-C, SIGTERM and SIGHUP end it too\n"
    "  -o LOG.csv     the log (written whole: it appears when the stream ends)\n"
    "\n" HOST_DEVICE_HELP;

static const char record_help[] =
    "usage: qtrack record -o POSES.csv [-d DEVICE] [--raw] [--duration S] [--log LOG.csv]\n"
    "\n"
    "Streams like qtrack stream with the device recording (RECORD start, stop at the end) and\n"
    "writes the training poses for `qtrack learn`: t,qw,qx,qy,qz, one row a sample (samples\n"
    "whose reading was refused, flag 0x20, are left out).\n"
    "  --raw          t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz: the readings beside the poses\n"
    "                 (as qtrack sim writes them)\n"
    "  --duration S   stop after S seconds of device time from the first sample\n"
    "  --stall S      end with an error when no report comes for S seconds (default 10)\n"
    "  --log LOG.csv  the stream's log as well, in qtrack stream's columns (what the device's own\n"
    "                 sample log holds of the session: qtrack download)\n"
    "\n" HOST_DEVICE_HELP;

/* record: the poses for learn */
static void pose_row(void *ctx, const host_sample_t *p)
{
    if (p->flags & QT_PROTO_F_BADIN) return; /* a held estimate is not a pose */
    FILE *f = ctx;
    fprintf(f, "%.6f,", p->t);
    if (p->has_raw)
        fprintf(f, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,", p->g[0], p->g[1], p->g[2], p->a[0], p->a[1], p->a[2],
                p->m[0], p->m[1], p->m[2]);
    fprintf(f, "%.7f,%.7f,%.7f,%.7f\n", p->q[0], p->q[1], p->q[2], p->q[3]);
}

static int set_record(host_link_t *l, uint8_t op)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_record_t r = {op, 0, 0, 0};
    qt_proto_enc_record(&r, rep);
    return host_link_set(l, rep);
}

typedef struct {
    const char *dev, *out, *log; /* log: record's stream log */
    double duration; /* s of device time, 0: until Ctrl-C */
    double stall;    /* s without a report that end the stream, 0: automatic */
    int rec, raw;
} stream_opts_t;

static int stream_run(const stream_opts_t *so)
{
    const char *cmd = so->rec ? "record" : "stream", *dev = so->dev, *out = so->out;
    double duration = so->duration;
    /* SIGTERM (systemd, timeout) and SIGHUP (a closed terminal) end the stream as Ctrl-C does:
     * the log closed and complete */
    signal(SIGINT, on_sigint), signal(SIGTERM, on_sigint), signal(SIGHUP, on_sigint);
    int orc;
    host_link_t *l = host_link_open_for(cmd, dev, &orc);
    if (!l) return orc;
    int rc = 0;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    int rec = so->rec;
    host_out_t o = {0}, lo = {0};
    if ((out && host_out_open(&o, out)) || (so->log && host_out_open(&lo, so->log))) {
        if (out && o.f) host_out_abort(&o);
        host_link_close(l);
        return 1;
    }
    if (rec) {
        fputs(so->raw ? "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz\n" : "t,qw,qx,qy,qz\n", o.f);
        if (set_record(l, QT_PROTO_REC_START)) {
            fprintf(stderr, "qtrack record: %s\n", host_link_error(l));
            host_out_abort(&o);
            if (so->log) host_out_abort(&lo);
            host_link_close(l);
            return 1;
        }
    }
    qt_proto_info_t in; /* also wakes a board that waits for its host (the QEMU boards' serial link) */
    if (host_link_get(l, QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &in)) {
        fprintf(stderr, "qtrack %s: %s does not answer (%s): is it a qtrack device?\n", cmd,
                dev ? dev : "the USB device", host_link_error(l));
        if (out) host_out_abort(&o);
        if (so->log) host_out_abort(&lo);
        host_link_close(l);
        return 1;
    }
    fprintf(stderr, "qtrack %s: %s, IMU %s, %u Hz, %s%s\n", cmd, in.board, in.imu, in.rate_hz,
            host_mode_name(in.mode), so->raw ? ", raw readings" : "");
    uint8_t old_stream = QT_PROTO_STREAM_ORIENT;
    if (so->raw && host_stream_bits(l, cmd, QT_PROTO_STREAM_ORIENT | QT_PROTO_STREAM_RAW, &old_stream)) {
        if (out) host_out_abort(&o);
        if (so->log) host_out_abort(&lo);
        host_link_close(l);
        return 1;
    }
    host_stream_t s;
    host_stream_init(&s, out && !rec ? o.f : so->log ? lo.f : NULL, so->raw);
    /* a device that stops sending while its port stays open: a stall, reported, not a hang
     * (a report carries up to 4 samples, so at a low rate reports come seldom) */
    double stall = so->stall > 0 ? so->stall : fmax(10, in.rate_hz ? 32.0 / in.rate_hz : 0);
    double last_rep = host_mono_s();
    int gone = 0, stalled = 0;
    while (!stop_flag) {
        int r = host_link_input(l, rep, 500);
        if (r < 0) {
            gone = 1;
            break;
        }
        if (r == 1) last_rep = host_mono_s(), host_stream_report(&s, rep, rec ? pose_row : NULL, rec ? o.f : NULL);
        else if (host_mono_s() - last_rep > stall) {
            stalled = 1;
            break;
        }
        host_stream_status(&s, stderr);
        if (duration > 0 && s.n && s.last.t - s.t_first >= duration) break; /* S seconds of device time */
    }
    int ended = gone && host_link_sim_ended(l); /* the simulated scenario is over: a normal end */
    if (rec && !gone) (void)set_record(l, QT_PROTO_REC_STOP);
    if (so->raw && !gone) (void)host_stream_bits(l, cmd, old_stream, NULL); /* as it was for the next tool */
    gone = gone && !ended;
    host_stream_status_end(&s, stderr);
    fprintf(stderr, "%lu samples, %lu lost, %lu rejected reports", s.n, s.lost, s.bad + host_link_dropped(l));
    if (so->raw) fprintf(stderr, ", %lu without their raw half", s.unjoined);
    fputc('\n', stderr);
    if (ended)
        fprintf(stderr, "qtrack %s: the simulated scenario ended after %.1f s of device time%s%s\n", cmd,
                s.n ? s.last.t - s.t_first : 0.0, out ? "; log: " : "", out ? out : "");
    if (stalled) {
        fprintf(stderr, "qtrack %s: %s sent nothing for %.0f s: stopped (--stall S waits longer)%s%s\n", cmd,
                dev ? dev : "the USB device", stall, out ? "; the log holds every sample received: " : "", out ? out : "");
        rc = 1;
    }
    if (gone) { /* unplugged, reset or ended: what arrived is kept */
        fprintf(stderr, "qtrack %s: %s: the device went away (%s)%s%s\n", cmd, dev ? dev : "the USB device",
                host_link_error(l), out ? "; the log holds every sample received: " : "", out ? out : "");
        rc = 1;
    }
    if (out && host_out_commit(&o)) rc = 1;
    if (so->log && host_out_commit(&lo)) rc = 1;
    host_link_close(l);
    return rc;
}

static int stream_cmd(int argc, char **argv, int rec)
{
    stream_opts_t o = {NULL, NULL, NULL, 0, 0, rec, 0};
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &o.dev), HOST_STR("--output", "-o", &o.out),
                               HOST_FLAG("--raw", NULL, &o.raw),
                               HOST_NUM_GT("--duration", &o.duration, 0, 1e9), HOST_NUM_GT("--stall", &o.stall, 0, 1e6),
                               HOST_STR("--log", NULL, &o.log), HOST_OPT_END};
    host_cmd_t c = {.cmd = rec ? "record" : "stream", .help = rec ? record_help : stream_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (rec && !o.out) {
        fprintf(stderr, "qtrack record: where to? (-o POSES.csv)\n");
        return 2;
    }
    if (o.log && !rec) {
        fprintf(stderr, "qtrack stream: --log is record's (qtrack stream -o LOG.csv writes the log)\n");
        return 2;
    }
    if (host_out_check(o.out, NULL, 0, rec ? "qtrack record" : "qtrack stream") ||
        (o.log && host_out_check(o.log, NULL, 0, "qtrack record")))
        return 2;
    return stream_run(&o);
}

int cmd_stream(int argc, char **argv) { return stream_cmd(argc, argv, 0); }
int cmd_record(int argc, char **argv) { return stream_cmd(argc, argv, 1); }
