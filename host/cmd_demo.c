/* qtrack demo: the main job on the simulated board — stream a shoulder session over the
 * protocol, learn a limit model from its first part, upload it, stream the rest with
 * violations flagged, write the log, print a summary. `--integrators` prints the Tait
 * schemes' errors against closed-form truth instead. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cmd.h"
#include "sim_exper.h"
#include "learn.h"
#include "link.h"
#include "opt.h"
#include "out.h"
#include "plot.h"
#include "stream.h"
#include "qtrack/quat.h"


static const char demo_help[] =
    "usage: qtrack demo [-o LOG.csv] [--learn S] [--duration S]\n"
    "       qtrack demo --integrators\n\n"
    "The main job on the simulated board (no hardware): starts qtrack-sim-board on a seated\n"
    "shoulder session, streams it over the protocol, learns a joint-limit model from the first\n"
    "S seconds (default 30), uploads it (CRC read back), streams the rest with violations\n"
    "flagged, writes the log (default qtrack-demo.csv), the model (.qvol) and the plot (.png)\n"
    "beside it, and prints a summary.\n\n"
    "--integrators: simulates two motions with exact truth and integrates each with every Tait scheme\n"
    "(first, rk4, exp, coning2, coning3) in double, float and Q1.30 fixed point:\n"
    "  spin    2000 deg/s about (1,2,3) for 10 s, gyro rates at 1 kHz: final error\n"
    "  coning  half-angle 1 deg at 10 Hz, angle increments at 500 Hz for 60 s: drift rate\n"
    "          beside the closed-form theory of the N-sample algorithms\n";

static int integrators(void);

typedef struct {
    qt_quatd_t *q;
    size_t n, cap;
    double learn_until;
    unsigned long after, after_inside, violations;
    int was_outside;
} demo_t;

static void on_sample(void *ctx, const host_sample_t *s)
{
    demo_t *d = ctx;
    if (!s->model && s->t < d->learn_until) {
        if (d->n == d->cap) {
            d->cap = d->cap ? 2 * d->cap : 8192;
            qt_quatd_t *nq = realloc(d->q, d->cap * sizeof *nq);
            if (!nq) return;
            d->q = nq;
        }
        d->q[d->n++] = qt_quatd_make(s->q[0], s->q[1], s->q[2], s->q[3]);
    }
    if (s->model) {
        d->after++;
        d->after_inside += (unsigned long)s->inside;
        if (!s->inside && !d->was_outside) d->violations++;
        d->was_outside = !s->inside;
    }
}


int cmd_demo(int argc, char **argv)
{
    const char *out = "qtrack-demo.csv";
    double learn_s = 30, dur = 90;
    int integ = 0;
    const host_opt_t opts[] = {HOST_FLAG("--integrators", NULL, &integ), HOST_STR("--output", "-o", &out),
                               HOST_NUM_GT("--learn", &learn_s, 1, 3600), HOST_NUM_GT("--duration", &dur, 6, 86400),
                               HOST_OPT_END};
    host_cmd_t c = {.cmd = "demo", .help = demo_help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (integ) return integrators();
    if (!(learn_s > 1 && dur > learn_s + 5)) {
        fprintf(stderr, "qtrack demo: need --learn > 1 s and --duration > learn + 5 s\n");
        return 2;
    }
    if (host_out_check(out, NULL, 0, "qtrack demo")) return 2;
    double t0 = host_mono_s();
    char uri[160], msg[300];
    snprintf(uri, sizeof uri, "sim:shoulder,--seed=7,--duration=%g,--speed=15,--start-paused,--noise=icm42688", dur);
    host_link_t *l = host_link_open(uri, msg, sizeof msg);
    if (!l) {
        fprintf(stderr, "qtrack demo: %s\n", msg);
        return 1;
    }
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_info_t info;
    if (host_link_get(l, QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &info)) {
        fprintf(stderr, "qtrack demo: the simulated board does not answer: %s\n", host_link_error(l));
        host_link_close(l);
        return 1;
    }
    printf("device: board %s, IMU %s (simulated), firmware %u.%u.%u; shoulder session of %.0f s at 100 Hz, 15x real time\n",
           info.board, info.imu, info.fw[0], info.fw[1], info.fw[2], dur);
    qt_proto_config_t cfg = {100, QT_PROTO_MODE_9D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&cfg, rep);
    host_out_t o;
    if (host_link_set(l, rep) != 0 || host_out_open(&o, out) != 0) {
        fprintf(stderr, "qtrack demo: cannot start streaming: %s\n", host_link_error(l));
        host_link_close(l);
        return 1;
    }
    host_stream_t st;
    host_stream_init(&st, o.f, 0);
    demo_t d = {0};
    d.learn_until = learn_s;
    int uploaded = 0, rc = 0;
    long model_len = 0;
    double share = 0;
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    for (;;) {
        int r = host_link_input(l, rep, 3000);
        if (r != 1) break;
        host_stream_report(&st, rep, on_sample, &d);
        host_stream_status(&st, stderr);
        if (!uploaded && st.last.t >= learn_s) {
            /* learn from what came in, hemisphere-consistent, and send it to the device */
            host_hemi_chain(d.q, d.n, NULL);
            host_learn_opts_t lo;
            host_learn_defaults(&lo);
            model_len = host_learn(d.q, d.n, &lo, blob, sizeof blob, msg, sizeof msg);
            qt_qvol_t m;
            if (model_len < 0 || qt_qvol_load(&m, blob, (size_t)model_len) != QT_OK) {
                fprintf(stderr, "\nqtrack demo: learning failed: %s\n", msg);
                rc = 1;
                break;
            }
            share = host_qvol_grid_share(&m);
            host_stream_status_end(&st, stderr);
            printf("learned from the first %.0f s (%zu poses): grid model, %ld bytes, %.1f%% of rotation space\n", learn_s,
                   d.n, model_len, 100 * share);
            if (host_upload(l, blob, (uint32_t)model_len, msg, sizeof msg)) {
                fprintf(stderr, "qtrack demo: upload failed: %s\n", msg);
                rc = 1;
                break;
            }
            printf("uploaded: %s; streaming the rest with the limit checked on the device\n", msg);
            uploaded = 1;
        }
    }
    host_stream_status_end(&st, stderr);
    st.bad += host_link_dropped(l); /* frames the link could not read count as rejected too */
    host_link_close(l);
    if (host_out_commit(&o)) rc = 1;
    if (rc) return rc;
    /* the model and the plot beside the log */
    char base[1024], mpath[1100], ppath[1100];
    snprintf(base, sizeof base, "%s", out);
    char *dot = strrchr(base, '.');
    if (dot && !strchr(dot, '/')) *dot = '\0';
    snprintf(mpath, sizeof mpath, "%s.qvol", base);
    snprintf(ppath, sizeof ppath, "%s.png", base);
    FILE *mf = fopen(mpath, "wb");
    if (!mf || fwrite(blob, 1, (size_t)model_len, mf) != (size_t)model_len) rc = 1;
    if (mf && fclose(mf)) rc = 1;
    if (rc) {
        fprintf(stderr, "qtrack demo: cannot write %s\n", mpath);
        return rc;
    }
    host_plot_opts_t po = {.in = out, .out = ppath, .model = mpath};
    if (host_plot_run(&po) != 0) return 1;
    printf("received %lu samples (%.1f s of device time), %lu lost, %lu rejected reports\n", st.n, st.last.t, st.lost,
           st.bad);
    printf("after the upload: %lu samples checked, %.1f%% inside, %lu excursions outside the learned range\n", d.after,
           d.after ? 100.0 * (double)d.after_inside / (double)d.after : 0, d.violations);
    printf("log: %s (t,seq,qw,qx,qy,qz,inside,margin_deg,flags), model %s, plot %s; %.1f s wall time\n", out, mpath,
           ppath, host_mono_s() - t0);
    free(d.q);
    return 0;
}

