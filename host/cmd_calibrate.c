/* qtrack calibrate-gyro, calibrate-acc (from a recording) and qtrack calibrate (guided, on a
 * device: records its raw readings, fits, uploads). The magnetometer's offline fit is
 * qtrack calibrate-mag (magcal.c). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calib.h"
#include "cmd.h"
#include "link.h"
#include "magcal.h"
#include "opt.h"
#include "out.h"
#include "qtrack/err.h"
#include "qtrack/quat.h"
#include "stream.h"

#define MAX_POSES 256

/* ---- the fits, shared by the offline commands and the guided one ---- */

/* the gyro bias: the longest still stretch's mean gyro */
static int fit_gyro(const host_imu_log_t *log, double min_s, double bias[3], double *held, char *msg, size_t n)
{
    static host_still_t p[MAX_POSES];
    int np = host_still_find(log, min_s, p, MAX_POSES), best = -1;
    for (int k = 0; k < np; k++)
        if (best < 0 || p[k].t1 - p[k].t0 > p[best].t1 - p[best].t0) best = k;
    if (best < 0) {
        snprintf(n ? msg : NULL, n, "no still stretch of %.0f s (gyro within %.0f deg/s, accelerometer within %.1f m/s^2): "
                 "lay the sensor down and leave it", min_s, HOST_STILL_GYRO * QT_DEG_PER_RAD, HOST_STILL_ACC);
        return QT_EINVAL;
    }
    memcpy(bias, p[best].g, sizeof p[best].g);
    *held = p[best].t1 - p[best].t0;
    return 0;
}

static int fit_acc(const host_imu_log_t *log, double gravity, host_accal_t *cal, char *msg, size_t n)
{
    static host_still_t p[MAX_POSES];
    int np = host_still_find(log, 1.5, p, MAX_POSES);
    int rc = host_accal_fit(p, np, gravity, cal, msg, n);
    if (rc) return rc;
    /* the gyro's axes too when the turns between the poses determine them; else said why */
    char why[300] = "";
    host_axcal_fit(log, p, np, gravity, cal, why, sizeof why);
    if (!cal->axes) printf("gyro axes not fitted: %s\n", why);
    return 0;
}

static int write_settings(const char *path, const char *cmd, const char *comment, const qt_fusion_settings_t *s,
                          unsigned parts)
{
    host_out_t o;
    if (host_out_open(&o, path)) return 1;
    fprintf(o.f, "# qtrack %s: %s\n# rounded to what the device stores (qtrack config --calib uploads it)\n", cmd, comment);
    if (parts & HOST_SET_GYRO_BIAS)
        fprintf(o.f, "gyro_bias %.4f,%.4f,%.4f\n", s->gyro_bias[0], s->gyro_bias[1], s->gyro_bias[2]);
    if (parts & HOST_SET_ACC_OFFSET)
        fprintf(o.f, "acc_offset %.3f,%.3f,%.3f\n", s->acc_offset[0], s->acc_offset[1], s->acc_offset[2]);
    if (parts & HOST_SET_ACC_SCALE)
        fprintf(o.f, "acc_scale %.5f,%.5f,%.5f\n", s->acc_scale[0], s->acc_scale[1], s->acc_scale[2]);
    if (parts & HOST_SET_ACC_CROSS)
        fprintf(o.f, "acc_cross %.4f,%.4f,%.4f\n", s->acc_cross[0], s->acc_cross[1], s->acc_cross[2]);
    if (parts & HOST_SET_GYRO_MATRIX) {
        fprintf(o.f, "gyro_matrix");
        for (int i = 0; i < 9; i++) fprintf(o.f, "%c%.5f", i ? ',' : ' ', s->gyro_matrix[i]);
        fputc('\n', o.f);
    }
    return host_out_commit(&o);
}

/* the fit rounded to the device's record; returns the settings' parts it holds */
static unsigned acc_settings(const host_accal_t *cal, qt_fusion_settings_t *s)
{
    for (int i = 0; i < 3; i++) {
        s->acc_offset[i] = (float)host_calib_round(cal->offset[i], QT_PROTO_CAL_OFFSET_LSB);
        s->acc_scale[i] = (float)host_calib_round(cal->scale[i], QT_PROTO_CAL_SCALE_LSB);
    }
    if (!cal->axes) return HOST_SET_ACC_OFFSET | HOST_SET_ACC_SCALE;
    for (int i = 0; i < 3; i++) s->acc_cross[i] = (float)host_calib_round(cal->cross[i], QT_PROTO_CAL_AXIS_LSB);
    for (int i = 0; i < 9; i++)
        s->gyro_matrix[i] = (float)host_calib_round(cal->gyro[i], i % 4 ? QT_PROTO_CAL_AXIS_LSB : QT_PROTO_CAL_SCALE_LSB);
    return HOST_SET_ACC_OFFSET | HOST_SET_ACC_SCALE | HOST_SET_ACC_CROSS | HOST_SET_GYRO_MATRIX;
}

