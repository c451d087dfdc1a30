/* firmware/core/fusion.c on the simulator's exact truth: alignment, bias estimation at rest,
 * rejection of bad input, and the accuracy of 10-minute random and shoulder runs for every
 * noise profile (with a magnetic disturbance in the shoulder runs), in the BROAD error
 * definitions; faults (a zero or saturated accelerometer, NaN readings, a gap) recovered
 * from. Prints the figures that `make bench` also prints; asserts the bounds reached
 * (docs/fusion.md). */
#include "check.h"
#include "qtrack/fusion.h"
#include "qtrack/quat.h"
#include "sim_scenario.h"
#include "sim_sensor.h"
#include "qtrack/err.h"


typedef struct {
    double incl, head, total; /* RMSE, deg */
    double max_incl;
    double head_before, head_after; /* with a magnet: the heading's RMSE before it and after */
} errs_t;

static void err_add(qt_quatd_t est, qt_quatd_t truth, double *si, double *sh, double *st, double *mi)
{
    qt_quatd_t e = qt_quatd_mul(est, qt_quatd_conj(truth));
    if (e.w < 0) e = qt_quatd_neg(e);
    double h = 2 * atan2(e.z, e.w), inc = 2 * acos(fmin(1, sqrt(e.w * e.w + e.z * e.z)));
    *si += inc * inc, *sh += h * h, *st += pow(qt_quatd_angle(e), 2);
    if (inc > *mi) *mi = inc;
}

static double g_translation = -1; /* m: the random scenario's translation, when >= 0 (else its default) */

/* Simulates scenario name for dur s at rate with profile, fuses in mode; scores after
 * the first 10 s (initial convergence). magnet (uT, body; may be NULL): a magnet fixed to the
 * sensor from dur/2 on, the heading scored on either side of it. */
static errs_t run(const char *name, const char *profile, qt_fusion_mode_t mode, double dur, double rate, int disturb,
                  uint64_t seed, const double *magnet)
{
    static sim_scenario_t sc;
    const sim_scenario_info_t *in = sim_scenario_find(name);
    double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < in->nparams; i++) {
        memcpy(v[i], in->params[i].def, sizeof v[i]);
        if (g_translation >= 0 && !strcmp(in->params[i].name, "translation")) v[i][0] = g_translation;
    }
    char msg[128];
    if (sim_scenario_build(&sc, in, (const double(*)[3])v, seed, dur, msg, sizeof msg)) {
        fprintf(stderr, "%s\n", msg);
        exit(2);
    }
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    if (disturb) env.dist_t0 = dur / 2, env.dist_dur = 20, env.dist_amp = 40, env.dist_dir = qt_vec3d_make(1, 0.3, 0.2);
    if (magnet) env.magnet_t0 = dur / 2, memcpy(env.magnet, magnet, sizeof env.magnet);
    double hb = 0, ha = 0;
    long nb = 0, na = 0;
    sim_sensor_t sen;
    sim_sensor_init(&sen, sim_noise_find(profile), &env, rate, seed);
    qt_fusion_t f;
    qt_fusion_init(&f, mode, NULL);
    double si = 0, sh = 0, st = 0, mi = 0;
    long n = (long)(dur * rate), scored = 0;
    for (long k = 0; k <= n; k++) {
        double t = k / rate;
        qt_quatd_t q = sim_scenario_q(&sc, t);
        sim_reading_t r;
        sim_sensor_sample(&sen, t, sim_scenario_rate(&sc, t), qt_vec3d_make(0, 0, 0), q, sim_scenario_acc(&sc, t), &r);
        qt_vec3_t g = qt_vec3_make((float)r.g[0], (float)r.g[1], (float)r.g[2]);
        qt_vec3_t a = qt_vec3_make((float)r.a[0], (float)r.a[1], (float)r.a[2]);
        qt_vec3_t m = qt_vec3_make((float)r.m[0], (float)r.m[1], (float)r.m[2]);
        if (k == 0) qt_fusion_align(&f, a, &m);
        else qt_fusion_update(&f, g, a, mode == QT_FUSION_9D ? &m : NULL, (float)(1 / rate));
        if (t < 10) continue;
        qt_quat_t e = qt_fusion_quat(&f);
        double sh0 = sh;
        err_add(qt_quatd_make(e.w, e.x, e.y, e.z), q, &si, &sh, &st, &mi);
        if (t < dur / 2) hb += sh - sh0, nb++;
        else ha += sh - sh0, na++;
        scored++;
    }
    errs_t r = {sqrt(si / scored) / QT_RAD_PER_DEG, sqrt(sh / scored) / QT_RAD_PER_DEG, sqrt(st / scored) / QT_RAD_PER_DEG,
                mi / QT_RAD_PER_DEG, sqrt(hb / (nb ? nb : 1)) / QT_RAD_PER_DEG, sqrt(ha / (na ? na : 1)) / QT_RAD_PER_DEG};
    return r;
}

