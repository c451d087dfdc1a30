/* Fusion cost for callgrind: `bench_fusion [--corr-rate HZ] gyro|6d|9d|gyrox|6dx|9dx|madgwick6d|madgwick9d RATE N [M]`
 * runs N updates (float, fixed point with the x suffix, or Madgwick's filter, madgwick.h, the
 * baseline, measured at the same boundary) on a simulated stream (random motion, icm42688
 * profile, drawn before bench_loop), each followed by the orientation's read-out as the
 * firmware does it (bench_sample: the cost boundary of a sample). With M, M more samples
 * follow, each in its own callgrind dump (the single sample's cost: mean and worst). --corr-rate
 * sets the corrections' rate (qt_fusion_settings_t corr_rate; the default 25 Hz otherwise), for
 * the cost side of bench.py's correction-rate trade-off. */
#include <stdio.h>
#include <valgrind/callgrind.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/fusion.h"
#include "qtrack/madgwick.h"
#include "sim_scenario.h"
#include "sim_sensor.h"

#define NS 4096
static qt_vec3_t g[NS], a[NS], m[NS];
static int32_t gx[NS][3], ax[NS][3], mx[NS][3];
volatile float bench_sink;

/* one sample: the update and the orientation read out (what app.c does per sample) */
__attribute__((noinline)) void bench_samplex(qt_fusionx_t *f, long k, uint32_t dt_us);
__attribute__((noinline)) void bench_samplex(qt_fusionx_t *f, long k, uint32_t dt_us)
{
    qt_fusionx_update(f, gx[k % NS], ax[k % NS], mx[k % NS], dt_us);
    bench_sink = (float)qt_fusionx_quat(f).w;
}
__attribute__((noinline)) void bench_samplem(qt_madgwick_t *f, long k, float dt);
__attribute__((noinline)) void bench_samplem(qt_madgwick_t *f, long k, float dt)
{
    qt_madgwick_update(f, g[k % NS], a[k % NS], &m[k % NS], dt);
    bench_sink = qt_madgwick_quat(f).w;
}
__attribute__((noinline)) void bench_sample(qt_fusion_t *f, long k, float dt);
__attribute__((noinline)) void bench_sample(qt_fusion_t *f, long k, float dt)
{
    qt_fusion_update(f, g[k % NS], a[k % NS], &m[k % NS], dt);
    bench_sink = qt_fusion_quat(f).w;
}

int main(int argc, char **argv)
{
    qt_fusion_settings_t set;
    qt_fusion_defaults(&set);
    int own = argc > 2 && !strcmp(argv[1], "--corr-rate"); /* else the defaults exactly (NULL) */
    if (own) {
        set.corr_rate = (float)atof(argv[2]);
        argc -= 2, argv += 2;
    }
    if ((argc != 4 && argc != 5) || !(set.corr_rate > 0)) {
        fprintf(stderr, "usage: bench_fusion [--corr-rate HZ] gyro|6d|9d|gyrox|6dx|9dx|madgwick6d|madgwick9d RATE N [M]\n");
        return 2;
    }
    qt_fusionx_settings_t setx;
    qt_fusion_settings_fixed(&set, &setx);
    int madg = !strncmp(argv[1], "madgwick", 8);
    if (madg) argv[1] += 8;
    qt_fusion_mode_t mode = !strncmp(argv[1], "gyro", 4) ? QT_FUSION_GYRO : !strncmp(argv[1], "6d", 2) ? QT_FUSION_6D : QT_FUSION_9D;
    int fixed = argv[1][strlen(argv[1]) - 1] == 'x';
    double rate = atof(argv[2]);
    static sim_scenario_t sc;
    const sim_scenario_info_t *in = sim_scenario_find("random");
    double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < in->nparams; i++) memcpy(v[i], in->params[i].def, sizeof v[i]);
    char msg[100];
    sim_scenario_build(&sc, in, (const double(*)[3])v, 1, 60, msg, sizeof msg);
    sim_mag_env_t env;
    sim_mag_env_default(&env);
    sim_sensor_t s;
    sim_sensor_init(&s, sim_noise_find("icm42688"), &env, rate, 1);
    for (int k = 0; k < NS; k++) {
        double t = k / rate;
        sim_reading_t r;
        sim_sensor_sample(&s, t, sim_scenario_rate(&sc, t), qt_vec3d_make(0, 0, 0), sim_scenario_q(&sc, t),
                          sim_scenario_acc(&sc, t), &r);
        g[k] = qt_vec3_make((float)r.g[0], (float)r.g[1], (float)r.g[2]);
        a[k] = qt_vec3_make((float)r.a[0], (float)r.a[1], (float)r.a[2]);
        m[k] = qt_vec3_make((float)r.m[0], (float)r.m[1], (float)r.m[2]);
        for (int i = 0; i < 3; i++)
            gx[k][i] = (int32_t)(r.g[i] * 16777216.0), ax[k][i] = (int32_t)(r.a[i] * 65536.0), mx[k][i] = (int32_t)(r.m[i] * 65536.0);
    }
    long n = atol(argv[3]), per = argc == 5 ? atol(argv[4]) : 0;
    uint32_t dt_us = (uint32_t)(1e6 / rate + 0.5);
    float dt = (float)(1 / rate);
    static qt_fusionx_t fx;
    static qt_fusion_t f;
    static qt_madgwick_t mg;
    qt_madgwick_init(&mg, QT_MADGWICK_BETA, mode == QT_FUSION_9D);
    qt_madgwick_align(&mg, a[0], &m[0]);
    if (fixed) qt_fusionx_init(&fx, mode, own ? &setx : NULL), qt_fusionx_align(&fx, ax[0], mx[0]);
    else qt_fusion_init(&f, mode, own ? &set : NULL), qt_fusion_align(&f, a[0], &m[0]);
    for (long k = 0; k < n + per; k++) {
        if (k == n) CALLGRIND_ZERO_STATS; /* the start-up is not counted */
        if (madg) bench_samplem(&mg, k, dt);
        else if (fixed) bench_samplex(&fx, k, dt_us);
        else bench_sample(&f, k, dt);
        if (k >= n) CALLGRIND_DUMP_STATS; /* collected only inside bench_sample: one sample a dump */
    }
    return 0;
}