static int integrators(void)
{
    sim_exper_motion_t spin = {.kind = SIM_EXPER_SPIN};
    spin.spin.axis = qt_vec3d_normalize(qt_vec3d_make(1, 2, 3));
    spin.spin.rate = 2000 / QT_DEG_PER_RAD;
    printf("spin 2000 deg/s, 10 s, rates at 1 kHz: final error (deg)\n");
    printf("  %-8s %14s %14s %14s\n", "scheme", "double", "float", "fixed");
    for (int m = 0; m < QT_TAIT_METHOD_COUNT; m++) {
        printf("  %-8s", qt_tait_method_name((qt_tait_method_t)m));
        for (int p = 0; p < 3; p++) {
            sim_exper_result_t r;
            if (sim_exper_run(&spin, (qt_tait_method_t)m, (sim_prec_t)p, 1000, 10, 0, &r) == 0)
                printf(" %14.3e", r.final_err * QT_DEG_PER_RAD);
            else
                printf(" %14s", "-");
        }
        printf("\n");
    }
    sim_exper_motion_t con = {.kind = SIM_EXPER_CONING};
    con.coning.half_angle = 1 / QT_DEG_PER_RAD;
    con.coning.omega = 2 * 3.14159265358979323846 * 10;
    printf("\nconing 1 deg at 10 Hz, increments at 500 Hz, 60 s: drift (deg/h)\n");
    printf("  %-8s %14s %14s %14s %14s\n", "scheme", "theory", "double", "float", "fixed");
    for (int m = 0; m < QT_TAIT_METHOD_COUNT; m++) {
        double th = sim_exper_coning_theory((qt_tait_method_t)m, con.coning.half_angle, con.coning.omega, 1.0 / 500);
        printf("  %-8s", qt_tait_method_name((qt_tait_method_t)m));
        if (th > 0) printf(" %14.4e", th * QT_DEG_PER_RAD * 3600);
        else printf(" %14s", "-");
        for (int p = 0; p < 3; p++) {
            sim_exper_result_t r;
            if (sim_exper_run(&con, (qt_tait_method_t)m, (sim_prec_t)p, 500, 60, 1, &r) == 0)
                printf(" %14.4e", fabs(r.drift) * QT_DEG_PER_RAD * 3600);
            else
                printf(" %14s", "-");
        }
        printf("\n");
    }
    return 0;
}
