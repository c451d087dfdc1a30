/* Drift correction in fixed point: the algorithm of fusion.c step for step, integer only
 * (no libm, no FPU). Formats in fusion.h; 64-bit intermediates, round to nearest. */
#include <string.h>

#include "qtrack/fusion.h"
#include "qtrack/tait.h"
#include "qtrack/err.h"

#define ONE30 ((int64_t)1 << 30)
#define PI29 1686629713 /* pi in Q3.29 */

static int64_t mul30(int64_t a, int64_t b) { return qt_fix_rshr(qt_fix_mul64x(a, b), 30); }
static int64_t divr(int64_t n, int64_t d) /* rounded n / d, d > 0 */
{
    return n >= 0 ? (n + d / 2) / d : -((-n + d / 2) / d);
}
static int32_t isqrt64(uint64_t v) { return (int32_t)qt_fix_isqrt64(v); }

void qt_fusionx_defaults(qt_fusionx_settings_t *s)
{
    memset(s, 0, sizeof *s);
    s->tau_acc_us = 3000000, s->tau_mag_us = 9000000, s->tau_bias_us = 60000000;
    s->bias_max_q24 = 10066330;  /* 0.6 rad/s */
    s->rest_gyro_q24 = 587203;   /* 0.035 rad/s */
    s->rest_acc_q16 = 32768;     /* 0.5 m/s^2 */
    s->rest_time_us = 1500000;
    s->rest_tau_us = 500000;
    s->mag_norm_tol_q16 = 6554;  /* 0.1 */
    s->mag_dip_tol_q29 = 93952410; /* 0.175 rad */
    s->mag_new_time_us = 20000000;
    s->corr_interval_us = 40000; /* 25 Hz */
    s->acc_min_q16 = 12858, s->acc_max_q16 = 5143265; /* 0.02 g, 8 g (QT_FUSION_G), Q16.16 */
    s->gyro_max_q24 = 70 << 24;
    s->mag_calib_q16[3] = s->mag_calib_q16[7] = s->mag_calib_q16[11] = 65536;
    s->acc_scale_q30[0] = s->acc_scale_q30[1] = s->acc_scale_q30[2] = 1 << 30;
    s->bias_var0_q32 = 171798692, s->bias_drift2_q32 = 4295;
    s->bias_var_rest_q32 = 107374, s->bias_var_motion_q32 = 42949673;
}

void qt_fusionx_init(qt_fusionx_t *f, qt_fusion_mode_t mode, const qt_fusionx_settings_t *s)
{
    memset(f, 0, sizeof *f);
    if (s) f->set = *s;
    else qt_fusionx_defaults(&f->set);
    f->mode = mode;
    f->q_gyr = f->q_acc = f->q_mag = f->q_win = qt_qfix_identity();
    for (int i = 0; i < 3; i++) f->bias[i] = f->set.gyro_bias_q24[i];
    int cal = f->bias[0] || f->bias[1] || f->bias[2];
    f->bias_P[0] = f->bias_P[1] = f->bias_P[2] = cal ? f->set.bias_var_rest_q32 : f->set.bias_var0_q32;
}

/* the accelerometer calibration, scale (raw - offset), Q16.16 */
static void calib_acc(const qt_fusionx_settings_t *s, const int32_t in[3], int32_t out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = qt_fix_sat32(qt_fix_rshr(((int64_t)in[i] - s->acc_offset_q16[i]) * s->acc_scale_q30[i], 30));
}

/* atan2 to ~0.005 rad with the float path's polynomial; Q29 rad in [-pi, pi] */
static int64_t atan2_x(int64_t y, int64_t x)
{
    int64_t ax = x < 0 ? -x : x, ay = y < 0 ? -y : y, mx = ax > ay ? ax : ay, mn = ax > ay ? ay : ax;
    if (mx == 0) return 0;
    int64_t a = divr(mn << 30, mx), s = mul30(a, a); /* Q30 */
    int64_t r = mul30(mul30(mul30(mul30(-49925210, s) + 171062341, s) - 351782264, s), a) + a; /* Q30 */
    r = qt_fix_rshr(r, 1); /* Q29 */
    if (ay > ax) r = PI29 / 2 - r;
    if (x < 0) r = PI29 - r;
    return y < 0 ? -r : r;
}