static void test_alignment_and_input(void)
{
    qt_fusion_t f;
    qt_fusion_init(&f, QT_FUSION_9D, NULL);
    /* a body turned 30 deg about x and 40 about z, at rest: gravity and field in body axes */
    qt_quatd_t q = qt_quatd_mul(qt_quatd_from_axis_angle(qt_vec3d_make(0, 0, 1), 40 * QT_RAD_PER_DEG),
                                qt_quatd_from_axis_angle(qt_vec3d_make(1, 0, 0), 30 * QT_RAD_PER_DEG));
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    qt_vec3d_t g = qt_quatd_rotate(qt_quatd_conj(q), qt_vec3d_make(0, 0, 9.81));
    qt_vec3d_t m = qt_quatd_rotate(qt_quatd_conj(q), sim_mag_world(&env, 0));
    qt_vec3_t gf = qt_vec3_make((float)g.x, (float)g.y, (float)g.z), mf = qt_vec3_make((float)m.x, (float)m.y, (float)m.z);
    qt_fusion_align(&f, gf, &mf);
    qt_quat_t e = qt_fusion_quat(&f);
    double d = qt_quatd_dist(qt_quatd_make(e.w, e.x, e.y, e.z), q) / QT_RAD_PER_DEG;
    CHECK(d < 0.01, "initial alignment %.4f deg off", d);
    /* bad input is refused and changes nothing */
    qt_vec3_t nan3 = qt_vec3_make(NAN, 0, 0), z = qt_vec3_make(0, 0, 0);
    CHECK(qt_fusion_update(&f, nan3, gf, &mf, 0.01f) == QT_EINVAL, "NaN gyro refused");
    CHECK(qt_fusion_update(&f, z, gf, &mf, 0) == QT_EINVAL && qt_fusion_update(&f, z, gf, &mf, 2) == QT_EINVAL, "bad dt refused");
    qt_quat_t e2 = qt_fusion_quat(&f);
    CHECK(!memcmp(&e, &e2, sizeof e), "state unchanged");
    for (int k = 0; k < 100; k++) qt_fusion_update(&f, z, k == 50 ? nan3 : gf, &mf, 0.01f);
    CHECK(f.bad_windows == 1, "a NaN accelerometer drops its window (%u)", f.bad_windows);
    e2 = qt_fusion_quat(&f);
    CHECK(qt_quatd_dist(qt_quatd_make(e2.w, e2.x, e2.y, e2.z), q) / QT_RAD_PER_DEG < 0.05, "still aligned after bad input");
}

static void test_bias_at_rest(void)
{
    /* ideal sensors at rest with a 2 deg/s bias added to the gyro: estimated within 0.02 deg/s */
    qt_fusion_t f;
    qt_fusion_init(&f, QT_FUSION_6D, NULL);
    qt_vec3_t b = qt_vec3_make(2 * QT_RAD_PER_DEG, -1 * QT_RAD_PER_DEG, 0.5 * QT_RAD_PER_DEG), a = qt_vec3_make(0, 0, 9.81f);
    qt_fusion_align(&f, a, NULL);
    for (int k = 0; k < 3000; k++) qt_fusion_update(&f, b, a, NULL, 0.01f); /* 30 s */
    qt_vec3_t e = qt_vec3_sub(f.bias, b);
    CHECK(qt_vec3_norm(e) / QT_RAD_PER_DEG < 0.02, "rest bias error %.4f deg/s", qt_vec3_norm(e) / QT_RAD_PER_DEG);
    qt_quat_t q = qt_fusion_quat(&f);
    /* the first 1.5 s (before rest is declared) tilt the gyro frame by up to 3 deg; the
     * inclination correction (tau 3 s) has taken that back after 30 s */
    double inc = 2 * acos(fminf(1, sqrtf(q.w * q.w + q.z * q.z))) / QT_RAD_PER_DEG;
    CHECK(inc < 0.1, "inclination after 30 s at rest with a 2 deg/s bias: %.3f deg", inc);
}

/* the fixed-point filter against the float one on the same stream: max angle (deg) */
/* scenario name with its default parameters, seed 5, dur s */
static void scenario_default(sim_scenario_t *sc, const char *name, double dur)
{
    const sim_scenario_info_t *in = sim_scenario_find(name);
    double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < in->nparams; i++) memcpy(v[i], in->params[i].def, sizeof v[i]);
    char msg[128];
    sim_scenario_build(sc, in, (const double(*)[3])v, 5, dur, msg, sizeof msg);
}

