/* firmware/core/curve.c against closed forms: a helix's Frenet frame, curvature and torsion;
 * the quaternion Frenet equations integrated from the helix's constant curvature and torsion;
 * a planar curve's inflection (the Frenet frame flips there, the parallel one does not); the
 * parallel transport's holonomy round a closed curve against the solid angle its tangents
 * enclose (a tilted circle: none; a (2,3) torus knot: the spherical area of its tangent
 * indicatrix, summed here from spherical triangles, and its total torsion); the minimal frame
 * of the knot closes, with no more total twist and less twist energy than any other closing
 * frame tried. */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "qtrack/curve.h"
#include "qtrack/quat.h"
#include "qtrack/rng.h"

#define N 2001
static double t[N], s[N], kap[N], tau[N];
static qt_vec3d_t p[N], d1[N], d2[N], d3[N];
static qt_quatd_t q[N], q2[N];
static qt_curve_work_t W = {d1, d2, d3, s, kap, tau};

static double ang(qt_quatd_t a, qt_quatd_t b) { return qt_quatd_dist(a, b); }

static qt_quatd_t frame(qt_vec3d_t x, qt_vec3d_t y, qt_vec3d_t z)
{
    qt_mat3d_t m = {{{x.x, y.x, z.x}, {x.y, y.y, z.y}, {x.z, y.z, z.z}}};
    return qt_quatd_from_mat(m);
}

static void test_helix(void)
{
    /* 401 samples over two turns: finer sampling would trade the differences' truncation
     * for rounding (a third derivative's weights grow as 1/h^3) */
    const double a = 1, b = 0.5, c = sqrt(a * a + b * b), K = a / (c * c), T0 = b / (c * c);
    const int n = 401;
    for (int k = 0; k < n; k++) t[k] = 4 * QT_PI * k / (n - 1), p[k] = qt_vec3d_make(a * cos(t[k]), a * sin(t[k]), b * t[k]);
    size_t flats;
    CHECK(qt_curve_frames(t, p, (size_t)n, QT_CURVE_FRENET, q, &W, NULL, &flats) == 0 && flats == 0, "helix frames");
    double worst = 0, wk = 0, wt = 0, ws = 0, wkq = 0, wtq = 0;
    for (int k = 0; k < n; k++) {
        double u = t[k];
        qt_quatd_t e = frame(qt_vec3d_make(-a * sin(u) / c, a * cos(u) / c, b / c), qt_vec3d_make(-cos(u), -sin(u), 0),
                             qt_vec3d_make(b * sin(u) / c, -b * cos(u) / c, a / c));
        worst = fmax(worst, ang(q[k], e));
        wk = fmax(wk, fabs(kap[k] - K)), wt = fmax(wt, fabs(tau[k] - T0)), ws = fmax(ws, fabs(s[k] - c * u));
        if (k) { /* curvature and torsion back from the frames themselves: 2 log(q0* q1) / ds */
            qt_vec3d_t r = qt_quatd_to_rotvec(qt_quatd_mul(qt_quatd_conj(q[k - 1]), q[k]));
            double ds = s[k] - s[k - 1];
            wtq = fmax(wtq, fabs(r.x / ds - T0)), wkq = fmax(wkq, fabs(r.z / ds - K));
            CHECK(fabs(r.y) < 1e-9, "no rotation about N in the Frenet frame (%.3g)", r.y);
        }
        q2[k] = e;
    }
    printf("helix: Frenet frame %.2e rad from the closed form; kappa %.2e, tau %.2e, arclength %.2e off; from the "
           "frames' steps kappa %.2e, tau %.2e\n", worst, wk, wt, ws, wkq, wtq);
    CHECK(worst <= 1e-9, "helix Frenet frame vs closed form: %.3g rad", worst);
    CHECK(wk <= 1e-9 && wt <= 1e-7 && ws <= 1e-9, "curvature %.3g, torsion %.3g, arclength %.3g", wk, wt, ws);
    CHECK(wkq <= 1e-6 && wtq <= 1e-6, "curvature and torsion from the frames: %.3g %.3g", wkq, wtq);
    /* the quaternion Frenet equations with the closed-form kappa, tau and s */
    for (int k = 0; k < n; k++) s[k] = c * t[k], kap[k] = K, tau[k] = T0;
    qt_curve_frenet_integrate(s, kap, tau, (size_t)n, q2[0], q);
    worst = 0;
    for (int k = 0; k < n; k++) worst = fmax(worst, ang(q[k], q2[k]));
    printf("helix: the Frenet equations in quaternion form integrated over 2 turns: %.2e rad from the closed form\n", worst);
    CHECK(worst <= 1e-9, "integrated quaternion Frenet frame: %.3g rad", worst);
}

