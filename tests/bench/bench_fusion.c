/* Fusion cost for callgrind: `bench_fusion gyro|6d|9d RATE N` runs N updates on a
 * simulated stream (random motion, icm42688 profile, drawn before bench_loop). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/fusion.h"
#include "sim_scenario.h"
#include "sim_sensor.h"

#define NS 4096
static qt_vec3_t g[NS], a[NS], m[NS];
volatile float bench_sink;

__attribute__((noinline)) void bench_loop(qt_fusion_t *f, long n, float dt);
__attribute__((noinline)) void bench_loop(qt_fusion_t *f, long n, float dt)
{
    for (long k = 0; k < n; k++) qt_fusion_update(f, g[k % NS], a[k % NS], &m[k % NS], dt);
    bench_sink = f->q_gyr.w;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: bench_fusion gyro|6d|9d RATE N\n");
        return 2;
    }
    qt_fusion_mode_t mode = !strcmp(argv[1], "gyro") ? QT_FUSION_GYRO : !strcmp(argv[1], "6d") ? QT_FUSION_6D : QT_FUSION_9D;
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
    }
    qt_fusion_t f;
    qt_fusion_init(&f, mode, NULL);
    qt_fusion_align(&f, a[0], &m[0]);
    bench_loop(&f, atol(argv[3]), (float)(1 / rate));
    return 0;
}
