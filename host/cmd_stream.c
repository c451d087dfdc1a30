/* qtrack stream, qtrack record: samples from a device, to a log or to training poses. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "out.h"
#include "learn.h"
#include "poses.h"
#include "qtrack/err.h"
#include "relative.h"
#include "stream.h"

static volatile sig_atomic_t stop_flag;
static void on_sigint(int s) { (void)s, stop_flag = 1; }

static const char stream_help[] =
    "usage: qtrack stream [-d DEVICE] [--raw] [--segments] [--duration S] [-o LOG.csv]\n"
    "       qtrack stream -d REFERENCE -d MOVING --relative [--model MODEL.qvol] [--duration S] [-o LOG.csv]\n"
    "\n"
    "Streams orientations from a device with a live status line (rate, samples lost by sequence\n"
    "gaps, pose, limit state). Ctrl-C ends it and closes the log, one row a sample:\n"
    "t,seq,qw,qx,qy,qz,inside,margin_deg,flags (inside -1: no model loaded).\n"
    "  --segments     a device with two sensors (the pose relative): each segment's world orientation\n"
    "                 too, columns tw,tx,ty,tz (reference) uw,ux,uy,uz (moving) flags_ref,flags_mov\n"
    "  --raw          the sensor readings too, in columns gx,gy,gz,ax,ay,az,mx,my,mz after seq\n"
    "                 (rad/s, m/s^2, uT; the board's axes after its mount matrix, calibration\n"
    "                 not applied; at the raw report's resolution, docs/protocol.md): the log\n"
    "                 feeds qtrack fuse, integrate, calibrate-acc and calibrate-mag\n"
    "  --duration S   stop after S seconds of device time from the first sample\n"
    "  --stall S      end with an error when no report comes for S seconds (default: 10, or\n"
    "                 eight reports' time at a slow rate); Ctrl-C, SIGTERM and SIGHUP end it too\n"
    "  -o LOG.csv     the log (written whole: it appears when the stream ends)\n"
    "  --relative     two devices, one joint: the first -d is the reference segment (the thorax,\n"
    "                 a stick's base), the second the moving one (the upper arm, the stick). Their\n"
    "                 clocks are aligned on the host's, each moving sample is paired with the\n"
    "                 reference interpolated at the same instant, and the log's rows are\n"
    "                 t,seq,rw,rx,ry,rz,inside,margin_deg,flags,t_ref,tw,tx,ty,tz,uw,ux,uy,uz: the\n"
    "                 relative pose q_ref* q_mov, the host's check, the reference's device time and\n"
    "                 both world orientations (t and seq the moving device's). A device that goes\n"
    "                 away leaves the other streaming: its fields empty, inside -1 (docs/host.md)\n"
    "  --model FILE   with --relative: the model the relative pose is checked against on the host\n"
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
    const char *dev2, *model;    /* --relative: the moving segment's device, the model */
    int relative;
    double duration; /* s of device time, 0: until Ctrl-C */
    double stall;    /* s without a report that end the stream, 0: automatic */
    int rec, raw, seg;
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
    qt_proto_config_t dcf = {0};
    int two = (in.flags & QT_PROTO_INFO_TWO_IMU) && host_device_settings(l, cmd, &dcf, NULL) == 0 && dcf.ref;
    if (two) fprintf(stderr, "qtrack %s: two sensors: q is the moving segment relative to the reference (q_ref* q_mov)\n", cmd);
    if (so->seg && !two) {
        fprintf(stderr, "qtrack %s: --segments: the device reports one sensor (a board with two IMUs: qtrack config --ref on)\n", cmd);
        if (out) host_out_abort(&o);
        if (so->log) host_out_abort(&lo);
        host_link_close(l);
        return 1;
    }
    uint8_t bits = (uint8_t)(QT_PROTO_STREAM_ORIENT | (so->raw ? QT_PROTO_STREAM_RAW : 0) | (so->seg ? QT_PROTO_STREAM_SEGMENTS : 0));
    if ((so->raw || so->seg) && host_stream_bits(l, cmd, bits, &old_stream)) {
        if (out) host_out_abort(&o);
        if (so->log) host_out_abort(&lo);
        host_link_close(l);
        return 1;
    }
    host_stream_t s;
    host_stream_init(&s, out && !rec ? o.f : so->log ? lo.f : NULL, (so->raw ? HOST_STREAM_RAW : 0) | (so->seg ? HOST_STREAM_SEG : 0));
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
        if (r == 1) {
            last_rep = host_mono_s(), host_stream_report(&s, rep, rec ? pose_row : NULL, rec ? o.f : NULL);
            if (two && s.n) host_stream_warn(&s, s.last.status, stderr);
        }
        else if (host_mono_s() - last_rep > stall) {
            stalled = 1;
            break;
        }
        host_stream_status(&s, stderr);
        if (duration > 0 && s.n && s.last.t - s.t_first >= duration) break; /* S seconds of device time */
    }
    int ended = gone && host_link_sim_ended(l); /* the simulated scenario is over: a normal end */
    if (rec && !gone) (void)set_record(l, QT_PROTO_REC_STOP);
    if ((so->raw || so->seg) && !gone) (void)host_stream_bits(l, cmd, old_stream, NULL); /* as it was for the next tool */
    gone = gone && !ended;
    host_stream_status_end(&s, stderr);
    fprintf(stderr, "%lu samples, %lu lost, %lu rejected reports", s.n, s.lost, s.bad + host_link_dropped(l));
    if (so->raw || so->seg) fprintf(stderr, ", %lu without all their parts", s.unjoined);
    if (two) fprintf(stderr, ", %lu with a sensor lost", s.n_seglost);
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

