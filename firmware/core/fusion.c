/* Drift correction (fusion.h). */
#include "qtrack/fusion.h"
#include "qtrack/quat.h"
#include "qtrack/err.h"

#include <math.h>
#include <string.h>

#include "quat_float.inc"

#include "fusion_stage.inc"

/* Turns about up, (w, 0, 0, z): the heading's factor q_mag and its corrections are such turns
 * exactly (their x and y stay 0 through products and normalization), so their products and
 * rotations take a quarter to a half of a general one's products. */
static qt_quat_t zq_mul(qt_quat_t u, qt_quat_t q) /* u q */
{
    return fq_make(u.w * q.w - u.z * q.z, u.w * q.x - u.z * q.y, u.w * q.y + u.z * q.x, u.w * q.z + u.z * q.w);
}
static qt_vec3_t zq_rotate(qt_quat_t u, qt_vec3_t v) /* u v u*: by the angle whose cos is w^2 - z^2 */
{
    float c = u.w * u.w - u.z * u.z, sn = 2 * u.w * u.z;
    return fv_make(c * v.x - sn * v.y, sn * v.x + c * v.y, v.z);
}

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
    s->hi_sigma = 1.0f, s->hi_sigma0 = 0.1f, s->hi_sigma_new = 100.0f, s->hi_turn = 0.35f;
    s->corr_rate = 25.0f;
    s->acc_min = 0.02f, s->acc_max = 8.0f;
    s->gyro_max = (float)QT_FUSION_GYRO_MAX;
    s->mag_calib[3] = s->mag_calib[7] = s->mag_calib[11] = 1.0f; /* soft iron identity */
    s->acc_scale[0] = s->acc_scale[1] = s->acc_scale[2] = 1.0f;
    s->gyro_matrix[0] = s->gyro_matrix[4] = s->gyro_matrix[8] = 1.0f;
}

/* the gyro's matrix: G v */
static qt_vec3_t gyro_axes(const float *G, qt_vec3_t v)
{
    return fv_make(G[0] * v.x + G[1] * v.y + G[2] * v.z, G[3] * v.x + G[4] * v.y + G[5] * v.z,
                   G[6] * v.x + G[7] * v.y + G[8] * v.z);
}

void qt_fusion_init(qt_fusion_t *f, qt_fusion_mode_t mode, const qt_fusion_settings_t *s)
{
    memset(f, 0, sizeof *f);
    if (s) f->set = *s;
    else qt_fusion_defaults(&f->set);
    f->mode = mode;
    f->q = f->q_acc = f->q_mag = f->q_win = fq_identity();
    f->acc_lo = f->set.acc_min * (float)QT_FUSION_G, f->acc_hi = f->set.acc_max * (float)QT_FUSION_G;
    qt_fusion_calibrate(f, &f->set, 1);
    /* a calibrated bias starts as well known as a rest measures it */
    int cal = f->set.gyro_bias[0] != 0 || f->set.gyro_bias[1] != 0 || f->set.gyro_bias[2] != 0;
    float s0 = cal ? f->set.bias_sigma_rest : f->set.bias_sigma0;
    f->bias_P[0] = f->bias_P[1] = f->bias_P[2] = s0 * s0;
    f->hi_P[0] = f->hi_P[1] = f->hi_P[2] = f->set.hi_sigma0 * f->set.hi_sigma0;
    f->hi_nis = f->hi_nis0 = 3;
}

void qt_fusion_calibrate(qt_fusion_t *f, const qt_fusion_settings_t *s, int set_bias)
{
    qt_fusion_settings_t *d = &f->set;
    if (d != s) {
        memcpy(d->acc_offset, s->acc_offset, sizeof s->acc_offset), memcpy(d->acc_scale, s->acc_scale, sizeof s->acc_scale);
        memcpy(d->acc_cross, s->acc_cross, sizeof s->acc_cross), memcpy(d->mag_calib, s->mag_calib, sizeof s->mag_calib);
        memcpy(d->gyro_bias, s->gyro_bias, sizeof s->gyro_bias), memcpy(d->gyro_matrix, s->gyro_matrix, sizeof s->gyro_matrix);
    }
    const float *G = d->gyro_matrix, *c = d->acc_cross;
    f->axes = c[0] != 0 || c[1] != 0 || c[2] != 0 || G[0] != 1 || G[1] != 0 || G[2] != 0 || G[3] != 0 ||
              G[4] != 1 || G[5] != 0 || G[6] != 0 || G[7] != 0 || G[8] != 1;
    const float *o = d->acc_offset, *k = d->acc_scale;
    f->acc_cal = f->axes ? 2 : o[0] != 0 || o[1] != 0 || o[2] != 0 || k[0] != 1 || k[1] != 1 || k[2] != 1;
    /* the bias of the calibrated reading G raw - G bias */
    if (set_bias) f->bias = gyro_axes(G, fv_make(d->gyro_bias[0], d->gyro_bias[1], d->gyro_bias[2]));
}

