/* Drift correction in fixed point: the algorithm of fusion.c step for step, integer only
 * (no libm, no FPU). Formats in fusion.h; 64-bit intermediates, round to nearest. */
#include <string.h>

#include "qtrack/fusion.h"
#include "qtrack/tait.h"
#include "qtrack/err.h"

#define ONE30 ((int64_t)1 << 30)
#define PI29 1686629713 /* pi in Q3.29 */

#include "fusion_stage.inc"

static int64_t mul30(int64_t a, int64_t b) { return qt_fix_rshr(qt_fix_mul64x(a, b), 30); }
/* the gyro's matrix (Q2.30) on a Q7.24 vector: G v */
static void gyro_axes(const int32_t G[9], const int32_t v[3], int32_t out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = qt_fix_sat32(qt_fix_rshr((int64_t)G[3 * i] * v[0] + (int64_t)G[3 * i + 1] * v[1] + (int64_t)G[3 * i + 2] * v[2], 30));
}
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
    s->gyro_max_q24 = QT_FUSION_GYRO_MAX << 24;
    s->mag_calib_q16[3] = s->mag_calib_q16[7] = s->mag_calib_q16[11] = 65536;
    s->acc_scale_q30[0] = s->acc_scale_q30[1] = s->acc_scale_q30[2] = 1 << 30;
    s->gyro_matrix_q30[0] = s->gyro_matrix_q30[4] = s->gyro_matrix_q30[8] = 1 << 30;
    s->bias_var0_q32 = 171798692, s->bias_drift2_q32 = 4295;
    s->bias_var_rest_q32 = 107374, s->bias_var_motion_q32 = 42949673;
    s->hi_var_q16 = 65536, s->hi_var0_q16 = 655, s->hi_var_new_q16 = 655360000;
    s->hi_turn_q30 = 186955768; /* 0.175 - 0.175^3 / 6, the float path's series */
}

void qt_fusionx_init(qt_fusionx_t *f, qt_fusion_mode_t mode, const qt_fusionx_settings_t *s)
{
    memset(f, 0, sizeof *f);
    if (s) f->set = *s;
    else qt_fusionx_defaults(&f->set);
    f->mode = mode;
    f->q = f->q_acc = f->q_mag = f->q_win = qt_qfix_identity();
    qt_fusionx_calibrate(f, &f->set, 1);
    int cal = f->set.gyro_bias_q24[0] || f->set.gyro_bias_q24[1] || f->set.gyro_bias_q24[2];
    f->bias_P[0] = f->bias_P[1] = f->bias_P[2] = cal ? f->set.bias_var_rest_q32 : f->set.bias_var0_q32;
    f->hi_P[0] = f->hi_P[1] = f->hi_P[2] = f->set.hi_var0_q16;
    f->hi_nis = f->hi_nis0 = 3 << 16;
}

void qt_fusionx_calibrate(qt_fusionx_t *f, const qt_fusionx_settings_t *s, int set_bias)
{
    qt_fusionx_settings_t *d = &f->set;
    if (d != s) {
        memcpy(d->acc_offset_q16, s->acc_offset_q16, sizeof s->acc_offset_q16);
        memcpy(d->acc_scale_q30, s->acc_scale_q30, sizeof s->acc_scale_q30);
        memcpy(d->acc_cross_q30, s->acc_cross_q30, sizeof s->acc_cross_q30);
        memcpy(d->mag_calib_q16, s->mag_calib_q16, sizeof s->mag_calib_q16);
        memcpy(d->gyro_bias_q24, s->gyro_bias_q24, sizeof s->gyro_bias_q24);
        memcpy(d->gyro_matrix_q30, s->gyro_matrix_q30, sizeof s->gyro_matrix_q30);
    }
    const int32_t *G = d->gyro_matrix_q30, *c = d->acc_cross_q30;
    f->axes = c[0] || c[1] || c[2] || G[0] != 1 << 30 || G[1] || G[2] || G[3] || G[4] != 1 << 30 || G[5] || G[6] ||
              G[7] || G[8] != 1 << 30;
    const int32_t *o = d->acc_offset_q16, *k = d->acc_scale_q30;
    f->acc_cal = f->axes ? 2 : o[0] || o[1] || o[2] || k[0] != 1 << 30 || k[1] != 1 << 30 || k[2] != 1 << 30;
    if (set_bias) gyro_axes(G, d->gyro_bias_q24, f->bias); /* the bias of the calibrated reading */
}

/* the accelerometer calibration, A (raw - offset), Q16.16: A's diagonal, and its cross terms
 * when axes */
