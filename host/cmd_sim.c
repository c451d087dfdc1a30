/* qtrack sim: simulated sensor recordings with exact truth (sim/). */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/err.h"
#include "cmd.h"
#include "csv.h"
#include "out.h"
#include "poses.h"
#include "sim_scenario.h"
#include "sim_sensor.h"
#include "qtrack/quat.h"


static void sim_usage(FILE *f)
{
    fprintf(f,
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
            "  --duration S         length (default: the scenario's own)\n"
            "  --seed N             random seed: noise, and the person/session of shoulder (default 1)\n"
            "  --noise PROFILE      ideal | mpu6050 | icm42688 | bmi270 | lsm6dso (default ideal)\n"
            "  --increments         add the angle-increment columns\n"
            "  -o OUT.csv           output (default standard output)\n"
            "  --mag-field B,I[,D]  Earth field uT, inclination deg (down), declination deg (49,66,0)\n"
            "  --hard-iron x,y,z    hard-iron offset, uT, body frame\n"
            "  --soft-iron m11,...,m33  soft-iron matrix, row by row (9 numbers)\n"
            "  --mag-disturbance T0,DUR,AMP[,dx,dy,dz]  a passing disturbance: centre s, width s,\n"
            "                       peak uT, direction in ENU (default east)\n");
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

static void scenario_help(const sim_scenario_info_t *in)
{
    printf("qtrack sim %s: %s\ndefault duration %g s\noptions:\n", in->name, in->summary, in->duration);
    for (int i = 0; i < in->nparams; i++) {
        const sim_param_def_t *p = &in->params[i];
        printf("  --%-14s %s (%s; default ", p->name, p->help, p->unit[0] ? p->unit : "-");
        for (int k = 0; k < p->n; k++) printf("%s%g", k ? "," : "", p->def[k]);
        printf(")\n");
    }
    if (!in->nparams) printf("  (none)\n");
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

static int parse_num(const char *opt, const char *s, double *v, int n, int nmin)
{
    for (int k = n; k >= nmin; k--)
        if (host_parse_list(s, v, k) == 0) return k;
    fprintf(stderr, "qtrack sim: %s wants %d%s comma-separated numbers, not '%s'\n", opt, n,
            nmin < n ? " (or fewer)" : "", s);
    return QT_EINVAL;
}

int cmd_sim(int argc, char **argv)
{
    if (argc < 2) {
        sim_usage(stderr);
        return 2;
    }
    if (!strcmp(argv[1], "--list")) {
        list_all();
        return 0;
    }
    if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
        sim_usage(stdout);
        return 0;
    }
    const char *name = argv[1], *replay_path = NULL;
    int ai = 2;
    const sim_scenario_info_t *info = sim_scenario_find(name);
    if (!strcmp(name, "replay")) {
        info = &sim_replay_info;
        if (argc < 3 || argv[2][0] == '-') {
            if (argc >= 3 && (!strcmp(argv[2], "--help") || !strcmp(argv[2], "-h"))) {
                scenario_help(info);
                return 0;
            }
            fprintf(stderr, "qtrack sim replay: expected FILE.csv\n");
            return 2;
        }
        replay_path = argv[2];
        ai = 3;
    }
    if (!info) {
        fprintf(stderr, "qtrack sim: unknown scenario '%s'; qtrack sim --list names them\n", name);
        return 2;
    }
    double rate = 200, duration = -1;
    uint64_t seed = 1;
    int incs = 0;
    const char *outpath = NULL;
    const sim_noise_profile_t *prof = sim_noise_find("ideal");
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    double vals[SIM_MAX_PARAMS][3];
    for (int i = 0; i < info->nparams; i++) memcpy(vals[i], info->params[i].def, sizeof vals[i]);

    for (; ai < argc; ai++) {
        const char *o = argv[ai];
        const char *arg = ai + 1 < argc ? argv[ai + 1] : NULL;
        double v[9];
        if (!strcmp(o, "-h") || !strcmp(o, "--help")) {
            scenario_help(info);
            return 0;
        }
        if (!strcmp(o, "--increments")) {
            incs = 1;
            continue;
        }
        if (!arg) {
            fprintf(stderr, "qtrack sim: %s needs a value (or is unknown; qtrack sim %s --help)\n", o, name);
            return 2;
        }
        ai++;
        if (!strcmp(o, "--rate")) {
            if (parse_num(o, arg, &rate, 1, 1) < 0) return 2;
            if (!(rate > 0 && rate <= 100000)) {
                fprintf(stderr, "qtrack sim: --rate must be in (0, 100000] Hz\n");
                return 2;
            }
        } else if (!strcmp(o, "--duration")) {
            if (parse_num(o, arg, &duration, 1, 1) < 0) return 2;
            if (!(duration > 0 && duration <= 86400)) {
                fprintf(stderr, "qtrack sim: --duration must be in (0, 86400] s\n");
                return 2;
            }
        } else if (!strcmp(o, "--seed")) {
            char *end;
            errno = 0;
            unsigned long long s = strtoull(arg, &end, 10);
            if (*end || end == arg || errno || arg[0] == '-' || arg[0] == '+') {
                fprintf(stderr, "qtrack sim: --seed wants a non-negative integer, not '%s'\n", arg);
                return 2;
            }
            seed = s;
        } else if (!strcmp(o, "--noise")) {
            prof = sim_noise_find(arg);
            if (!prof) {
                fprintf(stderr, "qtrack sim: unknown noise profile '%s' (ideal|mpu6050|icm42688|bmi270|lsm6dso)\n",
                        arg);
                return 2;
            }
        } else if (!strcmp(o, "-o") || !strcmp(o, "--output")) {
            outpath = arg;
        } else if (!strcmp(o, "--mag-field")) {
            int k = parse_num(o, arg, v, 3, 2);
            if (k < 0) return 2;
            env.field_ut = v[0], env.incl_deg = v[1], env.decl_deg = k > 2 ? v[2] : 0;
        } else if (!strcmp(o, "--hard-iron")) {
            if (parse_num(o, arg, env.hard, 3, 3) < 0) return 2;
        } else if (!strcmp(o, "--soft-iron")) {
            if (parse_num(o, arg, v, 9, 9) < 0) return 2;
            for (int k = 0; k < 9; k++) env.soft[k / 3][k % 3] = v[k];
        } else if (!strcmp(o, "--mag-disturbance")) {
            int k = parse_num(o, arg, v, 6, 3);
            if (k < 0) return 2;
            if (k != 3 && k != 6) {
                fprintf(stderr, "qtrack sim: --mag-disturbance wants T0,DUR,AMP or T0,DUR,AMP,dx,dy,dz\n");
                return 2;
            }
            env.dist_t0 = v[0], env.dist_dur = v[1], env.dist_amp = v[2];
            if (k == 6) env.dist_dir = qt_vec3d_make(v[3], v[4], v[5]);
            if (!(v[1] > 0) || qt_vec3d_norm(env.dist_dir) == 0) {
                fprintf(stderr, "qtrack sim: --mag-disturbance needs DUR > 0 and a non-zero direction\n");
                return 2;
            }
        } else {
            int found = 0;
            for (int i = 0; i < info->nparams; i++) {
                const sim_param_def_t *p = &info->params[i];
                if (o[0] == '-' && o[1] == '-' && !strcmp(o + 2, p->name)) {
                    if (parse_num(o, arg, vals[i], p->n, p->n) < 0) return 2;
                    found = 1;
                }
            }
            if (!found) {
                fprintf(stderr, "qtrack sim: unknown option '%s' for %s (qtrack sim %s --help)\n", o, name, name);
                return 2;
            }
        }
    }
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
        if (duration < 0) duration = info->duration;
        rc = sim_scenario_build(sc, info, (const double(*)[3])vals, seed, duration, msg, sizeof msg);
    }
    if (rc) {
        fprintf(stderr, "qtrack sim: %s\n", msg);
        free(sc), host_poses_free(&rec);
        return 2;
    }
    double t0 = replay_path ? rec.t[0] : 0;

    host_out_t out;
    if (host_out_open(&out, outpath) != 0) {
        free(sc), host_poses_free(&rec);
        return 1;
    }
    fprintf(out.f, "t,gx,gy,gz,ax,ay,az,mx,my,mz,qw,qx,qy,qz%s%s%s\n", incs ? ",dtx,dty,dtz" : "",
            info->extra_cols ? "," : "", info->extra_cols ? info->extra_cols : "");
    sim_sensor_t sen;
    sim_sensor_init(&sen, prof, &env, rate, seed);
    long n = (long)floor(duration * rate + 1e-9);
    int has_rel = info->extra_cols && !strncmp(info->extra_cols, "rw,", 3);
    int progress = n > 200000 && outpath;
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
        if (progress && k % 100000 == 0) fprintf(stderr, "\rqtrack sim: %3.0f%%", 100.0 * (double)k / (double)n);
    }
    if (progress) fprintf(stderr, "\rqtrack sim: 100%%\n");
    if (sen.g_sat || sen.a_sat)
        fprintf(stderr, "qtrack sim: %u gyro and %u accelerometer values clipped at full scale\n", sen.g_sat,
                sen.a_sat);
    free(sc), host_poses_free(&rec);
    return host_out_commit(&out) == 0 ? 0 : 1;
}