static void lp_design(qt_fusionx_t *f, uint32_t dt_us)
{
    /* K = tan(x), x = pi fc T = T / (sqrt 2 tau); tan x = x + x^3/3 (x < 0.1 here: 1e-6) */
    int64_t x = mul30(divr((int64_t)dt_us << 30, f->set.tau_acc_us), 759250125 /* 1/sqrt 2 */);
    int64_t K = x + mul30(mul30(x, x), x) / 3, K2 = mul30(K, K), s2K = mul30(1518500250 /* sqrt 2 */, K);
    int64_t n = divr(ONE30 << 30, K2 + s2K + ONE30); /* 1 / (K^2 + sqrt2 K + 1), Q30 */
    f->lp_b[0] = (int32_t)mul30(K2, n), f->lp_b[1] = 2 * f->lp_b[0], f->lp_b[2] = f->lp_b[0];
    f->lp_a[0] = (int32_t)mul30(2 * (K2 - ONE30), n), f->lp_a[1] = (int32_t)mul30(K2 - s2K + ONE30, n);
    f->lp_dt_us = dt_us;
}

/* x, y: Q16.24 in int64 */
static int64_t lp_run(const qt_fusionx_t *f, int64_t xs[2], int64_t ys[2], int64_t x)
{
    int64_t y = qt_fix_rshr(qt_fix_mul64x(f->lp_b[0], x) + qt_fix_mul64x(f->lp_b[1], xs[0]) +
                         qt_fix_mul64x(f->lp_b[2], xs[1]) - qt_fix_mul64x(f->lp_a[0], ys[0]) -
                         qt_fix_mul64x(f->lp_a[1], ys[1]),
                     30);
    xs[1] = xs[0], xs[0] = x;
    ys[1] = ys[0], ys[0] = y;
    return y;
}
static int64_t lp_step(qt_fusionx_t *f, int c, int64_t x) { return lp_run(f, f->lp_x[c], f->lp_y[c], x); }

/* ---- the bias's Kalman filter (the float path's, fusion.c): b Q24, P Q32, h Q30 ---- */
static void bias_predict_x(qt_fusionx_t *f, uint32_t dt_us)
{
    int64_t q = divr((int64_t)f->set.bias_drift2_q32 * dt_us, 1000000), cap = f->set.bias_var0_q32;
    for (int i = 0; i < 3; i++) f->bias_P[i] = f->bias_P[i] + q > cap ? cap : f->bias_P[i] + q;
}

static void bias_update_x(qt_fusionx_t *f, const int64_t h[3], int64_t y, int64_t r)
{
    const int64_t *p = f->bias_P;
    int64_t P[3][3] = {{p[0], p[3], p[4]}, {p[3], p[1], p[5]}, {p[4], p[5], p[2]}}, Ph[3], b[3];
    for (int i = 0; i < 3; i++) Ph[i] = qt_fix_rshr(P[i][0] * h[0] + P[i][1] * h[1] + P[i][2] * h[2], 30);
    int64_t S = qt_fix_rshr(h[0] * Ph[0] + h[1] * Ph[1] + h[2] * Ph[2], 30) + r;
    int64_t inn = y - qt_fix_rshr(h[0] * f->bias[0] + h[1] * f->bias[1] + h[2] * f->bias[2], 30);
    if (S <= 0) return;
    int64_t b2 = 0;
    for (int i = 0; i < 3; i++) {
        int64_t k = divr(Ph[i] * ONE30, S); /* Q30 */
        b[i] = f->bias[i] + qt_fix_rshr(k * inn, 30);
        for (int j = 0; j < 3; j++) P[i][j] -= qt_fix_rshr(k * Ph[j], 30);
        if (P[i][i] < 1) P[i][i] = 1;
        b2 += b[i] * b[i];
    }
    int64_t bm = f->set.bias_max_q24;
    if (b2 > bm * bm) {
        int64_t nb = isqrt64((uint64_t)b2);
        for (int i = 0; i < 3; i++) b[i] = divr(b[i] * bm, nb);
    }
    for (int i = 0; i < 3; i++) f->bias[i] = qt_fix_sat32(b[i]);
    int64_t *o = f->bias_P;
    o[0] = P[0][0], o[1] = P[1][1], o[2] = P[2][2];
    o[3] = (P[0][1] + P[1][0]) / 2, o[4] = (P[0][2] + P[2][0]) / 2, o[5] = (P[1][2] + P[2][1]) / 2;
}

