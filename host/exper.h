/* Integration experiments against closed-form truth: shared by `qtrack demo`,
 * `make bench` and the integrator tests. Prefix host_exper_. */
#ifndef QTRACK_HOST_EXPER_H
#define QTRACK_HOST_EXPER_H

#include "qtrack/tait.h"
#include "sim_motion.h"

typedef enum { HOST_PREC_DOUBLE = 0, HOST_PREC_FLOAT, HOST_PREC_FIXED } host_prec_t;
const char *host_prec_name(host_prec_t p);

typedef enum { HOST_MOTION_SPIN, HOST_MOTION_CONING } host_motion_kind_t;
typedef struct {
    host_motion_kind_t kind;
    sim_spin_t spin;
    sim_coning_t coning;
} host_motion_t;

typedef struct {
    double final_err;    /* rad, rotation angle between estimate and truth at the end */
    double drift;        /* rad/s, least-squares slope of the world-z error component
                            (sampled at coning-group boundaries) */
    double max_norm_dev; /* max | |q| - 1 | over the run */
    unsigned long steps;
} host_exper_result_t;

/* Integrates motion m sampled at hz for dur seconds with method and precision; inputs
 * are angle increments (use_inc) or held rates sampled at the interval ends. Fixed
 * point quantizes increments to Q1.30 rad, rates to Q7.24 rad/s with dt in whole us.
 * 0, or -1 when the combination does not exist (fixed rk4). */
int host_exper_run(const host_motion_t *m, qt_tait_method_t method, host_prec_t prec, double hz, double dur,
                   int use_inc, host_exper_result_t *r);

/* Closed-form coning drift (rad/s) of the N-sample rotation-vector algorithms for
 * half-angle a (rad), coning rate w (rad/s), sample interval h (s); N = 1 (exp), 2, 3:
 * a^2 w (wT)^2/12, a^2 w (wT)^4/960, a^2 w (wT)^6/204120 with T = N h. 0 for others. */
double host_exper_coning_theory(qt_tait_method_t method, double a, double w, double h);

/* The same quantized smooth random rate stream (Q7.24 rad/s at hz) integrated with EXP
 * in fixed point, double and float for dur seconds. */
typedef struct {
    double fix_vs_double;    /* rad, final angle between fixed and double */
    double float_vs_double;  /* rad */
    double fix_max_norm_dev; /* max | |q| - 1 | of the fixed state */
    double float_max_norm_dev;
    unsigned long steps;
} host_exper_cmp_t;
void host_exper_fixed_vs_double(uint64_t seed, double hz, double dur, host_exper_cmp_t *r);

#endif
