/* Drift correction (fusion.h). */
#include "qtrack/fusion.h"
#include "qtrack/quat.h"
#include "qtrack/err.h"

#include <math.h>
#include <string.h>

/* private inlinable copies of the float algebra (one source: quat_impl.inc) */
#define R float
#define Q qt_quat_t
#define V qt_vec3_t
#define M qt_mat3_t
#define F(n) fq_##n
#define FV(n) fv_##n
#define SQRT sqrtf
#define SIN sinf
#define COS cosf
#define ATAN2 atan2f
#define FABS fabsf
#define HYPOT hypotf
#define EPS 1.1920929e-07f
#define PI QT_PI_F
#define QT_DEF static inline __attribute__((unused))
#define QT_LOCAL static inline __attribute__((unused))
#include "quat_impl.inc"

void qt_fusion_defaults(qt_fusion_settings_t *s)
{
    memset(s, 0, sizeof *s);
    s->tau_acc = 3.0f;
    s->tau_mag = 9.0f;
    s->tau_bias = 60.0f;
    s->bias_sigma0 = 0.2f;
    s->bias_drift = 0.001f;
    s->bias_sigma_rest = 0.005f;
    s->bias_sigma_motion = 0.1f;
    s->bias_max = 0.6f;
    s->rest_gyro = 0.035f;
    s->rest_acc = 0.5f;
    s->rest_time = 1.5f;
    s->rest_tau = 0.5f;
    s->mag_norm_tol = 0.1f;
    s->mag_dip_tol = 0.175f;
    s->mag_new_time = 20.0f;
    s->mag_ref_tau = 30.0f;
    s->corr_rate = 25.0f;
    s->acc_min = 0.02f, s->acc_max = 8.0f;
    s->gyro_max = 70.0f;
    s->mag_calib[3] = s->mag_calib[7] = s->mag_calib[11] = 1.0f; /* soft iron identity */
    s->acc_scale[0] = s->acc_scale[1] = s->acc_scale[2] = 1.0f;
}

void qt_fusion_init(qt_fusion_t *f, qt_fusion_mode_t mode, const qt_fusion_settings_t *s)
{
    memset(f, 0, sizeof *f);
    if (s) f->set = *s;
    else qt_fusion_defaults(&f->set);
    f->mode = mode;
    f->q_gyr = f->q_acc = f->q_mag = fq_identity();
    f->acc_lo = f->set.acc_min * (float)QT_FUSION_G, f->acc_hi = f->set.acc_max * (float)QT_FUSION_G;
    f->bias = fv_make(f->set.gyro_bias[0], f->set.gyro_bias[1], f->set.gyro_bias[2]);
    /* a calibrated bias starts as well known as a rest measures it */
    int cal = f->set.gyro_bias[0] != 0 || f->set.gyro_bias[1] != 0 || f->set.gyro_bias[2] != 0;
    float s0 = cal ? f->set.bias_sigma_rest : f->set.bias_sigma0;
    f->bias_P[0] = f->bias_P[1] = f->bias_P[2] = s0 * s0;
}

/* ---- the bias's Kalman filter: state b (3), covariance P (symmetric, 6 stored) ---- */
static void P_full(const float *p, float P[3][3])
{
    P[0][0] = p[0], P[1][1] = p[1], P[2][2] = p[2];
    P[0][1] = P[1][0] = p[3], P[0][2] = P[2][0] = p[4], P[1][2] = P[2][1] = p[5];
}
static void P_store(float *p, float P[3][3])
{
    p[0] = P[0][0], p[1] = P[1][1], p[2] = P[2][2];
    p[3] = 0.5f * (P[0][1] + P[1][0]), p[4] = 0.5f * (P[0][2] + P[2][0]), p[5] = 0.5f * (P[1][2] + P[2][1]);
}

/* the bias wanders: P grows by drift^2 dt on the diagonal, up to the prior */
static void bias_predict(qt_fusion_t *f, float dt)
{
    float q = f->set.bias_drift * f->set.bias_drift * dt, cap = f->set.bias_sigma0 * f->set.bias_sigma0;
    for (int i = 0; i < 3; i++) f->bias_P[i] = f->bias_P[i] + q > cap ? cap : f->bias_P[i] + q;
}

/* One scalar measurement y = h . b + noise of variance r (several with independent noise
 * are taken one after the other: the same as their joint update, and no matrix inverse). */
