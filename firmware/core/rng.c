/* splitmix64 (Steele, Lea, Flood 2014) and Box-Muller; see rng.h. */
#include "qtrack/rng.h"

#include <math.h>

#include "qtrack/quat.h"

uint64_t qt_rng_next(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double qt_rng_uniform(uint64_t *state) { return (double)(qt_rng_next(state) >> 11) * 0x1.0p-53; }

qt_quatd_t qt_rng_rotation(uint64_t *state)
{
    /* drawn z first: the order the callers' inline qt_quatd_make(gauss, gauss, gauss, gauss)
     * took with gcc (its argument order is unspecified in C; here it is fixed, and every figure
     * sampled before stays the same) */
    double z = qt_rng_gauss(state), y = qt_rng_gauss(state), x = qt_rng_gauss(state), w = qt_rng_gauss(state);
    return qt_quatd_normalize(qt_quatd_make(w, x, y, z));
}

double qt_rng_gauss(uint64_t *state)
{
    /* u1 in (0, 1] so that the logarithm is finite */
    double u1 = 1.0 - qt_rng_uniform(state), u2 = qt_rng_uniform(state);
    return sqrt(-2 * log(u1)) * cos(2 * QT_PI * u2);
}