static qt_vfix_t calib_mag(const qt_fusionx_settings_t *s, const int32_t *m)
{
    const int32_t *c = s->mag_calib_q16;
    int64_t x = (int64_t)m[0] - c[0], y = (int64_t)m[1] - c[1], z = (int64_t)m[2] - c[2];
    qt_vfix_t r = {qt_fix_sat32(qt_fix_rshr(c[3] * x + c[4] * y + c[5] * z, 16)), qt_fix_sat32(qt_fix_rshr(c[6] * x + c[7] * y + c[8] * z, 16)),
                   qt_fix_sat32(qt_fix_rshr(c[9] * x + c[10] * y + c[11] * z, 16))};
    return r;
}

/* unit vector (Q30) of v (any Q); 0 if v = 0 */
static int unit3(const int64_t v[3], int64_t u[3])
{
    /* components of 2^30 and more are scaled down first, so that the squares and v * 2^30
     * stay inside int64; smaller ones (every vector the filter normally sees) as they are */
    int64_t w[3];
    unsigned sh = 0;
    for (int i = 0; i < 3; i++) {
        int64_t a = v[i] < 0 ? -v[i] : v[i];
        while ((a >> sh) >= ONE30) sh++;
    }
    for (int i = 0; i < 3; i++) w[i] = sh ? v[i] / ((int64_t)1 << sh) : v[i];
    uint64_t n2 = (uint64_t)(w[0] * w[0]) + (uint64_t)(w[1] * w[1]) + (uint64_t)(w[2] * w[2]);
    int64_t n = isqrt64(n2);
    if (n == 0) return 0;
    for (int i = 0; i < 3; i++) u[i] = divr(w[i] * ONE30, n);
    return 1;
}

/* An accelerometer sample (Q16.16) that can stand for gravity: its largest axis within
 * [acc_min, acc_max], as the float path tests it (compares only: no 64-bit products on the M0) */
static int usable_x(const qt_fusionx_settings_t *s, const int32_t a[3])
{
    int32_t m = 0;
    for (int i = 0; i < 3; i++) {
        int32_t v = a[i] < 0 ? (a[i] == INT32_MIN ? INT32_MAX : -a[i]) : a[i];
        if (v > m) m = v;
    }
    return m >= s->acc_min_q16 && m <= s->acc_max_q16;
}

/* the quaternion that turns unit ae (Q30) to up: (qw, ae_y / 2qw, -ae_x / 2qw, 0) */
static int up_corr(const int64_t ae[3], qt_qfix_t *qc)
{
    int64_t qw = isqrt64((uint64_t)((ae[2] + ONE30) / 2) << 30);
    if (qw <= ONE30 / 1000) return 0;
    int64_t h = divr(ONE30 << 29, qw); /* 0.5 / qw, Q30 */
    qt_qfix_t c = {(int32_t)qw, qt_fix_sat32(mul30(ae[1], h)), qt_fix_sat32(mul30(-ae[0], h)), 0};
    *qc = c;
    return 1;
}

static void start(qt_fusionx_t *f, const int32_t *acc)
{
    for (int c = 0; c < 3; c++) {
        int64_t a = (int64_t)acc[c] * 256; /* Q16 -> Q24 */
        f->lp_x[c][0] = f->lp_x[c][1] = f->lp_y[c][0] = f->lp_y[c][1] = a;
        f->rest_a[c] = acc[c];
    }
    f->started = 1;
}

