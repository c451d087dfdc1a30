/* qtrack fixed-point quaternion algebra: integer only (no libm, no FPU).
 *
 * Formats:
 *   qt_qfix_t  quaternion, each component Q1.30 in int32 (1.0 = 1 << 30, range [-2, 2))
 *   qt_vfix_t  3-vector; Q format given by the use (Q1.30 for unit vectors and for
 *              rotation vectors / angle increments in rad)
 *   qt_mfix_t  rotation matrix, entries Q1.30
 * Products use 64-bit intermediates and round to nearest; results that could leave the
 * int32 range saturate. Conventions as in quat.h (Hamilton, w first, body -> world).
 */
#ifndef QTRACK_QFIX_H
#define QTRACK_QFIX_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define QT_Q30_ONE ((int32_t)1 << 30)

typedef struct { int32_t w, x, y, z; } qt_qfix_t; /* Q1.30 */
typedef struct { int32_t x, y, z; } qt_vfix_t;    /* Q per use, see above */
typedef struct { int32_t m[3][3]; } qt_mfix_t;    /* Q1.30, m[row][col] */

/* Largest rotation vector qt_qfix_from_rotvec takes: 2 rad (Q1.30 raw 2^31 - 1). */
#define QT_QFIX_ROTVEC_MAX_RAD 2

/* a * b, exact 64-bit product. On ARMv6-M (Cortex-M0: MULS is 32x32->32 only) the compiler
 * calls a 64x64 library multiply, about 50 instructions with the call; instead four 16-bit
 * partial products, 18 instructions in registers (Thumb-1 assembly with GCC, else the same
 * steps in C: Hacker's Delight's mulhs, high word only, the low word from MULS).
 * Elsewhere the plain product (SMULL, imul). */
static inline int64_t qt_fix_mul64(int32_t a, int32_t b)
{
#if defined(__ARM_ARCH_6M__) && defined(__GNUC__) && !defined(QT_FIX_MUL64_SPLIT)
    uint32_t lo, hi, t0, t1;
    __asm__(".syntax unified\n\t"
            "uxth %[t0], %[a]\n\t"        /* a0 */
            "asrs %[a], %[a], #16\n\t"    /* a1 */
            "uxth %[t1], %[b]\n\t"        /* b0 */
            "asrs %[b], %[b], #16\n\t"    /* b1 */
            "movs %[lo], %[t0]\n\t"
            "muls %[lo], %[t1]\n\t"       /* a0 b0, unsigned */
            "muls %[t0], %[b]\n\t"        /* a0 b1 */
            "muls %[b], %[a]\n\t"         /* a1 b1: the high word's start */
            "muls %[t1], %[a]\n\t"        /* a1 b0 */
            "lsls %[a], %[t0], #16\n\t"   /* + a0 b1 2^16 */
            "asrs %[t0], %[t0], #16\n\t"
            "adds %[lo], %[lo], %[a]\n\t"
            "adcs %[b], %[t0]\n\t"
            "lsls %[a], %[t1], #16\n\t"   /* + a1 b0 2^16 */
            "asrs %[t1], %[t1], #16\n\t"
            "adds %[lo], %[lo], %[a]\n\t"
            "adcs %[b], %[t1]\n\t"
            "movs %[hi], %[b]"
            : [lo] "=&l"(lo), [hi] "=&l"(hi), [t0] "=&l"(t0), [t1] "=&l"(t1), [a] "+l"(a), [b] "+l"(b)
            :
            : "cc");
    return (int64_t)(((uint64_t)hi << 32) | lo);
#elif defined(__ARM_ARCH_6M__) || defined(QT_FIX_MUL64_SPLIT)
    int32_t a1 = a >> 16, b1 = b >> 16; /* arithmetic shifts: a = a1 2^16 + a0 */
    int32_t a0 = (int32_t)((uint32_t)a & 0xFFFFu), b0 = (int32_t)((uint32_t)b & 0xFFFFu);
    uint32_t w0 = (uint32_t)a0 * (uint32_t)b0;
    int32_t t = a1 * b0 + (int32_t)(w0 >> 16); /* each sum below stays within int32 */
    int32_t w1 = a0 * b1 + (t & 0xFFFF);
    int32_t hi = a1 * b1 + (t >> 16) + (w1 >> 16);
    uint32_t lo = (uint32_t)a * (uint32_t)b;
    return (int64_t)(((uint64_t)(uint32_t)hi << 32) | lo);
#else
    return (int64_t)a * b;
#endif
}

/* a * b of 64-bit operands whose product fits int64: on ARMv6-M the 32x32 form above when
 * both fit 32 bits (the usual case in the filter), else the library product; the same value
 * either way. Elsewhere the plain product. */
static inline int64_t qt_fix_mul64x(int64_t a, int64_t b)
{
#if defined(__ARM_ARCH_6M__)
    if (a == (int32_t)a && b == (int32_t)b) return qt_fix_mul64((int32_t)a, (int32_t)b);
#endif
    return a * b;
}

/* v / 2^s rounded to nearest (halves up), s >= 1: the one rounding shift of every
 * fixed-point module. */
static inline int64_t qt_fix_rshr(int64_t v, unsigned s) { return (v + ((int64_t)1 << (s - 1))) >> s; }

int32_t qt_fix_mul30(int32_t a, int32_t b);      /* a*b >> 30, rounded, saturated */
int32_t qt_fix_sat32(int64_t v);                 /* clamp to int32 */

qt_qfix_t qt_qfix_identity(void);
qt_qfix_t qt_qfix_mul(qt_qfix_t a, qt_qfix_t b);  /* Hamilton product */
qt_qfix_t qt_qfix_conj(qt_qfix_t q);
qt_qfix_t qt_qfix_neg(qt_qfix_t q);               /* saturates -(-2) */
int64_t qt_qfix_dot(qt_qfix_t a, qt_qfix_t b);    /* Q2.60 */
qt_qfix_t qt_qfix_hemi(qt_qfix_t q, qt_qfix_t ref);
/* Scale to unit norm with an integer inverse square root. 0, or QT_EINVAL for the zero
 * quaternion (then *out = identity). */
int qt_qfix_normalize(qt_qfix_t q, qt_qfix_t *out);
/* q v q*; v in any Q format with |components| < 2^30 raw; result in the same format. */
qt_vfix_t qt_qfix_rotate(qt_qfix_t q, qt_vfix_t v);
qt_mfix_t qt_qfix_to_mat(qt_qfix_t q);
qt_qfix_t qt_qfix_from_mat(qt_mfix_t m);          /* Shepperd; w >= 0; unit */
/* Rotation vector r (Q1.30 rad) -> unit quaternion exp(r/2), by power series of
 * cos(|r|/2) and sin(|r|/2)/|r| in |r|^2 (no square root, no trig tables). |r| is
 * limited to 2 rad: a larger r is scaled to 2 rad and QT_ERANGE returned. */
int qt_qfix_from_rotvec(qt_vfix_t r, qt_qfix_t *out);
/* Same from a 64-bit Q30 rotation vector (sums of increments before saturation). */
int qt_qfix_from_rotvec64(const int64_t r[3], qt_qfix_t *out);

/* Integer square root: floor(sqrt(v)). */
uint32_t qt_fix_isqrt64(uint64_t v);

#ifdef __cplusplus
}
#endif
#endif
