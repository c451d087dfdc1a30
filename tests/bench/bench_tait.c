/* Accuracy figures of the Tait integrator (printed by make bench): the demo's tables
 * plus one hour of fixed point against double on the same quantized gyro stream. */
#include <stdio.h>

#include "cmd.h"
#include "sim_exper.h"
#include "qtrack/quat.h"


int main(void)
{
    char a0[] = "demo", a1[] = "--integrators";
    char *argv[] = {a0, a1, NULL};
    int rc = cmd_demo(2, argv);
    sim_exper_cmp_t c;
    sim_exper_fixed_vs_double(42, 1000, 3600, &c);
    printf("\n1 h at 1 kHz, smooth random motion (RMS 1 rad/s per axis, 0.05-2 Hz), gyro quantized to\n"
           "Q7.24 rad/s, exp scheme, against double on the same stream:\n");
    printf("  fixed Q1.30 : final angle %.3e deg, max | |q|-1 | %.2e\n", c.fix_vs_double * QT_DEG_PER_RAD, c.fix_max_norm_dev);
    printf("  float       : final angle %.3e deg, max | |q|-1 | %.2e\n", c.float_vs_double * QT_DEG_PER_RAD,
           c.float_max_norm_dev);
    return rc;
}