/* ---- two devices, one joint ---- */

typedef struct {
    host_rel_t *rel;
    int seg;
} rel_ctx_t;

static void rel_sample(void *ctx, const host_sample_t *p)
{
    rel_ctx_t *c = ctx;
    qt_quatd_t q = {p->q[0], p->q[1], p->q[2], p->q[3]};
    host_rel_push(c->rel, c->seg, p->t, host_mono_s(), q, p->seq, p->flags);
}

static void q_fields(FILE *f, int ok, qt_quatd_t q)
{
    if (ok) fprintf(f, ",%.5f,%.5f,%.5f,%.5f", q.w, q.x, q.y, q.z);
    else fputs(",,,,", f); /* unknown (docs/conventions.md: an empty field) */
}

static int relative_run(const stream_opts_t *so)
{
    const char *cmd = "stream", *names[2] = {so->dev, so->dev2}, *role[2] = {"reference", "moving"};
    signal(SIGINT, on_sigint), signal(SIGTERM, on_sigint), signal(SIGHUP, on_sigint);
    static uint8_t blob[QT_QVOL_MAX_LEN];
    qt_qvol_t m;
    int have_model = 0;
    if (so->model) {
        size_t len;
        int e = host_qvol_read(so->model, blob, sizeof blob, &len, &m, 0, "qtrack stream");
        if (e) return e == QT_EIO ? 1 : 2;
        have_model = 1;
        qt_qvol_meta_t d;
        if (qt_qvol_meta(&m, &d) == 0 && d.pose != QT_QVOL_POSE_RELATIVE)
            fprintf(stderr, "qtrack stream: warning: %s checks %s, these rows are a segment relative to another\n",
                    so->model, host_qvol_pose_text(&d));
    }
    host_link_t *l[2] = {NULL, NULL};
    int orc = 0;
    for (int i = 0; i < 2; i++)
        if (!(l[i] = host_link_open_for(cmd, names[i], &orc))) {
            if (i) host_link_close(l[0]);
            return orc;
        }
    uint8_t rep[QT_PROTO_REPORT_LEN];
    double stall = so->stall > 0 ? so->stall : 10;
    for (int i = 0; i < 2; i++) {
        qt_proto_info_t in;
        if (host_link_get(l[i], QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &in)) {
            fprintf(stderr, "qtrack stream: %s does not answer (%s): is it a qtrack device?\n", names[i],
                    host_link_error(l[i]));
            host_link_close(l[0]), host_link_close(l[1]);
            return 1;
        }
        fprintf(stderr, "qtrack stream: %s segment %s: %s, IMU %s, %u Hz, %s\n", role[i], names[i], in.board, in.imu,
                in.rate_hz, host_mode_name(in.mode));
    }
    host_out_t o = {0};
    if (so->out && host_out_open(&o, so->out)) {
        host_link_close(l[0]), host_link_close(l[1]);
        return 1;
    }
    FILE *f = so->out ? o.f : NULL;
    if (f) fputs("t,seq,rw,rx,ry,rz,inside,margin_deg,flags,t_ref,tw,tx,ty,tz,uw,ux,uy,uz\n", f);
    static host_rel_t rel;
    host_rel_init(&rel);
    host_stream_t st[2];
    rel_ctx_t ctx[2] = {{&rel, 0}, {&rel, 1}};
    int gone[2] = {0, 0}, ended[2] = {0, 0};
    double last_rep[2] = {host_mono_s(), host_mono_s()}, t0 = NAN, t_last = 0;
    unsigned long rows = 0, n_inside = 0, n_checked = 0, viol = 0;
    int last_in = -1, rc = 0;
    for (int i = 0; i < 2; i++) host_stream_init(&st[i], NULL, 0);
    double last_status = 0;
    while (!stop_flag && !(gone[0] && gone[1])) {
        for (int i = 0; i < 2; i++) {
            if (gone[i]) continue;
            int r = host_link_input(l[i], rep, 5);
            if (r == 1) last_rep[i] = host_mono_s(), host_stream_report(&st[i], rep, rel_sample, &ctx[i]);
            if (r < 0 || (r == 0 && host_mono_s() - last_rep[i] > stall)) {
                gone[i] = 1, ended[i] = r < 0 && host_link_sim_ended(l[i]);
                host_rel_gone(&rel, i);
                if (!ended[i]) rc = 1;
                fprintf(stderr, "\nqtrack stream: the %s segment's device %s %s%s; %s\n", role[i], names[i],
                        ended[i] ? "ended its scenario" : r < 0 ? "went away: " : "sent nothing for the stall time",
                        r < 0 && !ended[i] ? host_link_error(l[i]) : "",
                        gone[!i] ? "nothing more to stream"
                                 : i ? "the reference keeps streaming, no relative pose (inside -1)"
                                     : "the moving segment keeps streaming, no relative pose (inside -1)");
            }
        }
        double now = host_mono_s();
        host_rel_out_t row;
        while (host_rel_next(&rel, (gone[0] && gone[1]) ? 1e300 : now, &row)) {
            int in = -1;
            float mg = 0;
            if (row.ref_ok && row.mov_ok && have_model) {
                in = qt_qvol_check(&m, host_pose_f(row.rel), &mg) == 1;
                n_checked++, n_inside += (unsigned long)in;
                if (last_in == 1 && in == 0) viol++;
                last_in = in;
            }
            uint8_t fl = (uint8_t)((row.mov_ok ? row.flags_mov : row.flags_ref) & ~(QT_PROTO_F_INSIDE | QT_PROTO_F_MODEL));
            if (in >= 0) fl |= QT_PROTO_F_MODEL | (in ? QT_PROTO_F_INSIDE : 0);
            if (f) {
                fprintf(f, "%.6f,%u", row.t, row.seq);
                q_fields(f, row.ref_ok && row.mov_ok, row.rel);
                if (in >= 0) fprintf(f, ",%d,%.3f,%u,", in, mg, fl);
                else fprintf(f, ",-1,0.000,%u,", fl);
                if (row.ref_ok) fprintf(f, "%.6f", row.t_ref);
                q_fields(f, row.ref_ok, row.ref);
                q_fields(f, row.mov_ok, row.mov);
                fputc('\n', f);
            }
            rows++;
            if (isnan(t0)) t0 = row.t;
            t_last = row.t;
        }
        if (now - last_status > 0.5 && isatty(2)) {
            fprintf(stderr, "\r%.1f s %lu rows, %lu paired, %lu without the reference%s", rows ? t_last - t0 : 0.0, rows,
                    rel.paired, rel.unpaired, have_model ? "" : "   ");
            if (have_model) fprintf(stderr, ", %.1f%% inside, %lu violations   ", n_checked ? 100.0 * n_inside / n_checked : 0.0, viol);
            last_status = now;
        }
        if (so->duration > 0 && rows && t_last - t0 >= so->duration) break;
    }
    if (isatty(2)) fputc('\n', stderr);
    fprintf(stderr, "%lu rows: %lu with both segments, %lu without the reference, %lu the reference alone; lost %lu "
            "(reference) and %lu (moving), rejected reports %lu and %lu",
            rows, rel.paired, rel.unpaired, rel.ref_only, st[0].lost, st[1].lost, st[0].bad + host_link_dropped(l[0]),
            st[1].bad + host_link_dropped(l[1]));
    if (have_model) fprintf(stderr, "; %.1f%% inside, %lu violations (the host's check)", n_checked ? 100.0 * n_inside / n_checked : 0.0, viol);
    fputc('\n', stderr);
    fprintf(stderr, "qtrack stream: clocks aligned: the moving device's time %+.3f s from the reference's\n",
            rel.off[1] - rel.off[0]);
    if (f && host_out_commit(&o)) rc = 1;
    host_link_close(l[0]), host_link_close(l[1]);
    return rc;
}

