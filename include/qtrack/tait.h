/* qtrack Tait integrator: dq/dt = 1/2 q (0, w) in body rates.
 *
 * Input per sample is either a gyro rate w (rad/s) held over the interval dt (s) that
 * ends at the sample (zero-order hold, docs/conventions.md), or the angle increment
 * dtheta = integral of w over that interval (rad), as delta-angle IMUs give. Under the
 * hold the rate is turned into dtheta = w dt, so every scheme is a function of dtheta.
 *
 * Schemes (qt_tait_method_t):
 *   FIRST    q += 1/2 q (0, dtheta), then normalize (what Fusion and Madgwick do)
 *   RK4      classic Runge-Kutta on the held rate, then normalize
 *   EXP      q = q exp((0, dtheta)/2): exact for a held rate (one-sample rotation vector)
 *   CONING2  two-sample rotation vector phi = d1 + d2 + 2/3 d1 x d2 every second sample
 *   CONING3  three-sample phi = d1 + d2 + d3 + 9/20 d1 x d3 + 27/40 d2 x (d3 - d1)
 * The coning schemes output after every sample: inside a group the orientation is the
 * group start times the rotation vector of the samples so far (by the lower-order
 * formula), so one output row per input row holds for every scheme.
 *
 * Renormalization: every scheme normalizes q after every update. The exact and coning
 * updates are norm-preserving in exact arithmetic, so this only removes rounding (cheap:
 * one inverse square root); FIRST and RK4 need it for stability.
 *
 * Float (qt_tait_*), double (qt_taitd_*) and Q1.30 fixed point (qt_taitx_*, every scheme
 * but RK4: with a held rate RK4 is the 4th-order truncation of EXP, which the fixed
 * series already evaluates exactly).
 */
#ifndef QTRACK_TAIT_H
#define QTRACK_TAIT_H

#include <stdint.h>

#include "qtrack/qfix.h"
#include "qtrack/quat.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    QT_TAIT_FIRST = 0,
    QT_TAIT_RK4,
    QT_TAIT_EXP,
    QT_TAIT_CONING2,
    QT_TAIT_CONING3,
    QT_TAIT_METHOD_COUNT
} qt_tait_method_t;

/* "first", "rk4", "exp", "coning2", "coning3"; 0 or QT_EINVAL. */
int qt_tait_method_parse(const char *name, qt_tait_method_t *m);
const char *qt_tait_method_name(qt_tait_method_t m);
/* Samples per coning group: 2 or 3 for CONING2/3, else 1. */
unsigned qt_tait_group_len(qt_tait_method_t m);

typedef struct {
    qt_tait_method_t method;
    qt_quat_t q;       /* orientation after the last sample, body -> world, unit */
    qt_quat_t base;    /* orientation at the start of the current coning group */
    qt_vec3_t inc[3];  /* increments of the current group so far, rad */
    unsigned n;        /* samples in the current group */
} qt_tait_t;

typedef struct {
    qt_tait_method_t method;
    qt_quatd_t q;
    qt_quatd_t base;
    qt_vec3d_t inc[3]; /* rad */
    unsigned n;
} qt_taitd_t;

void qt_tait_init(qt_tait_t *s, qt_tait_method_t m, qt_quat_t q0);
void qt_tait_update_inc(qt_tait_t *s, qt_vec3_t dtheta);           /* dtheta rad */
void qt_tait_update_rate(qt_tait_t *s, qt_vec3_t w, float dt);     /* w rad/s, dt s */

void qt_taitd_init(qt_taitd_t *s, qt_tait_method_t m, qt_quatd_t q0);
void qt_taitd_update_inc(qt_taitd_t *s, qt_vec3d_t dtheta);
void qt_taitd_update_rate(qt_taitd_t *s, qt_vec3d_t w, double dt);

/* ---- fixed point ---- */

/* Largest increment component taken: 1 rad (Q1.30 raw 2^30); larger ones are clamped
 * and counted in sat. */
#define QT_TAITX_INC_MAX ((int32_t)1 << 30)

typedef struct {
    qt_tait_method_t method; /* not RK4 */
    qt_qfix_t q;             /* Q1.30 */
    qt_qfix_t base;          /* Q1.30 */
    qt_vfix_t inc[3];        /* Q1.30 rad */
    unsigned n;
    uint32_t sat;            /* updates whose input or rotation vector was clamped */
} qt_taitx_t;

/* QT_EINVAL for RK4 or an unknown method (s then holds EXP). */
int qt_taitx_init(qt_taitx_t *s, qt_tait_method_t m, qt_qfix_t q0);
void qt_taitx_update_inc(qt_taitx_t *s, qt_vfix_t dtheta);             /* Q1.30 rad */
/* w in Q7.24 rad/s (+-128 rad/s), dt in microseconds (<= 1 s). */
void qt_taitx_update_rate(qt_taitx_t *s, qt_vfix_t w_q24, uint32_t dt_us);
/* w (Q7.24 rad/s) * dt (us) -> increment Q1.30 rad, rounded, saturated. */
int32_t qt_taitx_rate_to_inc(int32_t w_q24, uint32_t dt_us);

#ifdef __cplusplus
}
#endif
#endif