/* ---- the bias's Kalman filter: state b (3), covariance P (symmetric, 6 stored) ---- */
/* the bias wanders: P grows by drift^2 dt on the diagonal, up to the prior */
static void bias_predict(qt_fusion_t *f, float dt)
{
    float q = f->set.bias_drift * f->set.bias_drift * dt, cap = f->set.bias_sigma0 * f->set.bias_sigma0;
    for (int i = 0; i < 3; i++) f->bias_P[i] = f->bias_P[i] + q > cap ? cap : f->bias_P[i] + q;
}

/* One scalar measurement y = h . x + noise of variance r of a 3-state Kalman filter (x, P;
 * several with independent noise are taken one after the other: the same as their joint
 * update, and no matrix inverse). P - P h h' P / S keeps P symmetric: only its six entries
 * are updated. Returns the normalized innovation inn^2 / S, or -1 when nothing was done. */
static float kf3_update(qt_vec3_t *x, float *p, const float h[3], float y, float r)
{
    /* p: xx yy zz xy xz yz */
    float ph0 = p[0] * h[0] + p[3] * h[1] + p[4] * h[2], ph1 = p[3] * h[0] + p[1] * h[1] + p[5] * h[2];
    float ph2 = p[4] * h[0] + p[5] * h[1] + p[2] * h[2];
    float S = h[0] * ph0 + h[1] * ph1 + h[2] * ph2 + r;
    float inn = y - (h[0] * x->x + h[1] * x->y + h[2] * x->z);
    if (!(S > 0) || inn - inn != 0) return -1;
    float is = 1 / S, k0 = ph0 * is, k1 = ph1 * is, k2 = ph2 * is;
    x->x += k0 * inn, x->y += k1 * inn, x->z += k2 * inn;
    p[0] -= k0 * ph0, p[1] -= k1 * ph1, p[2] -= k2 * ph2, p[3] -= k0 * ph1, p[4] -= k0 * ph2, p[5] -= k1 * ph2;
    for (int i = 0; i < 3; i++)
        if (!(p[i] > 1e-12f)) p[i] = 1e-12f; /* rounding must not make it indefinite */
    return inn * inn * is;
}

/* the gyro bias's measurement, its norm held within bias_max */
static void bias_update(qt_fusion_t *f, const float h[3], float y, float r)
{
    if (kf3_update(&f->bias, f->bias_P, h, y, r) < 0) return;
    float bm = f->set.bias_max, bb = fv_dot(f->bias, f->bias);
    if (bb > bm * bm) f->bias = fv_scale(f->bias, bm / sqrtf(bb));
}

/* A (raw - offset): acc_scale on A's diagonal, acc_cross off it when axes (its nine products
 * only then). Without a calibration (acc_cal 0) the filter skips it: (a - 0) 1 is a exactly. */
static qt_vec3_t calib_acc(const qt_fusion_settings_t *s, int axes, qt_vec3_t a)
{
    float x = a.x - s->acc_offset[0], y = a.y - s->acc_offset[1], z = a.z - s->acc_offset[2];
    const float *k = s->acc_scale, *c = s->acc_cross;
    if (!axes) return fv_make(x * k[0], y * k[1], z * k[2]);
    return fv_make(k[0] * x + c[0] * y + c[1] * z, c[0] * x + k[1] * y + c[2] * z, c[1] * x + c[2] * y + k[2] * z);
}

/* Butterworth second-order low-pass with cut-off sqrt(2)/(2 pi tau): the bilinear transform
 * (pre-warped) of the analog filter, as a trapezoidal state-variable filter -- the same response
 * as the direct form, but its two states are integrators that move by small steps, so float
 * rounding stays at the signal's own 1e-7 instead of being amplified by 1/(1 - pole)^2 (~1e4
 * here): no double arithmetic, which the M4F would run in software. */
static void lp_design(qt_fusion_t *f, float dt)
{
    const double pi = 3.14159265358979, k = 1.4142135623731; /* k = 1/Q */
    /* g = tan x, x = pi fc T, by its series (x < 0.25 for any window: the next term 17 x^7 / 315
     * is below 3e-6 of it): no libm (qt_fusion_align says why) */
    double x = pi * (k / (2 * pi * f->set.tau_acc)) * dt, x2 = x * x;
    double g = x * (1 + x2 * (1.0 / 3 + x2 * (2.0 / 15))), a1 = 1 / (1 + g * (g + k));
    f->lp_g[0] = (float)a1, f->lp_g[1] = (float)(g * a1), f->lp_g[2] = (float)(g * g * a1);
    f->lp_dt = dt;
}

/* one step; s[0] the band state, s[1] the low-pass state (the output at rest) */
static float lp_run(const float g[3], float s[2], float x)
{
    float v3 = x - s[1], v1 = g[0] * s[0] + g[1] * v3, v2 = s[1] + g[1] * s[0] + g[2] * v3;
    s[0] = 2 * v1 - s[0], s[1] = 2 * v2 - s[1];
    return v2;
}

/* the steady state of a constant input x */
static void lp_hold(float s[2], float x) { s[0] = 0, s[1] = x; }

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

/* an accelerometer off gravity's norm by more than a still one may be: the first inclination is
 * off by the motion's acceleration (mag_judge follows the field's dip while it settles). Out of
 * line: start() is inlined where the correction's stages run, which pay for its root otherwise */