void qt_fusionx_align(qt_fusionx_t *f, const int32_t raw_acc[3], const int32_t *mag)
{
    int32_t acc[3];
    calib_acc(&f->set, raw_acc, acc);
    if (f->mode == QT_FUSION_GYRO || !usable_x(&f->set, acc)) return; /* later, then */
    int64_t v[3] = {acc[0], acc[1], acc[2]}, ae[3];
    if (!unit3(v, ae)) return;
    start(f, acc);
    qt_qfix_t qc;
    f->q_gyr = qt_qfix_identity();
    if (up_corr(ae, &qc)) (void)qt_qfix_normalize(qc, &f->q_acc);
    else f->q_acc = (qt_qfix_t){0, (int32_t)ONE30, 0, 0};
    if (f->mode == QT_FUSION_9D && mag) {
        qt_vfix_t me = qt_qfix_rotate(f->q_acc, calib_mag(&f->set, mag));
        int64_t h = atan2_x(me.x, me.y); /* Q29 */
        /* cos/sin of h/2 through the quaternion that turns north onto the field: */
        int64_t hz[3] = {me.x, me.y, 0}, u[3];
        if (unit3(hz, u)) {
            /* half-angle quaternion between north (0,1,0) and u about z: (1 + u.y, 0, 0, u.x)
             * normalized; it turns north onto u, i.e. by -h: q_mag is its conjugate */
            qt_qfix_t q = {qt_fix_sat32(ONE30 + u[1]), 0, 0, qt_fix_sat32(u[0])};
            if (u[1] < -ONE30 + 1024) q = (qt_qfix_t){0, 0, 0, (int32_t)ONE30};
            (void)qt_qfix_normalize(q, &f->q_mag);
        }
        (void)h;
        uint64_t h2 = (uint64_t)((int64_t)me.x * me.x) + (uint64_t)((int64_t)me.y * me.y);
        f->mag_norm = isqrt64(h2 + (uint64_t)((int64_t)me.z * me.z));
        f->mag_dip = (int32_t)atan2_x(-me.z, isqrt64(h2));
        f->mag_ref = 1;
    }
}

static void rest_step(qt_fusionx_t *f, const int64_t g[3], const int64_t a[3], uint32_t dt_us)
{
    const qt_fusionx_settings_t *s = &f->set;
    int64_t kr = divr((int64_t)dt_us << 30, (int64_t)s->rest_tau_us + dt_us); /* Q30 */
    if (f->nc == 1)
        for (int i = 0; i < 3; i++) f->rest_g[i] = (int32_t)g[i];
    int64_t dg2 = 0, da2 = 0, rg2 = 0;
    for (int i = 0; i < 3; i++) {
        f->rest_g[i] = (int32_t)(f->rest_g[i] + mul30(g[i] - f->rest_g[i], kr));
        f->rest_a[i] = (int32_t)(f->rest_a[i] + mul30(a[i] - f->rest_a[i], kr));
        int64_t dg = g[i] - f->rest_g[i], da = a[i] - f->rest_a[i];
        dg2 += dg * dg, da2 += da * da, rg2 += (int64_t)f->rest_g[i] * f->rest_g[i];
    }
    int still = dg2 < (int64_t)s->rest_gyro_q24 * s->rest_gyro_q24 && da2 < (int64_t)s->rest_acc_q16 * s->rest_acc_q16 &&
                rg2 < (int64_t)s->bias_max_q24 * s->bias_max_q24;
    f->rest_us = still ? f->rest_us + dt_us : 0;
    if (f->rest_us >= s->rest_time_us) {
        /* the low-passed gyro measures the bias; one in rest_tau / dt of its values is independent */
        int64_t r = divr((int64_t)s->bias_var_rest_q32 * ONE30, kr > 0 ? kr : 1);
        for (int i = 0; i < 3; i++) {
            int64_t h[3] = {0, 0, 0};
            h[i] = ONE30;
            bias_update_x(f, h, f->rest_g[i], r);
        }
        f->rest_n++;
    }
}

