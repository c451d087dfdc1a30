/* Quaternion frames along curves (curve.h). */
#include "qtrack/curve.h"

#include <math.h>
#include <string.h>

#include "qtrack/err.h"
#include "qtrack/tait.h"

#define ST 9 /* stencil: 9 samples, the third derivative to 6th order */

/* Fornberg (1988): weights c[d][j] of the derivatives d = 0..3 at z over the nodes x[0..ST) */
static void fornberg(double z, const double x[ST], double c[4][ST])
{
    double c1 = 1, c4 = x[0] - z;
    memset(c, 0, sizeof(double) * 4 * ST);
    c[0][0] = 1;
    for (int i = 1; i < ST; i++) {
        int mn = i < 3 ? i : 3;
        double c2 = 1, c5 = c4;
        c4 = x[i] - z;
        for (int j = 0; j < i; j++) {
            double c3 = x[i] - x[j];
            c2 *= c3;
            if (j == i - 1) {
                for (int k = mn; k >= 1; k--) c[k][i] = c1 * (k * c[k - 1][i - 1] - c5 * c[k][i - 1]) / c2;
                c[0][i] = -c1 * c5 * c[0][i - 1] / c2;
            }
            for (int k = mn; k >= 1; k--) c[k][j] = (c4 * c[k][j] - k * c[k - 1][j]) / c3;
            c[0][j] = c4 * c[0][j] / c3;
        }
        c1 = c2;
    }
}

/* the curve's size: the farthest sample from the first */
static double extent(const qt_vec3d_t *p, size_t n)
{
    double size = 0;
    for (size_t k = 1; k < n; k++) size = fmax(size, qt_vec3d_norm(qt_vec3d_sub(p[k], p[0])));
    return size;
}

int qt_curve_closed(const qt_vec3d_t *p, size_t n)
{
    double size = n < 3 ? 0 : extent(p, n);
    return size > 0 && qt_vec3d_norm(qt_vec3d_sub(p[n - 1], p[0])) <= 1e-9 * size;
}

/* derivatives at sample i from ST samples: a window inside [0, n) for an open curve, round
 * the loop (period m = n - 1 samples, t advancing by the period) for a closed one */
static void derivs(const double *t, const qt_vec3d_t *p, size_t n, int closed, size_t i, qt_vec3d_t d[3])
{
    double x[ST], c[4][ST];
    qt_vec3d_t v[ST];
    size_t m = n - 1; /* closed: sample n-1 repeats sample 0 */
    double period = closed ? t[m] - t[0] : 0;
    for (int j = 0; j < ST; j++) {
        if (closed) {
            long k = (long)i - ST / 2 + j, wrap = 0;
            while (k < 0) k += (long)m, wrap--;
            while (k >= (long)m) k -= (long)m, wrap++;
            x[j] = t[k] + (double)wrap * period, v[j] = p[k];
        } else {
            size_t s0 = i < ST / 2 ? 0 : i + ST / 2 + 1 > n ? n - ST : i - ST / 2;
            x[j] = t[s0 + (size_t)j], v[j] = p[s0 + (size_t)j];
        }
    }
    fornberg(t[i], x, c);
    for (int k = 0; k < 3; k++) {
        d[k] = qt_vec3d_make(0, 0, 0);
        for (int j = 0; j < ST; j++) d[k] = qt_vec3d_add(d[k], qt_vec3d_scale(v[j], c[k + 1][j]));
    }
}

/* the frame with columns x, y, z (orthonormal, right-handed) */
static qt_quatd_t frame_of(qt_vec3d_t x, qt_vec3d_t y, qt_vec3d_t z)
{
    qt_mat3d_t m = {{{x.x, y.x, z.x}, {x.y, y.y, z.y}, {x.z, y.z, z.z}}};
    return qt_quatd_from_mat(m);
}

/* a unit vector perpendicular to unit a */
static qt_vec3d_t perp(qt_vec3d_t a)
{
    qt_vec3d_t e = fabs(a.x) < 0.6 ? qt_vec3d_make(1, 0, 0) : qt_vec3d_make(0, 1, 0);
    return qt_vec3d_normalize(qt_vec3d_sub(e, qt_vec3d_scale(a, qt_vec3d_dot(a, e))));
}