static void calib_acc(const qt_fusionx_settings_t *s, int acc_cal, const int32_t in[3], int32_t out[3])
{
    if (!acc_cal) { /* none: as it is (the float path skips it too) */
        out[0] = in[0], out[1] = in[1], out[2] = in[2];
        return;
    }
    int axes = acc_cal == 2;
    int64_t d[3];
    for (int i = 0; i < 3; i++) d[i] = (int64_t)in[i] - s->acc_offset_q16[i];
    if (!axes) {
        for (int i = 0; i < 3; i++) out[i] = qt_fix_sat32(qt_fix_rshr(d[i] * s->acc_scale_q30[i], 30));
        return;
    }
    const int32_t *k = s->acc_scale_q30, *c = s->acc_cross_q30;
    out[0] = qt_fix_sat32(qt_fix_rshr(d[0] * k[0] + d[1] * c[0] + d[2] * c[1], 30));
    out[1] = qt_fix_sat32(qt_fix_rshr(d[0] * c[0] + d[1] * k[1] + d[2] * c[2], 30));
    out[2] = qt_fix_sat32(qt_fix_rshr(d[0] * c[1] + d[1] * c[2] + d[2] * k[2], 30));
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

/* the float path's state-variable low-pass (fusion.c): a1 = 1 / (1 + g (g + sqrt 2)), a2 = g a1,
 * a3 = g a2, g = tan x, x = pi fc T = T / (sqrt 2 tau); tan x = x + x^3/3 (x < 0.1 here: 1e-6) */
static void lp_design(qt_fusionx_t *f, uint32_t dt_us)
{
    int64_t x = mul30(divr((int64_t)dt_us << 30, f->set.tau_acc_us), 759250125 /* 1/sqrt 2 */);
    int64_t g = x + mul30(mul30(x, x), x) / 3, g2 = mul30(g, g), s2g = mul30(1518500250 /* sqrt 2 */, g);
    int64_t a1 = divr(ONE30 << 30, g2 + s2g + ONE30); /* Q30 */
    f->lp_g[0] = (int32_t)a1, f->lp_g[1] = (int32_t)mul30(g, a1), f->lp_g[2] = (int32_t)mul30(g2, a1);
    f->lp_dt_us = dt_us;
}

/* one step (s[0] band, s[1] low-pass; any Q, values within 32 bits) */
static int64_t lp_run(const int32_t g[3], int64_t s[2], int64_t x)
{
    int64_t v3 = x - s[1];
    int64_t v1 = qt_fix_rshr(qt_fix_mul64x(g[0], s[0]) + qt_fix_mul64x(g[1], v3), 30);
    int64_t v2 = s[1] + qt_fix_rshr(qt_fix_mul64x(g[1], s[0]) + qt_fix_mul64x(g[2], v3), 30);
    s[0] = 2 * v1 - s[0], s[1] = 2 * v2 - s[1];
    return v2;
}
static void lp_hold(int64_t s[2], int64_t x) { s[0] = 0, s[1] = x; }

/* ---- the bias's Kalman filter (the float path's, fusion.c): b Q24, P Q32, h Q30 ---- */
static void bias_predict_x(qt_fusionx_t *f, uint32_t dt_us)
{
    int64_t q = divr((int64_t)f->set.bias_drift2_q32 * dt_us, 1000000), cap = f->set.bias_var0_q32;
    for (int i = 0; i < 3; i++) f->bias_P[i] = f->bias_P[i] + q > cap ? cap : f->bias_P[i] + q;
}

/* One scalar measurement of a 3-state Kalman filter (fusion.c's kf3_update): x in any Q (y the
 * same), h Q30, P and r in any other Q; P - P h h' P / S, its six entries. Returns inn^2 / S in
 * 2Qx - Qp, or -1 when nothing was done. */
static int64_t kf3_update_x(int32_t x[3], int64_t p[6], const int64_t h[3], int64_t y, int64_t r, int64_t out[3])
{
    int64_t ph[3] = {qt_fix_rshr(p[0] * h[0] + p[3] * h[1] + p[4] * h[2], 30), qt_fix_rshr(p[3] * h[0] + p[1] * h[1] + p[5] * h[2], 30),
                     qt_fix_rshr(p[4] * h[0] + p[5] * h[1] + p[2] * h[2], 30)};
    int64_t S = qt_fix_rshr(h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2], 30) + r;
    int64_t inn = y - qt_fix_rshr(h[0] * x[0] + h[1] * x[1] + h[2] * x[2], 30);
    if (S <= 0) return -1;
    int64_t k[3];
    for (int i = 0; i < 3; i++) {
        k[i] = divr(ph[i] * ONE30, S); /* Q30 */
        out[i] = x[i] + qt_fix_rshr(k[i] * inn, 30);
    }
    p[0] -= qt_fix_rshr(k[0] * ph[0], 30), p[1] -= qt_fix_rshr(k[1] * ph[1], 30), p[2] -= qt_fix_rshr(k[2] * ph[2], 30);
    p[3] -= qt_fix_rshr(k[0] * ph[1], 30), p[4] -= qt_fix_rshr(k[0] * ph[2], 30), p[5] -= qt_fix_rshr(k[1] * ph[2], 30);
    for (int i = 0; i < 3; i++)
        if (p[i] < 1) p[i] = 1;
    int64_t a = inn < 0 ? -inn : inn;
    return a < ((int64_t)1 << 31) ? divr(inn * inn, S) : INT64_MAX / 2;
}

