/* Limit-check cost for callgrind: `bench_qvol MODEL.qvol float|fixed N` checks N
 * pseudo-random poses (drawn before bench_loop) against the model inside bench_loop(). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/qvol.h"
#include "qtrack/rng.h"
#include "qtrack/err.h"
#include "sim_motion.h"
#include "sim_sensor.h"

volatile int32_t bench_sink;
static qt_quat_t qf[4096];
static qt_qfix_t qx[4096];

__attribute__((noinline)) void bench_loop(const qt_qvol_t *m, int fixed, long n);
__attribute__((noinline)) void bench_loop(const qt_qvol_t *m, int fixed, long n)
{
    for (long k = 0; k < n; k++) {
        if (fixed) {
            int32_t mg;
            bench_sink += qt_qvol_checkx(m, qx[k & 4095], &mg) + mg;
        } else {
            float mg;
            bench_sink += qt_qvol_check(m, qf[k & 4095], &mg) + (int32_t)mg;
        }
    }
}

int main(int argc, char **argv)
{
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    if (argc != 4) {
        fprintf(stderr, "usage: bench_qvol MODEL.qvol float|fixed N\n");
        return 2;
    }
    FILE *f = fopen(argv[1], "rb");
    if (!f) {
        perror(argv[1]);
        return 1;
    }
    size_t len = fread(blob, 1, sizeof blob, f);
    fclose(f);
    qt_qvol_t m;
    qt_err_t e = qt_qvol_load(&m, blob, len);
    if (e != QT_OK) {
        fprintf(stderr, "%s: %s\n", argv[1], qt_err_str(e));
        return 2;
    }
    uint64_t r = 1;
    for (int i = 0; i < 4096; i++) {
        qt_quatd_t q = qt_quatd_normalize(qt_quatd_make(qt_rng_gauss(&r), qt_rng_gauss(&r), qt_rng_gauss(&r), qt_rng_gauss(&r)));
        qf[i] = qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z);
        qt_qfix_t x = {(int32_t)(q.w * 1073741823.0), (int32_t)(q.x * 1073741823.0), (int32_t)(q.y * 1073741823.0),
                       (int32_t)(q.z * 1073741823.0)};
        qx[i] = x;
    }
    bench_loop(&m, !strcmp(argv[2], "fixed"), atol(argv[3]));
    return 0;
}