static void test_inflection(void)
{
    /* y = x^3: the curvature changes sign at x = 0 (between two samples) */
    int n = 400;
    for (int k = 0; k < n; k++) t[k] = -1 + 2.0 * (k + 0.5) / n, p[k] = qt_vec3d_make(t[k], t[k] * t[k] * t[k], 0);
    qt_curve_frames(t, p, (size_t)n, QT_CURVE_FRENET, q, &W, NULL, NULL);
    qt_curve_frames(t, p, (size_t)n, QT_CURVE_PARALLEL, q2, &W, NULL, NULL);
    double flip = 0, pmax = 0;
    for (int k = 1; k < n; k++) {
        double af = ang(q[k - 1], q[k]), ap = ang(q2[k - 1], q2[k]);
        if (t[k - 1] < 0 && t[k] > 0) flip = af;
        pmax = fmax(pmax, ap);
    }
    printf("inflection of y = x^3: Frenet frame turns %.1f deg between the samples around it, the parallel frame "
           "at most %.3f deg a step\n", flip / QT_RAD_PER_DEG, pmax / QT_RAD_PER_DEG);
    CHECK(flip > 179 * QT_RAD_PER_DEG, "the Frenet frame flips at the inflection: %.2f deg", flip / QT_RAD_PER_DEG);
    CHECK(pmax < 1 * QT_RAD_PER_DEG, "the parallel frame does not: %.3f deg", pmax / QT_RAD_PER_DEG);
}

/* spherical area enclosed by a closed curve of unit vectors u[0..n), n[k] = u[k], as the sum
 * of the signed triangles (pole, u[k], u[k+1]) (Van Oosterom & Strackee) */
static double enclosed_area(const qt_vec3d_t *u, int n, qt_vec3d_t pole)
{
    double A = 0;
    for (int k = 0; k < n; k++) {
        qt_vec3d_t a = pole, b = u[k], c = u[(k + 1) % n];
        double num = qt_vec3d_dot(a, qt_vec3d_cross(b, c));
        double den = 1 + qt_vec3d_dot(a, b) + qt_vec3d_dot(b, c) + qt_vec3d_dot(c, a);
        A += 2 * atan2(num, den);
    }
    return A;
}

static double wrap(double x) { return x - 2 * QT_PI * floor((x + QT_PI) / (2 * QT_PI)); }

