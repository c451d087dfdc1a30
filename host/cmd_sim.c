/* qtrack sim: simulated sensor recordings with exact truth (sim/). */
#define _POSIX_C_SOURCE 200809L /* isatty */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "qtrack/err.h"
#include "cmd.h"
#include "csv.h"
#include "opt.h"
#include "out.h"
#include "poses.h"
#include "sim_scenario.h"
#include "sim_sensor.h"
#include "qtrack/quat.h"


static const char sim_help[] =
            "usage: qtrack sim SCENARIO [--rate HZ] [--duration S] [--seed N] [--noise PROFILE]\n"
            "                  [--increments] [-o OUT.csv] [scenario options] [magnetic options]\n"
            "       qtrack sim replay FILE.csv [same options]\n"
            "       qtrack sim --list            scenarios and noise profiles\n"
            "       qtrack sim SCENARIO --help   that scenario's options\n"
            "\n"
            "Writes t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz: body-frame gyro (rad/s), accelerometer\n"
            "(specific force, m/s^2), magnetometer (uT) and the true orientation (body -> ENU world)\n"
            "at each sample time; --increments adds dtx,dty,dtz, the integral of the true body rate\n"
            "over each sample interval (rad), with the sensor's errors. Some scenarios add columns\n"
            "(shoulder: rw..rz = upper arm relative to the torso, and its joint angles).\n"
            "\n"
            "  --rate HZ            output data rate (default 200)\n"
            "  --duration S         length (default: the scenario's own, to its end where it has one)\n"
            "  --seed N             random seed: noise, and the person/session of shoulder (default 1)\n"
            "  --noise PROFILE      ideal | mpu6050 | icm42688 | bmi270 | lsm6dso (default ideal)\n"
            "  --increments         add the angle-increment columns\n"
            "  --rest-start S       the body lies still in the first pose for S seconds before the\n"
            "                       scenario (a device powered up on a table; default 0)\n"
            "  --errors FILE        writes the sensor's drawn errors as the calibration that undoes\n"
            "                       them (a settings file: gyro_bias at the start, acc_offset,\n"
            "                       acc_scale; docs/fusion.md), to check a calibration against\n"
            "  -o OUT.csv           output (default standard output)\n"
            "  --mag-field B,I[,D]  Earth field uT, inclination deg (down), declination deg (49,66,0)\n"
            "  --hard-iron x,y,z    hard-iron offset, uT, body frame\n"
            "  --soft-iron m11,...,m33  soft-iron matrix, row by row (9 numbers)\n"
            "  --mag-disturbance T0,DUR,AMP[,dx,dy,dz]  a passing disturbance: centre s, width s,\n"
            "                       peak uT, direction in ENU (default east)\n"
            "  --magnet T0,x,y,z    a magnet fixed to the sensor from T0 s on: that much more hard\n"
            "                       iron, uT, body frame (a field that is steady in the body but wrong)\n";

/* The calibration that undoes the sensor's drawn errors (sim_sensor.h: a = M diag(s) f + b):
 * offset b, scale 1 / (s M_ii); the gyro bias at the start (turn-on plus instability). */
static int write_errors(const char *path, const sim_sensor_t *sen)
{
    host_out_t o;
    if (host_out_open(&o, path)) return 1;
    fprintf(o.f, "# the simulated %s's errors (qtrack sim --errors) as the calibration that undoes them\n",
            sen->p->name);
    fprintf(o.f, "gyro_bias %.9g,%.9g,%.9g\n", sen->g_bias0[0] + sen->g_gm[0], sen->g_bias0[1] + sen->g_gm[1],
            sen->g_bias0[2] + sen->g_gm[2]);
    fprintf(o.f, "acc_offset %.9g,%.9g,%.9g\n", sen->a_bias0[0] + sen->a_gm[0], sen->a_bias0[1] + sen->a_gm[1],
            sen->a_bias0[2] + sen->a_gm[2]);
    fprintf(o.f, "acc_scale %.9g,%.9g,%.9g\n", 1 / (sen->a_scale[0] * sen->a_mis[0][0]),
            1 / (sen->a_scale[1] * sen->a_mis[1][1]), 1 / (sen->a_scale[2] * sen->a_mis[2][2]));
    double inv[3][3];
    sim_sensor_gyro_undo(sen, inv);
    fprintf(o.f, "gyro_matrix");
    for (int k = 0; k < 9; k++) fprintf(o.f, "%c%.9g", k ? ',' : ' ', inv[k / 3][k % 3]);
    fputc('\n', o.f);
    return host_out_commit(&o);
}

