/* Madgwick's gradient-descent orientation filter (S. Madgwick, "An efficient orientation filter
 * for inertial and inertial/magnetic sensor arrays", 2010), as the baseline qtrack's own filter
 * (fusion.h) is compared with: the same input, the same frame (body -> ENU), the same scoring
 * (qtrack fuse --filter madgwick, qtrack eval-orientation) and the same cost boundary (the update
 * and the read-out, make bench). Not used by the firmware.
 *
 * Per sample: q' = q + (q (0, w) / 2 - beta grad / |grad|) dt, normalized, where grad is the
 * gradient of |R(q)' up - a|^2 / 2 (6D), plus |R(q)' b - m|^2 / 2 in 9D, with b the field's
 * reference (0, b_h, b_z) in ENU taken from the measurement itself each sample (Madgwick's
 * magnetic distortion compensation: b_h the horizontal part of R(q) m, so that the field's dip
 * steers no inclination). No gyro bias estimate (his filter's basic form). Prefix qt_madgwick_. */
#ifndef QTRACK_MADGWICK_H
#define QTRACK_MADGWICK_H

#include "qtrack/fusion.h"
#include "qtrack/quat.h"

typedef struct {
    qt_quat_t q; /* body -> ENU, unit */
    float beta;  /* gain, rad/s: the gradient step's rate */
    int mag;     /* 9D: the magnetometer steers the heading */
} qt_madgwick_t;

/* Madgwick's gain for his MARG experiments (beta = sqrt(3/4) times a gyro error of 2.7 deg/s) */
#define QT_MADGWICK_BETA 0.041f

#define QT_MADGWICK_GYRO_MAX ((float)QT_FUSION_GYRO_MAX) /* rad/s, as our filter's default gyro_max */

void qt_madgwick_init(qt_madgwick_t *f, float beta, int mag);
/* The orientation of the first sample: up from acc (m/s^2, any scale), north from mag (9D,
 * may be NULL); nothing when acc is zero or not finite. */
void qt_madgwick_align(qt_madgwick_t *f, qt_vec3_t acc, const qt_vec3_t *mag);
/* One sample: gyro rad/s, accelerometer m/s^2, magnetometer (any unit; NULL or zero: 6D step),
 * dt seconds. A zero accelerometer leaves the gyro's step alone (as in his filter); returns -1
 * and changes nothing on a non-finite input, a gyro axis beyond QT_MADGWICK_GYRO_MAX (no MEMS
 * gyro reads it; a wild value would overflow the step) or dt outside (0, 1). */
int qt_madgwick_update(qt_madgwick_t *f, qt_vec3_t gyr, qt_vec3_t acc, const qt_vec3_t *mag, float dt);
static inline qt_quat_t qt_madgwick_quat(const qt_madgwick_t *f) { return f->q; }

#endif