/* the gyro bias (b Q24, P Q32), its norm held within bias_max */
static void bias_update_x(qt_fusionx_t *f, const int64_t h[3], int64_t y, int64_t r)
{
    int64_t b[3];
    if (kf3_update_x(f->bias, f->bias_P, h, y, r, b) < 0) return;
    int64_t b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2], bm = f->set.bias_max_q24;
    if (b2 > bm * bm) {
        int64_t nb = isqrt64((uint64_t)b2);
        for (int i = 0; i < 3; i++) b[i] = divr(b[i] * bm, nb);
    }
    for (int i = 0; i < 3; i++) f->bias[i] = qt_fix_sat32(b[i]);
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
    int64_t x = (ae[2] + ONE30) / 2, qw; /* qw = sqrt x, Q30 */
    if (x > ONE30 - (1 << 22)) { /* near up, every correction after alignment: sqrt(1 + d) by its series
                                    (|d| < 2^-8: the next term 5 d^4 / 128 is below 2^-37) */
        int64_t d = x - ONE30, d2 = mul30(d, d);
        qw = ONE30 + d / 2 - d2 / 8 + mul30(d2, d) / 16;
    } else {
        qw = isqrt64((uint64_t)x << 30);
    }
    if (qw <= ONE30 / 1000) return 0;
    int64_t h = divr(ONE30 << 29, qw); /* 0.5 / qw, Q30 */
    qt_qfix_t c = {(int32_t)qw, qt_fix_sat32(mul30(ae[1], h)), qt_fix_sat32(mul30(-ae[0], h)), 0};
    *qc = c;
    return 1;
}

static void start(qt_fusionx_t *f, const int32_t *acc)
{
    for (int c = 0; c < 3; c++) {
        lp_hold(f->lp_s[c], (int64_t)acc[c] * 256); /* Q16 -> Q24 */
        f->rest_a[c] = acc[c];
    }
    f->started = 1;
    /* as the float path's start (fusion.c): off gravity's norm by more than rest_acc, the first
     * inclination is off by the motion's acceleration */
    int64_t an = isqrt64((uint64_t)((int64_t)acc[0] * acc[0] + (int64_t)acc[1] * acc[1] + (int64_t)acc[2] * acc[2])) -
                 QT_FUSION_G_Q16;
    f->mag_settled = !((an < 0 ? -an : an) > f->set.rest_acc_q16);
}

void qt_fusionx_align(qt_fusionx_t *f, const int32_t raw_acc[3], const int32_t *mag)
{
    int32_t acc[3];
    calib_acc(&f->set, f->acc_cal, raw_acc, acc);
    if (f->mode == QT_FUSION_GYRO || !usable_x(&f->set, acc)) return; /* later, then */
    int64_t v[3] = {acc[0], acc[1], acc[2]}, ae[3];
    if (!unit3(v, ae)) return;
    start(f, acc);
    qt_qfix_t qc;
    f->q_win = qt_qfix_identity(); /* q_gyr starts again */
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
    f->q = qt_qfix_mul(f->q_mag, f->q_acc);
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
        f->w.r[0] = divr((int64_t)s->bias_var_rest_q32 * ONE30, kr > 0 ? kr : 1);
        f->w.nmeas = 3; /* queued by rest_queue (fusion.c) */
        f->rest_n++;
    }
}

static uint8_t rest_queue(qt_fusionx_t *f, uint8_t next)
{
    qt_fusionx_window_t *w = &f->w;
    if (!w->nmeas) return next;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) w->h[i][j] = i == j ? ONE30 : 0;
        w->y[i] = f->rest_g[i], w->r[i] = w->r[0];
    }
    return ST_MEAS;
}