static void test_holonomy_and_minimal(void)
{
    /* a circle tilted out of every coordinate plane: its tangents sweep a great circle,
     * enclosing 2 pi: no holonomy */
    qt_quatd_t tilt = qt_quatd_from_axis_angle(qt_vec3d_make(1, 2, 0.5), 0.7);
    int n = 721;
    for (int k = 0; k < n; k++) {
        t[k] = 2 * QT_PI * k / (n - 1);
        p[k] = qt_quatd_rotate(tilt, qt_vec3d_make(2 * cos(t[k]), 2 * sin(t[k]), 0));
    }
    p[n - 1] = p[0];
    double phi;
    CHECK(qt_curve_frames(t, p, (size_t)n, QT_CURVE_PARALLEL, q, &W, &phi, NULL) == 0, "tilted circle");
    printf("tilted circle: holonomy %.2e rad (closed form 0)\n", phi);
    CHECK(fabs(phi) < 1e-9, "tilted circle holonomy %.3g", phi);

    /* a (2,3) torus knot */
    n = 1001;
    for (int k = 0; k < n; k++) {
        double u = 2 * QT_PI * k / (n - 1), r = 2 + cos(3 * u);
        t[k] = u, p[k] = qt_vec3d_make(r * cos(2 * u), r * sin(2 * u), -sin(3 * u));
    }
    p[n - 1] = p[0];
    CHECK(qt_curve_frames(t, p, (size_t)n, QT_CURVE_PARALLEL, q, &W, &phi, NULL) == 0, "knot, parallel");
    /* references: 2 pi minus the area its tangent indicatrix encloses, and minus the total
     * torsion (the Frenet frame closes too), both mod 2 pi */
    static qt_vec3d_t T[N];
    double tt = 0;
    for (int k = 0; k < n - 1; k++) T[k] = qt_vec3d_normalize(d1[k]);
    for (int k = 1; k + 1 < n; k += 2) /* Simpson over pairs of steps (the knot's samples are even in u) */
        tt += (s[k + 1] - s[k - 1]) / 6 * (tau[k - 1] + 4 * tau[k] + tau[k + 1]);
    qt_vec3d_t pole = qt_vec3d_make(0, 0, 1);
    double area = enclosed_area(T, n - 1, pole);
    /* (the signed area, to the left of the indicatrix, counted mod 2 pi) */
    double ref_area = wrap(area), ref_tors = wrap(-tt);
    printf("(2,3) torus knot: holonomy %.9f rad; area enclosed by its tangents %.9f, -total torsion %.9f\n", phi, ref_area,
           ref_tors);
    /* the discrete transport (least rotations between sampled tangents) gathers exactly the
     * area of the sampled tangents' spherical polygon; the continuous curve's holonomy, minus
     * its total torsion, differs from that polygon's by O(h^2) */
    CHECK(fabs(wrap(phi - ref_area)) < 1e-8, "holonomy vs the solid angle its tangents enclose: %.3g", wrap(phi - ref_area));
    CHECK(fabs(wrap(phi - ref_tors)) < 1e-3, "holonomy vs minus the total torsion: %.3g", wrap(phi - ref_tors));
    /* the minimal frame closes, with the least twist of the closing frames */
    CHECK(qt_curve_frames(t, p, (size_t)n, QT_CURVE_MINIMAL, q2, &W, NULL, NULL) == 0, "knot, minimal");
    double close = ang(q2[0], q2[n - 1]), open = ang(q[0], q[n - 1]);
    double twist_min = 0, energy_min = 0;
    for (int k = 1; k < n; k++) {
        qt_quatd_t r0 = qt_quatd_mul(qt_quatd_conj(q[k - 1]), q2[k - 1]), r1 = qt_quatd_mul(qt_quatd_conj(q[k]), q2[k]);
        double df = wrap(2 * atan2(r1.x, r1.w) - 2 * atan2(r0.x, r0.w));
        twist_min += fabs(df), energy_min += df * df / (s[k] - s[k - 1]);
    }
    /* other closing frames: the parallel frame turned by f(s), f(L) = -phi + 2 pi m, f smooth */
    uint64_t rng = 9;
    double best_tw = 1e9, best_en = 1e9;
    for (int trial = 0; trial < 200; trial++) {
        int m = (int)(qt_rng_next(&rng) % 5) - 2;
        double amp = 0.01 + qt_rng_uniform(&rng), fr = 1 + (double)(qt_rng_next(&rng) % 4);
        double L = s[n - 1], tw = 0, en = 0, prev = 0;
        for (int k = 1; k < n; k++) {
            double x = s[k] / L, f = (phi + 2 * QT_PI * m) * x + amp * sin(2 * QT_PI * fr * x);
            tw += fabs(f - prev), en += (f - prev) * (f - prev) / (s[k] - s[k - 1]), prev = f;
        }
        best_tw = fmin(best_tw, tw), best_en = fmin(best_en, en);
    }
    printf("minimal frame: closes to %.2e rad (the parallel frame misses by %.3f rad); total twist %.6f rad, twist "
           "energy %.6f rad^2/unit; of 200 other closing frames the least %.6f rad and %.6f\n", close, open, twist_min,
           energy_min, best_tw, best_en);
    CHECK(close <= 1e-9, "the minimal frame closes: %.3g rad", close);
    CHECK(fabs(twist_min - fabs(phi)) < 1e-9 && twist_min <= best_tw + 1e-12 && energy_min < best_en,
          "least twist: %.9f vs %.9f, energy %.9f vs %.9f", twist_min, best_tw, energy_min, best_en);
}

int main(void)
{
    test_helix();
    test_inflection();
    test_holonomy_and_minimal();
    return check_report("test_curve");
}
