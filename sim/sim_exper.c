#include "sim_exper.h"

#include <math.h>
#include "qtrack/err.h"

const char *sim_prec_name(sim_prec_t p)
{
    return p == SIM_PREC_DOUBLE ? "double" : p == SIM_PREC_FLOAT ? "float" : "fixed";
}

static qt_quatd_t motion_q(const sim_exper_motion_t *m, double t)
{
    return m->kind == SIM_EXPER_SPIN ? sim_spin_q(&m->spin, t) : sim_coning_q(&m->coning, t);
}
static qt_vec3d_t motion_rate(const sim_exper_motion_t *m, double t)
{
    return m->kind == SIM_EXPER_SPIN ? sim_spin_rate(&m->spin, t) : sim_coning_rate(&m->coning, t);
}
static qt_vec3d_t motion_inc(const sim_exper_motion_t *m, double t0, double t1)
{
    return m->kind == SIM_EXPER_SPIN ? sim_spin_inc(&m->spin, t0, t1) : sim_coning_inc(&m->coning, t0, t1);
}

static int32_t to_q(double v, int bits)
{
    double s = nearbyint(ldexp(v, bits));
    return s > 2147483647.0 ? INT32_MAX : s < -2147483648.0 ? INT32_MIN : (int32_t)s;
}
static qt_quatd_t from_qfix(qt_qfix_t q)
{
    return qt_quatd_make(ldexp(q.w, -30), ldexp(q.x, -30), ldexp(q.y, -30), ldexp(q.z, -30));
}
static qt_qfix_t to_qfix(qt_quatd_t q)
{
    qt_qfix_t r = {to_q(q.w, 30), to_q(q.x, 30), to_q(q.y, 30), to_q(q.z, 30)};
    return r;
}
static qt_quatd_t from_quatf(qt_quat_t q) { return qt_quatd_make(q.w, q.x, q.y, q.z); }

int sim_exper_run(const sim_exper_motion_t *m, qt_tait_method_t method, sim_prec_t prec, double hz, double dur,
                   int use_inc, sim_exper_result_t *r)
{
    if (prec == SIM_PREC_FIXED && method == QT_TAIT_RK4) return QT_EINVAL;
    unsigned long n = (unsigned long)llround(dur * hz);
    double h = 1.0 / hz;
    uint32_t dt_us = (uint32_t)llround(h * 1e6);
    unsigned group = qt_tait_group_len(method);
    qt_quatd_t q0 = motion_q(m, 0);
    qt_taitd_t sd;
    qt_tait_t sf;
    qt_taitx_t sx;
    qt_taitd_init(&sd, method, q0);
    qt_tait_init(&sf, method, qt_quat_make((float)q0.w, (float)q0.x, (float)q0.y, (float)q0.z));
    (void)qt_taitx_init(&sx, method, to_qfix(q0));
    /* least-squares slope of e_z(t) at group boundaries */
    double sw = 0, st = 0, se = 0, stt = 0, ste = 0;
    r->max_norm_dev = 0;
    qt_quatd_t q = q0;
    for (unsigned long k = 1; k <= n; k++) {
        double t0 = (double)(k - 1) * h, t1 = (double)k * h;
        qt_vec3d_t v = use_inc ? motion_inc(m, t0, t1) : motion_rate(m, t1);
        switch (prec) {
        case SIM_PREC_DOUBLE:
            if (use_inc) qt_taitd_update_inc(&sd, v);
            else qt_taitd_update_rate(&sd, v, h);
            q = sd.q;
            break;
        case SIM_PREC_FLOAT: {
            qt_vec3_t vf = qt_vec3_make((float)v.x, (float)v.y, (float)v.z);
            if (use_inc) qt_tait_update_inc(&sf, vf);
            else qt_tait_update_rate(&sf, vf, (float)h);
            q = from_quatf(sf.q);
            break;
        }
        case SIM_PREC_FIXED:
            if (use_inc) {
                qt_vfix_t d = {to_q(v.x, 30), to_q(v.y, 30), to_q(v.z, 30)};
                qt_taitx_update_inc(&sx, d);
            } else {
                qt_vfix_t w = {to_q(v.x, 24), to_q(v.y, 24), to_q(v.z, 24)};
                qt_taitx_update_rate(&sx, w, dt_us);
            }
            q = from_qfix(sx.q);
            break;
        }
        double dev = fabs(qt_quatd_norm(q) - 1);
        if (dev > r->max_norm_dev) r->max_norm_dev = dev;
        if (k % group == 0) {
            qt_quatd_t e = qt_quatd_mul(q, qt_quatd_conj(motion_q(m, t1)));
            double ez = qt_quatd_to_rotvec(e).z;
            sw += 1, st += t1, se += ez, stt += t1 * t1, ste += t1 * ez;
        }
    }
    r->steps = n;
    r->final_err = qt_quatd_dist(q, motion_q(m, (double)n * h));
    double den = sw * stt - st * st;
    r->drift = den > 0 ? (sw * ste - st * se) / den : 0;
    return 0;
}

double sim_exper_coning_theory(qt_tait_method_t method, double a, double w, double h)
{
    double wt;
    switch (method) {
    case QT_TAIT_EXP: wt = w * h; return a * a * w * wt * wt / 12;
    case QT_TAIT_CONING2: wt = w * 2 * h; return a * a * w * pow(wt, 4) / 960;
    case QT_TAIT_CONING3: wt = w * 3 * h; return a * a * w * pow(wt, 6) / 204120;
    default: return 0;
    }
}

void sim_exper_fixed_vs_double(uint64_t seed, double hz, double dur, sim_exper_cmp_t *r)
{
    sim_smooth_t m;
    sim_smooth_init(&m, seed, 1.0, 0.05, 2.0);
    unsigned long n = (unsigned long)llround(dur * hz);
    double h = 1.0 / hz;
    uint32_t dt_us = (uint32_t)llround(h * 1e6);
    qt_taitd_t sd;
    qt_tait_t sf;
    qt_taitx_t sx;
    qt_taitd_init(&sd, QT_TAIT_EXP, qt_quatd_identity());
    qt_tait_init(&sf, QT_TAIT_EXP, qt_quat_identity());
    (void)qt_taitx_init(&sx, QT_TAIT_EXP, qt_qfix_identity());
    r->fix_max_norm_dev = r->float_max_norm_dev = 0;
    for (unsigned long k = 1; k <= n; k++) {
        qt_vec3d_t w = sim_smooth_rate(&m, (double)k * h);
        qt_vfix_t wq = {to_q(w.x, 24), to_q(w.y, 24), to_q(w.z, 24)};
        /* the double and float paths see exactly the quantized values */
        qt_vec3d_t wd = qt_vec3d_make(ldexp(wq.x, -24), ldexp(wq.y, -24), ldexp(wq.z, -24));
        qt_taitd_update_rate(&sd, wd, h);
        qt_tait_update_rate(&sf, qt_vec3_make((float)wd.x, (float)wd.y, (float)wd.z), (float)h);
        qt_taitx_update_rate(&sx, wq, dt_us);
        double dx = fabs(qt_quatd_norm(from_qfix(sx.q)) - 1), df = fabs(qt_quatd_norm(from_quatf(sf.q)) - 1);
        if (dx > r->fix_max_norm_dev) r->fix_max_norm_dev = dx;
        if (df > r->float_max_norm_dev) r->float_max_norm_dev = df;
    }
    r->steps = n;
    r->fix_vs_double = qt_quatd_dist(from_qfix(sx.q), sd.q);
    r->float_vs_double = qt_quatd_dist(from_quatf(sf.q), sd.q);
}
