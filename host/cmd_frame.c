/* qtrack frame: quaternion frames along a sampled curve (qtrack/curve.h). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "csv.h"
#include "opt.h"
#include "out.h"
#include "qtrack/curve.h"
#include "qtrack/err.h"

static const char help[] =
    "usage: qtrack frame CURVE.csv [--method frenet|parallel|minimal] [-o FRAMES.csv]\n"
    "\n"
    "Frames a 3D curve with quaternions, after the course notes' part II: from rows t,x,y,z (a\n"
    "sampled curve, t strictly increasing, any spacing; a tracked path) writes\n"
    "t,qw,qx,qy,qz,kappa,tau,s: the frame (body -> world, x axis the tangent), the curvature and\n"
    "torsion (1/unit) and the arclength (unit).\n"
    "  --method frenet     (default) y the principal normal, z the binormal: undefined where the\n"
    "                      curvature vanishes (the frame holds there, counted), flips at inflections\n"
    "  --method parallel   parallel transport (Bishop): the least rotation from tangent to tangent,\n"
    "                      no twist and no flips\n"
    "  --method minimal    a closed curve (the last row repeats the first point): the parallel\n"
    "                      frame with its holonomy spread evenly, closing with the least twist\n"
    "  -o FRAMES.csv       output (written whole or not at all); default standard output\n"
    "Derivatives are 9-sample finite differences (round the loop for a closed curve); at least\n"
    "9 rows. The holonomy of a closed curve is printed on standard error.\n";

int cmd_frame(int argc, char **argv)
{
    const char *in = NULL, *out = NULL, *method_s = NULL;
    int np = 0;
    const host_opt_t opts[] = {HOST_STR("--method", "-m", &method_s), HOST_STR("--output", "-o", &out), HOST_OPT_END};
    host_cmd_t c = {.cmd = "frame", .help = help, .opts = opts, .pos = &in, .pos_max = 1, .npos = &np};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (!in) {
        fprintf(stderr, "qtrack frame: need CURVE.csv\n\n%s", help);
        return 2;
    }
    qt_curve_method_t m = QT_CURVE_FRENET;
    if (method_s && qt_curve_method_parse(method_s, &m)) {
        fprintf(stderr, "qtrack frame: unknown method '%s' (frenet|parallel|minimal)\n", method_s);
        return 2;
    }
    if (host_out_check(out, &in, 1, "qtrack frame")) return 2;
    host_csv_t csv;
    int rc = host_csv_open(&csv, in);
    int col[4] = {-1, -1, -1, -1};
    const char *names[4] = {"t", "x", "y", "z"};
    for (int k = 0; k < 4 && rc == 0; k++)
        if ((col[k] = host_csv_col(&csv, names[k])) < 0) rc = host_csv_fail(&csv, -1, "missing column: need t,x,y,z");
    double *t = NULL;
    qt_vec3d_t *p = NULL;
    size_t n = 0, cap = 0;
    while (rc == 0 && (rc = host_csv_next(&csv)) == 1) {
        double v[4];
        rc = 0;
        for (int k = 0; k < 4 && rc == 0; k++) rc = host_csv_num(&csv, col[k], &v[k], 0);
        if (rc) break;
        if (n && !(v[0] > t[n - 1])) {
            rc = host_csv_fail(&csv, col[0], "t not increasing: %.17g after %.17g", v[0], t[n - 1]);
            break;
        }
        if (n == cap) {
            cap = cap ? 2 * cap : 1024;
            double *nt = realloc(t, cap * sizeof *t);
            if (nt) t = nt;
            qt_vec3d_t *npp = nt ? realloc(p, cap * sizeof *p) : NULL;
            if (!nt || !npp) {
                fprintf(stderr, "qtrack frame: out of memory\n");
                free(t), free(p), host_csv_close(&csv);
                return 1;
            }
            p = npp;
        }
        t[n] = v[0], p[n] = qt_vec3d_make(v[1], v[2], v[3]), n++;
    }
    if (rc < 0) {
        fprintf(stderr, "qtrack frame: %s\n", csv.err);
        free(t), free(p), host_csv_close(&csv);
        return rc == -EIO ? 1 : 2;
    }
    host_csv_close(&csv);
    if (n < QT_CURVE_MIN_SAMPLES) {
        fprintf(stderr, "qtrack frame: %s: %zu rows, at least %d needed\n", in, n, QT_CURVE_MIN_SAMPLES);
        free(t), free(p);
        return 2;
    }
    qt_quatd_t *q = malloc(n * sizeof *q);
    qt_vec3d_t *d = malloc(3 * n * sizeof *d);
    double *sc = malloc(3 * n * sizeof *sc);
    if (!q || !d || !sc) {
        fprintf(stderr, "qtrack frame: out of memory\n");
        free(t), free(p), free(q), free(d), free(sc);
        return 1;
    }
    qt_curve_work_t w = {d, d + n, d + 2 * n, sc, sc + n, sc + 2 * n};
    double hol = 0;
    size_t flats = 0;
    int e = qt_curve_frames(t, p, n, m, q, &w, &hol, &flats);
    int status = 0;
    if (e == QT_ERANGE) {
        fprintf(stderr, "qtrack frame: %s: not a closed curve (the last point is %.6g from the first): minimal frames "
                        "need one; use parallel\n", in, qt_vec3d_norm(qt_vec3d_sub(p[n - 1], p[0])));
        status = 2;
    } else if (e) {
        fprintf(stderr, "qtrack frame: %s: the curve stands still somewhere (zero speed) or has a point that is not "
                        "finite\n", in);
        status = 2;
    } else {
        host_out_t o;
        if (host_out_open(&o, out)) status = 1;
        else {
            fprintf(o.f, "t,qw,qx,qy,qz,kappa,tau,s\n");
            for (size_t k = 0; k < n; k++)
                fprintf(o.f, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t[k], q[k].w, q[k].x, q[k].y, q[k].z,
                        w.kappa[k], w.tau[k], w.s[k]);
            status = host_out_commit(&o) ? 1 : 0;
            if (!status) {
                if (qt_curve_closed(p, n) && m != QT_CURVE_FRENET)
                    fprintf(stderr, "qtrack frame: closed curve, length %.6g; parallel-transport holonomy %.6f deg%s\n",
                            w.s[n - 1], hol / QT_RAD_PER_DEG, m == QT_CURVE_MINIMAL ? " (spread over the loop)" : "");
                if (flats)
                    fprintf(stderr, "qtrack frame: the curvature vanished at %zu sample%s: the Frenet frame held there\n",
                            flats, flats > 1 ? "s" : "");
            }
        }
    }
    free(t), free(p), free(q), free(d), free(sc);
    return status;
}