__attribute__((noinline)) static int still_start(const qt_fusion_t *f, qt_vec3_t acc)
{
    return !(fabsf(sqrtf(fv_dot(acc, acc)) - (float)QT_FUSION_G) > f->set.rest_acc);
}

static void start(qt_fusion_t *f, qt_vec3_t acc, float dt)
{
    if (dt > 0) lp_design(f, dt); /* else at the first update */
    /* the low-pass starts in its steady state at the first sample: instant alignment */
    lp_hold(f->lp_s[0], acc.x), lp_hold(f->lp_s[1], acc.y), lp_hold(f->lp_s[2], acc.z);
    f->acc_lp = acc;
    f->rest_a = acc;
    f->started = 1;
    f->mag_settled = still_start(f, acc);
}

void qt_fusion_align(qt_fusion_t *f, qt_vec3_t acc, const qt_vec3_t *mag)
{
    if (f->acc_cal) acc = calib_acc(&f->set, f->acc_cal == 2, acc);
    if (!finite3(acc) || f->mode == QT_FUSION_GYRO || !usable(f, acc)) return; /* later, then */
    start(f, acc, 0);
    qt_vec3_t ae = fv_normalize(acc);
    float qw = sqrtf((ae.z + 1) * 0.5f);
    f->q_win = fq_identity(); /* q_gyr starts again */
    if (qw > 1e-3f) f->q_acc = fq_normalize(fq_make(qw, ae.y * 0.5f / qw, -ae.x * 0.5f / qw, 0));
    else f->q_acc = fq_make(0, 1, 0, 0); /* upside down */
    if (f->mode == QT_FUSION_9D && mag && finite3(*mag)) {
        /* the turn about up by the heading h (the field's horizontal direction from north
         * toward east): (1 + cos h, 0, 0, sin h) normalized is (cos h/2, 0, 0, sin h/2). No
         * libm: the float path is +, -, *, / and sqrt only, exact in IEEE on every core, so
         * the M4F image computes what the host does to the bit */
        qt_vec3_t me = fq_rotate(f->q_acc, calib_mag(&f->set, *mag));
        float h2 = me.x * me.x + me.y * me.y, hn = sqrtf(h2);
        if (hn > 0) {
            float c = me.y / hn, sn = me.x / hn;
            f->q_mag = c > -1 + 1e-6f ? fq_normalize(fq_make(1 + c, 0, 0, sn)) : fq_make(0, 0, 0, 1);
        }
        f->mag_norm = sqrtf(h2 + me.z * me.z), f->mag_dip = atan2_fast(-me.z, hn), f->mag_ref = 1;
    }
    f->q = zq_mul(f->q_mag, f->q_acc);
}

/* Magnetometer heading correction (9D), in two stages. mag_judge: the field in E' (me, from
 * the body's field mb and the window's q_gyr qg) judged against the learned reference; 1 when
 * it may steer. */
static int mag_judge(qt_fusion_t *f, qt_vec3_t mb, qt_quat_t qg, float dt, qt_vec3_t *me_out)
{
    const qt_fusion_settings_t *s = &f->set;
    qt_vec3_t me = fq_rotate(fq_mul(f->q_acc, qg), mb);
    float h2 = me.x * me.x + me.y * me.y, norm = sqrtf(h2 + me.z * me.z);
    if (!(norm > 0)) return 0;
    float dip = atan2_fast(-me.z, sqrtf(h2));
    if (!f->mag_ref) f->mag_norm = norm, f->mag_dip = dip, f->mag_ref = 1;
    /* the dip is measured through the inclination: a body accelerating at the start (its first
     * sample off gravity's norm, start()) gave a first inclination off by tens of degrees, a dip
     * reference that the field failed by more than the tolerance once the inclination had settled,
     * and a heading that waited mag_new_time (20 s) for it (sim random, 0.2 m of translation: 9D
     * 5.8 deg, 33 deg off over the first 30 s). After such a start, while the inclination settles
     * (3 tau_acc), the reference's dip follows the field's with the inclination's own time
     * constant and is not judged (the norm still is). A still start keeps its first reference and
     * judges the dip from the first window: followed, an uncalibrated gyro's drifting tilt would
     * have been learned into it (the MPU-6050's random run: 7.3 -> 8.0 deg) */
    int settling = !f->mag_settled && (float)f->nc * dt < 3 * s->tau_acc;
    if (!f->mag_settled && !settling) f->mag_settled = 1;
    int dist = fabsf(norm - f->mag_norm) > s->mag_norm_tol * f->mag_norm || (!settling && fabsf(dip - f->mag_dip) > s->mag_dip_tol);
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
        float kn = dt / (s->mag_ref_tau + dt), kd = settling ? dt / (s->tau_acc + dt) : kn;
        f->mag_norm += (norm - f->mag_norm) * kn, f->mag_dip += (dip - f->mag_dip) * kd;
    }
    *me_out = me;
    return 1;
}