/* the field in E' judged (fusion.c's mag_judge): 1 when it may steer */
static int mag_judge(qt_fusionx_t *f, qt_vfix_t mb, qt_qfix_t qg, uint32_t dt_us, qt_vfix_t *me_out)
{
    const qt_fusionx_settings_t *s = &f->set;
    qt_vfix_t me = qt_qfix_rotate(qt_qfix_mul(f->q_acc, qg), mb);
    uint64_t h2 = (uint64_t)((int64_t)me.x * me.x) + (uint64_t)((int64_t)me.y * me.y);
    int64_t norm = isqrt64(h2 + (uint64_t)((int64_t)me.z * me.z)); /* Q16 */
    if (norm <= 0) return 0;
    int64_t dip = atan2_x(-me.z, isqrt64(h2));
    if (!f->mag_ref) f->mag_norm = (int32_t)norm, f->mag_dip = (int32_t)dip, f->mag_ref = 1;
    int64_t tol = qt_fix_rshr((int64_t)s->mag_norm_tol_q16 * f->mag_norm, 16);
    int64_t dn = norm - f->mag_norm, dd = dip - f->mag_dip;
    /* after a start in motion the dip follows while the inclination settles (fusion.c's mag_judge) */
    int settling = !f->mag_settled && (int64_t)f->nc * dt_us < 3 * (int64_t)s->tau_acc_us;
    if (!f->mag_settled && !settling) f->mag_settled = 1;
    int dist = (dn < 0 ? -dn : dn) > tol || (!settling && (dd < 0 ? -dd : dd) > s->mag_dip_tol_q29);
    if (dist) {
        f->mag_disturbed++;
        int64_t en = norm - f->mag_new_norm, ed = dip - f->mag_new_dip;
        int steady = (en < 0 ? -en : en) < qt_fix_rshr((int64_t)s->mag_norm_tol_q16 * f->mag_new_norm, 17) &&
                     (ed < 0 ? -ed : ed) < s->mag_dip_tol_q29 / 2;
        f->mag_dist_us = steady ? f->mag_dist_us + dt_us : 0;
        if (!steady) f->mag_new_norm = (int32_t)norm, f->mag_new_dip = (int32_t)dip;
        if (f->mag_dist_us <= s->mag_new_time_us) return 0;
        f->mag_norm = (int32_t)norm, f->mag_dip = (int32_t)dip, f->mag_dist_us = 0;
    } else {
        f->mag_dist_us = 0;
        int64_t kn = divr((int64_t)dt_us << 30, 30000000 + dt_us);
        int64_t kd = settling ? divr((int64_t)dt_us << 30, (int64_t)s->tau_acc_us + dt_us) : kn;
        f->mag_norm = (int32_t)(f->mag_norm + mul30(dn, kn)), f->mag_dip = (int32_t)(f->mag_dip + mul30(dd, kd));
    }
    *me_out = me;
    return 1;
}

/* q_mag turned toward north by the field me; *d the turn (unit); 0 if none */
static int mag_turn(qt_fusionx_t *f, qt_vfix_t me, uint32_t dt_us, qt_qfix_t *d)
{
    const qt_fusionx_settings_t *s = &f->set;
    qt_vfix_t mh = qt_qfix_rotate(f->q_mag, me);
    int64_t head = atan2_x(mh.x, mh.y); /* Q29 */
    int64_t k = divr((int64_t)dt_us << 30, s->tau_mag_us), k0 = ONE30 / (f->nc < 1 ? 1 : f->nc);
    if ((int64_t)f->nc * dt_us < s->tau_mag_us && k0 > k) k = k0;
    int64_t e = mul30(k, head); /* Q29 rad */
    qt_qfix_t qe = {(int32_t)ONE30, 0, 0, qt_fix_sat32(e / 1)}; /* (1, 0, 0, e/2) in Q30 = e in Q29 */
    if (qt_qfix_normalize(qe, d)) return 0;
    (void)qt_qfix_normalize(qt_qfix_mul(*d, f->q_mag), &f->q_mag);
    return 1;
}

/* ---- the residual hard iron, as the float path's (fusion.c) ---- */
static int hard_iron_views(qt_fusionx_t *f, qt_fusionx_window_t *w)
{
    if (!f->hi_anchor || f->hi_us > 2000000u) {
        f->hi_m0 = w->mb, f->hi_q0 = w->qg, f->hi_us = 0, f->hi_anchor = 1;
        return 0;
    }
    f->hi_us += w->dt_us;
    qt_qfix_t d = qt_qfix_mul(qt_qfix_conj(w->qg), f->hi_q0);
    int64_t sh = f->set.hi_turn_q30;
    if (mul30(d.x, d.x) + mul30(d.y, d.y) + mul30(d.z, d.z) < mul30(sh, sh)) return 0;
    w->hd = d, w->hm0 = f->hi_m0, w->ht_us = f->hi_us;
    f->hi_m0 = w->mb, f->hi_q0 = w->qg, f->hi_us = 0;
    return 1;
}

