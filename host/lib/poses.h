/* Reading orientation samples (t and a quaternion per row) from CSV. Prefix host_. */
#ifndef QTRACK_HOST_POSES_H
#define QTRACK_HOST_POSES_H

#include <stddef.h>

#include "qtrack/qfix.h"
#include "qtrack/quat.h"

typedef struct {
    double *t;       /* s; row index when the file has no t column */
    qt_quatd_t *q;   /* as read (normalized), NULL rows skipped */
    size_t n, cap;
    size_t skipped;  /* rows whose quaternion fields were empty (unknown truth) */
} host_poses_t;

/* Appends the rows of path: columns cols[0..3] (default qw,qx,qy,qz when cols is NULL),
 * t optional unless need_t. Empty quaternion fields skip the row (counted); any other bad
 * field, a non-unit-able quaternion or t not increasing within the file is an error.
 * Returns 0, or the exit code (1 I/O, 2 bad input) after printing file:line:col; on an error
 * p is freed (every file read so far). */
int host_poses_read(host_poses_t *p, const char *path, const char *const *cols, int need_t, const char *who);
void host_poses_free(host_poses_t *p);

/* "qw,qx,qy,qz": four different column names (each under 32 characters) into buf, pointed to
 * by cols. 0 or QT_EINVAL. */
int host_parse_cols(const char *s, char buf[4][32], const char *cols[4]);

/* A pose for the limit checks: as float (qt_qvol_check), as Q1.30 (qt_qvol_checkx), rounded. */
qt_quat_t host_pose_f(qt_quatd_t q);
qt_qfix_t host_pose_q30(qt_quatd_t q);

/* Four fields (w, x, y, z) as a unit quaternion, the same way for every reader: finite, not
 * zero (|q| >= 1e-3), normalized safely at any scale (1e300 or 1e-300 too). 0 or QT_EINVAL. */
int host_quat_fields(const double v[4], qt_quatd_t *q);

#endif