/* mag_turn: q_mag turned toward north by the field me; returns the turn made (unit, about up) */
static qt_quat_t mag_turn(qt_fusion_t *f, qt_vec3_t me, float dt)
{
    const qt_fusion_settings_t *s = &f->set;
    qt_vec3_t mh = zq_rotate(f->q_mag, me);
    float head = atan2_fast(mh.x, mh.y); /* from north toward east */
    /* the first tau_mag seconds average (fast start), then the time constant */
    float k = dt / s->tau_mag, k0 = 1.0f / (float)(f->nc < 1 ? 1 : f->nc);
    if ((float)f->nc * dt < s->tau_mag && k0 > k) k = k0;
    qt_quat_t d = fq_normalize(fq_make(1, 0, 0, 0.5f * k * head));
    f->q_mag = fq_normalize(zq_mul(d, f->q_mag));
    return d;
}

/* Rest: the window's mean gyro and accelerometer stay close to their low-passes for
 * rest_time; the low-passed gyro is then the bias. */
static void rest_step(qt_fusion_t *f, qt_vec3_t g, qt_vec3_t a, float dt) /* queues the rest's measurements */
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
        f->w.r[0] = s->bias_sigma_rest * s->bias_sigma_rest / kr;
        f->w.nmeas = 3; /* queued by rest_queue, applied one a stage (stage_run) */
        f->rest_n++;
    }
}

/* the rest's three measurements into the queue, just before they are applied (the hard iron's
 * stages use the queue's rows in between) */
static uint8_t rest_queue(qt_fusion_t *f, uint8_t next)
{
    qt_fusion_window_t *w = &f->w;
    if (!w->nmeas) return next;
    float y[3] = {f->rest_g.x, f->rest_g.y, f->rest_g.z};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) w->h[i][j] = i == j;
        w->y[i] = y[i], w->r[i] = w->r[0];
    }
    return ST_MEAS;
}

/* ---- the residual hard iron (9D) ----
 * A magnet fixed to the sensor adds a constant field in the body: m = R' B + hi, which no
 * world-frame test can tell from the Earth's field while the body holds still (the field is
 * steady, only wrong), and which turns with the body, so every heading it steers is off. Two
 * views of the same world field B, q_gyr q0 and q1 apart by D = R1' R0 (body 0 -> body 1), give
 * m1 - hi = D (m0 - hi): three equations (I - D) hi = m1 - D m0, linear in hi, as soon as the
 * body has turned by hi_turn (the anchor is then the new view; a view older than 2 s is
 * replaced, so that the gyro's drift between them stays small). A Kalman estimate of hi takes
 * them (noise hi_sigma); their normalized innovation, low-passed, far above its expected 3
 * says hi changed (a magnet attached or moved): the estimate's covariance is opened to
 * hi_sigma_new and it learns again within a few turns. While it is wrong, the field's norm
 * and dip are off and the heading correction waits (mag_judge). D comes from the gyro: while its
 * bias is unknown (before the first rest) the gyro turns a still body, and every still view would
 * "explain" the whole field as hard iron; so an equation's noise holds the turn's own uncertainty
 * too, |m0| sigma_b t over the pair's t seconds (sigma_b the bias's, from its Kalman filter). */
static int hard_iron_views(qt_fusion_t *f, qt_fusion_window_t *w)
{
    const qt_fusion_settings_t *s = &f->set;
    if (!f->hi_anchor || f->hi_t > 2.0f) {
        f->hi_m0 = w->mb, f->hi_q0 = w->qg, f->hi_t = 0, f->hi_anchor = 1;
        return 0;
    }
    f->hi_t += w->dt;
    qt_quat_t d = fq_mul(fq_conj(w->qg), f->hi_q0); /* body 0 -> body 1 for a world-fixed vector */
    float sh = 0.5f * (s->hi_turn < 1.5f ? s->hi_turn : 1.5f);
    sh -= sh * sh * sh * (1.0f / 6); /* sin of the half turn by its series (no libm: qt_fusion_align) */
    if (d.x * d.x + d.y * d.y + d.z * d.z < sh * sh) return 0;
    w->hd = d, w->hm0 = f->hi_m0, w->ht = f->hi_t; /* the pair, for hard_iron_equations */
    f->hi_m0 = w->mb, f->hi_q0 = w->qg, f->hi_t = 0;
    return 1;
}

/* the pair's three equations (I - D) hi = m1 - D m0 into the queue's rows */
static void hard_iron_equations(qt_fusion_window_t *w)
{
    qt_quat_t d = w->hd;
    float D[3][3] = {{1 - 2 * (d.y * d.y + d.z * d.z), 2 * (d.x * d.y - d.w * d.z), 2 * (d.x * d.z + d.w * d.y)},
                     {2 * (d.x * d.y + d.w * d.z), 1 - 2 * (d.x * d.x + d.z * d.z), 2 * (d.y * d.z - d.w * d.x)},
                     {2 * (d.x * d.z - d.w * d.y), 2 * (d.y * d.z + d.w * d.x), 1 - 2 * (d.x * d.x + d.y * d.y)}};
    float m0[3] = {w->hm0.x, w->hm0.y, w->hm0.z}, m1[3] = {w->mb.x, w->mb.y, w->mb.z};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) w->h[i][j] = (i == j) - D[i][j];
        w->y[i] = m1[i] - (D[i][0] * m0[0] + D[i][1] * m0[1] + D[i][2] * m0[2]);
    }
}

