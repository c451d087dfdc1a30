/* bench_margin MODEL.qvol [POSES] [SEED]: how close a model's margin is to the geodesic
 * distance to its own boundary (tests/unit/qvol_search.h: a search along geodesics using
 * the model's decisions only), on uniformly random rotations, each searched, by band of the
 * searched distance (0-5, 5-10, 10-20, 20-30 deg; what the margin reads does not choose the
 * poses, so a margin far off still counts), inside and outside: count,
 * mean and worst |error| in degrees, float check; and the fixed check's largest departure
 * from the float one. make bench runs it on learned models (tests/bench/bench.py). */
#include <stdio.h>
#include <stdlib.h>

#include "qtrack/qvol.h"
#include "qtrack/rng.h"
#include "qvol_search.h"

static qt_qfix_t q30x(qt_quatd_t q)
{
    qt_qfix_t r = {(int32_t)lround(q.w * 1073741824.0), (int32_t)lround(q.x * 1073741824.0),
                   (int32_t)lround(q.y * 1073741824.0), (int32_t)lround(q.z * 1073741824.0)};
    return r;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_margin MODEL.qvol [POSES (1000)] [SEED (5)]\n");
        return 2;
    }
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    FILE *f = fopen(argv[1], "rb");
    if (!f) {
        perror(argv[1]);
        return 1;
    }
    size_t n = fread(blob, 1, sizeof blob, f);
    fclose(f);
    qt_qvol_t m;
    if (qt_qvol_load(&m, blob, n) != QT_OK) {
        fprintf(stderr, "bench_margin: %s: not a model\n", argv[1]);
        return 1;
    }
    long want = argc > 2 ? atol(argv[2]) : 1000;
    uint64_t r = argc > 3 ? strtoull(argv[3], NULL, 10) : 5;
    static const double edge[5] = {0, 5, 10, 20, 30};
    int cnt[4][2] = {{0}};
    double sum[4][2] = {{0}}, worst[4][2] = {{0}}, fx = 0;
    for (long it = 0; it < want; it++) {
        qt_quatd_t q = qt_quatd_normalize(qt_quatd_make(qt_rng_gauss(&r), qt_rng_gauss(&r), qt_rng_gauss(&r), qt_rng_gauss(&r)));
        float mg;
        int32_t mx;
        int in = qt_qvol_check(&m, qvs_qf(q), &mg);
        (void)qt_qvol_checkx(&m, q30x(q), &mx);
        double ref = qvs_distance(&m, q, 31, 1);
        if (ref >= 30) continue;
        int b = 0;
        while (b < 3 && ref >= edge[b + 1]) b++;
        double e = fabs(fabs(mg) - ref);
        cnt[b][in]++, sum[b][in] += e;
        if (e > worst[b][in]) worst[b][in] = e;
        if (fabs(mx / 64.0 - mg) > fx) fx = fabs(mx / 64.0 - mg);
    }
    printf("margin vs the searched distance (%s, %ld random rotations):\n", argv[1], want);
    for (int b = 0; b < 4; b++)
        printf("  %2.0f-%2.0f deg: inside %4d mean %.2f worst %5.2f | outside %4d mean %.2f worst %5.2f\n", edge[b],
               edge[b + 1], cnt[b][1], cnt[b][1] ? sum[b][1] / cnt[b][1] : 0, worst[b][1], cnt[b][0],
               cnt[b][0] ? sum[b][0] / cnt[b][0] : 0, worst[b][0]);
    printf("  fixed vs float margin: worst %.3f deg\n", fx);
    return 0;
}