static void hard_iron_equations(qt_fusionx_window_t *w)
{
    qt_qfix_t d = w->hd;
    int64_t D[3][3] = {{ONE30 - 2 * (mul30(d.y, d.y) + mul30(d.z, d.z)), 2 * (mul30(d.x, d.y) - mul30(d.w, d.z)), 2 * (mul30(d.x, d.z) + mul30(d.w, d.y))},
                       {2 * (mul30(d.x, d.y) + mul30(d.w, d.z)), ONE30 - 2 * (mul30(d.x, d.x) + mul30(d.z, d.z)), 2 * (mul30(d.y, d.z) - mul30(d.w, d.x))},
                       {2 * (mul30(d.x, d.z) - mul30(d.w, d.y)), 2 * (mul30(d.y, d.z) + mul30(d.w, d.x)), ONE30 - 2 * (mul30(d.x, d.x) + mul30(d.y, d.y))}};
    int64_t m0[3] = {w->hm0.x, w->hm0.y, w->hm0.z}, m1[3] = {w->mb.x, w->mb.y, w->mb.z};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) w->h[i][j] = (i == j ? ONE30 : 0) - D[i][j];
        w->y[i] = m1[i] - qt_fix_rshr(D[i][0] * m0[0] + D[i][1] * m0[1] + D[i][2] * m0[2], 30); /* Q16 */
    }
}

static void hard_iron_update(qt_fusionx_t *f, qt_fusionx_window_t *w, int i0, int i1)
{
    const qt_fusionx_settings_t *s = &f->set;
    /* both views' noise, and the gyro's turn between them known to sigma_b t (fusion.c) */
    const int64_t *P = f->bias_P;
    int64_t sb2 = P[0] > P[1] ? (P[0] > P[2] ? P[0] : P[2]) : (P[1] > P[2] ? P[1] : P[2]); /* (rad/s)^2 Q32 */
    int64_t mm = ((int64_t)w->hm0.x * w->hm0.x + (int64_t)w->hm0.y * w->hm0.y + (int64_t)w->hm0.z * w->hm0.z) >> 16; /* uT^2 Q16 */
    if (mm > ((int64_t)1 << 34)) mm = (int64_t)1 << 34; /* 512 uT: far beyond any field steered by */
    /* sb2 < 2^31 (its prior caps it): in Q24, the product < 2^57 */
    int64_t t_ms = w->ht_us / 1000, turn = qt_fix_rshr(qt_fix_mul64x(mm, sb2 >> 8), 24); /* uT^2 (rad/s)^2 Q16 */
    turn = divr(divr(turn * t_ms, 1000) * t_ms, 1000);
    int64_t r = 2 * (int64_t)s->hi_var_q16 + turn; /* uT^2 Q16 */
    for (int i = i0; i < i1; i++) {
        int64_t a = w->y[i] < 0 ? -w->y[i] : w->y[i];
        int64_t v0 = a < ((int64_t)1 << 31) ? divr(w->y[i] * w->y[i], r) : INT64_MAX / 8; /* Q16 */
        int64_t x[3], v = f->hi_learning ? kf3_update_x(f->hi, f->hi_P, w->h[i], w->y[i], r, x) : -1;
        if (v >= 0)
            for (int j = 0; j < 3; j++) f->hi[j] = qt_fix_sat32(x[j]);
        w->hnis += v >= 0 ? v : v0, w->hnis0 += v0;
    }
    if (i1 < 3) return;
    int64_t k5 = 13107; /* 0.2, Q16 */
    f->hi_nis += qt_fix_rshr((w->hnis - f->hi_nis) * k5, 16);
    f->hi_nis0 += qt_fix_rshr((w->hnis0 - f->hi_nis0) * k5, 16);
    if (f->hi_nis > (12 << 16) && s->hi_var_new_q16 > 0) {
        f->hi_P[0] = f->hi_P[1] = f->hi_P[2] = s->hi_var_new_q16, f->hi_P[3] = f->hi_P[4] = f->hi_P[5] = 0;
        f->hi_nis = 3 << 16, f->hi_learning = 1, f->hi_resets++;
    } else if (f->hi_learning && f->hi_nis0 < (4 << 16)) {
        f->hi[0] = f->hi[1] = f->hi[2] = 0, f->hi_learning = 0;
        f->hi_P[0] = f->hi_P[1] = f->hi_P[2] = s->hi_var0_q16, f->hi_P[3] = f->hi_P[4] = f->hi_P[5] = 0;
    }
}

/* the field to steer by (fusion.c's hard_iron_field) */
static int hard_iron_field(const qt_fusionx_t *f, qt_vfix_t mb, qt_vfix_t *out)
{
    *out = mb;
    if (!f->hi_learning || !(4 * f->hi_nis < f->hi_nis0)) return 1;
    int64_t v = 100 * (int64_t)f->set.hi_var0_q16;
    *out = (qt_vfix_t){qt_fix_sat32((int64_t)mb.x - f->hi[0]), qt_fix_sat32((int64_t)mb.y - f->hi[1]), qt_fix_sat32((int64_t)mb.z - f->hi[2])};
    return f->hi_P[0] < v && f->hi_P[1] < v && f->hi_P[2] < v;
}

