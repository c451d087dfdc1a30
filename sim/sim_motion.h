/* Closed-form motions with exact truth, for tests, benchmarks and the demo.
 * All in double; body rates in rad/s, angle increments in rad, orientation body -> ENU
 * world (Hamilton, w first). Prefix sim_ (the simulator, sim/). */
#ifndef QTRACK_SIM_MOTION_H
#define QTRACK_SIM_MOTION_H

#include <stdint.h>

#include "qtrack/quat.h"

/* Constant rate rate_rad_s about unit axis, from identity. */
typedef struct {
    qt_vec3d_t axis; /* unit */
    double rate;     /* rad/s */
} sim_spin_t;

qt_quatd_t sim_spin_q(const sim_spin_t *m, double t);
qt_vec3d_t sim_spin_rate(const sim_spin_t *m, double t);
qt_vec3d_t sim_spin_inc(const sim_spin_t *m, double t0, double t1);

/* Classic coning: q(t) = (cos a/2, sin a/2 cos wt, sin a/2 sin wt, 0), half-angle a (rad),
 * coning frequency w = 2 pi f (rad/s). Body rate
 *   (-w sin a sin wt, w sin a cos wt, -w (1 - cos a)),
 * so the body drifts about z at w (1 - cos a) while its x-y axes cone. */
typedef struct {
    double half_angle; /* rad */
    double omega;      /* rad/s */
} sim_coning_t;

qt_quatd_t sim_coning_q(const sim_coning_t *m, double t);
qt_vec3d_t sim_coning_rate(const sim_coning_t *m, double t);
qt_vec3d_t sim_coning_inc(const sim_coning_t *m, double t0, double t1);

/* Smooth band-limited random body rates: per axis a sum of SIM_SMOOTH_TERMS sinusoids
 * with random frequency in [f_lo, f_hi] Hz, phase and amplitude, scaled so that the
 * axis's RMS rate is rms (rad/s). Deterministic for a seed. Truth is obtained by
 * integrating these rates (they have closed-form increments). */
#define SIM_SMOOTH_TERMS 6
typedef struct {
    double amp[3][SIM_SMOOTH_TERMS];   /* rad/s */
    double freq[3][SIM_SMOOTH_TERMS];  /* rad/s */
    double phase[3][SIM_SMOOTH_TERMS]; /* rad */
} sim_smooth_t;

void sim_smooth_init(sim_smooth_t *m, uint64_t seed, double rms, double f_lo, double f_hi);
qt_vec3d_t sim_smooth_rate(const sim_smooth_t *m, double t);
qt_vec3d_t sim_smooth_inc(const sim_smooth_t *m, double t0, double t1);


#endif
