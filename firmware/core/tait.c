/* Tait integrator: float and double from one body (tait_impl.inc), fixed point below. */
#include "qtrack/tait.h"
#include "qtrack/err.h"

static const char *const method_names[QT_TAIT_METHOD_COUNT] = {"first", "rk4", "exp", "coning2",
                                                               "coning3"};

int qt_tait_method_parse(const char *name, qt_tait_method_t *m)
{
    if (!name) return QT_EINVAL;
    for (int i = 0; i < QT_TAIT_METHOD_COUNT; i++) {
        const char *a = name, *b = method_names[i];
        while (*a && *a == *b) a++, b++;
        if (*a == '\0' && *b == '\0') {
            *m = (qt_tait_method_t)i;
            return QT_OK;
        }
    }
    return QT_EINVAL;
}

const char *qt_tait_method_name(qt_tait_method_t m)
{
    return (unsigned)m < QT_TAIT_METHOD_COUNT ? method_names[m] : "?";
}

unsigned qt_tait_group_len(qt_tait_method_t m)
{
    return m == QT_TAIT_CONING2 ? 2u : m == QT_TAIT_CONING3 ? 3u : 1u;
}

#define R float
#define Q qt_quat_t
#define V qt_vec3_t
#define S qt_tait_t
#define T(n) qt_tait_##n
#define QF(n) qt_quat_##n
#define VF(n) qt_vec3_##n
#include "tait_impl.inc"
#undef R
#undef Q
#undef V
#undef S
#undef T
#undef QF
#undef VF

#define R double
#define Q qt_quatd_t
#define V qt_vec3d_t
#define S qt_taitd_t
#define T(n) qt_taitd_##n
#define QF(n) qt_quatd_##n
#define VF(n) qt_vec3d_##n
#include "tait_impl.inc"

/* ---- fixed point (Q1.30) ---- */


int qt_taitx_init(qt_taitx_t *s, qt_tait_method_t m, qt_qfix_t q0)
{
    int rc = QT_OK;
    if (m >= QT_TAIT_METHOD_COUNT || m == QT_TAIT_RK4) m = QT_TAIT_EXP, rc = QT_EINVAL;
    s->method = m;
    if (qt_qfix_normalize(q0, &s->q) != QT_OK) rc = QT_EINVAL;
    s->base = s->q;
    s->n = 0;
    s->sat = 0;
    return rc;
}

int32_t qt_taitx_rate_to_inc(int32_t w_q24, uint32_t dt_us)
{
    /* Q24 * us * 2^6 / 1e6 = Q30 rad: divide by 15625, rounding half away from zero */
    int64_t p = (int64_t)w_q24 * (int64_t)dt_us;
    int64_t q = p >= 0 ? (p + 7812) / 15625 : -((-p + 7812) / 15625);
    return qt_fix_sat32(q);
}

/* Cross product of two Q1.30 vectors (components <= 1 rad) in Q30, rounded. */
static void cross30(qt_vfix_t a, qt_vfix_t b, int64_t c[3])
{
    c[0] = qt_fix_rshr(qt_fix_mul64(a.y, b.z) - qt_fix_mul64(a.z, b.y), 30);
    c[1] = qt_fix_rshr(qt_fix_mul64(a.z, b.x) - qt_fix_mul64(a.x, b.z), 30);
    c[2] = qt_fix_rshr(qt_fix_mul64(a.x, b.y) - qt_fix_mul64(a.y, b.x), 30);
}

/* k (Q31 fraction < 1) * v (Q30) -> Q30 */
static int64_t kmul(int64_t v, int64_t k31) { return qt_fix_rshr(v * k31, 31); }

#define K_2_3 1431655765   /* 2/3  in Q31 */
#define K_9_20 966367642   /* 9/20 in Q31 */
#define K_27_40 1449551462 /* 27/40 in Q31 */