static void bias_update(qt_fusion_t *f, const float h[3], float y, float r)
{
    float P[3][3], Ph[3], b[3] = {f->bias.x, f->bias.y, f->bias.z};
    P_full(f->bias_P, P);
    for (int i = 0; i < 3; i++) Ph[i] = P[i][0] * h[0] + P[i][1] * h[1] + P[i][2] * h[2];
    float S = h[0] * Ph[0] + h[1] * Ph[1] + h[2] * Ph[2] + r, inn = y - (h[0] * b[0] + h[1] * b[1] + h[2] * b[2]);
    if (!(S > 0) || inn - inn != 0) return;
    for (int i = 0; i < 3; i++) {
        float k = Ph[i] / S;
        b[i] += k * inn;
        for (int j = 0; j < 3; j++) P[i][j] -= k * Ph[j];
        if (!(P[i][i] > 1e-12f)) P[i][i] = 1e-12f; /* rounding must not make it indefinite */
    }
    P_store(f->bias_P, P);
    float bm = f->set.bias_max, b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    float sc = b2 > bm * bm ? bm / sqrtf(b2) : 1.0f;
    f->bias = fv_make(b[0] * sc, b[1] * sc, b[2] * sc);
}

static qt_vec3_t calib_acc(const qt_fusion_settings_t *s, qt_vec3_t a)
{
    return fv_make((a.x - s->acc_offset[0]) * s->acc_scale[0], (a.y - s->acc_offset[1]) * s->acc_scale[1],
                   (a.z - s->acc_offset[2]) * s->acc_scale[2]);
}

/* Butterworth second-order low-pass with cut-off sqrt(2)/(2 pi tau), bilinear transform */
static void lp_design(qt_fusion_t *f, float dt)
{
    const double pi = 3.14159265358979;
    double fc = 1.4142135623731 / (2 * pi * f->set.tau_acc);
    double K = tan(pi * fc * dt), K2 = K * K, n = 1 / (K2 + 1.4142135623731 * K + 1);
    f->lp_b[0] = K2 * n, f->lp_b[1] = 2 * K2 * n, f->lp_b[2] = K2 * n;
    f->lp_a[0] = 2 * (K2 - 1) * n, f->lp_a[1] = (K2 - 1.4142135623731 * K + 1) * n;
    f->lp_dt = dt;
}

static float lp_step(qt_fusion_t *f, int c, double x)
{
    double y = f->lp_b[0] * x + f->lp_b[1] * f->lp_x[c][0] + f->lp_b[2] * f->lp_x[c][1] - f->lp_a[0] * f->lp_y[c][0] -
              f->lp_a[1] * f->lp_y[c][1];
    f->lp_x[c][1] = f->lp_x[c][0], f->lp_x[c][0] = x;
    f->lp_y[c][1] = f->lp_y[c][0], f->lp_y[c][0] = y;
    return (float)y;
}

/* atan2(y, x) to ~0.005 rad, enough for a correction that drives the angle to zero */
static float atan2_fast(float y, float x)
{
    float ax = fabsf(x), ay = fabsf(y), mx = ax > ay ? ax : ay, mn = ax > ay ? ay : ax;
    if (mx == 0) return 0;
    float a = mn / mx, s = a * a;
    float r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
    if (ay > ax) r = 1.57079637f - r;
    if (x < 0) r = 3.14159274f - r;
    return y < 0 ? -r : r;
}

