/* Fixed-point quaternion algebra (Q1.30), integer only. */
#include "qtrack/qfix.h"
#include "qtrack/err.h"

/* Round-to-nearest arithmetic shift right (ties toward +inf) of a signed value. */

int32_t qt_fix_sat32(int64_t v)
{
    if (v > INT32_MAX) return INT32_MAX;
    if (v < INT32_MIN) return INT32_MIN;
    return (int32_t)v;
}

int32_t qt_fix_mul30(int32_t a, int32_t b) { return qt_fix_sat32(qt_fix_rshr(qt_fix_mul64(a, b), 30)); }

qt_qfix_t qt_qfix_identity(void)
{
    qt_qfix_t q = {QT_Q30_ONE, 0, 0, 0};
    return q;
}

/* a0 b0 +- a1 b1 +- a2 b2 +- a3 b3, each product >> 2 first (s_k = 1 adds, 0 subtracts); Q58.
 * Inlined where the compiler allows, so that the constant signs fold. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline int64_t dot4_sh2(int32_t a0, int32_t b0, int s1, int32_t a1, int32_t b1, int s2, int32_t a2,
                               int32_t b2, int s3, int32_t a3, int32_t b3)
{
    int64_t p1 = qt_fix_mul64(a1, b1) >> 2, p2 = qt_fix_mul64(a2, b2) >> 2, p3 = qt_fix_mul64(a3, b3) >> 2;
    return (qt_fix_mul64(a0, b0) >> 2) + (s1 ? p1 : -p1) + (s2 ? p2 : -p2) + (s3 ? p3 : -p3);
}

qt_qfix_t qt_qfix_mul(qt_qfix_t a, qt_qfix_t b)
{
    /* Each product is Q2.60 and up to 2^62; four of them may overflow int64, so each is
     * taken to Q58 first (the 2 bits lost are 2^-28 of an output LSB). */
    int64_t w = dot4_sh2(a.w, b.w, 0, a.x, b.x, 0, a.y, b.y, 0, a.z, b.z);
    int64_t x = dot4_sh2(a.w, b.x, 1, a.x, b.w, 1, a.y, b.z, 0, a.z, b.y);
    int64_t y = dot4_sh2(a.w, b.y, 0, a.x, b.z, 1, a.y, b.w, 1, a.z, b.x);
    int64_t z = dot4_sh2(a.w, b.z, 1, a.x, b.y, 0, a.y, b.x, 1, a.z, b.w);
    qt_qfix_t r = {qt_fix_sat32(qt_fix_rshr(w, 28)), qt_fix_sat32(qt_fix_rshr(x, 28)), qt_fix_sat32(qt_fix_rshr(y, 28)),
                   qt_fix_sat32(qt_fix_rshr(z, 28))};
    return r;
}

qt_qfix_t qt_qfix_conj(qt_qfix_t q)
{
    qt_qfix_t r = {q.w, qt_fix_sat32(-(int64_t)q.x), qt_fix_sat32(-(int64_t)q.y),
                   qt_fix_sat32(-(int64_t)q.z)};
    return r;
}

qt_qfix_t qt_qfix_neg(qt_qfix_t q)
{
    qt_qfix_t r = {qt_fix_sat32(-(int64_t)q.w), qt_fix_sat32(-(int64_t)q.x),
                   qt_fix_sat32(-(int64_t)q.y), qt_fix_sat32(-(int64_t)q.z)};
    return r;
}

int64_t qt_qfix_dot(qt_qfix_t a, qt_qfix_t b)
{
    /* Q58 sum (see mul), returned as Q60 saturated: the sign is what callers use. */
    int64_t s = dot4_sh2(a.w, b.w, 1, a.x, b.x, 1, a.y, b.y, 1, a.z, b.z);
    if (s > INT64_MAX / 4) return INT64_MAX;
    if (s < INT64_MIN / 4) return INT64_MIN;
    return s * 4;
}

qt_qfix_t qt_qfix_hemi(qt_qfix_t q, qt_qfix_t ref) { return qt_qfix_dot(q, ref) < 0 ? qt_qfix_neg(q) : q; }

