/* One Tait update per loop pass, for callgrind: `bench_cost METHOD PREC N` runs N
 * updates of METHOD (first|rk4|exp|coning2|coning3) in PREC (float|double|fixed) inside
 * bench_loop(), which tests/bench/bench.py measures with --toggle-collect. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/tait.h"

volatile int32_t bench_sink;

__attribute__((noinline)) void bench_loop(const char *prec, qt_tait_method_t m, long n);
__attribute__((noinline)) void bench_loop(const char *prec, qt_tait_method_t m, long n)
{
    if (!strcmp(prec, "fixed")) {
        qt_taitx_t s;
        (void)qt_taitx_init(&s, m, qt_qfix_identity());
        qt_vfix_t d = {1234567, -2345678, 345678}; /* ~1e-3 rad per axis, Q1.30 */
        for (long k = 0; k < n; k++) {
            d.x ^= (int32_t)(k & 7);
            qt_taitx_update_inc(&s, d);
        }
        bench_sink = s.q.w;
    } else if (!strcmp(prec, "float")) {
        qt_tait_t s;
        qt_tait_init(&s, m, qt_quat_identity());
        qt_vec3_t d = qt_vec3_make(1.15e-3f, -2.18e-3f, 3.2e-4f);
        for (long k = 0; k < n; k++) {
            d.x += 1e-9f;
            qt_tait_update_inc(&s, d);
        }
        bench_sink = (int32_t)(s.q.w * 1000);
    } else {
        qt_taitd_t s;
        qt_taitd_init(&s, m, qt_quatd_identity());
        qt_vec3d_t d = qt_vec3d_make(1.15e-3, -2.18e-3, 3.2e-4);
        for (long k = 0; k < n; k++) {
            d.x += 1e-12;
            qt_taitd_update_inc(&s, d);
        }
        bench_sink = (int32_t)(s.q.w * 1000);
    }
}

int main(int argc, char **argv)
{
    qt_tait_method_t m;
    if (argc != 4 || qt_tait_method_parse(argv[1], &m) != 0) {
        fprintf(stderr, "usage: bench_cost METHOD float|double|fixed N\n");
        return 2;
    }
    bench_loop(argv[2], m, atol(argv[3]));
    return 0;
}