static double fixed_vs_float_set(const char *name, const char *profile, qt_fusion_mode_t mode, double dur, double rate,
                                 const qt_fusion_settings_t *set)
{
    static sim_scenario_t sc;
    scenario_default(&sc, name, dur);
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    /* 9D: a magnet fixed to the sensor half-way, so that both learn the residual hard iron */
    if (mode == QT_FUSION_9D) env.magnet_t0 = dur / 2, env.magnet[0] = 30, env.magnet[1] = -20, env.magnet[2] = 22;
    sim_sensor_t sen;
    sim_sensor_init(&sen, sim_noise_find(profile), &env, rate, 5);
    qt_fusion_t f;
    qt_fusionx_t x;
    qt_fusionx_settings_t xs;
    if (set) qt_fusion_settings_fixed(set, &xs);
    qt_fusion_init(&f, mode, set);
    qt_fusionx_init(&x, mode, set ? &xs : NULL);
    double worst = 0;
    uint32_t dt_us = (uint32_t)llround(1e6 / rate);
    for (long k = 0; k <= (long)(dur * rate); k++) {
        double t = k / rate;
        sim_reading_t r;
        sim_sensor_sample(&sen, t, sim_scenario_rate(&sc, t), qt_vec3d_make(0, 0, 0), sim_scenario_q(&sc, t),
                          sim_scenario_acc(&sc, t), &r);
        /* both see the same numbers: the float path gets the fixed-point values */
        int32_t gq[3], aq[3], mq[3];
        for (int i = 0; i < 3; i++)
            gq[i] = (int32_t)llround(r.g[i] * 16777216.0), aq[i] = (int32_t)llround(r.a[i] * 65536.0),
            mq[i] = (int32_t)llround(r.m[i] * 65536.0);
        qt_vec3_t g = qt_vec3_make(gq[0] / 16777216.0f, gq[1] / 16777216.0f, gq[2] / 16777216.0f);
        qt_vec3_t a = qt_vec3_make(aq[0] / 65536.0f, aq[1] / 65536.0f, aq[2] / 65536.0f);
        qt_vec3_t m = qt_vec3_make(mq[0] / 65536.0f, mq[1] / 65536.0f, mq[2] / 65536.0f);
        if (k == 0) {
            qt_fusion_align(&f, a, &m);
            qt_fusionx_align(&x, aq, mq);
        } else {
            qt_fusion_update(&f, g, a, mode == QT_FUSION_9D ? &m : NULL, (float)(dt_us * 1e-6));
            qt_fusionx_update(&x, gq, aq, mode == QT_FUSION_9D ? mq : NULL, dt_us);
        }
        qt_quat_t qf = qt_fusion_quat(&f);
        qt_qfix_t qx = qt_fusionx_quat(&x);
        double d = qt_quatd_dist(qt_quatd_make(qf.w, qf.x, qf.y, qf.z),
                                 qt_quatd_make(qx.w / 1073741824.0, qx.x / 1073741824.0, qx.y / 1073741824.0,
                                               qx.z / 1073741824.0)) / QT_RAD_PER_DEG;
        if (d > worst) worst = d;
    }
    return worst;
}
static double fixed_vs_float(const char *name, const char *profile, qt_fusion_mode_t mode, double dur, double rate)
{
    return fixed_vs_float_set(name, profile, mode, dur, rate, NULL);
}

/* The gyro's matrix (calibrate-acc's gyro_matrix): an MPU-6050 (scale 1%, axes 0.7% sigma) turned at
 * random for two minutes, its gyro alone integrated, with the matrix that undoes the simulator's drawn
 * errors (their inverse, the independent reference) against without it: the orientation's drift falls
 * to a fifth or less; and the fixed path applies it as the float one does (within 0.05 deg) */