/* equations i0..i1-1 into the estimate while it learns; after the last, the tests: a
 * change (the views no longer fit the estimate) and no magnet (they fit zero) */
static void hard_iron_update(qt_fusion_t *f, qt_fusion_window_t *w, int i0, int i1)
{
    const qt_fusion_settings_t *s = &f->set;
    const float *P = f->bias_P;
    float sb2 = P[0] > P[1] ? (P[0] > P[2] ? P[0] : P[2]) : (P[1] > P[2] ? P[1] : P[2]);
    /* both views' noise, and the gyro's turn between them known to sigma_b t */
    float r = 2 * s->hi_sigma * s->hi_sigma + fv_dot(w->hm0, w->hm0) * sb2 * w->ht * w->ht;
    for (int i = i0; i < i1; i++) {
        float v = f->hi_learning ? kf3_update(&f->hi, f->hi_P, w->h[i], w->y[i], r) : -1;
        float v0 = w->y[i] * w->y[i] / r; /* the same equation if there were no magnet */
        w->hnis += v >= 0 ? v : v0, w->hnis0 += v0;
    }
    if (i1 < 3) return;
    f->hi_nis += 0.2f * (w->hnis - f->hi_nis);
    f->hi_nis0 += 0.2f * (w->hnis0 - f->hi_nis0);
    if (f->hi_nis > 12 && s->hi_sigma_new > 0) { /* 4 times the expected, over about five views: hi changed */
        float vn = s->hi_sigma_new * s->hi_sigma_new;
        f->hi_P[0] = f->hi_P[1] = f->hi_P[2] = vn, f->hi_P[3] = f->hi_P[4] = f->hi_P[5] = 0;
        f->hi_nis = 3, f->hi_learning = 1, f->hi_resets++;
    } else if (f->hi_learning && f->hi_nis0 < 4) {
        /* no magnet explains the views as well (a field that varies in the world, not in the
         * body, set the learning off): back to the calibration's zero */
        float v0 = s->hi_sigma0 * s->hi_sigma0;
        f->hi = fv_make(0, 0, 0), f->hi_learning = 0;
        f->hi_P[0] = f->hi_P[1] = f->hi_P[2] = v0, f->hi_P[3] = f->hi_P[4] = f->hi_P[5] = 0;
    }
}

/* The field to steer by: less the learned hard iron when it explains the views four times
 * better than none (a magnet, not a field that varies in the world); 0 while that estimate is
 * still too uncertain (an axis beyond 10 hi_sigma0, 1 uT) to steer by. */
static int hard_iron_field(const qt_fusion_t *f, qt_vec3_t mb, qt_vec3_t *out)
{
    *out = mb;
    if (!f->hi_learning || !(4 * f->hi_nis < f->hi_nis0)) return 1;
    float v = 100 * f->set.hi_sigma0 * f->set.hi_sigma0;
    *out = fv_sub(mb, f->hi);
    return f->hi_P[0] < v && f->hi_P[1] < v && f->hi_P[2] < v;
}

/* ---- the correction, in stages ----
 * A window closes every corr_every samples (close_window keeps its sums and the estimate at its
 * end); the correction from it then runs one stage a sample (more when windows are short)
 * during the next window, from the sample after the closing one (stage_schedule), so that no
 * sample pays for a whole correction, nor for a close and a stage: the window's means,
 * rest, the low-pass and inclination, its turn, the field judged and its heading turn (9D), the
 * bias's prediction and its motion measurement (its inputs, then its eight low-passes in two
 * halves), then one scalar bias update a stage; in 9D before the heading, the residual hard
 * iron (a pair of views, their equations, then one equation a stage). Each stage works on the closed window's values; a turn of the frame (inclination,
 * heading) is applied to q and to the sums of the window under way from the left, where it
 * acts: the estimate it would be had the correction been made at the window's end. */
/* q_mag q_acc: I -> ENU */
static qt_quat_t frame(const qt_fusion_t *f) { return f->mode == QT_FUSION_9D ? zq_mul(f->q_mag, f->q_acc) : f->q_acc; }

/* the frame turned by d (unit, in ENU) from the left: the estimate and the open window's sum */
static void turn(qt_fusion_t *f, qt_quat_t d)
{
    f->q = fq_mul(d, f->q);
    f->acc_sum = fq_rotate(d, f->acc_sum);
}
static void turn_up(qt_fusion_t *f, qt_quat_t d) /* the same for a turn about up */
{
    f->q = zq_mul(d, f->q);
    f->acc_sum = zq_rotate(d, f->acc_sum);
}

static void close_window(qt_fusion_t *f, const qt_vec3_t *mag)
{
    qt_fusion_window_t *w = &f->w;
    w->sum = f->acc_sum, w->q = f->q, w->n = f->sum_n, w->out = f->sum_out, w->dt = f->sum_dt;
    w->has_mag = f->mode == QT_FUSION_9D && mag;
    if (w->has_mag) w->mag = *mag;
    f->acc_sum = fv_make(0, 0, 0), f->sum_n = 0, f->sum_out = 0, f->sum_dt = 0;
    f->stage = ST_MEANS;
}

