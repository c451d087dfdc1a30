/* qtrack integrate: Tait's equation on a CSV of rates or increments. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/err.h"
#include "cmd.h"
#include "csv.h"
#include "opt.h"
#include "out.h"
#include "poses.h"
#include "qtrack/tait.h"

static const char integrate_help[] =
    "usage: qtrack integrate IN.csv [--method M] [--fixed] [--q0 w,x,y,z] [-o OUT.csv]\n"
    "\n"
    "Integrates body rates with Tait's equation dq/dt = 1/2 q (0, w) and writes t,qw,qx,qy,qz,\n"
    "one row per input row (body -> world, Hamilton, w first).\n"
    "\n"
    "IN.csv columns: t (s) and either dtx,dty,dtz (angle increment over the interval ending at\n"
    "t, rad; used when present) or gx,gy,gz (rate over that interval, rad/s, held constant).\n"
    "Row 0 only sets the start time and orientation. '-' reads standard input.\n"
    "\n"
    "  --method M      first | rk4 | exp | coning2 | coning3   (default exp)\n"
    "                  first: q += q(0,w)dt/2 (as Fusion/Madgwick); rk4: Runge-Kutta 4;\n"
    "                  exp: exact for a held rate; coningN: N-sample coning-compensated\n"
    "                  rotation vector (best for angle increments)\n"
    "  --fixed         run the device's Q1.30 fixed-point integrator (rates as Q7.24 rad/s\n"
    "                  with dt rounded to microseconds, increments as Q1.30 rad); not rk4\n"
    "  --q0 w,x,y,z    start orientation (normalized); default: the first row's qw,qx,qy,qz\n"
    "                  when present and filled, else identity\n"
    "  -o OUT.csv      output file (written whole or not at all); default standard output\n"
    "  -h, --help      this text\n"
    "\n"
    "Bad input (missing column, non-number, NaN/Inf, t not increasing, empty file) stops\n"
    "with file:line:column and exit code 2.\n";

typedef struct {
    int fixed;
    qt_taitd_t d;
    qt_taitx_t x;
} integ_t;

static double q30_to_d(int32_t v) { return (double)v / (double)QT_Q30_ONE; }
static int32_t d_to_q(double v, int frac_bits, int *sat)
{
    double s = nearbyint(ldexp(v, frac_bits));
    if (s > 2147483647.0) return *sat = 1, INT32_MAX;
    if (s < -2147483648.0) return *sat = 1, INT32_MIN;
    return (int32_t)s;
}

static qt_quatd_t integ_q(const integ_t *g)
{
    if (!g->fixed) return g->d.q;
    return qt_quatd_make(q30_to_d(g->x.q.w), q30_to_d(g->x.q.x), q30_to_d(g->x.q.y), q30_to_d(g->x.q.z));
}

typedef struct {
    const char *in, *out, *method_s;
    qt_tait_method_t method;
    int fixed, have_q0;
    double q0[4];    /* --q0 as given */
    qt_quatd_t q0n;  /* ... normalized (host_quat_fields) */
} integrate_opts_t;

/* argv -> options: 0, HOST_OPT_HELP, or 2 (message printed) */
static int integrate_parse(int argc, char **argv, integrate_opts_t *o)
{
    memset(o, 0, sizeof *o);
    o->method = QT_TAIT_EXP, o->q0[0] = 1;
    const host_opt_t opts[] = {HOST_STR("--method", "-m", &o->method_s), HOST_FLAG("--fixed", NULL, &o->fixed),
                               HOST_LIST("--q0", o->q0, 4, 4, &o->have_q0), HOST_STR("--output", "-o", &o->out),
                               HOST_OPT_END};
    const char *pos[1];
    int np = 0;
    host_cmd_t c = {.cmd = "integrate", .help = integrate_help, .opts = opts, .pos = pos, .pos_max = 1, .npos = &np};
    int rc = host_opt_parse(&c, argc, argv);
    if (rc) return rc;
    if (np != 1) {
        fprintf(stderr, "qtrack integrate: expected one input file\n\n%s", integrate_help);
        return 2;
    }
    o->in = pos[0];
    if (o->method_s && qt_tait_method_parse(o->method_s, &o->method) != 0) {
        fprintf(stderr, "qtrack integrate: unknown method '%s' (first|rk4|exp|coning2|coning3)\n", o->method_s);
        return 2;
    }
    if (o->have_q0 && host_quat_fields(o->q0, &o->q0n)) {
        fprintf(stderr, "qtrack integrate: --q0 wants four numbers w,x,y,z, not all zero\n");
        return 2;
    }
    if (o->fixed && o->method == QT_TAIT_RK4) {
        fprintf(stderr, "qtrack integrate: --fixed has no rk4 (with a held rate it equals exp)\n");
        return 2;
    }
    return 0;
}

static int integrate_run(const integrate_opts_t *o);

int cmd_integrate(int argc, char **argv)
{
    integrate_opts_t o;
    int rc = integrate_parse(argc, argv, &o);
    if (rc) return rc == HOST_OPT_HELP ? 0 : rc;
    if (host_out_check(o.out, &o.in, 1, "qtrack integrate")) return 2;
    return integrate_run(&o);
}

