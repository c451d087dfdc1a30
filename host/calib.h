/* Calibration on the host: sensor logs read once, still poses found in them, the
 * accelerometer's six-face fit and the gyro's bias at rest, and the device's calibration
 * record (proto.h CALIB) made from a settings file and shown. The magnetometer's fit is in
 * magcal.h. Prefix host_. Units: s, rad/s, m/s^2, uT. */
#ifndef QTRACK_HOST_CALIB_H
#define QTRACK_HOST_CALIB_H

#include <stddef.h>
#include <stdio.h>

#include "qtrack/fusion.h"
#include "qtrack/proto.h"

/* A sensor log (t and the columns asked for, as qtrack sim and stream --raw write them). */
typedef struct {
    size_t n;
    double *t;
    double (*g)[3], (*a)[3], (*m)[3]; /* NULL when not asked for */
} host_imu_log_t;
#define HOST_IMU_G 1
#define HOST_IMU_A 2
#define HOST_IMU_M 4
/* Reads the columns `need` of path: 0, or the exit code (2 bad input, 1 I/O) after
 * "qtrack CMD: file:line:column: why" on stderr. */
int host_imu_read(const char *path, unsigned need, host_imu_log_t *log, const char *cmd);
void host_imu_free(host_imu_log_t *log);

/* Still stretches: gyro and accelerometer within tol of their means over at least min_s
 * (the first and last quarter second left out: the hand lets go, takes hold). */
typedef struct {
    double t0, t1;     /* s */
    double g[3], a[3]; /* mean gyro (rad/s), accelerometer (m/s^2) */
    size_t n;          /* samples averaged */
} host_still_t;
#define HOST_STILL_GYRO 0.05 /* rad/s (3 deg/s) from the stretch's mean */
#define HOST_STILL_ACC 0.3   /* m/s^2 from the stretch's mean */
int host_still_find(const host_imu_log_t *log, double min_s, host_still_t *out, int max);

/* Solves the n x n system a x = b (a row-major, overwritten; x into b) by Gaussian elimination
 * with partial pivoting: 0, or QT_EINVAL when singular (a pivot below 1e-14 of a's largest). */
int host_solve(double *a, double *b, int n);

/* The faces the poses show: each axis within 45 deg of up (+) or of down (-). Returns how
 * many of the six; in names (may be NULL) those seen (want 1) or those missing (want 0), as
 * "+x -z ..." joined by sep. */
int host_faces(const host_still_t *p, int n, int want, const char *sep, char *names, size_t len);

/* The accelerometer's offset and scale from still poses: scale (a - offset) has norm
 * gravity in every pose (Gauss-Newton on the 6 unknowns). The poses must hold each axis
 * within 45 deg of up and of down once (the six-face procedure), else QT_EINVAL with msg
 * naming the faces missing. */
#define HOST_AX_TURNS 64 /* still poses host_axcal_fit takes at most */
typedef struct {
    double offset[3], scale[3];
    double rms_mg, worst_mg; /* residual of the norms, mg (1 g = 9.80665 m/s^2) */
    int poses;
    /* host_axcal_fit's, when axes: the accelerometer's matrix A = A' symmetric (scale on its
     * diagonal, cross xy xz yz off it), a = A (raw - offset); the gyro's G (row-major),
     * w = G (raw - bias), in A's frame */
    int axes, turns;         /* the matrices fitted; the turns between still poses used */
    double cross[3], gyro[9];
    double turn_rms_deg;     /* the gravity a turn's end was predicted to have, RMS off, deg */
    double sigma;            /* the largest standard error of the matrices' entries */
} host_accal_t;
int host_accal_fit(const host_still_t *p, int n, double gravity, host_accal_t *out, char *msg, size_t msglen);
/* The gyro's scale and axes from the turns between the still poses (Tedaldi et al. 2014): each
 * turn's gyro integrated must carry the gravity of the pose before it onto that of the pose
 * after it. Fitted with the accelerometer's full symmetric matrix (the frame both are then in:
 * the accelerometer's, its symmetric part taken; the rotation between it and the package's is
 * not observable), on out's offset and scale (host_accal_fit's) as the start. Needs nine still
 * poses or more with turns between them: round the six faces twice. 0 with out->axes set; 0 with
 * axes 0 and msg saying why when the turns do not determine them (out unchanged). */
int host_axcal_fit(const host_imu_log_t *log, const host_still_t *p, int n, double gravity, host_accal_t *out,
                   char *msg, size_t msglen);

/* The device's calibration record of the vectors a settings file holds (found:
 * HOST_SET_*, magcal.h), rounded to the record's units; parts not in the file are taken
 * from `keep` (the device's own). QT_OK, or the record's own check (qt_proto_calib_check)
 * with msg. */
int host_calib_record(const qt_fusion_settings_t *s, unsigned found, const qt_proto_calib_t *keep,
                      qt_proto_calib_t *out, char *msg, size_t msglen);
/* Uploads the calibration vectors of s that found names (HOST_SET_*) to device dev (the
 * parts not named stay as the device has them) and says so on stdout: 0, 1 (the device
 * refused or went away, said on stderr as "qtrack CMD: ..."), 2 (out of the record's range). */
int host_calib_upload(const char *cmd, const char *dev, const qt_fusion_settings_t *s, unsigned found);
/* The record as lines a person reads (and a settings file takes: key value). */
void host_calib_print(FILE *f, const qt_proto_calib_t *c, const char *indent);
/* A value rounded to the record's resolution (lsb), as the device will hold it. */
double host_calib_round(double v, double lsb);

#endif