/* the first half of the motion measurement's low-passes (k0 = 0) or the second (k0 = 4) */
static void bias_lp(qt_fusion_t *f, int k0)
{
    qt_fusion_window_t *w = &f->w;
    for (int k = k0; k < k0 + 4; k++) {
        if (!f->lpR_on) lp_hold(f->lpR_s[k], w->in[k]);
        w->in[k] = lp_run(f->lp_g, f->lpR_s[k], w->in[k]);
    }
}

__attribute__((noinline)) static uint8_t stage_run(qt_fusion_t *f, uint8_t st)
{
    const qt_fusion_settings_t *s = &f->set;
    qt_fusion_window_t *w = &f->w;
    float dt = w->dt;
    switch (st) {
    case ST_MEANS: {
        int used = w->n - (f->mode == QT_FUSION_GYRO ? 0 : w->out);
        qt_vec3_t mean = fv_scale(w->sum, 1.0f / (float)(used > 0 ? used : 1));
        qt_quat_t c = fq_conj(frame(f)); /* the frame of the window's end: no stage has turned it yet */
        w->qg = fq_mul(c, w->q);
        /* rest is judged on the body-frame mean, which is the ENU mean turned back by q at the
         * window's end, to within the window's turn (a degree at most while the gyro reads still) */
        if (f->mode == QT_FUSION_GYRO) w->ab = w->ai = mean;
        else w->ai = fq_rotate(c, mean), w->ab = fq_rotate(fq_conj(w->qg), w->ai);
        w->used = (uint16_t)used, w->impact = w->out > 0;
        float as = w->ai.x + w->ai.y + w->ai.z + w->ab.x + (w->has_mag ? w->mag.x + w->mag.y + w->mag.z : 0);
        w->ok = as - as == 0;
        return ST_REST;
    }
    case ST_REST: {
        f->nc++;
        /* the window's mean gyro from the rotation it made: 2 vec(q0* q) / dt + bias */
        qt_quat_t dq = fq_mul(fq_conj(f->q_win), w->qg);
        if (dq.w < 0) dq = fq_neg(dq);
        qt_vec3_t gmean = fv_add(fv_make(2 * dq.x / dt, 2 * dq.y / dt, 2 * dq.z / dt), f->bias);
        f->q_win = w->qg;
        /* rest is judged on the body-frame mean: the inertial frame turns against a resting
         * body at the bias's rate (7 deg/s from an uncalibrated MPU-6050 moves gravity there
         * by 0.6 m/s^2 within the rest low-pass's lag) */
        float was = f->rest_t;
        w->nmeas = 0;
        if (w->ok && w->used > 0 && !w->impact) rest_step(f, gmean, w->ab, dt);
        else if (w->ok) f->rest_t = 0; /* a zero, saturated or impact sample is no rest */
        else f->bad_windows++;
        /* a rest just established: the window's mean is gravity and the bias is known, so the
         * low-pass restarts there (what drifted before, at the unknown bias, is dropped at
         * once instead of over tau_acc) */
        w->settled = was < s->rest_time && f->rest_t >= s->rest_time;
        if (f->mode == QT_FUSION_GYRO || !w->ok || w->used == 0) /* nothing to steer by: the low-pass holds */
            return rest_queue(f, ST_NONE);
        return ST_LP;
    }
    case ST_LP: {
        if (!f->started) start(f, w->ai, dt); /* the first usable window aligns at once */
        if (fabsf(dt - f->lp_dt) > 0.1f * f->lp_dt) lp_design(f, dt);
        if (w->settled) lp_hold(f->lp_s[0], w->ai.x), lp_hold(f->lp_s[1], w->ai.y), lp_hold(f->lp_s[2], w->ai.z);
        f->acc_lp = fv_make(lp_run(f->lp_g, f->lp_s[0], w->ai.x), lp_run(f->lp_g, f->lp_s[1], w->ai.y),
                            lp_run(f->lp_g, f->lp_s[2], w->ai.z));
        /* inclination: the turn that aligns the filtered vector with up */
        qt_vec3_t ae = fv_normalize(fq_rotate(f->q_acc, f->acc_lp));
        float qw = sqrtf((ae.z + 1) * 0.5f), h = qw > 1e-3f ? 0.5f / qw : 0;
        w->qc = fq_make(qw, ae.y * h, -ae.x * h, 0);
        w->corr = fv_make(2 * w->qc.x, 2 * w->qc.y, 0); /* its rotation vector, frame E' */
        return qw > 1e-3f ? ST_TURN : w->has_mag ? ST_HI : ST_BIAS;
    }
    case ST_TURN:
        f->q_acc = fq_normalize(fq_mul(w->qc, f->q_acc));
        /* in ENU the turn is q_mag qc q_mag*: its axis, horizontal, turned about up by q_mag (the
         * identity outside 9D) */
        if (f->mode == QT_FUSION_9D) {
            qt_vec3_t ax = zq_rotate(f->q_mag, fv_make(w->qc.x, w->qc.y, 0));
            turn(f, fq_make(w->qc.w, ax.x, ax.y, 0));
        } else {
            turn(f, w->qc);
        }
        return w->has_mag ? ST_HI : ST_BIAS;
    case ST_HI: /* the residual hard iron: a new pair of views, its equations, one equation a stage */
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
        /* the heading correction is not fed to the bias: a magnetic disturbance that slips
         * through would turn into a gyro bias */
        qt_vec3_t m;
        int known = hard_iron_field(f, w->mb, &m);
        return mag_judge(f, m, w->qg, dt, &w->me) && known ? ST_HEAD : ST_BIAS;
    }
    case ST_HEAD:
        turn_up(f, mag_turn(f, w->me, dt));
        return ST_BIAS;
    case ST_BIAS: {
        /* motion bias (after VQF): a bias error e turns q_gyr by e dt in the body frame, which
         * the inclination corrections undo through the accelerometer's low-pass: corr / dt =
         * LP(R (b_hat - b)) in E' (rows x, y; R = body -> E'). So LP(R b_hat) - corr / dt
         * measures LP(R) b, with the low-pass the accelerometer's (the measurement's lag
         * modelled, not ignored). Not at rest (the rest measures it better), and not while
         * aligning. */
        bias_predict(f, dt);
        if (!(f->rest_t < s->rest_time && (float)f->nc * dt > 2 * s->tau_acc)) {
            f->lpR_on = 0; /* started afresh after a rest */
            return rest_queue(f, ST_NONE);
        }
        qt_quat_t r = fq_mul(f->q_acc, w->qg);
        float *in = w->in; /* rows x and y of R, in the body, and R b_hat */
        in[0] = 1 - 2 * (r.y * r.y + r.z * r.z), in[1] = 2 * (r.x * r.y - r.w * r.z), in[2] = 2 * (r.x * r.z + r.w * r.y);
        in[3] = 2 * (r.x * r.y + r.w * r.z), in[4] = 1 - 2 * (r.x * r.x + r.z * r.z), in[5] = 2 * (r.y * r.z - r.w * r.x);
        in[6] = in[0] * f->bias.x + in[1] * f->bias.y + in[2] * f->bias.z;
        in[7] = in[3] * f->bias.x + in[4] * f->bias.y + in[5] * f->bias.z;
        return ST_BIAS2;
    }
    case ST_BIAS2:
        bias_lp(f, 0);
        return ST_BIAS3;
    case ST_BIAS3: {
        bias_lp(f, 4);
        f->lpR_on = 1;
        /* sigma_motion is the noise of a 40 ms window's measurement; the noise is correlated
         * over the low-pass (seconds), so a longer window's measurement is worth as many
         * 40 ms ones as it spans: the information per second does not depend on corr_rate */
        float r2 = s->bias_sigma_motion * s->bias_sigma_motion * (0.04f / dt);
        for (int j = 0; j < 3; j++) w->h[0][j] = w->in[j], w->h[1][j] = w->in[3 + j];
        w->y[0] = w->in[6] - w->corr.x / dt, w->y[1] = w->in[7] - w->corr.y / dt;
        w->r[0] = w->r[1] = r2;
        w->nmeas = 2;
        return ST_MEAS;
    }
    default: { /* ST_MEAS + i: the i-th queued measurement */
        int i = st - ST_MEAS;
        bias_update(f, w->h[i], w->y[i], w->r[i]);
        return i + 1 < w->nmeas ? (uint8_t)(st + 1) : ST_NONE;
    }
    }
}