static void say_acc(const host_accal_t *cal)
{
    printf("offset %+.2f %+.2f %+.2f mg, scale %.4f %.4f %.4f over %d still poses; residual %.2f mg RMS, worst %.2f mg\n",
           cal->offset[0] / 9.80665e-3, cal->offset[1] / 9.80665e-3, cal->offset[2] / 9.80665e-3, cal->scale[0],
           cal->scale[1], cal->scale[2], cal->poses, cal->rms_mg, cal->worst_mg);
    if (cal->poses <= 6)
        printf("(six poses determine the six unknowns exactly, so the residual checks nothing: a seventh still pose,\n"
               "at any tilt, makes it a check)\n");
    if (cal->axes) {
        double off = 0; /* the largest entry off the gyro matrix's diagonal */
        for (int i = 0; i < 9; i++) off = i % 4 ? fmax(off, fabs(cal->gyro[i])) : off;
        printf("axes from %d turns: accelerometer cross terms %+.4f %+.4f %+.4f; gyro scale %.4f %.4f %.4f, cross terms"
               " up to %.4f; the turns' gravity predicted to %.3f deg RMS, entries known to %.4f\n",
               cal->turns, cal->cross[0], cal->cross[1], cal->cross[2], cal->gyro[0], cal->gyro[4], cal->gyro[8], off,
               cal->turn_rms_deg, cal->sigma);
    }
}

/* ---- offline ---- */

static const char gyro_help[] =
    "usage: qtrack calibrate-gyro IN.csv [-o SETTINGS.txt] [--still S]\n"
    "\n"
    "The gyro's bias from a recording (t,gx,gy,gz,ax,ay,az) in which the sensor lay still: the\n"
    "mean gyro over the longest still stretch (gyro within 3 deg/s and accelerometer within\n"
    "0.3 m/s^2 of their means, a quarter second trimmed at each end). Writes gyro_bias to a\n"
    "settings file for qtrack fuse --settings and qtrack config --calib.\n"
    "  --still S      the shortest stretch taken (default 3 s)\n"
    "  -d DEVICE      also upload it to that device (qtrack config -d DEVICE shows it)\n";

static const char acc_help[] =
    "usage: qtrack calibrate-acc IN.csv [-o SETTINGS.txt] [--gravity G]\n"
    "\n"
    "The accelerometer's offset and scale from a recording (t,gx,gy,gz,ax,ay,az) in which the\n"
    "sensor was held still on each of its six faces in turn, 2 s or more each (qtrack sim\n"
    "six-face shows it): the still poses are found, and offset and scale fitted so that\n"
    "scale (a - offset) has norm G in every pose. Prints the residual; writes acc_offset and\n"
    "acc_scale to a settings file for qtrack fuse --settings and qtrack config --calib.\n"
    "Gone round the six faces twice (nine still poses or more, qtrack sim six-face --rounds 2),\n"
    "the turns between them give the gyro's scale and axes too: gyro_matrix, and the\n"
    "accelerometer's cross terms acc_cross (docs/fusion.md); a MEMS gyro's scale is good to 1-3%,\n"
    "which every turn leaves in the heading.\n"
    "  --gravity G    the local gravity, m/s^2 (default 9.81, docs/conventions.md)\n"
    "  -d DEVICE      also upload it to that device (qtrack config -d DEVICE shows it)\n";