static void mag_step(qt_fusionx_t *f, const int32_t *mag, uint32_t dt_us)
{
    const qt_fusionx_settings_t *s = &f->set;
    qt_vfix_t me = qt_qfix_rotate(qt_qfix_mul(f->q_acc, f->q_gyr), calib_mag(s, mag));
    uint64_t h2 = (uint64_t)((int64_t)me.x * me.x) + (uint64_t)((int64_t)me.y * me.y);
    int64_t norm = isqrt64(h2 + (uint64_t)((int64_t)me.z * me.z)); /* Q16 */
    if (norm <= 0) return;
    int64_t dip = atan2_x(-me.z, isqrt64(h2));
    if (!f->mag_ref) f->mag_norm = (int32_t)norm, f->mag_dip = (int32_t)dip, f->mag_ref = 1;
    int64_t tol = qt_fix_rshr((int64_t)s->mag_norm_tol_q16 * f->mag_norm, 16);
    int64_t dn = norm - f->mag_norm, dd = dip - f->mag_dip;
    int dist = (dn < 0 ? -dn : dn) > tol || (dd < 0 ? -dd : dd) > s->mag_dip_tol_q29;
    if (dist) {
        f->mag_disturbed++;
        int64_t en = norm - f->mag_new_norm, ed = dip - f->mag_new_dip;
        int steady = (en < 0 ? -en : en) < qt_fix_rshr((int64_t)s->mag_norm_tol_q16 * f->mag_new_norm, 17) &&
                     (ed < 0 ? -ed : ed) < s->mag_dip_tol_q29 / 2;
        f->mag_dist_us = steady ? f->mag_dist_us + dt_us : 0;
        if (!steady) f->mag_new_norm = (int32_t)norm, f->mag_new_dip = (int32_t)dip;
        if (f->mag_dist_us <= s->mag_new_time_us) return;
        f->mag_norm = (int32_t)norm, f->mag_dip = (int32_t)dip, f->mag_dist_us = 0;
    } else {
        f->mag_dist_us = 0;
        int64_t kn = divr((int64_t)dt_us << 30, 30000000 + dt_us);
        f->mag_norm = (int32_t)(f->mag_norm + mul30(dn, kn)), f->mag_dip = (int32_t)(f->mag_dip + mul30(dd, kn));
    }
    qt_vfix_t mh = qt_qfix_rotate(f->q_mag, me);
    int64_t head = atan2_x(mh.x, mh.y); /* Q29 */
    int64_t k = divr((int64_t)dt_us << 30, s->tau_mag_us), k0 = ONE30 / (f->nc < 1 ? 1 : f->nc);
    if ((int64_t)f->nc * dt_us < s->tau_mag_us && k0 > k) k = k0;
    int64_t e = mul30(k, head); /* Q29 rad */
    qt_qfix_t qe = {(int32_t)ONE30, 0, 0, qt_fix_sat32(e / 1)}; /* (1, 0, 0, e/2) in Q30 = e in Q29 */
    (void)qt_qfix_normalize(qt_qfix_mul(qe, f->q_mag), &f->q_mag);
}