/* samples per correction window for a sample interval dt, and stages per sample: the stages of a
 * correction fit in the window's samples */
static uint16_t window_for(const qt_fusion_settings_t *s, float dt)
{
    float r = s->corr_rate > 0 ? s->corr_rate : 25;
    int k = (int)(1.0f / (dt * r));
    return (uint16_t)(k < 1 ? 1 : k > 64 ? 64 : k);
}
static void window_size(qt_fusion_t *f, float dt)
{
    f->corr_every = window_for(&f->set, dt);
    stage_schedule(f->corr_every, st_max[f->mode], &f->per_sample, &f->close_skip);
}

/* the window's end (its close, the rate checked) and the correction's stages: out of line, so that
 * a sample's own work (step) makes no call at all (no registers to save; a tail call) */
__attribute__((noinline)) static int window_tail(qt_fusion_t *f, const qt_vec3_t *mag)
{
    if (f->sum_n >= f->corr_every) {
        while (f->stage) f->stage = stage_run(f, f->stage); /* the last one's, if still pending */
        /* the sample rate changed (the window's size off by a quarter: more than jitter) */
        uint16_t want = window_for(&f->set, f->sum_dt / (float)f->sum_n), now = f->corr_every;
        if ((want > now ? want - now : now - want) * 4 >= (now > 4 ? now : 4)) window_size(f, f->sum_dt / (float)f->sum_n);
        close_window(f, mag);
        if (f->close_skip) return 0; /* its stages start with the next sample */
    }
    for (int j = 0; j < f->per_sample && f->stage; j++) f->stage = stage_run(f, f->stage);
    return 0;
}

/* One sample, its input checked (and calibrated, qt_fusion_update): the gyro's step and the
 * accelerometer into the window, then window_tail when a window closes or a stage is pending.
 * Inlined into the fast entry and the slow one. */