static int offline(int argc, char **argv, int acc)
{
    const char *in = NULL, *out = NULL, *dev = NULL, *cmd = acc ? "calibrate-acc" : "calibrate-gyro";
    double gravity = 9.81, still = 3;
    int np = 0;
    const host_opt_t opts_a[] = {HOST_STR("--output", "-o", &out), HOST_NUM_GT("--gravity", &gravity, 9, 10.5),
                                 HOST_STR("--device", "-d", &dev), HOST_OPT_END};
    const host_opt_t opts_g[] = {HOST_STR("--output", "-o", &out), HOST_NUM_GT("--still", &still, 0.5, 3600),
                                 HOST_STR("--device", "-d", &dev), HOST_OPT_END};
    host_cmd_t c = {.cmd = cmd, .help = acc ? acc_help : gyro_help, .opts = acc ? opts_a : opts_g, .pos = &in,
                    .pos_max = 1, .npos = &np};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (!in) {
        fprintf(stderr, "qtrack %s: need IN.csv\n\n%s", cmd, c.help);
        return 2;
    }
    char who[64];
    snprintf(who, sizeof who, "qtrack %s", cmd);
    if (host_out_check(out, &in, 1, who)) return 2;
    host_imu_log_t log;
    int rc = host_imu_read(in, HOST_IMU_G | HOST_IMU_A, &log, cmd);
    if (rc) return rc;
    char msg[300], comment[200];
    qt_fusion_settings_t s;
    qt_fusion_defaults(&s);
    unsigned parts;
    if (acc) {
        host_accal_t cal;
        rc = fit_acc(&log, gravity, &cal, msg, sizeof msg);
        if (!rc) {
            say_acc(&cal);
            parts = acc_settings(&cal, &s);
            snprintf(comment, sizeof comment, "%d still poses, residual %.2f mg RMS (worst %.2f mg)%s", cal.poses,
                     cal.rms_mg, cal.worst_mg, cal.axes ? "; the gyro's axes from the turns between them" : "");
        } else {
            parts = 0;
        }
    } else {
        double b[3], held;
        rc = fit_gyro(&log, still, b, &held, msg, sizeof msg);
        if (!rc) {
            printf("gyro bias %+.3f %+.3f %+.3f deg/s over %.1f s still\n", b[0] * QT_DEG_PER_RAD, b[1] * QT_DEG_PER_RAD,
                   b[2] * QT_DEG_PER_RAD, held);
            for (int i = 0; i < 3; i++) s.gyro_bias[i] = (float)host_calib_round(b[i], QT_PROTO_CAL_BIAS_LSB);
            snprintf(comment, sizeof comment, "the mean gyro over %.1f s still", held);
        }
        parts = HOST_SET_GYRO_BIAS;
    }
    host_imu_free(&log);
    if (rc) {
        fprintf(stderr, "qtrack %s: %s: %s\n", cmd, in, msg);
        return 2;
    }
    if (out && (rc = write_settings(out, cmd, comment, &s, parts)) != 0) return rc;
    return dev ? host_calib_upload(cmd, dev, &s, parts) : 0;
}

int cmd_calibrate_gyro(int argc, char **argv) { return offline(argc, argv, 0); }
int cmd_calibrate_acc(int argc, char **argv) { return offline(argc, argv, 1); }

/* ---- guided, on a device ---- */

static const char guided_help[] =
    "usage: qtrack calibrate --gyro|--acc|--mag [-d DEVICE] [--timeout S] [-o SETTINGS.txt] [--no-upload]\n"
    "\n"
    "Calibrates a device step by step: says what to do, records its raw readings (qtrack stream\n"
    "--raw), shows the progress, fits, prints the fit's quality and uploads the result (the\n"
    "device keeps it beside its limit model; qtrack config shows it).\n"
    "  --gyro         lay the sensor down and leave it for 5 s: the gyro's bias\n"
    "  --acc          hold it still on each of its six faces in turn, 2 s or more each: the\n"
    "                 accelerometer's offset and scale (as qtrack calibrate-acc)\n"
    "  --rounds N     with --acc: round the six faces N times (2: the gyro's scale and axes too)\n"
    "  --mag          turn it slowly through all directions, away from iron, for 30 s: the\n"
    "                 magnetometer's hard and soft iron (as qtrack calibrate-mag)\n"
    "  --timeout S    give up after S seconds of device time (default 120)\n"
    "  -o FILE        also write the result as a settings file (qtrack fuse --settings)\n"
    "  --no-upload    fit and show, do not upload\n"
    "\n" HOST_DEVICE_HELP;

static volatile sig_atomic_t stop_flag;
static void on_sig(int s) { (void)s, stop_flag = 1; }

typedef struct {
    host_imu_log_t log;
    size_t cap;
    int oom;
} collect_t;