static void correct(qt_fusionx_t *f, const int32_t *mag)
{
    const qt_fusionx_settings_t *s = &f->set;
    uint32_t dt = f->sum_us;
    int64_t n = f->sum_n - (f->mode == QT_FUSION_GYRO ? 0 : f->sum_out);
    int impact = f->sum_out > 0;
    f->nc++;
    (void)qt_qfix_normalize(f->q_gyr, &f->q_gyr);
    /* the window's mean gyro from the rotation it made: 2 vec(q0* q) / dt + bias (Q24) */
    qt_qfix_t dq = qt_qfix_mul(qt_qfix_conj(f->q_win), f->q_gyr);
    if (dq.w < 0) dq = qt_qfix_neg(dq);
    int64_t gmean[3] = {divr((int64_t)dq.x * 31250, dt) + f->bias[0], divr((int64_t)dq.y * 31250, dt) + f->bias[1],
                        divr((int64_t)dq.z * 31250, dt) + f->bias[2]}; /* Q30 * 2e6/dt >> 6 = * 31250 / dt */
    f->q_win = f->q_gyr;
    int64_t ai[3], ab[3]; /* rest on the body-frame mean, as the float path (the inertial frame turns at the bias) */
    for (int i = 0; i < 3; i++) {
        ab[i] = n > 0 ? divr(f->ab_sum[i], n) : 0; /* Q16 */
        ai[i] = f->mode == QT_FUSION_GYRO ? ab[i] : n > 0 ? divr(f->acc_sum[i], n) : 0;
    }
    uint32_t was = f->rest_us;
    if (n > 0 && !impact) rest_step(f, gmean, ab, dt);
    else f->rest_us = 0; /* a zero, saturated or impact sample is no rest */
    int settled = was < s->rest_time_us && f->rest_us >= s->rest_time_us; /* the low-pass restarts (fusion.c) */
    for (int i = 0; i < 3; i++) f->acc_sum[i] = f->ab_sum[i] = 0;
    f->sum_n = 0, f->sum_out = 0, f->sum_us = 0;
    if (f->mode == QT_FUSION_GYRO || n == 0) return; /* nothing to steer by: the low-pass holds */
    if (!f->started) { /* the first usable window aligns at once */
        int32_t a32[3] = {qt_fix_sat32(ai[0]), qt_fix_sat32(ai[1]), qt_fix_sat32(ai[2])};
        start(f, a32);
    }
    uint32_t dd = dt > f->lp_dt_us ? dt - f->lp_dt_us : f->lp_dt_us - dt;
    if (10 * (uint64_t)dd > f->lp_dt_us) lp_design(f, dt);
    if (settled)
        for (int c = 0; c < 3; c++) f->lp_x[c][0] = f->lp_x[c][1] = f->lp_y[c][0] = f->lp_y[c][1] = ai[c] * 256;
    int64_t lp[3];
    for (int i = 0; i < 3; i++) lp[i] = lp_step(f, i, ai[i] * 256); /* Q24 */
    qt_vfix_t l16 = {qt_fix_sat32(qt_fix_rshr(lp[0], 8)), qt_fix_sat32(qt_fix_rshr(lp[1], 8)), qt_fix_sat32(qt_fix_rshr(lp[2], 8))};
    qt_vfix_t r = qt_qfix_rotate(f->q_acc, l16);
    int64_t rv[3] = {(int64_t)r.x * 256, (int64_t)r.y * 256, (int64_t)r.z * 256}, ae[3];
    int64_t corr[3] = {0, 0, 0}; /* Q30 rad, frame E' */
    qt_qfix_t qc;
    if (unit3(rv, ae) && up_corr(ae, &qc)) {
        (void)qt_qfix_normalize(qt_qfix_mul(qc, f->q_acc), &f->q_acc);
        corr[0] = 2 * (int64_t)qc.x, corr[1] = 2 * (int64_t)qc.y;
    }
    if (f->mode == QT_FUSION_9D && mag) mag_step(f, mag, dt);
    bias_predict_x(f, dt);
    if (f->rest_us < s->rest_time_us && (int64_t)f->nc * dt > 2 * (int64_t)s->tau_acc_us) {
        /* motion bias: LP(R b_hat) - corr / dt measures LP(R) b (fusion.c) */
        qt_qfix_t qr = qt_qfix_conj(qt_qfix_mul(f->q_acc, f->q_gyr));
        qt_vfix_t ex = qt_qfix_rotate(qr, (qt_vfix_t){(int32_t)ONE30, 0, 0}), ey = qt_qfix_rotate(qr, (qt_vfix_t){0, (int32_t)ONE30, 0});
        int64_t in[8] = {ex.x, ex.y, ex.z, ey.x, ey.y, ey.z, 0, 0}, out[8];
        for (int i = 0; i < 3; i++) in[6] += (int64_t)in[i] * f->bias[i], in[7] += (int64_t)in[3 + i] * f->bias[i];
        in[6] = qt_fix_rshr(in[6], 24), in[7] = qt_fix_rshr(in[7], 24); /* Q30 rad/s (|b| < 2) */
        for (int k = 0; k < 8; k++) {
            if (!f->lpR_on) f->lpR_x[k][0] = f->lpR_x[k][1] = f->lpR_y[k][0] = f->lpR_y[k][1] = in[k];
            out[k] = lp_run(f, f->lpR_x[k], f->lpR_y[k], in[k]);
        }
        f->lpR_on = 1;
        /* Q30 throughout: the recursion's poles near 1 amplify its rounding, so the states keep
         * 30 fractional bits (every value fits 32 bits, as qt_fix_mul64x wants) */
        int64_t hx[3] = {out[0], out[1], out[2]}, hy[3] = {out[3], out[4], out[5]};
        out[6] = qt_fix_rshr(out[6], 6), out[7] = qt_fix_rshr(out[7], 6); /* Q24 */
        /* corr (Q30 rad) / dt -> Q24 rad/s: * 1e6 / dt >> 6 */
        int64_t cx = divr(corr[0] * 15625, dt), cy = divr(corr[1] * 15625, dt);
        bias_update_x(f, hx, out[6] - cx, s->bias_var_motion_q32);
        bias_update_x(f, hy, out[7] - cy, s->bias_var_motion_q32);
    } else {
        f->lpR_on = 0;
    }
}

