/* Simulated motions with exact truth (the scenarios of `qtrack sim`).
 *
 * A scenario's orientation is a chain of elementary rotations about fixed axes,
 *   q(t) = e_0(t) e_1(t) ... e_{n-1}(t),   e_i = exp(theta_i(t) n_i / 2),
 * each angle a smooth closed-form profile (constant + linear + sinusoids + minimum-jerk
 * moves between knots). Orientation and body rate are then closed forms:
 *   omega_body = sum_i (e_{i+1} ... e_{n-1})* (theta_i' n_i) (e_{i+1} ... e_{n-1}),
 * and angle increments (integral of omega_body over a sample interval) come from
 * Gauss-Legendre quadrature to machine precision. The sensor's position (for the
 * accelerometer) is a closed form too, differentiated twice numerically.
 *
 * Units: s, rad, rad/s, m, m/s^2. Orientation body -> ENU world (Hamilton, w first).
 * Prefix sim_.
 */
#ifndef QTRACK_SIM_SCENARIO_H
#define QTRACK_SIM_SCENARIO_H

#include <stdint.h>

#include "qtrack/quat.h"

#define SIM_MAX_SINES 8
#define SIM_MAX_KNOTS 2048
#define SIM_MAX_CHAIN 12
#define SIM_MAX_PARAMS 8
#define SIM_MAX_EXTRA 4

/* theta(t) = c0 + c1 t + sum amp sin(freq t + phase) + knot moves.
 * Knots: before kt[0] the move term is kv[0], after the last one kv[n-1]; between two
 * knots a minimum-jerk (quintic, rest-to-rest) move. */
typedef struct {
    double c0, c1;                                                        /* rad, rad/s */
    int nsin;
    double amp[SIM_MAX_SINES], freq[SIM_MAX_SINES], phase[SIM_MAX_SINES]; /* rad, rad/s, rad */
    int nknots;
    double kt[SIM_MAX_KNOTS], kv[SIM_MAX_KNOTS];                          /* s, rad */
} sim_profile_t;

void sim_profile_eval(const sim_profile_t *p, double t, double *v, double *dv);
/* Appends a knot; times must increase. 0 or -1 when full / out of order. */
int sim_profile_knot(sim_profile_t *p, double t, double v);

typedef struct {
    qt_vec3d_t axis; /* unit */
    sim_profile_t angle;
} sim_elem_t;

/* Scenario parameter: up to three numbers (a vector is written a,b,c). */
typedef struct {
    const char *name;
    int n;
    double def[3];
    const char *unit;
    const char *help;
    double lo, hi;   /* a single number's allowed range (lo == hi: any; vectors: non-zero) */
    int excl_lo;     /* lo itself not allowed */
} sim_param_def_t;

typedef struct {
    const char *name;
    const char *summary;
    double duration;       /* default duration, s */
    const sim_param_def_t *params;
    int nparams;
    const char *extra_cols; /* extra output columns, comma separated, or NULL */
} sim_scenario_info_t;

/* The built scenario. */
typedef struct {
    const sim_scenario_info_t *info;
    int n;
    sim_elem_t e[SIM_MAX_CHAIN];
    int rel_start;          /* q_rel = e_rel_start ... e_{n-1}: arm in thorax, stick in base */
    qt_vec3d_t lever;       /* sensor position in the body frame, m */
    qt_vec3d_t pivot;       /* chain origin in the frame of e_0..e_{rel_start-1}, m */
    double tr_amp[3], tr_freq[3], tr_phase[3]; /* extra world translation, m, rad/s, rad */
    int nextra;                                 /* extra columns (joint angles, deg) */
    int extra_elem[SIM_MAX_EXTRA];              /* element whose angle a column shows */
    double extra_sign[SIM_MAX_EXTRA];
    double extra_offset[SIM_MAX_EXTRA];         /* deg */
    double end_time;        /* s: the scenario's natural length (0 = unbounded) */
    double rest;            /* s the body lies still in its first pose before the scenario
                               starts (a device powered up on a table): set after building */
    /* replay: orientations at times rt (caller-owned), slerp between them; the body
     * rate is constant on each piece */
    const double *rt;
    const qt_quatd_t *rq;   /* unit, sign-continuous */
    int rn;
} sim_scenario_t;

/* Registry. */
int sim_scenario_count(void);
const sim_scenario_info_t *sim_scenario_info(int i);
const sim_scenario_info_t *sim_scenario_find(const char *name);

/* A scenario option "--NAME" with its value ARG (comma-separated numbers) into vals (indexed
 * as info->params): 1 taken, 0 taken but ARG is needed (NULL), -1 not one of the scenario's,
 * -2 ARG is not p->n numbers. */
int sim_scenario_param(const sim_scenario_info_t *info, const char *opt, const char *arg, double vals[][3]);

/* Builds a scenario: vals[i] holds the values of info->params[i]; duration (s) lets
 * open-ended scenarios (shoulder, joystick, random) fill the time. 0 or -1 with msg. */
int sim_scenario_build(sim_scenario_t *s, const sim_scenario_info_t *info, const double vals[][3],
                       uint64_t seed, double duration, char *msg, int msglen);

/* Replay of recorded orientations q[i] at increasing times t[i] (n >= 2), kept by the
 * caller. Makes q sign-continuous in place. 0, or -1 with msg. */
int sim_scenario_build_replay(sim_scenario_t *s, const double *t, qt_quatd_t *q, int n, char *msg, int msglen);
extern const sim_scenario_info_t sim_replay_info;

/* The reference segment of a scenario with a joint (shoulder: the thorax; joystick: the
 * base) as a scenario of its own: the chain's elements before rel_start and the same
 * translation, its sensor at lever (m, in that segment's frame), so that its orientation,
 * rates and accelerations are exact too (two simulated IMUs). 0, or -1 when s has no
 * reference segment (rel_start 0) or is a replay. */
int sim_scenario_reference(const sim_scenario_t *s, qt_vec3d_t lever, sim_scenario_t *out);

qt_quatd_t sim_scenario_q(const sim_scenario_t *s, double t);          /* body -> world */
qt_quatd_t sim_scenario_q_rel(const sim_scenario_t *s, double t);      /* relative pose */
qt_vec3d_t sim_scenario_rate(const sim_scenario_t *s, double t);       /* body rate, rad/s */
qt_vec3d_t sim_scenario_inc(const sim_scenario_t *s, double t0, double t1); /* rad */
qt_vec3d_t sim_scenario_pos(const sim_scenario_t *s, double t);        /* sensor, world, m */
qt_vec3d_t sim_scenario_acc(const sim_scenario_t *s, double t);        /* sensor, world, m/s^2 */
double sim_scenario_extra(const sim_scenario_t *s, int k, double t);   /* deg */

#endif