/* ---- the correction in stages, as the float path's (fusion.c) ---- */
static qt_qfix_t frame(const qt_fusionx_t *f) { return f->mode == QT_FUSION_9D ? qt_qfix_mul(f->q_mag, f->q_acc) : f->q_acc; }

static qt_vfix_t sum_vec(const int64_t v[3]) { return (qt_vfix_t){qt_fix_sat32(v[0]), qt_fix_sat32(v[1]), qt_fix_sat32(v[2])}; }

static void turn(qt_fusionx_t *f, qt_qfix_t d)
{
    f->q = qt_qfix_mul(d, f->q);
    qt_vfix_t a = qt_qfix_rotate(d, sum_vec(f->acc_sum)); /* |sum| < 2^31: 64 samples of at most 8 g */
    f->acc_sum[0] = a.x, f->acc_sum[1] = a.y, f->acc_sum[2] = a.z;
}

static void close_window(qt_fusionx_t *f, const int32_t *mag)
{
    qt_fusionx_window_t *w = &f->w;
    memcpy(w->sum, f->acc_sum, sizeof w->sum);
    w->q = f->q, w->n = f->sum_n, w->out = f->sum_out, w->dt_us = f->sum_us;
    w->has_mag = f->mode == QT_FUSION_9D && mag;
    if (w->has_mag) memcpy(w->mag, mag, sizeof w->mag);
    for (int i = 0; i < 3; i++) f->acc_sum[i] = 0;
    f->sum_n = 0, f->sum_out = 0, f->sum_us = 0;
    f->stage = ST_MEANS;
}

static void bias_lp(qt_fusionx_t *f, int k0)
{
    qt_fusionx_window_t *w = &f->w;
    for (int k = k0; k < k0 + 4; k++) {
        if (!f->lpR_on) lp_hold(f->lpR_s[k], w->in[k]);
        w->in[k] = lp_run(f->lp_g, f->lpR_s[k], w->in[k]);
    }
}