int qt_curve_frames(const double *t, const qt_vec3d_t *p, size_t n, qt_curve_method_t m, qt_quatd_t *q,
                    qt_curve_work_t *w, double *holonomy, size_t *flats)
{
    if (holonomy) *holonomy = 0;
    if (flats) *flats = 0;
    if (n < QT_CURVE_MIN_SAMPLES) return QT_EINVAL;
    for (size_t k = 0; k < n; k++) {
        if (!isfinite(t[k]) || !isfinite(p[k].x) || !isfinite(p[k].y) || !isfinite(p[k].z)) return QT_EINVAL;
        if (k && !(t[k] > t[k - 1])) return QT_EINVAL;
    }
    int closed = qt_curve_closed(p, n);
    if (m == QT_CURVE_MINIMAL && !closed) return QT_ERANGE;
    double size = extent(p, n);
    for (size_t k = 0; k < n; k++) {
        qt_vec3d_t d[3];
        derivs(t, p, n, closed, k, d);
        w->d1[k] = d[0], w->d2[k] = d[1], w->d3[k] = d[2];
        double v = qt_vec3d_norm(d[0]);
        if (!(v > 1e-12 * (size > 0 ? size : 1) / (t[n - 1] - t[0]))) return QT_EINVAL; /* standing still */
        qt_vec3d_t c = qt_vec3d_cross(d[0], d[1]);
        double c2 = qt_vec3d_dot(c, c);
        /* relative size of r' x r'' against |r'| |r''|: below, the curvature is 0 to rounding */
        int bent = sqrt(c2) / (v * qt_vec3d_norm(d[1]) + 1e-300) > 1e-9;
        w->kappa[k] = bent ? sqrt(c2) / (v * v * v) : 0;
        w->tau[k] = bent ? qt_vec3d_dot(c, d[2]) / c2 : 0;
    }
    /* arclength: trapezoid with its end correction (Euler-Maclaurin, 4th order) */
    w->s[0] = 0;
    for (size_t k = 1; k < n; k++) {
        double h = t[k] - t[k - 1], v0 = qt_vec3d_norm(w->d1[k - 1]), v1 = qt_vec3d_norm(w->d1[k]);
        double a0 = qt_vec3d_dot(w->d1[k - 1], w->d2[k - 1]) / v0, a1 = qt_vec3d_dot(w->d1[k], w->d2[k]) / v1;
        w->s[k] = w->s[k - 1] + 0.5 * h * (v0 + v1) + h * h / 12 * (a0 - a1);
    }
    for (size_t k = 0; k < n; k++) {
        qt_vec3d_t T = qt_vec3d_normalize(w->d1[k]);
        if (m == QT_CURVE_FRENET || k == 0) {
            qt_vec3d_t c = qt_vec3d_cross(w->d1[k], w->d2[k]);
            if (w->kappa[k] > 0) {
                qt_vec3d_t B = qt_vec3d_normalize(c), N = qt_vec3d_cross(B, T);
                q[k] = frame_of(T, N, B);
                continue;
            }
            if (m == QT_CURVE_FRENET && flats) ++*flats;
            if (k == 0) { /* no normal at the start: any perpendicular */
                qt_vec3d_t N = perp(T);
                q[0] = frame_of(T, N, qt_vec3d_cross(T, N));
                continue;
            }
        }
        /* the last frame turned by the least rotation from its tangent to this one */
        qt_vec3d_t T0 = qt_quatd_rotate(q[k - 1], qt_vec3d_make(1, 0, 0));
        q[k] = qt_quatd_normalize(qt_quatd_mul(qt_quatd_from_two_vectors(T0, T), q[k - 1]));
    }
    if (closed && m != QT_CURVE_FRENET) {
        qt_quatd_t r = qt_quatd_mul(qt_quatd_conj(q[0]), q[n - 1]); /* about x, the common tangent */
        if (r.w < 0) r = qt_quatd_neg(r);
        double phi = 2 * atan2(r.x, r.w);
        if (holonomy) *holonomy = phi;
        if (m == QT_CURVE_MINIMAL) {
            double L = w->s[n - 1];
            for (size_t k = 0; k < n; k++)
                q[k] = qt_quatd_mul(q[k], qt_quatd_from_axis_angle(qt_vec3d_make(1, 0, 0), -phi * w->s[k] / L));
        }
    }
    return 0;
}

void qt_curve_frenet_integrate(const double *s, const double *kappa, const double *tau, size_t n, qt_quatd_t q0,
                               qt_quatd_t *q)
{
    qt_taitd_t st;
    qt_taitd_init(&st, QT_TAIT_EXP, q0);
    q[0] = q0;
    for (size_t k = 1; k < n; k++) {
        double ds = s[k] - s[k - 1];
        /* the Darboux vector in the frame's own axes (x = T, y = N, z = B): (tau, 0, kappa) */
        qt_taitd_update_inc(&st, qt_vec3d_make(0.5 * (tau[k - 1] + tau[k]) * ds, 0, 0.5 * (kappa[k - 1] + kappa[k]) * ds));
        q[k] = st.q;
    }
}

int qt_curve_method_parse(const char *name, qt_curve_method_t *m)
{
    static const char *const names[] = {"frenet", "parallel", "minimal"};
    for (int i = 0; i < 3; i++)
        if (name && !strcmp(name, names[i])) return *m = (qt_curve_method_t)i, QT_OK;
    return QT_EINVAL;
}
