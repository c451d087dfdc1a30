/* qtrack demo: the main job on the simulated default. For now: simulate motions with
 * closed-form truth, integrate them with every scheme in double, float and fixed point,
 * and print each one's error against the truth. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cmd.h"
#include "exper.h"

#define DEG (180.0 / 3.14159265358979323846)

static const char demo_help[] =
    "usage: qtrack demo\n\n"
    "Simulates two motions with exact truth and integrates each with every Tait scheme\n"
    "(first, rk4, exp, coning2, coning3) in double, float and Q1.30 fixed point:\n"
    "  spin    2000 deg/s about (1,2,3) for 10 s, gyro rates at 1 kHz: final error\n"
    "  coning  half-angle 1 deg at 10 Hz, angle increments at 500 Hz for 60 s: drift rate\n"
    "          beside the closed-form theory of the N-sample algorithms\n";

int cmd_demo(int argc, char **argv)
{
    if (argc > 1 && (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help"))) {
        fputs(demo_help, stdout);
        return 0;
    }
    if (argc > 1) {
        fprintf(stderr, "qtrack demo: no arguments expected\n\n%s", demo_help);
        return 2;
    }
    host_motion_t spin = {.kind = HOST_MOTION_SPIN};
    spin.spin.axis = qt_vec3d_normalize(qt_vec3d_make(1, 2, 3));
    spin.spin.rate = 2000 / DEG;
    printf("spin 2000 deg/s, 10 s, rates at 1 kHz: final error (deg)\n");
    printf("  %-8s %14s %14s %14s\n", "scheme", "double", "float", "fixed");
    for (int m = 0; m < QT_TAIT_METHOD_COUNT; m++) {
        printf("  %-8s", qt_tait_method_name((qt_tait_method_t)m));
        for (int p = 0; p < 3; p++) {
            host_exper_result_t r;
            if (host_exper_run(&spin, (qt_tait_method_t)m, (host_prec_t)p, 1000, 10, 0, &r) == 0)
                printf(" %14.3e", r.final_err * DEG);
            else
                printf(" %14s", "-");
        }
        printf("\n");
    }
    host_motion_t con = {.kind = HOST_MOTION_CONING};
    con.coning.half_angle = 1 / DEG;
    con.coning.omega = 2 * 3.14159265358979323846 * 10;
    printf("\nconing 1 deg at 10 Hz, increments at 500 Hz, 60 s: drift (deg/h)\n");
    printf("  %-8s %14s %14s %14s %14s\n", "scheme", "theory", "double", "float", "fixed");
    for (int m = 0; m < QT_TAIT_METHOD_COUNT; m++) {
        double th = host_exper_coning_theory((qt_tait_method_t)m, con.coning.half_angle, con.coning.omega, 1.0 / 500);
        printf("  %-8s", qt_tait_method_name((qt_tait_method_t)m));
        if (th > 0) printf(" %14.4e", th * DEG * 3600);
        else printf(" %14s", "-");
        for (int p = 0; p < 3; p++) {
            host_exper_result_t r;
            if (host_exper_run(&con, (qt_tait_method_t)m, (host_prec_t)p, 500, 60, 1, &r) == 0)
                printf(" %14.4e", fabs(r.drift) * DEG * 3600);
            else
                printf(" %14s", "-");
        }
        printf("\n");
    }
    return 0;
}