__attribute__((noinline)) static uint8_t stage_run(qt_fusionx_t *f, uint8_t st)
{
    const qt_fusionx_settings_t *s = &f->set;
    qt_fusionx_window_t *w = &f->w;
    uint32_t dt = w->dt_us;
    switch (st) {
    case ST_MEANS: {
        int64_t n = w->n - (f->mode == QT_FUSION_GYRO ? 0 : w->out), m[3];
        for (int i = 0; i < 3; i++) m[i] = n > 0 ? divr(w->sum[i], n) : 0; /* Q16 */
        qt_qfix_t c = qt_qfix_conj(frame(f));
        w->qg = qt_qfix_mul(c, w->q);
        if (f->mode == QT_FUSION_GYRO) {
            for (int i = 0; i < 3; i++) w->ab[i] = w->ai[i] = m[i];
        } else { /* the body-frame mean for rest: the mean turned back (fusion.c) */
            qt_vfix_t ai = qt_qfix_rotate(c, sum_vec(m)), ab = qt_qfix_rotate(qt_qfix_conj(w->qg), ai);
            w->ai[0] = ai.x, w->ai[1] = ai.y, w->ai[2] = ai.z, w->ab[0] = ab.x, w->ab[1] = ab.y, w->ab[2] = ab.z;
        }
        w->used = (uint16_t)n, w->impact = w->out > 0; /* integers are always finite */
        return ST_REST;
    }
    case ST_REST: {
        f->nc++;
        /* the window's mean gyro from the rotation it made: 2 vec(q0* q) / dt + bias (Q24) */
        qt_qfix_t dq = qt_qfix_mul(qt_qfix_conj(f->q_win), w->qg);
        if (dq.w < 0) dq = qt_qfix_neg(dq);
        int64_t gmean[3] = {divr((int64_t)dq.x * 31250, dt) + f->bias[0], divr((int64_t)dq.y * 31250, dt) + f->bias[1],
                            divr((int64_t)dq.z * 31250, dt) + f->bias[2]}; /* Q30 * 2e6/dt >> 6 = * 31250 / dt */
        f->q_win = w->qg;
        uint32_t was = f->rest_us;
        w->nmeas = 0;
        if (w->used > 0 && !w->impact) rest_step(f, gmean, w->ab, dt);
        else f->rest_us = 0; /* a zero, saturated or impact sample is no rest */
        w->settled = was < s->rest_time_us && f->rest_us >= s->rest_time_us; /* the low-pass restarts */
        if (f->mode == QT_FUSION_GYRO || w->used == 0) return rest_queue(f, ST_NONE);
        return ST_LP;
    }
    case ST_LP: {
        if (!f->started) { /* the first usable window aligns at once */
            int32_t a32[3] = {qt_fix_sat32(w->ai[0]), qt_fix_sat32(w->ai[1]), qt_fix_sat32(w->ai[2])};
            start(f, a32);
        }
        uint32_t dd = dt > f->lp_dt_us ? dt - f->lp_dt_us : f->lp_dt_us - dt;
        if (10 * (uint64_t)dd > f->lp_dt_us) lp_design(f, dt);
        if (w->settled)
            for (int c = 0; c < 3; c++) lp_hold(f->lp_s[c], w->ai[c] * 256);
        int64_t lp[3];
        for (int i = 0; i < 3; i++) lp[i] = lp_run(f->lp_g, f->lp_s[i], w->ai[i] * 256); /* Q24 */
        qt_vfix_t l16 = {qt_fix_sat32(qt_fix_rshr(lp[0], 8)), qt_fix_sat32(qt_fix_rshr(lp[1], 8)), qt_fix_sat32(qt_fix_rshr(lp[2], 8))};
        qt_vfix_t r = qt_qfix_rotate(f->q_acc, l16);
        int64_t rv[3] = {(int64_t)r.x * 256, (int64_t)r.y * 256, (int64_t)r.z * 256}, ae[3];
        w->corr[0] = w->corr[1] = 0; /* Q30 rad, frame E' */
        if (unit3(rv, ae) && up_corr(ae, &w->qc)) {
            w->corr[0] = 2 * (int64_t)w->qc.x, w->corr[1] = 2 * (int64_t)w->qc.y;
            return ST_TURN;
        }
        return w->has_mag ? ST_HI : ST_BIAS;
    }
    case ST_TURN:
        (void)qt_qfix_normalize(qt_qfix_mul(w->qc, f->q_acc), &f->q_acc);
        turn(f, f->mode == QT_FUSION_9D ? qt_qfix_mul(qt_qfix_mul(f->q_mag, w->qc), qt_qfix_conj(f->q_mag)) : w->qc);
        return w->has_mag ? ST_HI : ST_BIAS;
    case ST_HI:
        w->mb = calib_mag(s, w->mag), w->hnis = w->hnis0 = 0;
        return hard_iron_views(f, w) ? ST_HIV : ST_MAG;
    case ST_HIV:
        hard_iron_equations(w);
        return ST_HI2;
    case ST_HI2:
    case ST_HI3:
    case ST_HI4: /* one equation a stage */
        hard_iron_update(f, w, st - ST_HI2, st - ST_HI2 + 1);
        return st == ST_HI4 ? ST_MAG : (uint8_t)(st + 1);
    case ST_MAG: {
        qt_vfix_t m;
        int known = hard_iron_field(f, w->mb, &m);
        return mag_judge(f, m, w->qg, dt, &w->me) && known ? ST_HEAD : ST_BIAS;
    }
    case ST_HEAD: {
        qt_qfix_t d;
        if (mag_turn(f, w->me, dt, &d)) turn(f, d);
        return ST_BIAS;
    }
    case ST_BIAS: {
        bias_predict_x(f, dt);
        if (!(f->rest_us < s->rest_time_us && (int64_t)f->nc * dt > 2 * (int64_t)s->tau_acc_us)) {
            f->lpR_on = 0;
            return rest_queue(f, ST_NONE);
        }
        /* motion bias: LP(R b_hat) - corr / dt measures LP(R) b (fusion.c); rows x, y of R */
        qt_qfix_t r = qt_qfix_mul(f->q_acc, w->qg);
        int64_t *in = w->in;
        in[0] = ONE30 - 2 * (mul30(r.y, r.y) + mul30(r.z, r.z)), in[1] = 2 * (mul30(r.x, r.y) - mul30(r.w, r.z));
        in[2] = 2 * (mul30(r.x, r.z) + mul30(r.w, r.y)), in[3] = 2 * (mul30(r.x, r.y) + mul30(r.w, r.z));
        in[4] = ONE30 - 2 * (mul30(r.x, r.x) + mul30(r.z, r.z)), in[5] = 2 * (mul30(r.y, r.z) - mul30(r.w, r.x));
        in[6] = in[7] = 0;
        for (int i = 0; i < 3; i++) in[6] += in[i] * f->bias[i], in[7] += in[3 + i] * f->bias[i];
        in[6] = qt_fix_rshr(in[6], 24), in[7] = qt_fix_rshr(in[7], 24); /* Q30 rad/s (|b| < 2) */
        return ST_BIAS2;
    }
    case ST_BIAS2:
        bias_lp(f, 0);
        return ST_BIAS3;
    case ST_BIAS3:
        bias_lp(f, 4);
        f->lpR_on = 1;
        for (int j = 0; j < 3; j++) w->h[0][j] = w->in[j], w->h[1][j] = w->in[3 + j];
        /* corr (Q30 rad) / dt -> Q24 rad/s: * 1e6 / dt >> 6 */
        w->y[0] = qt_fix_rshr(w->in[6], 6) - divr(w->corr[0] * 15625, dt);
        w->y[1] = qt_fix_rshr(w->in[7], 6) - divr(w->corr[1] * 15625, dt);
        /* a 40 ms window's noise, scaled to the window's length (fusion.c) */
        w->r[0] = w->r[1] = divr((int64_t)s->bias_var_motion_q32 * 40000, dt);
        w->nmeas = 2;
        return ST_MEAS;
    default: {
        int i = st - ST_MEAS;
        bias_update_x(f, w->h[i], w->y[i], w->r[i]);
        return i + 1 < w->nmeas ? (uint8_t)(st + 1) : ST_NONE;
    }
    }
}