static inline __attribute__((always_inline)) int step(qt_fusion_t *f, qt_vec3_t gyr, qt_vec3_t acc,
                                                     const qt_vec3_t *mag, float dt)
{
    f->n++;
    /* the hot path is written out in scalars: per sample it is all the filter does */
    /* Tait: q = q exp((w - b) dt / 2) by its series (|w dt| << 1): q_gyr's step, which the
     * corrections' factors to its left leave as it is */
    float h = dt * 0.5f;
    float wx = (gyr.x - f->bias.x) * h, wy = (gyr.y - f->bias.y) * h, wz = (gyr.z - f->bias.z) * h;
    float t2 = wx * wx + wy * wy + wz * wz, c = 1 - 0.5f * t2, sc = 1 - t2 * (1.0f / 6);
    wx *= sc, wy *= sc, wz *= sc;
    qt_quat_t p = f->q;
    float qw = p.w * c - p.x * wx - p.y * wy - p.z * wz;
    float qx = p.w * wx + p.x * c + p.y * wz - p.z * wy;
    float qy = p.w * wy - p.x * wz + p.y * c + p.z * wx;
    float qz = p.w * wz + p.x * wy - p.y * wx + p.z * c;
    /* kept unit at every step, by the first-order step of 1/sqrt: |q|^2 = 1 + e becomes 1 + O(e^2),
     * no root, no division. Rounding moves |q| by ~1e-7 a step, and a reader's 2 acos(w)
     * would make an angle of 2 sqrt(2e) out of it: 0.05 deg after 10 steps */
    float k = 1.5f - 0.5f * (qw * qw + qx * qx + qy * qy + qz * qz);
    qw *= k, qx *= k, qy *= k, qz *= k;
    f->q.w = qw, f->q.x = qx, f->q.y = qy, f->q.z = qz;
    if (f->mode == QT_FUSION_GYRO) {
        f->acc_sum.x += acc.x, f->acc_sum.y += acc.y, f->acc_sum.z += acc.z; /* in the body: rest only */
    } else {
        /* accelerometer into ENU (the frame's turns follow it: turn()): a + w t + u x t, t = 2 u x a */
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
    return ++f->sum_n >= f->corr_every || f->stage ? window_tail(f, mag) : 0;
}

/* the first sample (the window's size, the alignment) and calibrated sensors */
__attribute__((noinline)) static int update_slow(qt_fusion_t *f, qt_vec3_t gyr, qt_vec3_t acc, const qt_vec3_t *mag,
                                                 float dt)
{
    const qt_fusion_settings_t *s = &f->set;
    if (f->acc_cal) acc = calib_acc(s, f->acc_cal == 2, acc);
    if (f->axes) gyr = gyro_axes(s->gyro_matrix, gyr);
    if (!f->corr_every) {
        if (!f->started && f->mode != QT_FUSION_GYRO && finite3(acc) && usable(f, acc)) start(f, acc, 0);
        window_size(f, dt);
        f->q_win = fq_mul(fq_conj(frame(f)), f->q);
    }
    return step(f, gyr, acc, mag, dt);
}

int qt_fusion_update(qt_fusion_t *f, qt_vec3_t gyr, qt_vec3_t acc, const qt_vec3_t *mag, float dt)
{
    /* the gyro is checked here (NaN and infinities propagate through the sum); the
     * accelerometer and magnetometer at the correction, where a bad window is dropped. dt in
     * (0, 1) as one test: dt (1 - dt) > 0 fails for dt <= 0, dt >= 1, infinities and NaN */
    float gm = f->set.gyro_max; /* NaN fails the comparisons too */
    if (!(fabsf(gyr.x) <= gm && fabsf(gyr.y) <= gm && fabsf(gyr.z) <= gm) || !(dt * (1 - dt) > 0)) return QT_EINVAL;
    if (__builtin_expect(f->acc_cal || f->axes || !f->corr_every, 0))
        return update_slow(f, gyr, acc, mag, dt); /* a tail call: the arguments stay where they are */
    return step(f, gyr, acc, mag, dt);
}

qt_quat_t qt_fusion_quat(const qt_fusion_t *f) { return f->q; }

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
    x->hi_var_q16 = fix((double)s->hi_sigma * s->hi_sigma, q16), x->hi_var0_q16 = fix((double)s->hi_sigma0 * s->hi_sigma0, q16);
    x->hi_var_new_q16 = fix((double)s->hi_sigma_new * s->hi_sigma_new, q16);
    double ht = 0.5 * (s->hi_turn < 1.5f ? s->hi_turn : 1.5f);
    x->hi_turn_q30 = fix(ht - ht * ht * ht / 6, q30); /* as the float path's series */
    for (int k = 0; k < 3; k++) {
        x->acc_offset_q16[k] = fix(s->acc_offset[k], q16);
        x->acc_scale_q30[k] = fix(s->acc_scale[k], q30), x->acc_cross_q30[k] = fix(s->acc_cross[k], q30);
        x->gyro_bias_q24[k] = fix(s->gyro_bias[k], q24);
    }
    for (int k = 0; k < 9; k++) x->gyro_matrix_q30[k] = fix(s->gyro_matrix[k], q30);
}