static void test_gyro_axes(void)
{
    const double rate = 200, dur = 120;
    static sim_scenario_t sc;
    scenario_default(&sc, "random", dur);
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    sim_sensor_t sen;
    sim_sensor_init(&sen, sim_noise_find("mpu6050"), &env, rate, 5);
    /* the matrix that undoes the drawn errors; the bias as drawn at the start */
    double G[3][3];
    sim_sensor_gyro_undo(&sen, G);
    qt_fusion_settings_t with, without;
    qt_fusion_defaults(&without);
    for (int i = 0; i < 3; i++) without.gyro_bias[i] = (float)(sen.g_bias0[i] + sen.g_gm[i]);
    with = without;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) with.gyro_matrix[3 * i + j] = (float)G[i][j];
    qt_fusion_t f[2];
    qt_fusion_init(&f[0], QT_FUSION_GYRO, &without);
    qt_fusion_init(&f[1], QT_FUSION_GYRO, &with);
    qt_quatd_t q0 = sim_scenario_q(&sc, 0);
    for (int k = 0; k < 2; k++) f[k].q = qt_quat_make((float)q0.w, (float)q0.x, (float)q0.y, (float)q0.z);
    double end[2] = {0, 0};
    for (long n = 1; n <= (long)(dur * rate); n++) {
        double t = n / rate;
        sim_reading_t r;
        qt_quatd_t qt = sim_scenario_q(&sc, t);
        /* the mean rate over the sample's interval, as the simulated board's gyro reports it */
        sim_sensor_sample(&sen, t, qt_vec3d_scale(sim_scenario_inc(&sc, t - 1 / rate, t), rate), qt_vec3d_make(0, 0, 0), qt,
                          sim_scenario_acc(&sc, t), &r);
        qt_vec3_t g = qt_vec3_make((float)r.g[0], (float)r.g[1], (float)r.g[2]);
        qt_vec3_t a = qt_vec3_make((float)r.a[0], (float)r.a[1], (float)r.a[2]);
        for (int k = 0; k < 2; k++) {
            qt_fusion_update(&f[k], g, a, NULL, (float)(1 / rate));
            qt_quat_t e = qt_fusion_quat(&f[k]);
            if (n * 10 >= (long)(dur * rate) * 9)
                end[k] = fmax(end[k], qt_quatd_dist(qt_quatd_make(e.w, e.x, e.y, e.z), qt) / QT_RAD_PER_DEG);
        }
    }
    printf("gyro axes: 2 min of random turns integrated, the last 12 s %.3f deg off with the matrix, %.3f without\n",
           end[1], end[0]);
    CHECK(end[1] <= 0.2 * end[0], "gyro axes: %.3f deg with the matrix, %.3f without (<= a fifth)", end[1], end[0]);
    with.acc_cross[0] = 0.004f, with.acc_cross[1] = -0.006f, with.acc_cross[2] = 0.003f;
    for (int mi = 0; mi < 3; mi++) {
        double w = fixed_vs_float_set("random", "mpu6050", (qt_fusion_mode_t)mi, 60, 200, &with);
        CHECK(w <= 0.05, "fixed vs float with the gyro's matrix and the accelerometer's cross terms, mode %d: %.4f deg", mi, w);
        printf("fixed vs float with the axes calibrated, mode %d: max %.4f deg\n", mi, w);
    }
}

/* the shoulder scenario's first 30 s (seed 2), the fault and rate-change tests' motion */
static void shoulder_30s(sim_scenario_t *sc)
{
    const sim_scenario_info_t *in = sim_scenario_find("shoulder");
    double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < in->nparams; i++) memcpy(v[i], in->params[i].def, sizeof v[i]);
    char msg[128];
    sim_scenario_build(sc, in, (const double(*)[3])v, 2, 30, msg, sizeof msg);
}

/* Faults against the simulator's truth (ideal sensors, shoulder motion, 100 Hz), float and
 * fixed point, 6D and 9D: a zero accelerometer for the first 0.5 s (power-up), 0.1 s of a
 * saturated accelerometer (16 g on every axis) at 5 s, 50 ms of NaN readings at 10 s, a 0.3 s
 * gap at 15 s. No output is ever NaN or non-unit, and 2 s after each fault ends the
 * inclination is within 2 deg of the truth (and stays so until the next). */
