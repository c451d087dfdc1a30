/* sim/sim_scenario.c: every scenario's body rate against the numerical derivative
 * of its orientation, its increments against integration back to the orientation, and
 * each scenario's own closed-form property (belt end signs, rolling-ball holonomy,
 * gimbal rank loss, shoulder ranges, joystick cone). */
#include "check.h"
#include "qtrack/tait.h"
#include "qtrack/quat.h"
#include "sim_scenario.h"


static int build(sim_scenario_t *s, const char *name, uint64_t seed, double dur, const char *opt, const double *ov)
{
    const sim_scenario_info_t *in = sim_scenario_find(name);
    double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < in->nparams; i++) {
        memcpy(v[i], in->params[i].def, sizeof v[i]);
        if (opt && !strcmp(in->params[i].name, opt)) memcpy(v[i], ov, sizeof v[i]);
    }
    char msg[160];
    int rc = sim_scenario_build(s, in, (const double(*)[3])v, seed, dur, msg, sizeof msg);
    CHECK(rc == 0, "%s: %s", name, msg);
    return rc;
}

/* omega = 2 vec(q* dq/dt), dq/dt by a central difference (h = 2 us: truncation and
 * rounding both < 1e-7 rad/s here) */
static qt_vec3d_t numeric_rate(const sim_scenario_t *s, double t)
{
    const double h = 2e-6;
    qt_quatd_t a = sim_scenario_q(s, t + h), b = sim_scenario_q(s, t - h), q = sim_scenario_q(s, t);
    b = qt_quatd_hemi(b, a);
    qt_quatd_t d = qt_quatd_make((a.w - b.w) / (2 * h), (a.x - b.x) / (2 * h), (a.y - b.y) / (2 * h), (a.z - b.z) / (2 * h));
    qt_quatd_t p = qt_quatd_mul(qt_quatd_conj(qt_quatd_hemi(q, a)), d);
    return qt_vec3d_make(2 * p.x, 2 * p.y, 2 * p.z);
}

static double duration_of(const sim_scenario_t *s, const char *name)
{
    double d = s->end_time > 0 ? s->end_time : sim_scenario_find(name)->duration;
    return d > 30 ? 30 : d;
}

static void test_rates_and_increments(void)
{
    static sim_scenario_t s;
    for (int i = 0; i < sim_scenario_count(); i++) {
        const char *name = sim_scenario_info(i)->name;
        if (build(&s, name, 3, 30, NULL, NULL)) continue;
        double dur = duration_of(&s, name);
        /* rate against the derivative of the truth, at 200 Hz sample times */
        double worst = 0;
        for (double t = 0.005; t < dur; t += 0.005) {
            qt_vec3d_t d = qt_vec3d_sub(sim_scenario_rate(&s, t), numeric_rate(&s, t));
            worst = fmax(worst, fmax(fabs(d.x), fmax(fabs(d.y), fabs(d.z))));
        }
        CHECK(worst <= 1e-6, "%s: rate vs derivative of the truth off by %.3g rad/s", name, worst);
        /* increments integrated back: the three-sample coning scheme at 5 kHz has a residual
         * far below 1e-9 rad for these motions, so any error in the increments would show */
        qt_taitd_t it;
        qt_taitd_init(&it, QT_TAIT_CONING3, sim_scenario_q(&s, 0));
        const double h = 1.0 / 5000;
        long n = (long)(dur / h) / 3 * 3;
        double maxerr = 0;
        for (long k = 1; k <= n; k++) {
            qt_taitd_update_inc(&it, sim_scenario_inc(&s, (k - 1) * h, k * h));
            if (k % 3 == 0 && k % 300 == 0) maxerr = fmax(maxerr, qt_quatd_dist(it.q, sim_scenario_q(&s, k * h)));
        }
        CHECK(maxerr <= 1e-9, "%s: increments integrate to %.3g rad from the truth", name, maxerr);
        printf("%-13s rate vs d/dt(truth) %.2e rad/s, increments -> truth %.2e rad over %.0f s\n", name, worst, maxerr,
               dur);
    }
}

