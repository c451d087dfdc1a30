/* The independent reference for a limit model's margin: the geodesic distance from a pose
 * to the nearest rotation the model judges otherwise, found by searching along geodesics
 * with the model's decisions only (never its margin). Shared by tests/unit/core/test_qvol.c
 * and tests/bench/bench_margin.c. Prefix qvs_. */
#ifndef QTRACK_TESTS_QVOL_SEARCH_H
#define QTRACK_TESTS_QVOL_SEARCH_H

#include <math.h>

#include "qtrack/quat.h"
#include "qtrack/qvol.h"

static qt_quat_t qvs_qf(qt_quatd_t q) { return qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z); }

/* The distance (deg) along the geodesic q exp(theta n / 2) to the first rotation the model
 * judges otherwise than q, stepped by 0.25 deg then bisected to 0.001 deg; lim when none
 * before it. Only the model's decisions are used, not its margin. */
static double qvs_ray(const qt_qvol_t *m, qt_quatd_t q, qt_vec3d_t n, int st, double lim)
{
    for (double th = 0.25; th < lim; th += 0.25) {
        qt_quatd_t p = qt_quatd_mul(q, qt_quatd_from_rotvec(qt_vec3d_scale(n, th * QT_RAD_PER_DEG)));
        if (qt_qvol_check(m, qvs_qf(p), NULL) == st) continue;
        double lo = th - 0.25, hi = th;
        for (int it = 0; it < 8; it++) {
            double mid = 0.5 * (lo + hi);
            p = qt_quatd_mul(q, qt_quatd_from_rotvec(qt_vec3d_scale(n, mid * QT_RAD_PER_DEG)));
            if (qt_qvol_check(m, qvs_qf(p), NULL) == st) lo = mid;
            else hi = mid;
        }
        return hi;
    }
    return lim;
}

/* The distance (deg) from q to the nearest rotation the model judges otherwise, by search:
 * along 400 geodesics, n spread evenly on the sphere; none within lim: lim. With refine, the
 * three best directions are searched again, 200 geodesics each within 12 deg of them (the
 * nearest point of a region's corner, far off, lies in a narrow cone of directions). */
static double qvs_distance(const qt_qvol_t *m, qt_quatd_t q, double lim, int refine)
{
    int st = qt_qvol_check(m, qvs_qf(q), NULL);
    double best = lim, top[3] = {lim, lim, lim};
    qt_vec3d_t dir[3] = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
    for (int k = 0; k < 400; k++) {
        double z = 1 - (2 * k + 1) / 400.0, rr = sqrt(1 - z * z), ph = k * 2.399963229728653;
        qt_vec3d_t n = qt_vec3d_make(rr * cos(ph), rr * sin(ph), z);
        double d = qvs_ray(m, q, n, st, refine ? top[2] : best);
        if (d < best) best = d;
        for (int t = 0; t < 3; t++)
            if (d < top[t]) {
                for (int u = 2; u > t; u--) top[u] = top[u - 1], dir[u] = dir[u - 1];
                top[t] = d, dir[t] = n;
                break;
            }
    }
    for (int t = 0; refine && t < 3; t++) {
        if (top[t] >= lim) continue;
        /* a frame about dir[t]: directions at angles up to 12 deg from it, a spiral */
        qt_vec3d_t a = dir[t], e1 = qt_vec3d_normalize(qt_vec3d_cross(a, fabs(a.z) < 0.9 ? qt_vec3d_make(0, 0, 1)
                                                                                             : qt_vec3d_make(1, 0, 0)));
        qt_vec3d_t e2 = qt_vec3d_cross(a, e1);
        for (int k = 0; k < 200; k++) {
            double al = 12 * QT_RAD_PER_DEG * sqrt((k + 0.5) / 200.0), ph = k * 2.399963229728653;
            qt_vec3d_t n = qt_vec3d_add(qt_vec3d_scale(a, cos(al)),
                                        qt_vec3d_add(qt_vec3d_scale(e1, sin(al) * cos(ph)), qt_vec3d_scale(e2, sin(al) * sin(ph))));
            double d = qvs_ray(m, q, n, st, best);
            if (d < best) best = d;
        }
    }
    return best;
}

#endif