static void test_faults(void)
{
    static sim_scenario_t sc;
    shoulder_30s(&sc);
    const double fault_end[4] = {0.5, 5.1, 10.05, 15.3};
    for (int fixed = 0; fixed < 2; fixed++)
        for (int mi = 1; mi <= 2; mi++) {
            qt_fusion_mode_t mode = (qt_fusion_mode_t)mi;
            sim_mag_env_t env;
            sim_mag_env_default(&env);
            sim_sensor_t sen;
            sim_sensor_init(&sen, sim_noise_find("ideal"), &env, 100, 2);
            qt_fusion_t f;
            qt_fusionx_t x;
            qt_fusion_init(&f, mode, NULL);
            qt_fusionx_init(&x, mode, NULL);
            double worst[4] = {0, 0, 0, 0};
            int bad_out = 0;
            double t_prev = 0;
            for (long k = 0; k <= 3000; k++) {
                double t = k / 100.0;
                if (t > 15.0 && t < 15.3) continue; /* the gap */
                sim_reading_t r;
                qt_quatd_t qt = sim_scenario_q(&sc, t);
                sim_sensor_sample(&sen, t, sim_scenario_rate(&sc, t), qt_vec3d_make(0, 0, 0), qt, sim_scenario_acc(&sc, t), &r);
                float g[3], a[3], m[3];
                for (int i = 0; i < 3; i++) g[i] = (float)r.g[i], a[i] = (float)r.a[i], m[i] = (float)r.m[i];
                if (t < 0.5)
                    for (int i = 0; i < 3; i++) a[i] = 0;
                if (t >= 5.0 && t < 5.1)
                    for (int i = 0; i < 3; i++) a[i] = 16 * 9.80665f;
                if (t >= 10.0 && t < 10.05) g[1] = NAN, a[2] = NAN;
                float dt = (float)(t - t_prev);
                t_prev = t;
                qt_quatd_t e;
                if (!fixed) {
                    qt_vec3_t gv = qt_vec3_make(g[0], g[1], g[2]), av = qt_vec3_make(a[0], a[1], a[2]);
                    qt_vec3_t mv = qt_vec3_make(m[0], m[1], m[2]);
                    if (k == 0) qt_fusion_align(&f, av, &mv);
                    else (void)qt_fusion_update(&f, gv, av, mode == QT_FUSION_9D ? &mv : NULL, dt);
                    qt_quat_t q = qt_fusion_quat(&f);
                    e = qt_quatd_make(q.w, q.x, q.y, q.z);
                } else {
                    int32_t gq[3], aq[3], mq[3];
                    int ok = 1;
                    for (int i = 0; i < 3; i++) {
                        ok &= isfinite(g[i]) && isfinite(a[i]);
                        gq[i] = isfinite(g[i]) ? (int32_t)lrintf(g[i] * 16777216.0f) : 0;
                        aq[i] = isfinite(a[i]) ? (int32_t)lrintf(a[i] * 65536.0f) : 0;
                        mq[i] = (int32_t)lrintf(m[i] * 65536.0f);
                    }
                    /* the device refuses a non-finite reading before the filter (app.c) */
                    if (k == 0) qt_fusionx_align(&x, aq, mq);
                    else if (ok) (void)qt_fusionx_update(&x, gq, aq, mode == QT_FUSION_9D ? mq : NULL, (uint32_t)lrint(dt * 1e6));
                    qt_qfix_t q = qt_fusionx_quat(&x);
                    e = qt_quatd_make(q.w / 1073741824.0, q.x / 1073741824.0, q.y / 1073741824.0, q.z / 1073741824.0);
                }
                double n = qt_quatd_norm(e);
                if (!(fabs(n - 1) < 1e-3)) bad_out++;
                qt_quatd_t d = qt_quatd_mul(e, qt_quatd_conj(qt));
                double inc = 2 * acos(fmin(1, sqrt(d.w * d.w + d.z * d.z))) / QT_RAD_PER_DEG;
                for (int j = 0; j < 4; j++)
                    if (t >= fault_end[j] + 2 && (j == 3 || t < fault_end[j + 1] - 0.5) && inc > worst[j]) worst[j] = inc;
            }
            printf("faults, %s %s: inclination 2 s after each (zero start, saturation, NaN, gap): %.3f %.3f %.3f %.3f deg\n",
                   fixed ? "fixed" : "float", mode == QT_FUSION_9D ? "9D" : "6D", worst[0], worst[1], worst[2], worst[3]);
            CHECK(bad_out == 0, "%s mode %d: %d outputs NaN or not unit", fixed ? "fixed" : "float", mi, bad_out);
            /* left out, counted: the zero start's updates (t = 0.01 .. 0.49: 49; sample 0 aligns)
             * and the saturation's (t = 5.00 .. 5.09: 10); the NaN samples are refused whole */
            uint32_t out_n = fixed ? x.acc_out : f.acc_out;
            CHECK(out_n == 59, "%s mode %d: %u accelerometer samples left out, 59 faulty", fixed ? "fixed" : "float", mi, out_n);
            for (int j = 0; j < 4; j++)
                CHECK(worst[j] <= 2, "%s mode %d: fault %d not recovered within 2 s: %.2f deg", fixed ? "fixed" : "float", mi, j,
                      worst[j]);
        }
}

/* One sample of r into the float filter f or (fixed) the fixed one x, the reading in its formats;
 * sample 0 aligns; the estimate back in double. The magnetometer in 9D only. */
static qt_quatd_t step(int fixed, qt_fusion_t *f, qt_fusionx_t *x, long k, const sim_reading_t *r, qt_fusion_mode_t mode,
                       double dt)
{
    if (!fixed) {
        qt_vec3_t g = qt_vec3_make((float)r->g[0], (float)r->g[1], (float)r->g[2]);
        qt_vec3_t a = qt_vec3_make((float)r->a[0], (float)r->a[1], (float)r->a[2]);
        qt_vec3_t m = qt_vec3_make((float)r->m[0], (float)r->m[1], (float)r->m[2]);
        if (k == 0) qt_fusion_align(f, a, &m);
        else (void)qt_fusion_update(f, g, a, mode == QT_FUSION_9D ? &m : NULL, (float)dt);
        qt_quat_t q = qt_fusion_quat(f);
        return qt_quatd_make(q.w, q.x, q.y, q.z);
    }
    int32_t gq[3], aq[3], mq[3];
    for (int i = 0; i < 3; i++)
        gq[i] = (int32_t)lrint(r->g[i] * 16777216.0), aq[i] = (int32_t)lrint(r->a[i] * 65536.0),
        mq[i] = (int32_t)lrint(r->m[i] * 65536.0);
    if (k == 0) qt_fusionx_align(x, aq, mq);
    else (void)qt_fusionx_update(x, gq, aq, mode == QT_FUSION_9D ? mq : NULL, (uint32_t)lrint(dt * 1e6));
    qt_qfix_t q = qt_fusionx_quat(x);
    return qt_quatd_make(q.w / 1073741824.0, q.x / 1073741824.0, q.y / 1073741824.0, q.z / 1073741824.0);
}