static void test_exact_scheme_fixed_axis(void)
{
    /* where the axis is fixed over each interval, the exact scheme at the output rate
     * (200 Hz) recovers the truth from the increments */
    static sim_scenario_t s;
    const char *names[] = {"spin", "belt360", "belt720", "gimbal"};
    for (int i = 0; i < 4; i++) {
        if (build(&s, names[i], 1, 60, NULL, NULL)) continue;
        double dur = duration_of(&s, names[i]), h = 1.0 / 200, e = 0;
        qt_taitd_t it;
        qt_taitd_init(&it, QT_TAIT_EXP, sim_scenario_q(&s, 0));
        for (long k = 1; k * h <= dur; k++) {
            qt_taitd_update_inc(&it, sim_scenario_inc(&s, (k - 1) * h, k * h));
            e = fmax(e, qt_quatd_dist(it.q, sim_scenario_q(&s, k * h)));
        }
        CHECK(e <= 1e-9, "%s: exact scheme on increments %.3g rad", names[i], e);
    }
}

static void test_belt(void)
{
    static sim_scenario_t s;
    for (int turns = 1; turns <= 2; turns++) {
        const char *name = turns == 1 ? "belt360" : "belt720";
        if (build(&s, name, 1, 6, NULL, NULL)) continue;
        qt_quatd_t q0 = sim_scenario_q(&s, 0), q1 = sim_scenario_q(&s, s.end_time);
        double sgn = turns == 1 ? -1 : 1;
        double d = fmax(fmax(fabs(q1.w - sgn * q0.w), fabs(q1.x - sgn * q0.x)),
                        fmax(fabs(q1.y - sgn * q0.y), fabs(q1.z - sgn * q0.z)));
        CHECK(d <= 1e-9, "%s ends at %s q0: off by %.3g", name, turns == 1 ? "-" : "+", d);
        /* the gyro data alone carries the path to -q0 / +q0 */
        qt_taitd_t it;
        qt_taitd_init(&it, QT_TAIT_EXP, q0);
        double h = 1.0 / 200;
        for (long k = 1; k * h <= s.end_time + 1e-12; k++) qt_taitd_update_inc(&it, sim_scenario_inc(&s, (k - 1) * h, k * h));
        CHECK(fabs(qt_quatd_dot(it.q, q0) - sgn) <= 1e-9, "%s: integrated end . q0 = %.12f", name, qt_quatd_dot(it.q, q0));
    }
}

static void test_rolling_ball(void)
{
    static sim_scenario_t s;
    if (build(&s, "rolling-ball", 1, 10, NULL, NULL)) return;
    /* defaults: R = 0.1 m, r = 0.08 m, 1 Hz; k = r / 2R; 5 loops, so that the net turn (2.42
     * rad) stays below pi and its rotation vector is the closed form's, not its wrap */
    double k = 0.08 / (2 * 0.1), loops = 5, theory = loops * 2 * QT_PI * (sqrt(1 + k * k) - 1);
    qt_taitd_t it;
    qt_taitd_init(&it, QT_TAIT_CONING3, sim_scenario_q(&s, 0));
    double h = 1.0 / 600;
    for (long n = 1; n <= 3000; n++) qt_taitd_update_inc(&it, sim_scenario_inc(&s, (n - 1) * h, n * h));
    qt_quatd_t net = qt_quatd_mul(it.q, qt_quatd_conj(sim_scenario_q(&s, 0))); /* world frame */
    qt_vec3d_t r = qt_quatd_to_rotvec(net);
    /* closed form: q(t) = exp(W t z/2) exp(t c/2), c = (-a, 0, -W), a = k W, so after N
     * loops the ball has turned N 2 pi (sqrt(1 + k^2) - 1) about (-k, 0, -1)/sqrt(1 + k^2):
     * mostly about -z, against the counterclockwise circles */
    qt_vec3d_t want = qt_vec3d_scale(qt_vec3d_make(-k, 0, -1), theory / sqrt(1 + k * k));
    double err = qt_vec3d_norm(qt_vec3d_sub(r, want));
    printf("rolling-ball: net turn after 5 loops %.6f rad (about -z %.6f), closed form %.6f rad (off %.2e)\n",
           qt_vec3d_norm(r), -r.z, theory, err / theory);
    CHECK(err <= 0.01 * theory, "holonomy %.6g,%.6g,%.6g vs %.6g,%.6g,%.6g", r.x, r.y, r.z, want.x, want.y, want.z);
    CHECK(-r.z > 0.99 * theory / sqrt(1 + k * k), "the ball turns against the circles");
}

