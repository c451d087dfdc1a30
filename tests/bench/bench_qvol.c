/* Limit-check cost for callgrind: `bench_qvol MODEL.qvol float|fixed[-decision] N [POSES.csv]`
 * checks N poses against the model inside bench_loop(), with the margin (float, fixed) or
 * without (-decision); the poses are pseudo-random rotations, or up to 4096 rows of POSES.csv
 * (t,qw,qx,qy,qz) spread over the file, all read before bench_loop. */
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

static int npose = 4096;

__attribute__((noinline)) void bench_loop(const qt_qvol_t *m, int fixed, int margin, long n);
__attribute__((noinline)) void bench_loop(const qt_qvol_t *m, int fixed, int margin, long n)
{
    for (long k = 0; k < n; k++) {
        if (fixed) {
            int32_t mg = 0;
            bench_sink += qt_qvol_checkx(m, qx[k % npose], margin ? &mg : NULL) + mg;
        } else {
            float mg = 0;
            bench_sink += qt_qvol_check(m, qf[k % npose], margin ? &mg : NULL) + (int32_t)mg;
        }
    }
}

/* up to 4096 poses of a CSV, every k-th row so that they span the file */
static int read_poses(const char *path, qt_quatd_t *out)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        perror(path);
        return -1;
    }
    static qt_quatd_t all[200000];
    int n = 0;
    char line[512];
    while (fgets(line, sizeof line, f) && n < 200000) {
        double t, w, x, y, z;
        if (sscanf(line, "%lf,%lf,%lf,%lf,%lf", &t, &w, &x, &y, &z) == 5) all[n++] = qt_quatd_normalize(qt_quatd_make(w, x, y, z));
    }
    fclose(f);
    int step = n > 4096 ? n / 4096 : 1, k = 0;
    for (int i = 0; i < n && k < 4096; i += step) out[k++] = all[i];
    return k;
}

int main(int argc, char **argv)
{
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    if (argc != 4 && argc != 5) {
        fprintf(stderr, "usage: bench_qvol MODEL.qvol float|fixed|float-decision|fixed-decision N [POSES.csv]\n");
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
    static qt_quatd_t qd[4096];
    uint64_t r = 1;
    for (int i = 0; i < 4096; i++)
        qd[i] = qt_quatd_normalize(qt_quatd_make(qt_rng_gauss(&r), qt_rng_gauss(&r), qt_rng_gauss(&r), qt_rng_gauss(&r)));
    if (argc == 5 && (npose = read_poses(argv[4], qd)) <= 0) {
        fprintf(stderr, "%s: no poses (t,qw,qx,qy,qz)\n", argv[4]);
        return 2;
    }
    for (int i = 0; i < npose; i++) {
        qt_quatd_t q = qd[i];
        qf[i] = qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z);
        qt_qfix_t x = {(int32_t)(q.w * 1073741823.0), (int32_t)(q.x * 1073741823.0), (int32_t)(q.y * 1073741823.0),
                       (int32_t)(q.z * 1073741823.0)};
        qx[i] = x;
    }
    bench_loop(&m, !strncmp(argv[2], "fixed", 5), strstr(argv[2], "-decision") == NULL, atol(argv[3]));
    return 0;
}