/* A magnetometer that drops out in 9D: it reads zero from 15 to 20 s, then holds one stuck value
 * from 35 to 40 s (a stalled chip: a field constant in the body, which the hard-iron estimate
 * could take for a magnet); random motion, icm42688, float and fixed. Nothing stays stuck: from
 * 10 s after each fault the heading's worst is within 0.5 deg of its worst before the first
 * (from 8 s, past the start-up), every output unit. */
static void test_mag_dropout(void)
{
    static sim_scenario_t sc;
    const sim_scenario_info_t *in = sim_scenario_find("random");
    double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < in->nparams; i++) memcpy(v[i], in->params[i].def, sizeof v[i]);
    char msg[128];
    sim_scenario_build(&sc, in, (const double(*)[3])v, 4, 60, msg, sizeof msg);
    for (int fixed = 0; fixed < 2; fixed++) {
        sim_mag_env_t env;
        sim_mag_env_default(&env);
        sim_sensor_t sen;
        sim_sensor_init(&sen, sim_noise_find("icm42688"), &env, 100, 4);
        static qt_fusion_t f;
        static qt_fusionx_t x;
        qt_fusion_init(&f, QT_FUSION_9D, NULL);
        qt_fusionx_init(&x, QT_FUSION_9D, NULL);
        double worst[3] = {0, 0, 0}, stuck[3] = {0, 0, 0};
        int bad = 0;
        for (long k = 0; k <= 6000; k++) {
            double t = k / 100.0;
            sim_reading_t r;
            qt_quatd_t qt = sim_scenario_q(&sc, t);
            sim_sensor_sample(&sen, t, sim_scenario_rate(&sc, t), qt_vec3d_make(0, 0, 0), qt, sim_scenario_acc(&sc, t), &r);
            if (t < 35) memcpy(stuck, r.m, sizeof stuck);
            for (int i = 0; i < 3; i++) r.m[i] = t >= 15 && t < 20 ? 0 : t >= 35 && t < 40 ? stuck[i] : r.m[i];
            qt_quatd_t e = step(fixed, &f, &x, k, &r, QT_FUSION_9D, 0.01);
            if (!(fabs(qt_quatd_norm(e) - 1) < 1e-5)) bad++;
            qt_quatd_t d = qt_quatd_mul(e, qt_quatd_conj(qt));
            if (d.w < 0) d = qt_quatd_neg(d);
            double h = fabs(2 * atan2(d.z, d.w)) / QT_RAD_PER_DEG;
            int j = t >= 8 && t < 15 ? 0 : t >= 30 && t < 35 ? 1 : t >= 50 ? 2 : -1;
            if (j >= 0 && h > worst[j]) worst[j] = h;
        }
        printf("magnetometer dropped, %s: heading worst before %.3f, after reading zero %.3f, after stuck %.3f deg\n",
               fixed ? "fixed" : "float", worst[0], worst[1], worst[2]);
        CHECK(worst[1] <= worst[0] + 0.5 && worst[2] <= worst[0] + 0.5 && bad == 0,
              "%s: heading %.2f before, %.2f / %.2f deg after, %d not unit", fixed ? "fixed" : "float", worst[0], worst[1],
              worst[2], bad);
    }
}

/* The sample rate changes under the filter (100 Hz, then 1 kHz, then 100 Hz again: a device
 * reconfigured, a host that changed its mind): the correction windows follow (4 samples, then
 * 40, then 4: 25 Hz throughout) and the inclination stays within 2 deg of the truth from 2 s
 * after each change, float and fixed, 6D and 9D; every output unit. */
