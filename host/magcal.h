/* Magnetometer hard/soft-iron calibration and the fusion settings file. Prefix host_.
 *
 * Settings file: lines "key value" (# comments): the fields of qt_fusion_settings_t by
 * name (tau_acc 3, ...), and the calibration's vectors: "mag_hard x,y,z" (uT), "mag_soft
 * m11,...,m33" (row-major): calibrated = soft (raw - hard); "acc_offset x,y,z" (m/s^2),
 * "acc_scale x,y,z": calibrated = scale (raw - offset); "gyro_bias x,y,z" (rad/s). */
#ifndef QTRACK_HOST_MAGCAL_H
#define QTRACK_HOST_MAGCAL_H

#include <stddef.h>
#include <stdio.h>

#include "qtrack/fusion.h"

typedef struct {
    double hard[3];     /* uT */
    double soft[3][3];  /* symmetric */
    double radius, rms; /* uT: mean field radius, residual */
    size_t n;           /* samples fitted */
    size_t dropped;     /* samples left out as outliers (host_magcal_fit_robust) */
} host_magcal_t;

/* Ellipsoid fit of raw samples m[0..n) (least squares, every sample); 0, or QT_EINVAL with msg. */
int host_magcal_fit(const double (*m)[3], size_t n, host_magcal_t *out, char *msg, size_t msglen);
/* The same, robust to glitches: samples far from the data's median distance, then those
 * beyond 6 robust sigmas of the fit, are left out and the fit repeated; refused (QT_EINVAL,
 * msg) when more than 5% are outliers or the residual exceeds 5% of the field. */
int host_magcal_fit_robust(const double (*m)[3], size_t n, host_magcal_t *out, char *msg, size_t msglen);
int host_settings_write(FILE *f, const host_magcal_t *c);
/* The fit as the settings' mag_calib (hard iron, then the soft-iron matrix). */
void host_magcal_settings(const host_magcal_t *c, qt_fusion_settings_t *s);
/* Reads a settings file over s (keys not in the file keep their values); 0 or QT_EINVAL with
 * msg naming file:line. *found (may be NULL): the calibration vectors the file holds. */
#define HOST_SET_MAG_HARD 0x01
#define HOST_SET_MAG_SOFT 0x02
#define HOST_SET_ACC_OFFSET 0x04
#define HOST_SET_ACC_SCALE 0x08
#define HOST_SET_GYRO_BIAS 0x10
#define HOST_SET_ACC_CROSS 0x20  /* the accelerometer matrix off its diagonal */
#define HOST_SET_GYRO_MATRIX 0x40
int host_settings_read(const char *path, qt_fusion_settings_t *s, unsigned *found, char *msg, size_t msglen);

/* Eigen-decomposition of a symmetric 3x3 (Jacobi rotations): m = v diag(e) v^T, the
 * eigenvectors in v's columns (also the session's plane fit). */
void host_eig3(const double m[3][3], double e[3], double v[3][3]);

#endif
