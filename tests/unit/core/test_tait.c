/* firmware/core/tait.c against closed forms: constant spin (exact rotation; the
 * first-order and RK4 step errors in closed form), classic coning (drift of the N-sample
 * algorithms, Ignagni's formulas), and fixed point against double on one hour of the same
 * quantized gyro stream. */
#include "check.h"
#include "sim_exper.h"
#include "qtrack/rng.h"
#include "qtrack/quat.h"


static void test_spin(void)
{
    sim_exper_motion_t m = {.kind = SIM_EXPER_SPIN};
    m.spin.axis = qt_vec3d_normalize(qt_vec3d_make(1, 2, 3));
    m.spin.rate = 2000 / QT_DEG_PER_RAD;
    sim_exper_result_t r;
    double th = m.spin.rate * 1e-3; /* rad per step */

    CHECK(sim_exper_run(&m, QT_TAIT_EXP, SIM_PREC_DOUBLE, 1000, 10, 0, &r) == 0, "run");
    CHECK(r.final_err * QT_DEG_PER_RAD <= 1e-6, "exp spin error %.3g deg", r.final_err * QT_DEG_PER_RAD);
    printf("spin 2000 deg/s 10 s 1 kHz: exp (double) %.3g deg", r.final_err * QT_DEG_PER_RAD);

    /* first order: the normalized step (1, th/2) turns by 2 atan(th/2) instead of th */
    CHECK(sim_exper_run(&m, QT_TAIT_FIRST, SIM_PREC_DOUBLE, 1000, 10, 0, &r) == 0, "run");
    double first = 10000 * (th - 2 * atan(th / 2));
    CHECK_NEAR(r.final_err, first, 1e-9, "first-order %.12g vs closed form %.12g", r.final_err, first);
    printf(", first %.4g deg (closed form %.4g)", r.final_err * QT_DEG_PER_RAD, first * QT_DEG_PER_RAD);

    /* RK4 on a held rate is the 4th-order Taylor polynomial of exp(th/2) */
    double w = 1 - th * th / 8 + th * th * th * th / 384, v = th / 2 - th * th * th / 48;
    double rk4 = 10000 * fabs(th - 2 * atan2(v, w));
    CHECK(sim_exper_run(&m, QT_TAIT_RK4, SIM_PREC_DOUBLE, 1000, 10, 0, &r) == 0, "run");
    CHECK_NEAR(r.final_err, rk4, 1e-9, "rk4 %.12g vs closed form %.12g", r.final_err, rk4);
    printf(", rk4 %.4g deg (closed form %.4g)\n", r.final_err * QT_DEG_PER_RAD, rk4 * QT_DEG_PER_RAD);

    /* a fixed axis has no coning: the coning schemes are exact too, from increments */
    for (int k = QT_TAIT_CONING2; k <= QT_TAIT_CONING3; k++) {
        CHECK(sim_exper_run(&m, (qt_tait_method_t)k, SIM_PREC_DOUBLE, 1000, 10, 1, &r) == 0, "run");
        CHECK(r.final_err * QT_DEG_PER_RAD <= 1e-6, "%s spin error %.3g deg", qt_tait_method_name((qt_tait_method_t)k),
              r.final_err * QT_DEG_PER_RAD);
    }
}

static void test_varying_dt(void)
{
    /* exact scheme with irregular intervals (1..3 ms) on a constant spin */
    sim_spin_t s = {qt_vec3d_normalize(qt_vec3d_make(-1, 0.5, 2)), 7.0};
    qt_taitd_t d;
    qt_taitd_init(&d, QT_TAIT_EXP, qt_quatd_identity());
    uint64_t rng = 7;
    double t = 0;
    for (int k = 0; k < 20000; k++) {
        double dt = 1e-3 * (1 + 2 * qt_rng_uniform(&rng));
        t += dt;
        qt_taitd_update_rate(&d, sim_spin_rate(&s, t), dt);
    }
    double e = qt_quatd_dist(d.q, sim_spin_q(&s, t));
    CHECK(e <= 1e-9, "varying dt exp error %.3g rad", e);
}