static void test_rate_change(void)
{
    static sim_scenario_t sc;
    shoulder_30s(&sc);
    for (int fixed = 0; fixed < 2; fixed++)
        for (int mi = 1; mi <= 2; mi++) {
            qt_fusion_mode_t mode = (qt_fusion_mode_t)mi;
            sim_mag_env_t env;
            sim_mag_env_default(&env);
            sim_sensor_t sen;
            sim_sensor_init(&sen, sim_noise_find("ideal"), &env, 100, 2);
            static qt_fusion_t f;
            static qt_fusionx_t x;
            qt_fusion_init(&f, mode, NULL);
            qt_fusionx_init(&x, mode, NULL);
            double worst = 0, t = 0;
            int bad = 0, every[3] = {0, 0, 0};
            for (long k = 0; t < 30; k++) {
                double dt = t >= 10 && t < 20 ? 0.001 : 0.01;
                if (k) t += dt;
                sim_reading_t r;
                qt_quatd_t qt = sim_scenario_q(&sc, t);
                sim_sensor_sample(&sen, t, sim_scenario_rate(&sc, t), qt_vec3d_make(0, 0, 0), qt, sim_scenario_acc(&sc, t), &r);
                qt_quatd_t e = step(fixed, &f, &x, k, &r, mode, dt);
                int ce = fixed ? x.corr_every : f.corr_every;
                if (t > 9.9 && t < 10) every[0] = ce;
                if (t > 19.9 && t < 20) every[1] = ce;
                if (t > 29.9) every[2] = ce;
                if (!(fabs(qt_quatd_norm(e) - 1) < 1e-5)) bad++;
                qt_quatd_t d = qt_quatd_mul(e, qt_quatd_conj(qt));
                double inc = 2 * acos(fmin(1, sqrt(d.w * d.w + d.z * d.z))) / QT_RAD_PER_DEG;
                if (t > 2 && !(t >= 10 && t < 12) && !(t >= 20 && t < 22) && inc > worst) worst = inc;
            }
            printf("rate change, %s %s: windows of %d, %d, %d samples; inclination worst %.3f deg\n", fixed ? "fixed" : "float",
                   mode == QT_FUSION_9D ? "9D" : "6D", every[0], every[1], every[2], worst);
            CHECK(every[0] == 4 && every[1] == 40 && every[2] == 4, "%s mode %d: windows %d %d %d (4, 40, 4)",
                  fixed ? "fixed" : "float", mi, every[0], every[1], every[2]);
            CHECK(worst <= 2 && bad == 0, "%s mode %d: inclination %.2f deg after a rate change, %d outputs not unit",
                  fixed ? "fixed" : "float", mi, worst, bad);
        }
}

/* The fixed-point filter at the ends of its input range (run under UBSan in host-asan: a
 * signed overflow aborts): two accelerometer axes at INT32_MAX (32768 m/s^2), then 300 m/s^2
 * on every axis, each for a second, then the body at rest; its inclination comes back. */
static void test_fixed_extremes(void)
{
    for (int mi = 1; mi <= 2; mi++) {
        qt_fusionx_t x;
        qt_fusionx_init(&x, (qt_fusion_mode_t)mi, NULL);
        int32_t g[3] = {0, 0, 0}, up[3] = {0, 0, 642908 /* 9.81 Q16 */}, m[3] = {0, 1310720, -2949120};
        int32_t fs[3] = {INT32_MAX, INT32_MAX, 0}, big[3] = {300 << 16, 300 << 16, 300 << 16};
        qt_fusionx_align(&x, up, m);
        for (int k = 0; k < 100; k++) (void)qt_fusionx_update(&x, g, fs, mi == 2 ? m : NULL, 10000);
        for (int k = 0; k < 100; k++) (void)qt_fusionx_update(&x, g, big, mi == 2 ? m : NULL, 10000);
        for (int k = 0; k < 200; k++) (void)qt_fusionx_update(&x, g, up, mi == 2 ? m : NULL, 10000);
        qt_qfix_t q = qt_fusionx_quat(&x);
        double w = q.w / 1073741824.0, z = q.z / 1073741824.0;
        double inc = 2 * acos(fmin(1, sqrt(w * w + z * z))) / QT_RAD_PER_DEG;
        CHECK(inc < 0.5, "fixed mode %d after full-scale and 300 m/s^2 readings: inclination %.3f deg", mi, inc);
    }
}

