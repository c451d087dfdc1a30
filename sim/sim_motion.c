/* Closed-form motions (see sim_motion.h). */
#include "sim_motion.h"
#include "qtrack/rng.h"
#include "qtrack/quat.h"

#include <math.h>


qt_quatd_t sim_spin_q(const sim_spin_t *m, double t) { return qt_quatd_from_axis_angle(m->axis, m->rate * t); }
qt_vec3d_t sim_spin_rate(const sim_spin_t *m, double t)
{
    (void)t;
    return qt_vec3d_scale(m->axis, m->rate);
}
qt_vec3d_t sim_spin_inc(const sim_spin_t *m, double t0, double t1)
{
    return qt_vec3d_scale(m->axis, m->rate * (t1 - t0));
}

qt_quatd_t sim_coning_q(const sim_coning_t *m, double t)
{
    double c = cos(m->half_angle / 2), s = sin(m->half_angle / 2), p = m->omega * t;
    return qt_quatd_make(c, s * cos(p), s * sin(p), 0);
}

qt_vec3d_t sim_coning_rate(const sim_coning_t *m, double t)
{
    double w = m->omega, a = m->half_angle, p = w * t;
    return qt_vec3d_make(-w * sin(a) * sin(p), w * sin(a) * cos(p), -w * (1 - cos(a)));
}

qt_vec3d_t sim_coning_inc(const sim_coning_t *m, double t0, double t1)
{
    double w = m->omega, a = m->half_angle, p0 = w * t0, p1 = w * t1;
    /* integrals of the rate above; differences of cos/sin written as products so that
     * short intervals keep their digits */
    double hm = (p1 - p0) / 2, hs = (p1 + p0) / 2;
    double dcos = -2 * sin(hs) * sin(hm), dsin = 2 * cos(hs) * sin(hm);
    return qt_vec3d_make(sin(a) * dcos, sin(a) * dsin, -w * (1 - cos(a)) * (t1 - t0));
}

void sim_smooth_init(sim_smooth_t *m, uint64_t seed, double rms, double f_lo, double f_hi)
{
    uint64_t st = seed;
    for (int a = 0; a < 3; a++) {
        double p = 0;
        for (int k = 0; k < SIM_SMOOTH_TERMS; k++) {
            m->amp[a][k] = 0.2 + qt_rng_uniform(&st);
            m->freq[a][k] = 2 * QT_PI * (f_lo + (f_hi - f_lo) * qt_rng_uniform(&st));
            m->phase[a][k] = 2 * QT_PI * qt_rng_uniform(&st);
            p += m->amp[a][k] * m->amp[a][k] / 2;
        }
        for (int k = 0; k < SIM_SMOOTH_TERMS; k++) m->amp[a][k] *= rms / sqrt(p);
    }
}

static double smooth_axis(const sim_smooth_t *m, int a, double t)
{
    double v = 0;
    for (int k = 0; k < SIM_SMOOTH_TERMS; k++) v += m->amp[a][k] * sin(m->freq[a][k] * t + m->phase[a][k]);
    return v;
}

static double smooth_axis_int(const sim_smooth_t *m, int a, double t0, double t1)
{
    double v = 0;
    for (int k = 0; k < SIM_SMOOTH_TERMS; k++) {
        double f = m->freq[a][k], hm = f * (t1 - t0) / 2, hs = f * (t1 + t0) / 2 + m->phase[a][k];
        /* -(cos(f t1 + p) - cos(f t0 + p)) / f = 2 sin(hs) sin(hm) / f */
        v += m->amp[a][k] * 2 * sin(hs) * sin(hm) / f;
    }
    return v;
}

qt_vec3d_t sim_smooth_rate(const sim_smooth_t *m, double t)
{
    return qt_vec3d_make(smooth_axis(m, 0, t), smooth_axis(m, 1, t), smooth_axis(m, 2, t));
}

qt_vec3d_t sim_smooth_inc(const sim_smooth_t *m, double t0, double t1)
{
    return qt_vec3d_make(smooth_axis_int(m, 0, t0, t1), smooth_axis_int(m, 1, t0, t1),
                         smooth_axis_int(m, 2, t0, t1));
}
