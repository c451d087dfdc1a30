/* Deterministic pseudo-random numbers (splitmix64) for the simulator, the learner's
 * seeding, the plots' samples of rotation space and the tests: the same seed gives the same
 * sequence on every machine. Not for anything secret. Prefix qt_rng_. */
#ifndef QTRACK_RNG_H
#define QTRACK_RNG_H

#include <stdint.h>

#include "qtrack/quat.h"

/* The state is one uint64_t, any value; each call advances it. */
uint64_t qt_rng_next(uint64_t *state);
double qt_rng_uniform(uint64_t *state); /* [0, 1), 53 bits */
double qt_rng_gauss(uint64_t *state);   /* standard normal (Box-Muller, two draws a call) */
/* A rotation uniform on SO(3): four normal deviates, normalized (uniform on S^3). */
qt_quatd_t qt_rng_rotation(uint64_t *state);

#endif
