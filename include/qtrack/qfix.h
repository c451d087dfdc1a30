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