static int integrate_run(const integrate_opts_t *o)
{
    qt_tait_method_t method = o->method;
    int fixed = o->fixed, have_q0 = o->have_q0;
    const char *outpath = o->out;
    const char *inpath = o->in;

    host_csv_t in;
    host_out_t out = {0};
    int rc = host_csv_open(&in, inpath), status = 2;
    if (rc) goto bad_input;
    int ct = host_csv_col(&in, "t");
    int cg[3] = {host_csv_col(&in, "dtx"), host_csv_col(&in, "dty"), host_csv_col(&in, "dtz")};
    int incr = cg[0] >= 0 && cg[1] >= 0 && cg[2] >= 0;
    if (!incr) cg[0] = host_csv_col(&in, "gx"), cg[1] = host_csv_col(&in, "gy"), cg[2] = host_csv_col(&in, "gz");
    int cq[4] = {host_csv_col(&in, "qw"), host_csv_col(&in, "qx"), host_csv_col(&in, "qy"), host_csv_col(&in, "qz")};
    if (ct < 0 || cg[0] < 0 || cg[1] < 0 || cg[2] < 0) {
        rc = host_csv_fail(&in, -1, "missing column: need t and gx,gy,gz (rad/s) or dtx,dty,dtz (rad)");
        goto bad_input;
    }
    int have_qcols = cq[0] >= 0 && cq[1] >= 0 && cq[2] >= 0 && cq[3] >= 0;
    if (host_out_open(&out, outpath) != 0) {
        host_csv_close(&in);
        return 1;
    }
    fprintf(out.f, "t,qw,qx,qy,qz\n");

    integ_t g = {.fixed = fixed};
    double t_prev = 0;
    unsigned long rows = 0, sat = 0;
    while ((rc = host_csv_next(&in)) == 1) {
        double t, v[3];
        if ((rc = host_csv_num(&in, ct, &t, 0)) != 0) goto bad_input;
        for (int k = 0; k < 3; k++)
            if ((rc = host_csv_num(&in, cg[k], &v[k], 0)) != 0) goto bad_input;
        if (rows > 0 && !(t > t_prev)) {
            rc = host_csv_fail(&in, ct, "t not increasing: %.17g after %.17g", t, t_prev);
            goto bad_input;
        }
        if (rows == 0) {
            /* the start: --q0, else the first row's quaternion when filled and not zero, else
             * identity; normalized as every reader does (host_quat_fields) */
            qt_quatd_t q0 = qt_quatd_identity(), qq;
            if (have_q0) q0 = o->q0n;
            else if (have_qcols) {
                double qv[4];
                int filled = 1;
                for (int k = 0; k < 4; k++) {
                    if ((rc = host_csv_num(&in, cq[k], &qv[k], 1)) != 0) goto bad_input;
                    if (isnan(qv[k])) filled = 0;
                }
                if (filled && host_quat_fields(qv, &qq) == 0) q0 = qq;
            }
            qt_taitd_init(&g.d, method, q0);
            int s = 0;
            qt_qfix_t qx = {d_to_q(q0.w, 30, &s), d_to_q(q0.x, 30, &s), d_to_q(q0.y, 30, &s), d_to_q(q0.z, 30, &s)};
            (void)qt_taitx_init(&g.x, method, qx);
        } else if (!fixed) {
            qt_vec3d_t w = qt_vec3d_make(v[0], v[1], v[2]);
            if (incr) qt_taitd_update_inc(&g.d, w);
            else qt_taitd_update_rate(&g.d, w, t - t_prev);
        } else {
            int s = 0;
            if (incr) {
                qt_vfix_t d = {d_to_q(v[0], 30, &s), d_to_q(v[1], 30, &s), d_to_q(v[2], 30, &s)};
                qt_taitx_update_inc(&g.x, d);
            } else {
                qt_vfix_t w = {d_to_q(v[0], 24, &s), d_to_q(v[1], 24, &s), d_to_q(v[2], 24, &s)};
                double dt_us = nearbyint((t - t_prev) * 1e6);
                if (dt_us < 1 || dt_us > 1e6) {
                    rc = host_csv_fail(&in, ct, "--fixed needs 1 us <= dt <= 1 s, dt = %.17g s", t - t_prev);
                    goto bad_input;
                }
                qt_taitx_update_rate(&g.x, w, (uint32_t)dt_us);
            }
            sat += (unsigned long)s;
        }
        qt_quatd_t q = integ_q(&g);
        fprintf(out.f, "%.17g,%.17g,%.17g,%.17g,%.17g\n", t, q.w, q.x, q.y, q.z);
        t_prev = t;
        rows++;
    }
    if (rc < 0) goto bad_input;
    if (rows == 0) {
        rc = host_csv_fail(&in, -1, "no data rows after the header");
        goto bad_input;
    }
    if (fixed && (sat || g.x.sat))
        fprintf(stderr, "qtrack integrate: warning: %lu input values and %lu updates saturated the fixed-point range\n",
                sat, (unsigned long)g.x.sat);
    host_csv_close(&in);
    return host_out_commit(&out) == 0 ? 0 : 1;

bad_input:
    fprintf(stderr, "qtrack integrate: %s\n", in.err);
    if (rc == -EIO) status = 1;
    host_csv_close(&in);
    host_out_abort(&out);
    return status;
}
