/* Sensor model (see sim_sensor.h; figures and sources in docs/simulator.md). */
#include "sim_sensor.h"

#include <math.h>
#include <string.h>

#include "sim_motion.h"
#include "qtrack/rng.h"
#include "qtrack/quat.h"

#define DPS (QT_PI / 180)     /* rad/s per deg/s */
#define DPH (DPS / 3600)   /* rad/s per deg/h */
#define G0 9.80665
#define UG (G0 * 1e-6)     /* m/s^2 per micro-g */
#define MG (G0 * 1e-3)

/* Turn-on bias and tolerances are datasheet limits; they are taken as 1 sigma here (the
 * vendors' "typical" is 1 sigma, min/max 3 sigma). Bias instability is not in these
 * datasheets: typical values from published Allan-variance characterizations. */
static const sim_noise_profile_t profiles[] = {
    {"ideal", "no errors, no quantization", 0, 0, 1, 0, 0, 0, 0, 1e9, 0, 0, 0, 0, 0, 0, 1e9, 0, 0, 0, 1e9},
    {"mpu6050", "InvenSense PS-MPU-6000A-00 rev 3.4 (FS 2000 dps, 16 g)",
     0.005 * DPS, 10 * DPH, 200, 0.0002 * DPS, 20 * DPS / 3, 0.03 / 3, 0.02 / 3, 2000 * DPS, DPS / 16.4,
     400 * UG, 0.1 * MG, 50 * MG / 3, 0.03 / 3, 0.02 / 3, 16 * G0, G0 / 2048, 0.3, 0.015, 8000},
    {"icm42688", "TDK InvenSense ICM-42688-P DS-000347 rev 1.x (FS 2000 dps, 16 g)",
     0.0028 * DPS, 3 * DPH, 200, 0.0001 * DPS, 0.5 * DPS, 0.005, 0.0125 / 3, 2000 * DPS, DPS / 16.4,
     70 * UG, 0.04 * MG, 20 * MG, 0.005, 0.01 / 3, 16 * G0, G0 / 2048, 0.3, 0.015, 32000},
    {"bmi270", "Bosch Sensortec BST-BMI270-DS000 (FS 2000 dps, 16 g)",
     0.007 * DPS, 5 * DPH, 200, 0.0001 * DPS, 0.5 * DPS, 0.004, 0.01 / 3, 2000 * DPS, DPS / 16.384,
     160 * UG, 0.05 * MG, 20 * MG, 0.004, 0.01 / 3, 16 * G0, G0 / 2048, 0.3, 0.015, 6400},
    {"lsm6dso", "STMicroelectronics DS12140 rev 2 (FS 2000 dps, 16 g, high-performance mode)",
     0.0038 * DPS, 4 * DPH, 200, 0.0001 * DPS, 1 * DPS, 0.01 / 3, 0.01 / 3, 2000 * DPS, 0.070 * DPS,
     70 * UG, 0.04 * MG, 20 * MG, 0.01 / 3, 0.01 / 3, 16 * G0, 0.488 * MG, 0.3, 0.015, 6664},
};

int sim_noise_count(void) { return (int)(sizeof profiles / sizeof profiles[0]); }
const sim_noise_profile_t *sim_noise_profile(int i) { return i >= 0 && i < sim_noise_count() ? &profiles[i] : NULL; }
const sim_noise_profile_t *sim_noise_find(const char *name)
{
    for (int i = 0; i < sim_noise_count(); i++)
        if (!strcmp(profiles[i].name, name)) return &profiles[i];
    return NULL;
}

void sim_mag_env_default(sim_mag_env_t *e)
{
    memset(e, 0, sizeof *e);
    e->field_ut = 49;
    e->incl_deg = 66;
    for (int i = 0; i < 3; i++) e->soft[i][i] = 1;
    e->dist_dir = qt_vec3d_make(1, 0, 0);
}

qt_vec3d_t sim_mag_world(const sim_mag_env_t *e, double t)
{
    double I = e->incl_deg * QT_PI / 180, D = e->decl_deg * QT_PI / 180;
    qt_vec3d_t b = qt_vec3d_make(e->field_ut * cos(I) * sin(D), e->field_ut * cos(I) * cos(D), -e->field_ut * sin(I));
    if (e->dist_amp != 0 && e->dist_dur > 0) {
        double u = (t - e->dist_t0) / (e->dist_dur / 2);
        b = qt_vec3d_add(b, qt_vec3d_scale(qt_vec3d_normalize(e->dist_dir), e->dist_amp * exp(-u * u * 2)));
    }
    return b;
}

static void mis_matrix(uint64_t *r, double sigma, double m[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) m[i][j] = i == j ? 1 : sigma * qt_rng_gauss(r);
}