static void group_rotvec_fix(const qt_vfix_t *d, unsigned n, int64_t r[3])
{
    int64_t c[3], c2[3];
    r[0] = d[0].x, r[1] = d[0].y, r[2] = d[0].z;
    if (n == 1) return;
    r[0] += d[1].x, r[1] += d[1].y, r[2] += d[1].z;
    if (n == 2) {
        cross30(d[0], d[1], c);
        for (int i = 0; i < 3; i++) r[i] += kmul(c[i], K_2_3);
        return;
    }
    r[0] += d[2].x, r[1] += d[2].y, r[2] += d[2].z;
    cross30(d[0], d[2], c);
    qt_vfix_t diff = {d[2].x - d[0].x, d[2].y - d[0].y, d[2].z - d[0].z}; /* |.| <= 2^31 - 1 */
    cross30(d[1], diff, c2);
    for (int i = 0; i < 3; i++) r[i] += kmul(c[i], K_9_20) + kmul(c2[i], K_27_40);
}

static int32_t clamp_inc(int32_t v, uint32_t *clamped)
{
    if (v > QT_TAITX_INC_MAX) return *clamped = 1, QT_TAITX_INC_MAX;
    if (v < -QT_TAITX_INC_MAX) return *clamped = 1, -QT_TAITX_INC_MAX;
    return v;
}

void qt_taitx_update_inc(qt_taitx_t *s, qt_vfix_t d)
{
    uint32_t clamped = 0;
    d.x = clamp_inc(d.x, &clamped);
    d.y = clamp_inc(d.y, &clamped);
    d.z = clamp_inc(d.z, &clamped);
    qt_qfix_t dq, q = s->q;
    switch (s->method) {
    case QT_TAIT_FIRST: {
        /* q + 1/2 q (0, d): product in Q60, halved -> Q30 is >> 31 */
        int64_t w = -qt_fix_mul64(q.x, d.x) - qt_fix_mul64(q.y, d.y) - qt_fix_mul64(q.z, d.z);
        int64_t x = qt_fix_mul64(q.w, d.x) + qt_fix_mul64(q.y, d.z) - qt_fix_mul64(q.z, d.y);
        int64_t y = qt_fix_mul64(q.w, d.y) - qt_fix_mul64(q.x, d.z) + qt_fix_mul64(q.z, d.x);
        int64_t z = qt_fix_mul64(q.w, d.z) + qt_fix_mul64(q.x, d.y) - qt_fix_mul64(q.y, d.x);
        qt_qfix_t p = {qt_fix_sat32(q.w + qt_fix_rshr(w, 31)), qt_fix_sat32(q.x + qt_fix_rshr(x, 31)),
                       qt_fix_sat32(q.y + qt_fix_rshr(y, 31)), qt_fix_sat32(q.z + qt_fix_rshr(z, 31))};
        (void)qt_qfix_normalize(p, &s->q);
        break;
    }
    case QT_TAIT_CONING2:
    case QT_TAIT_CONING3: {
        int64_t r[3];
        s->inc[s->n++] = d;
        group_rotvec_fix(s->inc, s->n, r);
        if (qt_qfix_from_rotvec64(r, &dq) != QT_OK) clamped = 1;
        (void)qt_qfix_normalize(qt_qfix_mul(s->base, dq), &s->q);
        if (s->n == qt_tait_group_len(s->method)) {
            s->base = s->q;
            s->n = 0;
        }
        break;
    }
    case QT_TAIT_EXP:
    default:
        if (qt_qfix_from_rotvec(d, &dq) != QT_OK) clamped = 1;
        (void)qt_qfix_normalize(qt_qfix_mul(q, dq), &s->q);
        break;
    }
    s->sat += clamped;
}

void qt_taitx_update_rate(qt_taitx_t *s, qt_vfix_t w, uint32_t dt_us)
{
    qt_vfix_t d = {qt_taitx_rate_to_inc(w.x, dt_us), qt_taitx_rate_to_inc(w.y, dt_us),
                   qt_taitx_rate_to_inc(w.z, dt_us)};
    qt_taitx_update_inc(s, d);
}