static void list_all(void)
{
    printf("scenarios:\n");
    for (int i = 0; i < sim_scenario_count(); i++) {
        const sim_scenario_info_t *in = sim_scenario_info(i);
        printf("  %-13s %s\n", in->name, in->summary);
    }
    printf("  %-13s %s\n", sim_replay_info.name, sim_replay_info.summary);
    printf("noise profiles:\n");
    for (int i = 0; i < sim_noise_count(); i++) {
        const sim_noise_profile_t *p = sim_noise_profile(i);
        printf("  %-13s %s\n", p->name, p->source);
    }
}

/* The help page of one scenario: its own options, then the common ones. */
static void scenario_help(const sim_scenario_info_t *in, char *b, size_t cap)
{
    size_t n = 0;
#define ADD(...) (n += (size_t)snprintf(b + n, n < cap ? cap - n : 0, __VA_ARGS__))
    ADD("qtrack sim %s: %s\ndefault duration %g s (a scenario with an end: to its end)\noptions of this scenario:\n", in->name, in->summary, in->duration);
    for (int i = 0; i < in->nparams; i++) {
        const sim_param_def_t *p = &in->params[i];
        ADD("  --%-14s %s (%s; default ", p->name, p->help, p->unit[0] ? p->unit : "-");
        for (int k = 0; k < p->n; k++) ADD("%s%g", k ? "," : "", p->def[k]);
        ADD(")\n");
    }
    if (!in->nparams) ADD("  (none)\n");
    ADD("\n%s", sim_help);
#undef ADD
}

/* Loads t,qw,qx,qy,qz of a recording for replay. 0 or exit code. */
static int load_replay(const char *path, host_poses_t *p)
{
    int rc = host_poses_read(p, path, NULL, 1, "qtrack sim");
    if (rc) return rc;
    if (p->skipped)
        fprintf(stderr, "qtrack sim: replay: %zu rows without orientation bridged by interpolation\n", p->skipped);
    if (p->n < 2) {
        fprintf(stderr, "qtrack sim: %s: replay needs at least two rows with an orientation\n", path);
        return 2;
    }
    return 0;
}

/* The scenario's own options (host_opt_parse's extra hook). */
typedef struct {
    const sim_scenario_info_t *info;
    double (*vals)[3];
} sim_extra_t;

static int sim_extra(void *ctx, const char *o, const char *arg)
{
    const sim_extra_t *x = ctx;
    int r = sim_scenario_param(x->info, o, arg, x->vals);
    if (r == -2) {
        const sim_param_def_t *p = NULL;
        for (int i = 0; i < x->info->nparams; i++)
            if (!strcmp(o + 2, x->info->params[i].name)) p = &x->info->params[i];
        fprintf(stderr, "qtrack sim: %s wants %d comma-separated number%s, not '%s'\n", o, p ? p->n : 1,
                p && p->n > 1 ? "s" : "", arg);
    }
    return r == 0 ? 1 : r; /* 1 with no value: "needs a value" */
}