static void test_gimbal(void)
{
    static sim_scenario_t s;
    if (build(&s, "gimbal", 1, 60, NULL, NULL)) return;
    /* omega_body = J (theta', phi', psi') with J's columns Rz(psi)^T Ry(phi)^T x, Rz(psi)^T y, z;
     * det J = cos phi */
    double worst = 0, det_end = 1;
    for (double t = 0.01; t < s.end_time; t += 0.01) {
        double a[3], d[3];
        for (int k = 0; k < 3; k++) sim_profile_eval(&s.e[k].angle, t, &a[k], &d[k]);
        qt_quatd_t qz = qt_quatd_from_axis_angle(qt_vec3d_make(0, 0, 1), a[2]);
        qt_quatd_t qy = qt_quatd_from_axis_angle(qt_vec3d_make(0, 1, 0), a[1]);
        qt_vec3d_t c1 = qt_quatd_rotate(qt_quatd_conj(qt_quatd_mul(qy, qz)), qt_vec3d_make(1, 0, 0));
        qt_vec3d_t c2 = qt_quatd_rotate(qt_quatd_conj(qz), qt_vec3d_make(0, 1, 0));
        qt_vec3d_t c3 = qt_vec3d_make(0, 0, 1);
        qt_vec3d_t w = qt_vec3d_add(qt_vec3d_add(qt_vec3d_scale(c1, d[0]), qt_vec3d_scale(c2, d[1])), qt_vec3d_scale(c3, d[2]));
        qt_vec3d_t e = qt_vec3d_sub(w, sim_scenario_rate(&s, t));
        worst = fmax(worst, qt_vec3d_norm(e));
        double det = qt_vec3d_dot(c1, qt_vec3d_cross(c2, c3));
        CHECK(fabs(det - cos(a[1])) < 1e-12, "det J %.15f vs cos phi %.15f", det, cos(a[1]));
        det_end = det;
    }
    CHECK(worst < 1e-12, "sim rate vs Euler-rate map: %.3g", worst);
    /* at the last level phi = 89.5 deg the map has all but lost a rank */
    CHECK(fabs(det_end - sin(0.5 * QT_RAD_PER_DEG)) < 1e-9, "det J at phi -> 90: %.6g", det_end);
    printf("gimbal: det of the Euler-rate map 1 at phi = 0, %.4f at 30 deg, %.2e at 89.5 deg\n", cos(30 * QT_RAD_PER_DEG), det_end);
}