/* samples per window for n samples over us microseconds (fusion.c) */
static uint16_t window_for(const qt_fusionx_settings_t *s, uint32_t us, uint32_t n)
{
    uint64_t k = (uint64_t)s->corr_interval_us * n / (us ? us : 1);
    return (uint16_t)(k < 1 ? 1 : k > 64 ? 64 : k);
}
static void window_size(qt_fusionx_t *f, uint32_t us, uint32_t n)
{
    f->corr_every = window_for(&f->set, us, n);
    stage_schedule(f->corr_every, st_max[f->mode], &f->per_sample, &f->close_skip);
}

int qt_fusionx_update(qt_fusionx_t *f, const int32_t gyr[3], const int32_t raw_acc[3], const int32_t *mag, uint32_t dt_us)
{
    if (dt_us == 0 || dt_us >= 1000000) return QT_EINVAL;
    const qt_fusionx_settings_t *s = &f->set;
    int32_t acc[3], gc[3];
    calib_acc(s, f->acc_cal, raw_acc, acc);
    for (int i = 0; i < 3; i++)
        if (gyr[i] > s->gyro_max_q24 || gyr[i] < -s->gyro_max_q24) return QT_EINVAL;
    if (f->axes) gyro_axes(s->gyro_matrix_q30, gyr, gc), gyr = gc;
    if (!f->corr_every) {
        if (!f->started && f->mode != QT_FUSION_GYRO && usable_x(s, acc)) start(f, acc);
        window_size(f, dt_us, 1);
        f->q_win = qt_qfix_mul(qt_qfix_conj(frame(f)), f->q);
    }
    f->n++;
    /* Tait: the same second-order series as the float path, half-angle vector in Q30 */
    int64_t w[3];
    for (int i = 0; i < 3; i++) w[i] = qt_taitx_rate_to_inc(qt_fix_sat32((int64_t)gyr[i] - f->bias[i]), dt_us) / 2;
    int64_t t2 = mul30(w[0], w[0]) + mul30(w[1], w[1]) + mul30(w[2], w[2]);
    int64_t c = ONE30 - t2 / 2, sc = ONE30 - t2 / 6;
    qt_qfix_t d = {(int32_t)c, (int32_t)mul30(w[0], sc), (int32_t)mul30(w[1], sc), (int32_t)mul30(w[2], sc)};
    qt_qfix_t q = qt_qfix_mul(f->q, d);
    /* kept unit at every step by the first-order step of 1/sqrt (fusion.c) */
    int64_t k = 3 * (ONE30 / 2) - (qt_fix_rshr((int64_t)q.w * q.w + (int64_t)q.x * q.x + (int64_t)q.y * q.y + (int64_t)q.z * q.z, 30) / 2);
    f->q = (qt_qfix_t){(int32_t)mul30(q.w, k), (int32_t)mul30(q.x, k), (int32_t)mul30(q.y, k), (int32_t)mul30(q.z, k)};
    if (f->mode == QT_FUSION_GYRO) {
        for (int i = 0; i < 3; i++) f->acc_sum[i] += acc[i];
    } else if (usable_x(s, acc)) { /* gyro mode sums every sample (rest only) */
        qt_vfix_t a = {acc[0], acc[1], acc[2]};
        qt_vfix_t ai = qt_qfix_rotate(f->q, a);
        f->acc_sum[0] += ai.x, f->acc_sum[1] += ai.y, f->acc_sum[2] += ai.z;
    } else {
        f->sum_out++, f->acc_out++;
    }
    f->sum_us += dt_us;
    if (++f->sum_n >= f->corr_every) {
        while (f->stage) f->stage = stage_run(f, f->stage);
        uint16_t want = window_for(s, f->sum_us, f->sum_n), now = f->corr_every; /* the rate changed (fusion.c) */
        if ((want > now ? want - now : now - want) * 4 >= (now > 4 ? now : 4)) window_size(f, f->sum_us, f->sum_n);
        close_window(f, mag);
        if (f->close_skip) return 0; /* its stages start with the next sample (fusion.c) */
    }
    for (int j = 0; j < f->per_sample && f->stage; j++) f->stage = stage_run(f, f->stage);
    return 0;
}

qt_qfix_t qt_fusionx_quat(const qt_fusionx_t *f) { return f->q; } /* kept unit */