int cmd_sim(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "qtrack sim: which scenario? (qtrack sim --list names them)\n\n%s", sim_help);
        return 2;
    }
    if (!strcmp(argv[1], "--list")) {
        list_all();
        return 0;
    }
    if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
        fputs(sim_help, stdout);
        return 0;
    }
    const char *name = argv[1], *replay_path = NULL;
    int ai = 1;
    const sim_scenario_info_t *info = sim_scenario_find(name);
    if (!strcmp(name, "replay")) info = &sim_replay_info;
    if (!info) {
        fprintf(stderr, "qtrack sim: unknown scenario '%s'; qtrack sim --list names them\n", name);
        return 2;
    }
    double rate = 200, duration = -1, rest = 0;
    const char *errors = NULL;
    uint64_t seed = 1;
    int incs = 0, nfield = 0, nhard = 0, nsoft = 0, ndist = 0, nmagnet = 0, np = 0;
    const char *outpath = NULL, *noise = NULL, *pos[1] = {NULL};
    const sim_noise_profile_t *prof = sim_noise_find("ideal");
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    double vals[SIM_MAX_PARAMS][3], field[3], soft[9], dist[6], magnet[4];
    for (int i = 0; i < info->nparams; i++) memcpy(vals[i], info->params[i].def, sizeof vals[i]);
    const host_opt_t opts[] = {HOST_NUM_GT("--rate", &rate, 0, 100000), HOST_NUM_GT("--duration", &duration, 0, 86400),
                               HOST_U64("--seed", &seed), HOST_STR("--noise", NULL, &noise),
                               HOST_FLAG("--increments", NULL, &incs), HOST_STR("--output", "-o", &outpath),
                               HOST_NUM("--rest-start", &rest, 0, 86400), HOST_STR("--errors", NULL, &errors),
                               HOST_LIST("--mag-field", field, 3, 2, &nfield), HOST_LIST("--hard-iron", env.hard, 3, 3, &nhard),
                               HOST_LIST("--soft-iron", soft, 9, 9, &nsoft), HOST_LIST("--mag-disturbance", dist, 6, 3, &ndist),
                               HOST_LIST("--magnet", magnet, 4, 4, &nmagnet),
                               HOST_OPT_END};
    static char help[8192];
    scenario_help(info, help, sizeof help);
    sim_extra_t x = {info, vals};
    int is_replay = info == &sim_replay_info;
    host_cmd_t c = {.cmd = "sim", .help = help, .opts = opts, .pos = pos, .pos_max = is_replay ? 1 : 0, .npos = &np,
                    .extra = sim_extra, .extra_ctx = &x};
    int prc = host_opt_parse(&c, argc - ai, argv + ai);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (is_replay) {
        if (np != 1) {
            fprintf(stderr, "qtrack sim replay: expected FILE.csv\n");
            return 2;
        }
        replay_path = pos[0];
    }
    if (host_out_check(outpath, &replay_path, replay_path ? 1 : 0, "qtrack sim")) return 2;
    if (noise && !(prof = sim_noise_find(noise))) {
        fprintf(stderr, "qtrack sim: unknown noise profile '%s' (ideal|mpu6050|icm42688|bmi270|lsm6dso)\n", noise);
        return 2;
    }
    if (nfield) env.field_ut = field[0], env.incl_deg = field[1], env.decl_deg = nfield > 2 ? field[2] : 0;
    if (nsoft)
        for (int k = 0; k < 9; k++) env.soft[k / 3][k % 3] = soft[k];
    if (ndist) {
        if (ndist != 3 && ndist != 6) {
            fprintf(stderr, "qtrack sim: --mag-disturbance wants T0,DUR,AMP or T0,DUR,AMP,dx,dy,dz\n");
            return 2;
        }
        env.dist_t0 = dist[0], env.dist_dur = dist[1], env.dist_amp = dist[2];
        if (ndist == 6) env.dist_dir = qt_vec3d_make(dist[3], dist[4], dist[5]);
        if (!(dist[1] > 0) || qt_vec3d_norm(env.dist_dir) == 0) {
            fprintf(stderr, "qtrack sim: --mag-disturbance needs DUR > 0 and a non-zero direction\n");
            return 2;
        }
    }
    if (nmagnet) env.magnet_t0 = magnet[0], env.magnet[0] = magnet[1], env.magnet[1] = magnet[2], env.magnet[2] = magnet[3];
    if (rate > prof->max_odr)
        fprintf(stderr, "qtrack sim: warning: %g Hz is above the %s's highest output data rate (%g Hz)\n", rate,
                prof->name, prof->max_odr);

    sim_scenario_t *sc = malloc(sizeof *sc);
    host_poses_t rec = {0};
    if (!sc) {
        fprintf(stderr, "qtrack sim: out of memory\n");
        return 1;
    }
    char msg[160];
    int rc;
    if (replay_path) {
        if ((rc = load_replay(replay_path, &rec)) != 0) {
            free(sc);
            host_poses_free(&rec);
            return rc;
        }
        rc = sim_scenario_build_replay(sc, rec.t, rec.q, (int)rec.n, msg, sizeof msg);
        if (duration < 0) duration = rec.t[rec.n - 1] - rec.t[0];
    } else {
        int asked = duration >= 0;
        if (!asked) duration = info->duration;
        rc = sim_scenario_build(sc, info, (const double(*)[3])vals, seed, duration, msg, sizeof msg);
        /* a bounded scenario runs to its end (its parameters set it: six-face --rounds, a slower turn) */
        if (!rc && !asked && sc->end_time > 0) duration = sc->end_time;
    }
    if (rc) {
        fprintf(stderr, "qtrack sim: %s\n", msg);
        free(sc), host_poses_free(&rec);
        return 2;
    }
    double t0 = replay_path ? rec.t[0] : 0;
    sc->rest = rest, duration += rest;

    host_out_t out;
    if (host_out_open(&out, outpath) != 0) {
        free(sc), host_poses_free(&rec);
        return 1;
    }
    fprintf(out.f, "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz%s%s%s\n", incs ? ",dtx,dty,dtz" : "",
            info->extra_cols ? "," : "", info->extra_cols ? info->extra_cols : "");
    sim_sensor_t sen;
    sim_sensor_init(&sen, prof, &env, rate, seed);
    if (errors && write_errors(errors, &sen)) {
        host_out_abort(&out);
        free(sc), host_poses_free(&rec);
        return 1;
    }
    long n = (long)floor(duration * rate + 1e-9);
    int has_rel = info->extra_cols && !strncmp(info->extra_cols, "rw,", 3);
    /* progress on a terminal rewritten in place; into a file or a pipe, a line at each tenth */
    int progress = n > 200000 && outpath, tty = isatty(2);
    long step = tty ? 100000 : (n / 10 > 100000 ? n / 10 : 100000);
    for (long k = 0; k <= n; k++) {
        double t = t0 + (double)k / rate, tp = t0 + (double)(k - 1) / rate;
        qt_quatd_t q = sim_scenario_q(sc, t);
        qt_vec3d_t w = sim_scenario_rate(sc, t);
        qt_vec3d_t inc = k ? sim_scenario_inc(sc, tp, t) : qt_vec3d_make(0, 0, 0);
        sim_reading_t r;
        sim_sensor_sample(&sen, t, w, inc, q, sim_scenario_acc(sc, t), &r);
        fprintf(out.f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", t,
                r.g[0], r.g[1], r.g[2], r.a[0], r.a[1], r.a[2], r.m[0], r.m[1], r.m[2], q.w, q.x, q.y, q.z);
        if (incs) fprintf(out.f, ",%.17g,%.17g,%.17g", k ? r.inc[0] : 0.0, k ? r.inc[1] : 0.0, k ? r.inc[2] : 0.0);
        if (has_rel) {
            qt_quatd_t qr = sim_scenario_q_rel(sc, t);
            fprintf(out.f, ",%.17g,%.17g,%.17g,%.17g", qr.w, qr.x, qr.y, qr.z);
        }
        for (int e = 0; e < sc->nextra; e++) fprintf(out.f, ",%.9g", sim_scenario_extra(sc, e, t));
        fputc('\n', out.f);
        if (progress && k % step == 0 && (tty || k))
            fprintf(stderr, "%sqtrack sim: %3.0f%%%s", tty ? "\r" : "", 100.0 * (double)k / (double)n, tty ? "" : "\n");
    }
    if (progress) fprintf(stderr, "%sqtrack sim: 100%%\n", tty ? "\r" : "");
    if (sen.g_sat || sen.a_sat)
        fprintf(stderr, "qtrack sim: %u gyro and %u accelerometer values clipped at full scale\n", sen.g_sat,
                sen.a_sat);
    free(sc), host_poses_free(&rec);
    return host_out_commit(&out) == 0 ? 0 : 1;
}