static int more_devices(void *ctx, const char *opt, const char *arg)
{
    stream_opts_t *o = ctx;
    if (strcmp(opt, "-d") && strcmp(opt, "--device")) return -1;
    if (!arg) return 1; /* "needs a value" */
    if (o->dev && o->dev2) {
        fprintf(stderr, "qtrack stream: at most two devices (-d REFERENCE -d MOVING --relative)\n");
        return -2;
    }
    if (o->dev) o->dev2 = arg;
    else o->dev = arg;
    return 1;
}

static int stream_cmd(int argc, char **argv, int rec)
{
    stream_opts_t o = {.rec = rec};
    const host_opt_t opts[] = {HOST_STR("--output", "-o", &o.out), HOST_FLAG("--raw", NULL, &o.raw),
                               HOST_NUM_GT("--duration", &o.duration, 0, 1e9), HOST_NUM_GT("--stall", &o.stall, 0, 1e6),
                               HOST_STR("--log", NULL, &o.log), HOST_FLAG("--relative", NULL, &o.relative),
                               HOST_STR("--model", NULL, &o.model), HOST_FLAG("--segments", NULL, &o.seg), HOST_OPT_END};
    host_cmd_t c = {.cmd = rec ? "record" : "stream", .help = rec ? record_help : stream_help, .opts = opts,
                    .extra = more_devices, .extra_ctx = &o};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    const char *who = rec ? "qtrack record" : "qtrack stream";
    if (o.seg && (rec || o.relative)) {
        fprintf(stderr, "%s: --segments is for one device with two sensors (qtrack stream)\n", who);
        return 2;
    }
    if (rec && (o.relative || o.dev2 || o.model)) {
        fprintf(stderr, "qtrack record: one device (--relative and --model are stream's)\n");
        return 2;
    }
    if (!rec && o.dev2 && !o.relative) {
        fprintf(stderr, "qtrack stream: two devices make one joint: add --relative (the first the reference)\n");
        return 2;
    }
    if (o.relative && (!o.dev || !o.dev2)) {
        fprintf(stderr, "qtrack stream: --relative wants two devices: -d REFERENCE -d MOVING\n");
        return 2;
    }
    if (o.model && !o.relative) {
        fprintf(stderr, "qtrack stream: --model goes with --relative (one device checks on itself: qtrack upload)\n");
        return 2;
    }
    if (o.relative && o.raw) {
        fprintf(stderr, "qtrack stream: --raw streams one device\n");
        return 2;
    }
    if (o.relative) return host_out_check(o.out, NULL, 0, who) ? 2 : relative_run(&o);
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