static void test_coning(void)
{
    sim_exper_motion_t m = {.kind = SIM_EXPER_CONING};
    m.coning.half_angle = 1 / QT_DEG_PER_RAD;
    m.coning.omega = 2 * 3.14159265358979323846 * 10;
    printf("coning 1 deg 10 Hz, increments at 500 Hz, 60 s, drift rad/s:\n");
    for (int k = QT_TAIT_EXP; k <= QT_TAIT_CONING3; k++) {
        qt_tait_method_t meth = (qt_tait_method_t)k;
        double th = sim_exper_coning_theory(meth, m.coning.half_angle, m.coning.omega, 1.0 / 500);
        sim_exper_result_t r, rr;
        CHECK(sim_exper_run(&m, meth, SIM_PREC_DOUBLE, 500, 60, 1, &r) == 0, "run");
        CHECK(sim_exper_run(&m, meth, SIM_PREC_DOUBLE, 500, 60, 0, &rr) == 0, "run");
        double rel = fabs(fabs(r.drift) - th) / th;
        printf("  %-8s theory %.4e  increments %.4e (%.1f%%)  rates %.4e\n", qt_tait_method_name(meth), th,
               fabs(r.drift), 100 * rel, fabs(rr.drift));
        CHECK(rel <= 0.10, "%s drift %.4e vs theory %.4e", qt_tait_method_name(meth), r.drift, th);
        /* the algorithms' residual drift is opposite to the cone's own turn about +z... */
        CHECK(r.drift < 0, "%s drift sign", qt_tait_method_name(meth));
    }
}

static void test_fixed_rate_to_inc(void)
{
    /* Q7.24 rad/s * us -> Q1.30 rad = w * dt * 64 / 1e6 */
    CHECK(qt_taitx_rate_to_inc(1 << 24, 1000000) == 1 << 30, "1 rad/s for 1 s");
    CHECK(qt_taitx_rate_to_inc(-(1 << 24), 1000) == -1073742, "-1 rad/s for 1 ms: %d",
          qt_taitx_rate_to_inc(-(1 << 24), 1000));
    CHECK(qt_taitx_rate_to_inc(INT32_MAX, 1000000) == INT32_MAX, "saturates");
    qt_taitx_t s;
    CHECK(qt_taitx_init(&s, QT_TAIT_RK4, qt_qfix_identity()) != 0, "fixed rk4 refused");
    qt_vfix_t big = {INT32_MAX, 0, 0};
    CHECK(qt_taitx_init(&s, QT_TAIT_EXP, qt_qfix_identity()) == 0, "init");
    qt_taitx_update_inc(&s, big);
    CHECK(s.sat == 1, "oversized increment counted");
}

static void test_fixed_vs_double(void)
{
    sim_exper_cmp_t c;
    sim_exper_fixed_vs_double(42, 1000, 3600, &c);
    printf("1 h at 1 kHz of smooth random motion (exp): fixed vs double %.3g deg, max | |q|-1 | %.3g;"
           " float vs double %.3g deg, max | |q|-1 | %.3g\n",
           c.fix_vs_double * QT_DEG_PER_RAD, c.fix_max_norm_dev, c.float_vs_double * QT_DEG_PER_RAD, c.float_max_norm_dev);
    CHECK(c.steps == 3600000, "steps %lu", c.steps);
    CHECK(c.fix_vs_double * QT_DEG_PER_RAD <= 0.01, "fixed vs double %.3g deg", c.fix_vs_double * QT_DEG_PER_RAD);
    CHECK(c.fix_max_norm_dev <= 1e-7, "fixed norm deviation %.3g", c.fix_max_norm_dev);
}

int main(void)
{
    test_spin();
    test_varying_dt();
    test_coning();
    test_fixed_rate_to_inc();
    test_fixed_vs_double();
    return check_report("test_tait");
}
