/* Quaternion frames along a sampled 3D curve (Hanson, Visualizing Quaternions, part II).
 * Every frame is a unit quaternion q (body -> world) whose x axis is the curve's tangent T:
 *   Frenet    y = N (toward the centre of curvature), z = B = T x N; undefined where the
 *             curvature vanishes (the frame then holds, turned with the tangent) and flipped
 *             through an inflection, where N changes side;
 *   parallel  (Bishop) each frame is the last one turned by the least rotation taking the
 *             last tangent to this one: no twist about T, no flips (the discrete transport:
 *             round a closed curve it gathers exactly the spherical area of the sampled
 *             tangents' polygon, within O(h^2) of the smooth curve's holonomy);
 *   minimal   for a closed curve, the parallel frame with its holonomy (the twist it gathers
 *             round the loop) spread evenly over the arclength, so that it closes with the
 *             least total twist.
 * The Frenet equations in quaternion form, dq/ds = 1/2 q (0, tau, 0, kappa), are integrated
 * with the Tait machinery (qt_taitd, exact for piecewise-constant kappa and tau).
 * Derivatives come from 9-sample finite differences (Fornberg weights, any spacing; the third
 * derivative to 6th order; around the loop for a closed curve). Double precision, no allocation: the caller
 * owns every array. Units: whatever the points are in (m); kappa, tau 1/unit. Prefix qt_curve_. */
#ifndef QTRACK_CURVE_H
#define QTRACK_CURVE_H

#include <stddef.h>

#include "qtrack/quat.h"

typedef enum { QT_CURVE_FRENET = 0, QT_CURVE_PARALLEL, QT_CURVE_MINIMAL } qt_curve_method_t;

#define QT_CURVE_MIN_SAMPLES 9

/* What the frames are computed from, per sample; arrays of n. */
typedef struct {
    qt_vec3d_t *d1, *d2, *d3; /* first to third derivatives of the points by t */
    double *s;                /* arclength from the first sample */
    double *kappa, *tau;      /* curvature and torsion (tau 0 where kappa is 0) */
} qt_curve_work_t;

/* Whether the samples close on themselves (the last point repeats the first to 1e-9 of the
 * curve's size): such a curve is differentiated round the loop. */
int qt_curve_closed(const qt_vec3d_t *p, size_t n);

/* Frames of the n samples (t strictly increasing, n >= QT_CURVE_MIN_SAMPLES) into q[n]; fills
 * w. Returns 0, QT_EINVAL for bad samples (t not increasing, a point not finite, the curve
 * standing still somewhere: zero speed), QT_ERANGE for minimal on a curve that does not close.
 * *holonomy (may be NULL): the parallel frame's twist round a closed curve, rad in (-pi, pi],
 * the rotation about T that takes the first frame to the last; 0 for open curves. *flats (may
 * be NULL): Frenet samples where the curvature vanished (frame held). */
int qt_curve_frames(const double *t, const qt_vec3d_t *p, size_t n, qt_curve_method_t m, qt_quatd_t *q,
                    qt_curve_work_t *w, double *holonomy, size_t *flats);

/* The Frenet equations in quaternion form from q0: kappa[k], tau[k] at arclength s[k]; each
 * step uses the mean of its two ends. q[0] = q0. */
void qt_curve_frenet_integrate(const double *s, const double *kappa, const double *tau, size_t n, qt_quatd_t q0,
                               qt_quatd_t *q);

int qt_curve_method_parse(const char *name, qt_curve_method_t *m);

#endif