static int finite3(qt_vec3_t v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

static qt_vec3_t calib_mag(const qt_fusion_settings_t *s, qt_vec3_t m)
{
    const float *c = s->mag_calib;
    float x = m.x - c[0], y = m.y - c[1], z = m.z - c[2];
    return fv_make(c[3] * x + c[4] * y + c[5] * z, c[6] * x + c[7] * y + c[8] * z, c[9] * x + c[10] * y + c[11] * z);
}

/* A sample that can stand for gravity: acc_min2 <= |a|^2 <= acc_max2 (NaN passes, and makes
 * its window a bad one) */
/* A sample that can stand for gravity: its largest axis within [acc_min, acc_max] g (NaN
 * passes, and makes its window a bad one). The largest axis rather than the norm: compares
 * only, the cheapest test on every core. */
static int usable(const qt_fusion_t *f, qt_vec3_t a)
{
    float x = fabsf(a.x), y = fabsf(a.y), z = fabsf(a.z), lo = f->acc_lo, hi = f->acc_hi;
    return !(x < lo && y < lo && z < lo) && !(x > hi || y > hi || z > hi);
}

static void start(qt_fusion_t *f, qt_vec3_t acc, float dt)
{
    if (dt > 0) lp_design(f, dt); /* else at the first update */
    /* the low-pass starts in its steady state at the first sample: instant alignment */
    float a[3] = {acc.x, acc.y, acc.z};
    for (int c = 0; c < 3; c++) f->lp_x[c][0] = f->lp_x[c][1] = f->lp_y[c][0] = f->lp_y[c][1] = a[c];
    f->acc_lp = acc;
    f->rest_a = acc;
    f->started = 1;
}

void qt_fusion_align(qt_fusion_t *f, qt_vec3_t acc, const qt_vec3_t *mag)
{
    acc = calib_acc(&f->set, acc);
    if (!finite3(acc) || f->mode == QT_FUSION_GYRO || !usable(f, acc)) return; /* later, then */
    start(f, acc, 0);
    qt_vec3_t ae = fv_normalize(acc);
    float qw = sqrtf((ae.z + 1) * 0.5f);
    f->q_gyr = fq_identity();
    if (qw > 1e-3f) f->q_acc = fq_normalize(fq_make(qw, ae.y * 0.5f / qw, -ae.x * 0.5f / qw, 0));
    else f->q_acc = fq_make(0, 1, 0, 0); /* upside down */
    if (f->mode == QT_FUSION_9D && mag && finite3(*mag)) {
        qt_vec3_t me = fq_rotate(f->q_acc, calib_mag(&f->set, *mag));
        float h = atan2f(me.x, me.y);
        f->q_mag = fq_make(cosf(h / 2), 0, 0, sinf(h / 2));
        f->mag_norm = fv_norm(me), f->mag_dip = atan2f(-me.z, sqrtf(me.x * me.x + me.y * me.y)), f->mag_ref = 1;
    }
}

/* Magnetometer heading correction at a correction step (9D). Returns the heading
 * correction applied (rad, about up). */
static float mag_step(qt_fusion_t *f, qt_vec3_t mag, float dt)
{
    const qt_fusion_settings_t *s = &f->set;
    qt_vec3_t me = fq_rotate(fq_mul(f->q_acc, f->q_gyr), calib_mag(s, mag));
    float h2 = me.x * me.x + me.y * me.y, norm = sqrtf(h2 + me.z * me.z);
    if (!(norm > 0)) return 0;
    float dip = atan2_fast(-me.z, sqrtf(h2));
    if (!f->mag_ref) f->mag_norm = norm, f->mag_dip = dip, f->mag_ref = 1;
    int dist = fabsf(norm - f->mag_norm) > s->mag_norm_tol * f->mag_norm || fabsf(dip - f->mag_dip) > s->mag_dip_tol;
    if (dist) {
        f->mag_disturbed++;
        /* a new, steady field (moved to another room) becomes the reference */
        int steady = fabsf(norm - f->mag_new_norm) < s->mag_norm_tol * 0.5f * f->mag_new_norm &&
                     fabsf(dip - f->mag_new_dip) < s->mag_dip_tol * 0.5f;
        f->mag_dist_t = steady ? f->mag_dist_t + dt : 0;
        if (!steady) f->mag_new_norm = norm, f->mag_new_dip = dip;
        if (f->mag_dist_t <= s->mag_new_time) return 0;
        f->mag_norm = norm, f->mag_dip = dip, f->mag_dist_t = 0;
    } else {
        f->mag_dist_t = 0;
        float kn = dt / (s->mag_ref_tau + dt);
        f->mag_norm += (norm - f->mag_norm) * kn, f->mag_dip += (dip - f->mag_dip) * kn;
    }
    qt_vec3_t mh = fq_rotate(f->q_mag, me);
    float head = atan2_fast(mh.x, mh.y); /* from north toward east */
    /* the first tau_mag seconds average (fast start), then the time constant */
    float k = dt / s->tau_mag, k0 = 1.0f / (float)(f->nc < 1 ? 1 : f->nc);
    if ((float)f->nc * dt < s->tau_mag && k0 > k) k = k0;
    float e = k * head;
    f->q_mag = fq_normalize(fq_mul(fq_make(1, 0, 0, 0.5f * e), f->q_mag));
    return e;
}

/* Rest: the window's mean gyro and accelerometer stay close to their low-passes for
 * rest_time; the low-passed gyro is then the bias. */
static void rest_step(qt_fusion_t *f, qt_vec3_t g, qt_vec3_t a, float dt)
{
    const qt_fusion_settings_t *s = &f->set;
    float kr = dt / (s->rest_tau + dt);
    if (f->nc == 1) f->rest_g = g;
    f->rest_g = fv_add(f->rest_g, fv_scale(fv_sub(g, f->rest_g), kr));
    f->rest_a = fv_add(f->rest_a, fv_scale(fv_sub(a, f->rest_a), kr));
    qt_vec3_t dg = fv_sub(g, f->rest_g), da = fv_sub(a, f->rest_a);
    int still = fv_dot(dg, dg) < s->rest_gyro * s->rest_gyro && fv_dot(da, da) < s->rest_acc * s->rest_acc &&
                fv_dot(f->rest_g, f->rest_g) < s->bias_max * s->bias_max;
    f->rest_t = still ? f->rest_t + dt : 0;
    if (f->rest_t >= s->rest_time) {
        /* at rest the low-passed gyro is the bias; its samples overlap the low-pass's memory,
         * so one in rest_tau / dt is independent: the noise is scaled up by that */
        static const float I3[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        float y[3] = {f->rest_g.x, f->rest_g.y, f->rest_g.z}, r = s->bias_sigma_rest * s->bias_sigma_rest / kr;
        for (int i = 0; i < 3; i++) bias_update(f, I3[i], y[i], r);
        f->rest_n++;
    }
}

/* The correction step, every corr_every samples, on the window's means. */
static void correct(qt_fusion_t *f, const qt_vec3_t *mag)
{
    const qt_fusion_settings_t *s = &f->set;
    int used = f->sum_n - (f->mode == QT_FUSION_GYRO ? 0 : f->sum_out), impact = f->sum_out > 0;
    float dt = f->sum_dt, inv = 1.0f / (float)(used > 0 ? used : 1);
    f->nc++;
    f->q_gyr = fq_normalize(f->q_gyr);
    /* the window's mean gyro from the rotation it made: 2 vec(q0* q) / dt + bias */
    qt_quat_t dq = fq_mul(fq_conj(f->q_win), f->q_gyr);
    if (dq.w < 0) dq = fq_neg(dq);
    qt_vec3_t gmean = fv_add(fv_make(2 * dq.x / dt, 2 * dq.y / dt, 2 * dq.z / dt), f->bias);
    f->q_win = f->q_gyr;
    /* rest is judged on the body-frame mean: the inertial frame turns against a resting body
     * at the bias's rate (7 deg/s from an uncalibrated MPU-6050 moves gravity there by 0.6
     * m/s^2 within the rest low-pass's lag) */
    qt_vec3_t ab = fv_scale(f->ab_sum, inv), ai = f->mode == QT_FUSION_GYRO ? ab : fv_scale(f->acc_sum, inv);
    float as = ai.x + ai.y + ai.z + ab.x + (mag ? mag->x + mag->y + mag->z : 0);
    int ok = as - as == 0;
    float was = f->rest_t;
    if (ok && used > 0 && !impact) rest_step(f, gmean, ab, dt);
    else if (ok) f->rest_t = 0; /* a zero, saturated or impact sample is no rest */
    else f->bad_windows++;
    /* a rest just established: the window's mean is gravity and the bias is known, so the
     * low-pass restarts there (what drifted before, at the unknown bias, is dropped at once
     * instead of over tau_acc) */
    int settled = was < s->rest_time && f->rest_t >= s->rest_time;
    f->acc_sum = f->ab_sum = fv_make(0, 0, 0), f->sum_n = 0, f->sum_out = 0, f->sum_dt = 0;
    if (f->mode == QT_FUSION_GYRO || !ok || used == 0) return; /* nothing to steer by: the low-pass holds */
    if (!f->started) start(f, ai, dt); /* the first usable window aligns at once */
    if (fabsf(dt - f->lp_dt) > 0.1f * f->lp_dt) lp_design(f, dt);
    if (settled) {
        double a[3] = {ai.x, ai.y, ai.z};
        for (int c = 0; c < 3; c++) f->lp_x[c][0] = f->lp_x[c][1] = f->lp_y[c][0] = f->lp_y[c][1] = a[c];
    }
    f->acc_lp = fv_make(lp_step(f, 0, ai.x), lp_step(f, 1, ai.y), lp_step(f, 2, ai.z));
    /* inclination: align the filtered vector with up */
    qt_vec3_t ae = fv_normalize(fq_rotate(f->q_acc, f->acc_lp));
    float qw = sqrtf((ae.z + 1) * 0.5f);
    qt_vec3_t corr = fv_make(0, 0, 0); /* correction rotation vector, frame E' */
    if (qw > 1e-3f) {
        float h = 0.5f / qw;
        qt_quat_t qc = fq_make(qw, ae.y * h, -ae.x * h, 0);
        f->q_acc = fq_normalize(fq_mul(qc, f->q_acc));
        corr = fv_make(2 * qc.x, 2 * qc.y, 0);
    }
    /* the heading correction is not fed to the bias: a magnetic disturbance that slips
     * through would turn into a gyro bias */
    if (f->mode == QT_FUSION_9D && mag) (void)mag_step(f, *mag, dt);
    /* motion bias (after VQF): a bias error e turns q_gyr by e dt in the body frame, which the
     * inclination corrections undo through the accelerometer's low-pass: corr / dt =
     * LP(R (b_hat - b)) in E' (rows x, y; R = body -> E'). So LP(R b_hat) - corr / dt measures
     * LP(R) b, with the low-pass the accelerometer's (the measurement's lag modelled, not
     * ignored). Not at rest (the rest measures it better), and not while aligning. */
    bias_predict(f, dt);
    if (f->rest_t < s->rest_time && (float)f->nc * dt > 2 * s->tau_acc) {
        qt_quat_t qr = fq_mul(f->q_acc, f->q_gyr);
        qt_vec3_t ex = fq_rotate(fq_conj(qr), fv_make(1, 0, 0)), ey = fq_rotate(fq_conj(qr), fv_make(0, 1, 0));
        qt_vec3_t b = f->bias;
        float in[8] = {ex.x, ex.y, ex.z, ey.x, ey.y, ey.z, fv_dot(ex, b), fv_dot(ey, b)}, out[8];
        for (int k = 0; k < 8; k++) {
            if (!f->lpR_on) f->lpR_x[k][0] = f->lpR_x[k][1] = f->lpR_y[k][0] = f->lpR_y[k][1] = in[k];
            out[k] = (float)(f->lp_b[0] * in[k] + f->lp_b[1] * f->lpR_x[k][0] + f->lp_b[2] * f->lpR_x[k][1] -
                             f->lp_a[0] * f->lpR_y[k][0] - f->lp_a[1] * f->lpR_y[k][1]);
            f->lpR_x[k][1] = f->lpR_x[k][0], f->lpR_x[k][0] = in[k];
            f->lpR_y[k][1] = f->lpR_y[k][0], f->lpR_y[k][0] = out[k];
        }
        f->lpR_on = 1;
        float hx[3] = {out[0], out[1], out[2]}, hy[3] = {out[3], out[4], out[5]}, r = s->bias_sigma_motion * s->bias_sigma_motion;
        bias_update(f, hx, out[6] - corr.x / dt, r);
        bias_update(f, hy, out[7] - corr.y / dt, r);
    } else {
        f->lpR_on = 0; /* started afresh after a rest */
    }
}

int qt_fusion_update(qt_fusion_t *f, qt_vec3_t gyr, qt_vec3_t acc, const qt_vec3_t *mag, float dt)
{
    /* the gyro is checked here (NaN and infinities propagate through the sum); the
     * accelerometer and magnetometer at the correction, where a bad window is dropped */
    float gm = f->set.gyro_max; /* NaN fails the comparisons too */
    if (!(fabsf(gyr.x) <= gm && fabsf(gyr.y) <= gm && fabsf(gyr.z) <= gm) || !(dt > 0 && dt < 1)) return QT_EINVAL;
    const qt_fusion_settings_t *s = &f->set;
    acc = calib_acc(s, acc);
    if (!f->corr_every) {
        if (!f->started && f->mode != QT_FUSION_GYRO && finite3(acc) && usable(f, acc)) start(f, acc, 0);
        float r = s->corr_rate > 0 ? s->corr_rate : 25;
        int k = (int)(1.0f / (dt * r));
        f->corr_every = (uint16_t)(k < 1 ? 1 : k > 64 ? 64 : k);
        f->q_win = f->q_gyr;
    }
    f->n++;

    /* the hot path is written out in scalars: per sample it is all the filter does */
    if (f->mode == QT_FUSION_GYRO || usable(f, acc)) f->ab_sum.x += acc.x, f->ab_sum.y += acc.y, f->ab_sum.z += acc.z;

    /* Tait: q_gyr = q_gyr exp((w - b) dt / 2) by its series (|w dt| << 1) */
    float h = dt * 0.5f;
    float wx = (gyr.x - f->bias.x) * h, wy = (gyr.y - f->bias.y) * h, wz = (gyr.z - f->bias.z) * h;
    float t2 = wx * wx + wy * wy + wz * wz, c = 1 - 0.5f * t2, sc = 1 - t2 * (1.0f / 6);
    wx *= sc, wy *= sc, wz *= sc;
    qt_quat_t p = f->q_gyr;
    float qw = p.w * c - p.x * wx - p.y * wy - p.z * wz;
    float qx = p.w * wx + p.x * c + p.y * wz - p.z * wy;
    float qy = p.w * wy - p.x * wz + p.y * c + p.z * wx;
    float qz = p.w * wz + p.x * wy - p.y * wx + p.z * c;
    /* renormalized at each correction: the series keeps |q| within 1e-7 a step */
    f->q_gyr.w = qw, f->q_gyr.x = qx, f->q_gyr.y = qy, f->q_gyr.z = qz;
    if (f->mode != QT_FUSION_GYRO) {
        /* accelerometer into the inertial frame: a + w t + u x t, t = 2 u x a */
        if (usable(f, acc)) {
            float tx = 2 * (qy * acc.z - qz * acc.y), ty = 2 * (qz * acc.x - qx * acc.z), tz = 2 * (qx * acc.y - qy * acc.x);
            f->acc_sum.x += acc.x + qw * tx + qy * tz - qz * ty;
            f->acc_sum.y += acc.y + qw * ty + qz * tx - qx * tz;
            f->acc_sum.z += acc.z + qw * tz + qx * ty - qy * tx;
        } else {
            f->sum_out++, f->acc_out++;
        }
    }
    f->sum_dt += dt;
    if (++f->sum_n >= f->corr_every) correct(f, mag);
    return 0;
}

qt_quat_t qt_fusion_quat(const qt_fusion_t *f)
{
    return fq_normalize(fq_mul(f->q_mag, fq_mul(f->q_acc, f->q_gyr)));
}

static int32_t fix(double v, double one) { return qt_fix_sat32(llround(v * one)); }

void qt_fusion_settings_fixed(const qt_fusion_settings_t *s, qt_fusionx_settings_t *x)
{
    qt_fusionx_defaults(x);
    const double us = 1e6, q16 = 65536.0, q24 = 16777216.0, q30 = 1073741824.0, q32 = 4294967296.0;
    x->tau_acc_us = (uint32_t)llround(s->tau_acc * us), x->tau_mag_us = (uint32_t)llround(s->tau_mag * us);
    x->tau_bias_us = (uint32_t)llround(s->tau_bias * us), x->rest_time_us = (uint32_t)llround(s->rest_time * us);
    x->mag_new_time_us = (uint32_t)llround(s->mag_new_time * us), x->rest_tau_us = (uint32_t)llround(s->rest_tau * us);
    x->bias_max_q24 = fix(s->bias_max, q24), x->rest_gyro_q24 = fix(s->rest_gyro, q24);
    x->rest_acc_q16 = fix(s->rest_acc, q16), x->mag_norm_tol_q16 = fix(s->mag_norm_tol, q16);
    x->mag_dip_tol_q29 = fix(s->mag_dip_tol, 536870912.0);
    x->corr_interval_us = (uint32_t)llround(us / (s->corr_rate > 0 ? s->corr_rate : 25));
    x->acc_min_q16 = fix(s->acc_min * QT_FUSION_G, q16), x->acc_max_q16 = fix(s->acc_max * QT_FUSION_G, q16);
    x->gyro_max_q24 = fix(s->gyro_max, q24);
    for (int k = 0; k < 12; k++) x->mag_calib_q16[k] = fix(s->mag_calib[k], q16);
    x->bias_var0_q32 = fix((double)s->bias_sigma0 * s->bias_sigma0, q32);
    x->bias_drift2_q32 = fix((double)s->bias_drift * s->bias_drift, q32);
    x->bias_var_rest_q32 = fix((double)s->bias_sigma_rest * s->bias_sigma_rest, q32);
    x->bias_var_motion_q32 = fix((double)s->bias_sigma_motion * s->bias_sigma_motion, q32);
    for (int k = 0; k < 3; k++) {
        x->acc_offset_q16[k] = fix(s->acc_offset[k], q16);
        x->acc_scale_q30[k] = fix(s->acc_scale[k], q30);
        x->gyro_bias_q24[k] = fix(s->gyro_bias[k], q24);
    }
}