int main(int argc, char **argv)
{
    double dur = argc > 1 ? atof(argv[1]) : 600;
    test_alignment_and_input();
    test_faults();
    test_rate_change();
    test_mag_dropout();
    test_fixed_extremes();
    test_bias_at_rest();
    test_gyro_axes();
    /* fixed point within 0.05 deg of float throughout (shoulder with its holds and random; in
     * 9D with a magnet fixed to the sensor half-way) */
    for (int mi = 0; mi < 3; mi++) {
        qt_fusion_mode_t m = (qt_fusion_mode_t)mi;
        double w1 = fixed_vs_float("shoulder", "icm42688", m, 120, 200), w2 = fixed_vs_float("random", "bmi270", m, 120, 200);
        printf("fixed vs float, mode %d: max %.4f deg (shoulder), %.4f deg (random)\n", mi, w1, w2);
        CHECK(w1 <= 0.05 && w2 <= 0.05, "fixed vs float mode %d: %.4f / %.4f deg", mi, w1, w2);
    }
    /* bounds reached (RMSE, deg, 10-minute runs at 100 Hz, seed 3), 15% above the measured
     * figures (docs/fusion.md): a regression guard, not a goal. They are far above BROAD's
     * because the simulated parts are uncalibrated: accelerometer offsets of 20-50 mg tilt
     * the estimate by 1-3 deg unobservably, and the mpu6050's 7 deg/s (1 sigma) turn-on gyro
     * bias is not learned during these runs' continuous motion. */
    const char *profiles[] = {"ideal", "mpu6050", "icm42688", "bmi270", "lsm6dso"};
    const double bound_incl[5][2] = {{0.61, 0.48}, {20.6, 10.1}, {3.34, 2.57}, {3.33, 2.57}, {4.61, 2.96}};
    const double bound_head[5][2] = {{0.51, 2.52}, {15.9, 56.0}, {2.69, 5.84}, {2.65, 5.85}, {3.51, 7.19}};
    printf("RMSE (deg) over %.0f s at 100 Hz after 10 s of convergence:\n", dur);
    printf("%-9s %-9s %8s %8s %8s\n", "profile", "scenario", "6D incl", "9D incl", "9D head");
    for (int p = 0; p < 5; p++) {
        for (int s = 0; s < 2; s++) {
            const char *sc = s ? "shoulder" : "random";
            errs_t e6 = run(sc, profiles[p], QT_FUSION_6D, dur, 100, 0, 3, NULL);
            errs_t e9 = run(sc, profiles[p], QT_FUSION_9D, dur, 100, s, 3, NULL);
            printf("%-9s %-9s %8.3f %8.3f %8.3f%s\n", profiles[p], sc, e6.incl, e9.incl, e9.head,
                   s ? "  (with a 40 uT disturbance for 20 s)" : "");
            if (dur < 600) continue; /* the bounds are for 10-minute runs */
            CHECK(e6.incl <= bound_incl[p][s] && e9.incl <= bound_incl[p][s], "%s %s inclination %.3f / %.3f > %.2f",
                  profiles[p], sc, e6.incl, e9.incl, bound_incl[p][s]);
            CHECK(e9.head <= bound_head[p][s], "%s %s heading %.3f > %.2f", profiles[p], sc, e9.head, bound_head[p][s]);
        }
    }
    /* A magnet fixed to the sensor half-way (42 uT in the body, a small magnet a few cm away):
     * the residual hard iron is learned again, and the heading after it is what it was before
     * (bound: 1.25 times before, plus 0.5 deg). Before the estimate, the heading after such a
     * magnet was 1.5-8x worse (docs/fusion.md). */
    static const double mag[3] = {30, -20, 22};
    printf("9D heading RMSE (deg) before / after a magnet is fixed to the sensor at %.0f s:\n", dur / 2);
    for (int p = 0; p < 5; p++) {
        for (int s = 0; s < 2; s++) {
            const char *sc = s ? "shoulder" : "random";
            errs_t e = run(sc, profiles[p], QT_FUSION_9D, dur, 100, 0, 3, mag);
            printf("%-9s %-9s %8.3f %8.3f\n", profiles[p], sc, e.head_before, e.head_after);
            if (dur < 600) continue;
            CHECK(e.head_after <= 1.25 * e.head_before + 0.5, "%s %s: heading after the magnet %.3f, before %.3f",
                  profiles[p], sc, e.head_after, e.head_before);
        }
    }
    /* A start in motion: random motion with 0.2 m of translation (up to 8 m/s^2 at 0.2-1 Hz), the
     * first sample off gravity's norm. Its first inclination is off by tens of degrees, and the
     * magnetometer's dip reference taken through it made the settled field look disturbed: the
     * heading waited 20 s for it (0-30 s: 33 deg off; 10-120 s RMSE 13.1 deg before mag_judge's
     * reference dip followed the settling inclination after such a start). Bound: the heading of
     * the same run without the translation (0.05 m, the default), plus 1 deg. */
    g_translation = 0.2;
    errs_t mv = run("random", "icm42688", QT_FUSION_9D, 120, 100, 0, 1, NULL);
    g_translation = -1;
    errs_t st = run("random", "icm42688", QT_FUSION_9D, 120, 100, 0, 1, NULL);
    printf("9D heading RMSE (deg), 10-120 s, icm42688 random: moving start (0.2 m translation) %.3f, default %.3f\n",
           mv.head, st.head);
    CHECK(mv.head <= st.head + 1.0, "a start in motion: heading %.3f deg against %.3f", mv.head, st.head);
    return check_report("test_fusion");
}