static void test_shoulder(void)
{
    static sim_scenario_t s;
    double maxv[4] = {-1e9, -1e9, -1e9, -1e9}, minv[4] = {1e9, 1e9, 1e9, 1e9}, first_flex = 0;
    for (uint64_t seed = 1; seed <= 4; seed++) {
        if (build(&s, "shoulder", seed, 300, NULL, NULL)) continue;
        double fmaxs = -1e9, recon = 0;
        for (double t = 0; t < 300; t += 0.01) {
            double a[4];
            for (int k = 0; k < 4; k++) a[k] = sim_scenario_extra(&s, k, t);
            for (int k = 0; k < 4; k++) maxv[k] = fmax(maxv[k], a[k]), minv[k] = fmin(minv[k], a[k]);
            fmaxs = fmax(fmaxs, a[0]);
            /* the relative pose is the stated composition of the joint angles */
            qt_quatd_t q = qt_quatd_mul(qt_quatd_from_axis_angle(qt_vec3d_make(0, 1, 0), -a[2] * QT_RAD_PER_DEG),
                                        qt_quatd_from_axis_angle(qt_vec3d_make(1, 0, 0), -a[0] * QT_RAD_PER_DEG));
            q = qt_quatd_mul(q, qt_quatd_from_axis_angle(qt_vec3d_make(0, 0, 1), (a[1] - 90) * QT_RAD_PER_DEG));
            q = qt_quatd_mul(q, qt_quatd_from_axis_angle(qt_vec3d_make(1, 0, 0), -a[3] * QT_RAD_PER_DEG));
            recon = fmax(recon, qt_quatd_dist(q, sim_scenario_q_rel(&s, t)));
        }
        CHECK(recon < 1e-6, "seed %llu: q_rel vs joint angles %.3g rad", (unsigned long long)seed, recon);
        if (seed == 1) first_flex = fmaxs;
        else CHECK(fabs(fmaxs - first_flex) > 0.1, "seeds give different people (max flexion %.2f vs %.2f)", fmaxs, first_flex);
    }
    /* published normal ranges: flexion 180, extension 60, abduction 180, ER 90, IR 70;
     * horizontal adduction 130 / abduction 45 */
    CHECK(maxv[0] <= 180 && minv[0] >= -60, "flexion/extension %.1f .. %.1f", minv[0], maxv[0]);
    CHECK(maxv[1] <= 180 && minv[1] >= -45, "abduction/adduction %.1f .. %.1f", minv[1], maxv[1]);
    CHECK(maxv[2] <= 130 && minv[2] >= -45, "horizontal ad/abduction %.1f .. %.1f", minv[2], maxv[2]);
    CHECK(maxv[3] <= 90 && minv[3] >= -70, "external/internal rotation %.1f .. %.1f", minv[3], maxv[3]);
    CHECK(maxv[0] > 140 && maxv[1] > 140 && maxv[3] > 60 && minv[3] < -45, "the session reaches near the ends");
    printf("shoulder (4 seeds): flex %.0f..%.0f abd %.0f..%.0f hor %.0f..%.0f rot %.0f..%.0f deg\n", minv[0], maxv[0],
           minv[1], maxv[1], minv[2], maxv[2], minv[3], maxv[3]);
    /* the arm hangs at the start: q_rel = (0.707, 0, 0, -0.707) as the real data */
    qt_quatd_t q0 = sim_scenario_q_rel(&s, 0);
    CHECK(fabs(q0.w - sqrt(0.5)) < 1e-9 && fabs(q0.z + sqrt(0.5)) < 1e-9, "start pose hanging");
}

static void test_joystick(void)
{
    static sim_scenario_t s;
    double half = 25, tw = 8;
    const double hv[3] = {half, 0, 0}, tv[3] = {tw, 0, 0};
    if (build(&s, "joystick", 7, 120, "half-angle", hv)) return;
    (void)tv;
    double maxtilt = 0, maxtw = 0;
    for (double t = 0; t < 120; t += 0.005) {
        qt_quatd_t q = sim_scenario_q_rel(&s, t);
        qt_vec3d_t ax = qt_quatd_rotate(q, qt_vec3d_make(0, 0, 1));
        double tilt = acos(fmin(1, ax.z)) / QT_RAD_PER_DEG;
        double twist = 2 * atan2(q.z, q.w) / QT_RAD_PER_DEG;
        if (twist > 180) twist -= 360;
        if (twist < -180) twist += 360;
        maxtilt = fmax(maxtilt, tilt);
        maxtw = fmax(maxtw, fabs(twist));
    }
    CHECK(maxtilt <= half + 1e-6, "stick leaves its cone: %.6f deg", maxtilt);
    CHECK(maxtilt >= half - 0.01, "stick reaches the rim: %.6f deg", maxtilt);
    CHECK(maxtw <= 10 + 1e-6, "twist bound: %.6f deg", maxtw);
    printf("joystick: max tilt %.4f deg (cone %.0f), max twist %.3f deg (bound 10)\n", maxtilt, half, maxtw);
}

int main(void)
{
    test_rates_and_increments();
    test_exact_scheme_fixed_axis();
    test_belt();
    test_rolling_ball();
    test_gimbal();
    test_shoulder();
    test_joystick();
    return check_report("test_sim_scenario");
}
