/* Integration experiments against closed-form truth: shared by `qtrack demo`,
 * `make bench` and the integrator tests. Prefix sim_exper_. */
#ifndef QTRACK_SIM_EXPER_H
#define QTRACK_SIM_EXPER_H

#include "qtrack/tait.h"
#include "sim_motion.h"

typedef enum { SIM_PREC_DOUBLE = 0, SIM_PREC_FLOAT, SIM_PREC_FIXED } sim_prec_t;
const char *sim_prec_name(sim_prec_t p);

typedef enum { SIM_EXPER_SPIN, SIM_EXPER_CONING } sim_exper_kind_t;
typedef struct {
    sim_exper_kind_t kind;
    sim_spin_t spin;
    sim_coning_t coning;
} sim_exper_motion_t;

typedef struct {
    double final_err;    /* rad, rotation angle between estimate and truth at the end */
    double drift;        /* rad/s, least-squares slope of the world-z error component
                            (sampled at coning-group boundaries) */
    double max_norm_dev; /* max | |q| - 1 | over the run */
    unsigned long steps;
} sim_exper_result_t;

/* Integrates motion m sampled at hz for dur seconds with method and precision; inputs
 * are angle increments (use_inc) or held rates sampled at the interval ends. Fixed
 * point quantizes increments to Q1.30 rad, rates to Q7.24 rad/s with dt in whole us.
 * 0, or -1 when the combination does not exist (fixed rk4). */
int sim_exper_run(const sim_exper_motion_t *m, qt_tait_method_t method, sim_prec_t prec, double hz, double dur,
                   int use_inc, sim_exper_result_t *r);

/* Closed-form coning drift (rad/s) of the N-sample rotation-vector algorithms for
 * half-angle a (rad), coning rate w (rad/s), sample interval h (s); N = 1 (exp), 2, 3:
 * a^2 w (wT)^2/12, a^2 w (wT)^4/960, a^2 w (wT)^6/204120 with T = N h. 0 for others. */
double sim_exper_coning_theory(qt_tait_method_t method, double a, double w, double h);

/* The same quantized smooth random rate stream (Q7.24 rad/s at hz) integrated with EXP
 * in fixed point, double and float for dur seconds. */
typedef struct {
    double fix_vs_double;    /* rad, final angle between fixed and double */
    double float_vs_double;  /* rad */
    double fix_max_norm_dev; /* max | |q| - 1 | of the fixed state */
    double float_max_norm_dev;
    unsigned long steps;
} sim_exper_cmp_t;
void sim_exper_fixed_vs_double(uint64_t seed, double hz, double dur, sim_exper_cmp_t *r);

#endif