static void collect(void *ctx, const host_sample_t *s)
{
    collect_t *c = ctx;
    host_imu_log_t *L = &c->log;
    if (!s->has_raw || c->oom) return;
    if (L->n == c->cap) {
        size_t cap = c->cap ? 2 * c->cap : 8192;
        void *t = realloc(L->t, cap * sizeof *L->t), *g = realloc(L->g, cap * sizeof *L->g),
             *a = realloc(L->a, cap * sizeof *L->a), *m = realloc(L->m, cap * sizeof *L->m);
        if (t) L->t = t;
        if (g) L->g = g;
        if (a) L->a = a;
        if (m) L->m = m;
        if (!t || !g || !a || !m) {
            c->oom = 1;
            return;
        }
        c->cap = cap;
    }
    L->t[L->n] = s->t;
    memcpy(L->g[L->n], s->g, sizeof s->g), memcpy(L->a[L->n], s->a, sizeof s->a), memcpy(L->m[L->n], s->m, sizeof s->m);
    L->n++;
}

/* which of the six faces the still poses so far show, as "+x -z ..."; *poses the still poses */
static int faces(const host_imu_log_t *log, char *out, size_t n, int *poses)
{
    static host_still_t p[MAX_POSES];
    *poses = host_still_find(log, 1.5, p, MAX_POSES);
    return host_faces(p, *poses, 1, " ", out, n);
}