uint32_t qt_fix_isqrt64(uint64_t v)
{
    /* Bit-by-bit (digit) method: 32 steps, no multiply or divide. */
    uint64_t res = 0, bit = (uint64_t)1 << 62;
    while (bit > v) bit >>= 2;
    while (bit) {
        if (v >= res + bit) {
            v -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return (uint32_t)res;
}

/* Sum of squares of four Q1.30 values: Q2.60 in uint64 (< 4 * 2^62, no overflow). */
static uint64_t sumsq4(int32_t a, int32_t b, int32_t c, int32_t d)
{
    return (uint64_t)qt_fix_mul64(a, a) + (uint64_t)qt_fix_mul64(b, b) + (uint64_t)qt_fix_mul64(c, c) +
           (uint64_t)qt_fix_mul64(d, d);
}

/* Near-unit path: with s = 2^60 (1 + d), 1/sqrt(1 + d) = 1 - d/2 + O(d^2). Exact to
 * 2^-32 when |d| < 2^-16. Returns the factor in Q32. */
static int64_t rsqrt_near1_q32(uint64_t s)
{
    int64_t d = (int64_t)(s - ((uint64_t)1 << 60)); /* Q60 */
    /* 3/8 d^2 term: d in Q60 -> Q32 is d >> 28; square >> 32 stays Q32 */
    int64_t d32 = qt_fix_rshr(d, 28);
    int64_t quad = (3 * ((d32 * d32) >> 32)) >> 3;
    return ((int64_t)1 << 32) - qt_fix_rshr(d, 29) + quad;
}

static int near1(uint64_t s)
{
    uint64_t one = (uint64_t)1 << 60, tol = (uint64_t)1 << 45; /* |d| < 2^-15 */
    return s > one - tol && s < one + tol;
}

/* General path: 1/sqrt(s / 2^60) to about 2^-29 relative, as a Q31 mantissa y and a
 * power of two: factor = y * 2^e. Newton on 1/sqrt(M), M in [1, 4). */
static int32_t rsqrt_general(uint64_t s, int *e)
{
    int k = 0; /* s = m * 4^k with m in [2^60, 2^62) */
    while (s >= ((uint64_t)1 << 62)) s >>= 2, k++;
    while (s < ((uint64_t)1 << 60)) s <<= 2, k--;
    int64_t m29 = (int64_t)(s >> 31);                           /* M in Q29, [2^29, 2^31) */
    int64_t y = (((int64_t)7 << 31) - (m29 << 2)) / 6;         /* chord of 1/sqrt on [1,4], Q31 */
    if (y > ((int64_t)1 << 31)) y = (int64_t)1 << 31;
    if (y < ((int64_t)1 << 30)) y = (int64_t)1 << 30;
    for (int it = 0; it < 6; it++) {
        int64_t y2 = (y * y) >> 31;                             /* Q31 */
        int64_t my2 = (m29 * y2) >> 29;                         /* Q31 */
        int64_t half = (((int64_t)3 << 31) - my2) >> 1;         /* Q31 */
        y = (y * half) >> 31;
    }
    *e = -k;
    return (int32_t)(y > INT32_MAX ? INT32_MAX : y);
}

static qt_qfix_t scale_q32(qt_qfix_t q, int64_t f32)
{
    qt_qfix_t r = {qt_fix_sat32(qt_fix_rshr((int64_t)q.w * f32, 32)), qt_fix_sat32(qt_fix_rshr((int64_t)q.x * f32, 32)),
                   qt_fix_sat32(qt_fix_rshr((int64_t)q.y * f32, 32)), qt_fix_sat32(qt_fix_rshr((int64_t)q.z * f32, 32))};
    return r;
}

static int32_t scale_exp(int32_t v, int32_t y31, int e)
{
    int64_t p = qt_fix_mul64(v, y31); /* Q(30+31) */
    int sh = 31 - e;
    if (sh <= 0) return qt_fix_sat32(p * ((int64_t)1 << (-sh > 30 ? 30 : -sh))); /* no shift of a negative */
    if (sh >= 63) return 0;
    return qt_fix_sat32(qt_fix_rshr(p, (unsigned)sh));
}

int qt_qfix_normalize(qt_qfix_t q, qt_qfix_t *out)
{
    uint64_t s = sumsq4(q.w, q.x, q.y, q.z);
    if (s == 0) {
        *out = qt_qfix_identity();
        return QT_EINVAL;
    }
    if (!near1(s)) {
        /* coarse scale first, then the exact near-unit step below refines it */
        int e;
        int32_t y = rsqrt_general(s, &e);
        qt_qfix_t c = {scale_exp(q.w, y, e), scale_exp(q.x, y, e), scale_exp(q.y, y, e),
                       scale_exp(q.z, y, e)};
        q = c;
        s = sumsq4(q.w, q.x, q.y, q.z);
    }
    *out = scale_q32(q, rsqrt_near1_q32(s));
    return QT_OK;
}

qt_vfix_t qt_qfix_rotate(qt_qfix_t q, qt_vfix_t v)
{
    /* v' = v + w t + u x t, t = 2 u x v. |u| <= 1 (Q30), |v| < 2^30 raw: t in Q(n+30)
     * is < 2^62; it is carried in Q(n+1) (< 2^32) so that the second products fit int64,
     * and only the final sum is rounded to Qn. */
    int64_t tx = qt_fix_rshr(2 * (qt_fix_mul64(q.y, v.z) - qt_fix_mul64(q.z, v.y)), 29);
    int64_t ty = qt_fix_rshr(2 * (qt_fix_mul64(q.z, v.x) - qt_fix_mul64(q.x, v.z)), 29);
    int64_t tz = qt_fix_rshr(2 * (qt_fix_mul64(q.x, v.y) - qt_fix_mul64(q.y, v.x)), 29);
    int64_t ox = ((int64_t)v.x * 2) + qt_fix_rshr(qt_fix_mul64x(q.w, tx), 30) +
                 qt_fix_rshr(qt_fix_mul64x(q.y, tz) - qt_fix_mul64x(q.z, ty), 30);
    int64_t oy = ((int64_t)v.y * 2) + qt_fix_rshr(qt_fix_mul64x(q.w, ty), 30) +
                 qt_fix_rshr(qt_fix_mul64x(q.z, tx) - qt_fix_mul64x(q.x, tz), 30);
    int64_t oz = ((int64_t)v.z * 2) + qt_fix_rshr(qt_fix_mul64x(q.w, tz), 30) +
                 qt_fix_rshr(qt_fix_mul64x(q.x, ty) - qt_fix_mul64x(q.y, tx), 30);
    qt_vfix_t r = {qt_fix_sat32(qt_fix_rshr(ox, 1)), qt_fix_sat32(qt_fix_rshr(oy, 1)), qt_fix_sat32(qt_fix_rshr(oz, 1))};
    return r;
}

qt_mfix_t qt_qfix_to_mat(qt_qfix_t q)
{
    int64_t xx = qt_fix_mul64(q.x, q.x), yy = qt_fix_mul64(q.y, q.y), zz = qt_fix_mul64(q.z, q.z);
    int64_t xy = qt_fix_mul64(q.x, q.y), xz = qt_fix_mul64(q.x, q.z), yz = qt_fix_mul64(q.y, q.z);
    int64_t wx = qt_fix_mul64(q.w, q.x), wy = qt_fix_mul64(q.w, q.y), wz = qt_fix_mul64(q.w, q.z);
    int64_t one = (int64_t)1 << 30;
    qt_mfix_t m;
    /* Q60 sums of two products (< 2^62 for unit q); 2 * Q60 -> Q30 is >> 29 */
    m.m[0][0] = qt_fix_sat32(one - qt_fix_rshr(yy + zz, 29));
    m.m[0][1] = qt_fix_sat32(qt_fix_rshr(xy - wz, 29));
    m.m[0][2] = qt_fix_sat32(qt_fix_rshr(xz + wy, 29));
    m.m[1][0] = qt_fix_sat32(qt_fix_rshr(xy + wz, 29));
    m.m[1][1] = qt_fix_sat32(one - qt_fix_rshr(xx + zz, 29));
    m.m[1][2] = qt_fix_sat32(qt_fix_rshr(yz - wx, 29));
    m.m[2][0] = qt_fix_sat32(qt_fix_rshr(xz - wy, 29));
    m.m[2][1] = qt_fix_sat32(qt_fix_rshr(yz + wx, 29));
    m.m[2][2] = qt_fix_sat32(one - qt_fix_rshr(xx + yy, 29));
    return m;
}

qt_qfix_t qt_qfix_from_mat(qt_mfix_t mm)
{
    /* As the float version: 4|c| q from the largest component, |.| in [2, 4], held in
     * Q2.29 so that it fits int32 before normalizing (normalizing divides the rounding). */
    int64_t m[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) m[i][j] = mm.m[i][j];
    int64_t one = (int64_t)1 << 30, t = m[0][0] + m[1][1] + m[2][2];
    int64_t u[4];
    if (t >= m[0][0] && t >= m[1][1] && t >= m[2][2]) {
        u[0] = one + t; u[1] = m[2][1] - m[1][2]; u[2] = m[0][2] - m[2][0]; u[3] = m[1][0] - m[0][1];
    } else if (m[0][0] >= m[1][1] && m[0][0] >= m[2][2]) {
        u[0] = m[2][1] - m[1][2]; u[1] = one + m[0][0] - m[1][1] - m[2][2];
        u[2] = m[0][1] + m[1][0]; u[3] = m[0][2] + m[2][0];
    } else if (m[1][1] >= m[2][2]) {
        u[0] = m[0][2] - m[2][0]; u[1] = m[0][1] + m[1][0];
        u[2] = one + m[1][1] - m[0][0] - m[2][2]; u[3] = m[1][2] + m[2][1];
    } else {
        u[0] = m[1][0] - m[0][1]; u[1] = m[0][2] + m[2][0]; u[2] = m[1][2] + m[2][1];
        u[3] = one + m[2][2] - m[0][0] - m[1][1];
    }
    if (u[0] < 0)
        for (int i = 0; i < 4; i++) u[i] = -u[i];
    qt_qfix_t h = {qt_fix_sat32(qt_fix_rshr(u[0], 1)), qt_fix_sat32(qt_fix_rshr(u[1], 1)), qt_fix_sat32(qt_fix_rshr(u[2], 1)),
                   qt_fix_sat32(qt_fix_rshr(u[3], 1))};
    qt_qfix_t r;
    (void)qt_qfix_normalize(h, &r);
    return r;
}

/* Reciprocals 2^32 / ((2k-1) 2k) and 2^32 / (2k (2k+1)), k = 1..10, rounded: the
 * factors between successive terms of the cos and sinc series. */
static const uint32_t rc_cos[10] = {2147483648u, 357913941u, 143165577u, 76695845u, 47721859u, 32537631u, 23598721u, 17895697u, 14035841u, 11302546u};
static const uint32_t rc_sinc[10] = {715827883u, 214748365u, 102261126u, 59652324u, 39045157u, 27531842u, 20452225u, 15790321u, 12558384u, 10226113u};

/* sum_{k>=0} (-1)^k x^k * prod_{j<=k} rc[j] / 2^32, x in Q31 (x <= 1): result Q31.
 * Stops when a term rounds to zero; at most 10 terms (x^10/20! < 2^-61). */
static int64_t alt_series_q31(int64_t x31, const uint32_t *rc)
{
    int64_t sum = (int64_t)1 << 31, term = (int64_t)1 << 31;
    for (int k = 0; k < 10 && term != 0; k++) {
        term = qt_fix_rshr(term * x31, 31);        /* <= 2^62 */
        term = qt_fix_rshr(term * (int64_t)rc[k], 32);
        term = -term;
        sum += term;
    }
    return sum;
}

int qt_qfix_from_rotvec64(const int64_t r[3], qt_qfix_t *out)
{
    int rc = QT_OK;
    int64_t v[3] = {r[0], r[1], r[2]};
    /* |r| <= 2 rad keeps x = (|r|/2)^2 <= 1 below. Components beyond +-2 rad are clamped
     * first so that the sum of squares fits uint64 (such an r is out of range anyway). */
    for (int i = 0; i < 3; i++) {
        int64_t lim = (int64_t)2 << 30;
        if (v[i] > lim) v[i] = lim, rc = QT_ERANGE;
        if (v[i] < -lim) v[i] = -lim, rc = QT_ERANGE;
    }
    uint64_t s = (uint64_t)(v[0] * v[0]) + (uint64_t)(v[1] * v[1]) + (uint64_t)(v[2] * v[2]); /* Q60 */
    if (s > ((uint64_t)4 << 60)) {
        /* scale to |r| = 2 rad */
        uint32_t n = qt_fix_isqrt64(s >> 2); /* |r| in Q29 */
        for (int i = 0; i < 3; i++) v[i] = v[i] * ((int64_t)1 << 30) / (int64_t)n;
        s = (uint64_t)(v[0] * v[0]) + (uint64_t)(v[1] * v[1]) + (uint64_t)(v[2] * v[2]);
        if (s > ((uint64_t)4 << 60)) s = (uint64_t)4 << 60;
        rc = QT_ERANGE;
    }
    int64_t x31 = (int64_t)((s + ((uint64_t)1 << 30)) >> 31);   /* (|r|/2)^2: Q60/4 -> Q31 */
    int64_t c31 = alt_series_q31(x31, rc_cos);                  /* cos(|r|/2), Q31 */
    int64_t s31 = alt_series_q31(x31, rc_sinc);                 /* sin(h)/h, Q31 */
    qt_qfix_t q;
    q.w = qt_fix_sat32(qt_fix_rshr(c31, 1));
    /* vector part = (r/2) sin(h)/h: Q30 * Q31 = Q61, /2 -> Q30 is >> 32 */
    q.x = qt_fix_sat32(qt_fix_rshr(v[0] * s31, 32));
    q.y = qt_fix_sat32(qt_fix_rshr(v[1] * s31, 32));
    q.z = qt_fix_sat32(qt_fix_rshr(v[2] * s31, 32));
    *out = q;
    return rc;
}

int qt_qfix_from_rotvec(qt_vfix_t r, qt_qfix_t *out)
{
    int64_t v[3] = {r.x, r.y, r.z};
    return qt_qfix_from_rotvec64(v, out);
}