int qt_fusionx_update(qt_fusionx_t *f, const int32_t gyr[3], const int32_t raw_acc[3], const int32_t *mag, uint32_t dt_us)
{
    if (dt_us == 0 || dt_us >= 1000000) return QT_EINVAL;
    const qt_fusionx_settings_t *s = &f->set;
    int32_t acc[3];
    calib_acc(s, raw_acc, acc);
    for (int i = 0; i < 3; i++)
        if (gyr[i] > s->gyro_max_q24 || gyr[i] < -s->gyro_max_q24) return QT_EINVAL;
    if (!f->corr_every) {
        if (!f->started && f->mode != QT_FUSION_GYRO && usable_x(s, acc)) start(f, acc);
        uint32_t k = s->corr_interval_us / dt_us;
        f->corr_every = (uint16_t)(k < 1 ? 1 : k > 64 ? 64 : k);
        f->q_win = f->q_gyr;
    }
    f->n++;
    if (f->mode == QT_FUSION_GYRO || usable_x(s, acc))
        for (int i = 0; i < 3; i++) f->ab_sum[i] += acc[i];
    /* Tait: the same second-order series as the float path, half-angle vector in Q30 */
    int64_t w[3];
    for (int i = 0; i < 3; i++) w[i] = qt_taitx_rate_to_inc(qt_fix_sat32((int64_t)gyr[i] - f->bias[i]), dt_us) / 2;
    int64_t t2 = mul30(w[0], w[0]) + mul30(w[1], w[1]) + mul30(w[2], w[2]);
    int64_t c = ONE30 - t2 / 2, sc = ONE30 - t2 / 6;
    qt_qfix_t d = {(int32_t)c, (int32_t)mul30(w[0], sc), (int32_t)mul30(w[1], sc), (int32_t)mul30(w[2], sc)};
    f->q_gyr = qt_qfix_mul(f->q_gyr, d);
    if (f->mode != QT_FUSION_GYRO) {
        if (usable_x(s, acc)) {
            qt_vfix_t a = {acc[0], acc[1], acc[2]};
            qt_vfix_t ai = qt_qfix_rotate(f->q_gyr, a);
            f->acc_sum[0] += ai.x, f->acc_sum[1] += ai.y, f->acc_sum[2] += ai.z;
        } else {
            f->sum_out++, f->acc_out++;
        }
    }
    f->sum_us += dt_us;
    if (++f->sum_n >= f->corr_every) correct(f, mag);
    return 0;
}

qt_qfix_t qt_fusionx_quat(const qt_fusionx_t *f)
{
    qt_qfix_t q;
    (void)qt_qfix_normalize(qt_qfix_mul(f->q_mag, qt_qfix_mul(f->q_acc, f->q_gyr)), &q);
    return q;
}