int cmd_calibrate(int argc, char **argv)
{
    const char *dev = NULL, *out = NULL;
    int g = 0, a = 0, m = 0, noup = 0;
    double timeout = 120, rounds = 1;
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_FLAG("--gyro", NULL, &g), HOST_FLAG("--acc", NULL, &a),
                               HOST_FLAG("--mag", NULL, &m), HOST_NUM_GT("--timeout", &timeout, 0, 86400),
                               HOST_STR("--output", "-o", &out), HOST_FLAG("--no-upload", NULL, &noup),
                               HOST_NUM("--rounds", &rounds, 1, 10), HOST_OPT_END};
    host_cmd_t c = {.cmd = "calibrate", .help = guided_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (g + a + m != 1) {
        fprintf(stderr, "qtrack calibrate: which sensor? one of --gyro, --acc, --mag\n");
        return 2;
    }
    if (host_out_check(out, NULL, 0, "qtrack calibrate")) return 2;
    signal(SIGINT, on_sig), signal(SIGTERM, on_sig);
    int orc;
    host_link_t *l = host_link_open_for("calibrate", dev, &orc);
    if (!l) return orc;
    uint8_t rep[QT_PROTO_REPORT_LEN], old_stream = QT_PROTO_STREAM_ORIENT;
    qt_proto_calib_t cal;
    if (host_device_settings(l, "calibrate", NULL, &cal) ||
        host_stream_bits(l, "calibrate", QT_PROTO_STREAM_ORIENT | QT_PROTO_STREAM_RAW, &old_stream)) {
        host_link_close(l);
        return 1;
    }
    fprintf(stderr, "%s\n", g ? "Lay the sensor down and leave it still for 5 s."
                          : a ? (rounds >= 2 ? "Hold the sensor still on each of its six faces in turn, 2 s or more each; then "
                                               "round them again (the turns between them calibrate the gyro)."
                                             : "Hold the sensor still on each of its six faces in turn, 2 s or more each.")
                              : "Turn the sensor slowly through all directions, away from iron, for 30 s.");
    collect_t col;
    memset(&col, 0, sizeof col);
    host_stream_t st;
    host_stream_init(&st, NULL, 1);
    int rc = 0, done = 0, gone = 0, last_faces = -1, last_poses = -1;
    double t_first = -1, last_say = -1, bias[3] = {0}, held = 0;
    char msg[300];
    while (!stop_flag && !done) {
        int r = host_link_input(l, rep, 1000);
        if (r < 0) {
            gone = 1;
            break;
        }
        if (r == 0) continue;
        host_stream_report(&st, rep, collect, &col);
        if (col.oom) break;
        if (!col.log.n) continue;
        double t = col.log.t[col.log.n - 1];
        if (t_first < 0) t_first = t;
        double el = t - t_first;
        if (el - last_say < 1) continue; /* judged once a second of device time */
        last_say = el;
        if (g) {
            done = fit_gyro(&col.log, 5, bias, &held, NULL, 0) == 0;
            if (!done) fprintf(stderr, "  %.0f s: waiting for 5 s still\n", el);
        } else if (a) {
            char fl[64];
            int np, nf = faces(&col.log, fl, sizeof fl, &np), want = 6 * (int)rounds;
            if (rounds >= 2 && np != last_poses)
                fprintf(stderr, "  %.0f s: faces %d of 6 (%s), still poses %d of %d\n", el, nf, nf ? fl : "none yet", np,
                        want);
            else if (rounds < 2 && nf != last_faces)
                fprintf(stderr, "  %.0f s: faces %d of 6 (%s)\n", el, nf, nf ? fl : "none yet");
            last_faces = nf, last_poses = np;
            done = nf == 6 && np >= want;
        } else {
            if ((int)el % 5 == 0) fprintf(stderr, "  %.0f s of 30\n", el);
            done = el >= 30;
        }
        if (!done && el > timeout) break;
    }
    int ended = gone && host_link_sim_ended(l);
    if (!gone) (void)host_stream_bits(l, "calibrate", old_stream, NULL); /* as it was for the next tool */
    if (col.oom) fprintf(stderr, "qtrack calibrate: out of memory\n"), rc = 1;
    else if (!done && stop_flag) fprintf(stderr, "qtrack calibrate: stopped; nothing changed on the device\n"), rc = 1;
    else if (!done && gone && !ended)
        fprintf(stderr, "qtrack calibrate: the device went away (%s); nothing changed\n", host_link_error(l)), rc = 1;
    qt_fusion_settings_t s;
    qt_fusion_defaults(&s);
    unsigned parts = 0;
    char comment[200] = "";
    if (!rc) {
        if (g) {
            if (!done) rc = fit_gyro(&col.log, 5, bias, &held, msg, sizeof msg) ? 2 : 0;
            if (!rc) {
                printf("gyro bias %+.3f %+.3f %+.3f deg/s over %.1f s still\n", bias[0] * QT_DEG_PER_RAD,
                       bias[1] * QT_DEG_PER_RAD, bias[2] * QT_DEG_PER_RAD, held);
                for (int i = 0; i < 3; i++) s.gyro_bias[i] = (float)host_calib_round(bias[i], QT_PROTO_CAL_BIAS_LSB);
                parts = HOST_SET_GYRO_BIAS;
                snprintf(comment, sizeof comment, "the mean gyro over %.1f s still", held);
            }
        } else if (a) {
            host_accal_t ac;
            rc = fit_acc(&col.log, 9.81, &ac, msg, sizeof msg) ? 2 : 0;
            if (!rc) {
                say_acc(&ac);
                parts = acc_settings(&ac, &s);
                snprintf(comment, sizeof comment, "%d still poses, residual %.2f mg RMS", ac.poses, ac.rms_mg);
            }
        } else {
            host_magcal_t mc;
            rc = host_magcal_fit_robust((const double(*)[3])col.log.m, col.log.n, &mc, msg, sizeof msg) ? 2 : 0;
            if (!rc) {
                printf("hard iron %+.2f %+.2f %+.2f uT, field %.1f uT, residual %.2f uT RMS over %zu samples\n", mc.hard[0],
                       mc.hard[1], mc.hard[2], mc.radius, mc.rms, mc.n);
                host_magcal_settings(&mc, &s);
                parts = HOST_SET_MAG_HARD | HOST_SET_MAG_SOFT;
            }
        }
        if (rc) fprintf(stderr, "qtrack calibrate: %s%s\n", msg, done ? "" : " (timed out: --timeout S waits longer)");
    }
    qt_proto_calib_t nc;
    if (!rc && host_calib_record(&s, parts, &cal, &nc, msg, sizeof msg)) {
        fprintf(stderr, "qtrack calibrate: the fit is out of the device's range: %s\n", msg);
        rc = 2;
    }
    if (!rc && out) {
        host_out_t o;
        if (host_out_open(&o, out)) rc = 1;
        else {
            fprintf(o.f, "# qtrack calibrate: %s\n", comment[0] ? comment : "magnetometer hard and soft iron");
            host_calib_print(o.f, &nc, "");
            rc = host_out_commit(&o);
        }
    }
    if (!rc && !noup) {
        if (gone) {
            fprintf(stderr, "qtrack calibrate: the simulated board's scenario ended: not uploaded\n");
        } else {
            if (host_calib_set(l, &nc, msg, sizeof msg) == 0) {
                printf("uploaded; the device applies it now:\n");
                host_calib_print(stdout, &nc, "  ");
            } else {
                fprintf(stderr, "qtrack calibrate: %s\n", msg);
                rc = 1;
            }
        }
    }
    host_imu_free(&col.log);
    host_link_close(l);
    return rc;
}