void sim_sensor_init(sim_sensor_t *s, const sim_noise_profile_t *p, const sim_mag_env_t *env, double rate,
                     uint64_t seed)
{
    memset(s, 0, sizeof *s);
    s->p = p;
    s->env = *env;
    s->rate = rate;
    s->rng = seed ^ 0xA5A5A5A55A5A5A5Aull;
    for (int i = 0; i < 3; i++) {
        s->g_scale[i] = 1 + p->g_scale * qt_rng_gauss(&s->rng);
        s->a_scale[i] = 1 + p->a_scale * qt_rng_gauss(&s->rng);
        s->g_bias0[i] = p->g_turn_on * qt_rng_gauss(&s->rng);
        s->a_bias0[i] = p->a_turn_on * qt_rng_gauss(&s->rng);
        s->g_gm[i] = p->g_bias_inst * qt_rng_gauss(&s->rng);
        s->a_gm[i] = p->a_bias_inst * qt_rng_gauss(&s->rng);
    }
    mis_matrix(&s->rng, p->g_misalign, s->g_mis);
    mis_matrix(&s->rng, p->a_misalign, s->a_mis);
}

static double quant_sat(double v, double lsb, double fs, uint32_t *sat)
{
    if (v > fs) v = fs, (*sat)++;
    if (v < -fs) v = -fs, (*sat)++;
    return lsb > 0 ? nearbyint(v / lsb) * lsb : v;
}

static void apply(const double M[3][3], const double sc[3], const double in[3], double out[3])
{
    for (int i = 0; i < 3; i++) out[i] = M[i][0] * sc[0] * in[0] + M[i][1] * sc[1] * in[1] + M[i][2] * sc[2] * in[2];
}

void sim_sensor_gyro_undo(const sim_sensor_t *s, double G[3][3])
{
    double m[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) m[i][j] = s->g_mis[i][j] * s->g_scale[j];
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                 m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    for (int i = 0; i < 3; i++) /* the inverse by cofactors */
        for (int j = 0; j < 3; j++) {
            int a = (j + 1) % 3, b = (j + 2) % 3, c = (i + 1) % 3, d = (i + 2) % 3;
            G[i][j] = (m[a][c] * m[b][d] - m[a][d] * m[b][c]) / det;
        }
}

void sim_sensor_sample(sim_sensor_t *s, double t, qt_vec3d_t w, qt_vec3d_t inc, qt_quatd_t q, qt_vec3d_t acc,
                       sim_reading_t *o)
{
    const sim_noise_profile_t *p = s->p;
    double h = 1 / s->rate, sq = sqrt(s->rate);
    /* bias processes advance one sample */
    double gm = exp(-h / p->g_bias_tau);
    for (int i = 0; i < 3; i++) {
        s->g_gm[i] = gm * s->g_gm[i] + p->g_bias_inst * sqrt(1 - gm * gm) * qt_rng_gauss(&s->rng);
        s->a_gm[i] = gm * s->a_gm[i] + p->a_bias_inst * sqrt(1 - gm * gm) * qt_rng_gauss(&s->rng);
        s->g_rw[i] += p->g_rrw * sqrt(h) * qt_rng_gauss(&s->rng);
    }
    double wv[3] = {w.x, w.y, w.z}, iv[3] = {inc.x, inc.y, inc.z}, gw[3], gi[3];
    apply(s->g_mis, s->g_scale, wv, gw);
    apply(s->g_mis, s->g_scale, iv, gi);
    for (int i = 0; i < 3; i++) {
        double bias = s->g_bias0[i] + s->g_gm[i] + s->g_rw[i], n = p->g_noise * sq * qt_rng_gauss(&s->rng);
        o->g[i] = quant_sat(gw[i] + bias + n, p->g_lsb, p->g_fs, &s->g_sat);
        /* a delta-angle output integrates the same errors over the interval */
        o->inc[i] = gi[i] + (bias + n) * h;
    }
    qt_quatd_t qc = qt_quatd_conj(q);
    qt_vec3d_t f = qt_quatd_rotate(qc, qt_vec3d_add(acc, qt_vec3d_make(0, 0, SIM_GRAVITY)));
    double fv[3] = {f.x, f.y, f.z}, fa[3];
    apply(s->a_mis, s->a_scale, fv, fa);
    for (int i = 0; i < 3; i++)
        o->a[i] = quant_sat(fa[i] + s->a_bias0[i] + s->a_gm[i] + p->a_noise * sq * qt_rng_gauss(&s->rng), p->a_lsb,
                            p->a_fs, &s->a_sat);
    qt_vec3d_t b = qt_quatd_rotate(qc, sim_mag_world(&s->env, t));
    double bv[3] = {b.x, b.y, b.z};
    for (int i = 0; i < 3; i++) {
        double m = s->env.soft[i][0] * bv[0] + s->env.soft[i][1] * bv[1] + s->env.soft[i][2] * bv[2] + s->env.hard[i];
        if (t >= s->env.magnet_t0) m += s->env.magnet[i];
        m += p->m_noise * qt_rng_gauss(&s->rng);
        o->m[i] = p->m_lsb > 0 ? nearbyint(m / p->m_lsb) * p->m_lsb : m;
    }
}
