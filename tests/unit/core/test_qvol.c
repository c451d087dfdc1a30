/* firmware/core/qvol.c: the loader refuses every malformed blob for the right reason and
 * never reads outside it (every truncation, random corruption; run under ASan); the grid
 * and cone checks against an independent swing-twist computation (acos/atan2 in double)
 * on random rotations, in float and in Q1.30. Blobs are built byte by byte here from the
 * format of docs/model-format.md, not with the host learner. */
#include <stdint.h>

#include "check.h"
#include "qtrack/crc.h"
#include "qtrack/qvol.h"
#include "qtrack/rng.h"
#include "qtrack/quat.h"
#include "qtrack/err.h"
#include "sim_motion.h"
#include "sim_sensor.h"
#include "qvol_search.h"


static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];

static void put32(uint8_t *p, uint32_t v) { p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16), p[3] = (uint8_t)(v >> 24); }
static int32_t q30(double v) { return (int32_t)nearbyint(v * 1073741824.0); }

static size_t seal(uint8_t kind, size_t plen)
{
    memcpy(blob, "QVOL", 4);
    blob[4] = 1, blob[5] = kind, blob[6] = blob[7] = 0;
    put32(blob + 8, (uint32_t)plen);
    uint32_t c = qt_crc32(0, blob, 12);
    c = qt_crc32(c, blob + 16, plen);
    put32(blob + 12, c);
    return 16 + plen;
}

static void common(int axis, int p1, int p2)
{
    uint8_t *p = blob + 16;
    put32(p, (uint32_t)q30(1)), put32(p + 4, 0), put32(p + 8, 0), put32(p + 12, 0);
    p[16] = (uint8_t)axis, p[17] = (uint8_t)p1, p[18] = (uint8_t)p2, p[19] = 0;
}

/* grid, axis x, N = 4: the cells of face +x allow twist bins 12..19 = tau in [-45, 45) deg */
static size_t make_grid(void)
{
    int N = 4;
    memset(blob, 0, sizeof blob);
    common(0, N, 32);
    for (int f = 0; f < 6; f++)
        for (int c = 0; c < N * N; c++) put32(blob + 36 + 4 * (f * N * N + c), f == 1 ? 0x000FF000u : 0);
    return seal(1, 20 + 6 * N * N * 4);
}

/* cone about z: swing <= 30 deg (a = sin 15 deg), twist in [-20, 20] deg */
static size_t make_cone(void)
{
    memset(blob, 0, sizeof blob);
    common(2, 0, 0);
    uint8_t *c = blob + 36;
    int32_t v[8] = {q30(sin(15 * QT_RAD_PER_DEG)), q30(sin(15 * QT_RAD_PER_DEG)), q30(cos(-10 * QT_RAD_PER_DEG)), q30(sin(-10 * QT_RAD_PER_DEG)),
                    q30(cos(10 * QT_RAD_PER_DEG)), q30(sin(10 * QT_RAD_PER_DEG)), 30 << 16, 30 << 16};
    for (int k = 0; k < 8; k++) put32(c + 4 * k, (uint32_t)v[k]);
    return seal(2, 20 + 32);
}

static qt_quatd_t rand_q(uint64_t *r)
{
    return qt_quatd_normalize(qt_quatd_make(qt_rng_gauss(r), qt_rng_gauss(r), qt_rng_gauss(r), qt_rng_gauss(r)));
}
static qt_quat_t qf(qt_quatd_t q) { return qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z); }
static qt_qfix_t qx(qt_quatd_t q)
{
    qt_qfix_t r = {q30(q.w), q30(q.x), q30(q.y), q30(q.z)};
    return r;
}

/* independent swing-twist about body axis a: swing angle and twist angle (deg) */
static void swing_twist(qt_quatd_t q, int a, double *swing, double *twist, qt_vec3d_t *d)
{
    if (q.w < 0) q = qt_quatd_neg(q);
    qt_vec3d_t e = qt_vec3d_make(a == 0, a == 1, a == 2);
    *d = qt_quatd_rotate(q, e);
    *swing = acos(fmax(-1, fmin(1, qt_vec3d_dot(*d, e)))) / QT_RAD_PER_DEG;
    double ra = a == 0 ? q.x : a == 1 ? q.y : q.z;
    *twist = 2 * atan2(ra, q.w) / QT_RAD_PER_DEG;
}

/* a random rotation whose swing of +z is at most max_sw deg (any twist) */
static qt_quatd_t rand_swing_within(uint64_t *r, double max_sw)
{
    qt_quatd_t q;
    double sw, tw;
    qt_vec3d_t d;
    do {
        q = rand_q(r);
        swing_twist(q, 2, &sw, &tw, &d);
    } while (sw > max_sw);
    return q;
}

static void test_loader(void)
{
    qt_qvol_t m;
    size_t len = make_grid();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "valid grid loads");
    CHECK(m.kind == QT_QVOL_GRID && m.p1 == 4 && m.len == len, "fields");
    /* every truncation is refused */
    for (size_t l = 0; l < len; l++) CHECK(qt_qvol_load(&m, blob, l) != QT_OK, "truncated to %zu accepted", l);
    struct {
        size_t at;
        uint8_t val;
        int reseal;
        qt_err_t want;
    } cases[] = {
        {0, 'X', 1, QT_E_MODEL_MAGIC}, {4, 3, 1, QT_E_MODEL_VERSION}, {5, 9, 1, QT_E_MODEL_KIND},
        {6, 1, 1, QT_E_MODEL_PARAM},   {40, 0xFF, 0, QT_E_MODEL_CRC}, {33, 0, 1, QT_E_MODEL_PARAM},
        {33, 17, 1, QT_E_MODEL_PARAM}, {34, 16, 1, QT_E_MODEL_PARAM}, {32, 3, 1, QT_E_MODEL_PARAM},
        {19, 0x20, 1, QT_E_MODEL_PARAM}, /* reference far from unit */
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        len = make_grid();
        blob[cases[k].at] = cases[k].val;
        if (cases[k].reseal) {
            /* keep the header's own fields but recompute the CRC so that the field is judged */
            uint32_t c = qt_crc32(qt_crc32(0, blob, 12), blob + 16, len - 16);
            put32(blob + 12, c);
        }
        qt_err_t e = qt_qvol_load(&m, blob, len);
        CHECK(e == cases[k].want, "case %zu: got '%s', want '%s'", k, qt_err_str(e), qt_err_str(cases[k].want));
    }
    /* payload length larger / smaller than the blob */
    len = make_grid();
    put32(blob + 8, (uint32_t)(len - 16 + 4));
    CHECK(qt_qvol_load(&m, blob, len) == QT_E_MODEL_SHORT, "length beyond the blob");
    put32(blob + 8, 0xFFFFFFFFu);
    CHECK(qt_qvol_load(&m, blob, len) == QT_E_MODEL_SHORT, "huge length");
    len = make_grid();
    CHECK(qt_qvol_load(&m, blob, len + 4) == QT_E_MODEL_SIZE, "trailing bytes");
    /* a grid whose N does not match its payload */
    len = make_grid();
    blob[33] = 3;
    put32(blob + 12, qt_crc32(qt_crc32(0, blob, 12), blob + 16, len - 16));
    CHECK(qt_qvol_load(&m, blob, len) == QT_E_MODEL_SIZE, "N inconsistent with size");
    /* cone with a zero semi-axis; implicit with K not matching */
    len = make_cone();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "valid cone loads");
    put32(blob + 36, 0);
    put32(blob + 12, qt_crc32(qt_crc32(0, blob, 12), blob + 16, len - 16));
    CHECK(qt_qvol_load(&m, blob, len) == QT_E_MODEL_PARAM, "zero semi-axis");
    memset(blob, 0, sizeof blob);
    common(0, 2, 0);
    len = seal(3, 20 + 4 + 44);
    CHECK(qt_qvol_load(&m, blob, len) == QT_E_MODEL_SIZE, "implicit K=2 with one primitive");
    /* random corruption: refused, or (CRC collision) still safe to check */
    uint64_t r = 99;
    int refused = 0, changed = 0;
    static uint8_t orig[sizeof blob];
    for (int it = 0; it < 20000; it++) {
        len = it % 2 ? make_grid() : make_cone();
        memcpy(orig, blob, len);
        int flips = 1 + (int)(qt_rng_next(&r) % 4);
        for (int f = 0; f < flips; f++) blob[qt_rng_next(&r) % len] ^= (uint8_t)(1u << (qt_rng_next(&r) % 8));
        size_t l = qt_rng_next(&r) % 8 == 0 ? (size_t)(qt_rng_next(&r) % (len + 8)) : len;
        int differs = l != len || memcmp(orig, blob, len) != 0; /* two flips of one bit cancel */
        changed += differs;
        if (qt_qvol_load(&m, blob, l) != QT_OK) {
            refused++;
            continue;
        }
        CHECK(!differs, "a corrupted blob loaded (iteration %d)", it);
        float mg;
        (void)qt_qvol_check(&m, qt_quat_identity(), &mg);
    }
    CHECK(refused == changed && changed > 19000, "all %d corrupted blobs refused (%d)", changed, refused);
}

static void test_grid_semantics(void)
{
    qt_qvol_t m;
    size_t len = make_grid();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "grid");
    uint64_t r = 5;
    int wrong_f = 0, wrong_x = 0, near = 0, inside = 0;
    for (int i = 0; i < 200000; i++) {
        qt_quatd_t q = rand_q(&r);
        double sw, tw;
        qt_vec3d_t d;
        swing_twist(q, 0, &sw, &tw, &d);
        int face_px = d.x >= fabs(d.y) && d.x >= fabs(d.z);
        int want = face_px && tw >= -45 && tw < 45;
        /* near a boundary (face edge or twist limit) rounding may go either way */
        double edge = fmin(fmin(d.x - fabs(d.y), d.x - fabs(d.z)), fmin(fabs(tw + 45), fabs(tw - 45)));
        if (fabs(edge) < 1e-4) {
            near++;
            continue;
        }
        float mg;
        int32_t mx;
        int f = qt_qvol_check(&m, qf(q), &mg), x = qt_qvol_checkx(&m, qx(q), &mx);
        wrong_f += f != want, wrong_x += x != want;
        inside += want;
        CHECK((mg > 0) == f && (mx > 0) == x, "margin sign follows the decision");
    }
    CHECK(wrong_f == 0 && wrong_x == 0, "grid decisions: %d float, %d fixed wrong (%d near edges skipped)", wrong_f,
          wrong_x, near);
    /* share of rotation space: one face (1/6 of directions) x 8/32 of twist = 1/24 */
    CHECK(fabs(inside / 200000.0 - 1.0 / 24) < 0.002, "grid share %.4f vs 1/24", inside / 200000.0);
}

static void test_cone_semantics(void)
{
    qt_qvol_t m;
    size_t len = make_cone();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "cone");
    uint64_t r = 6;
    int wrong_f = 0, wrong_x = 0, inside = 0;
    double worst_margin = 0;
    for (int i = 0; i < 400000; i++) {
        /* concentrate samples near the cone so that both sides are exercised */
        qt_quatd_t q = i % 2 ? rand_q(&r)
                             : qt_quatd_from_rotvec(qt_vec3d_make(0.6 * qt_rng_gauss(&r), 0.6 * qt_rng_gauss(&r), 0.4 * qt_rng_gauss(&r)));
        double sw, tw;
        qt_vec3d_t d;
        swing_twist(q, 2, &sw, &tw, &d);
        int want = sw <= 30 && tw >= -20 && tw <= 20;
        if (fabs(sw - 30) < 1e-3 || fabs(fabs(tw) - 20) < 1e-3) continue;
        float mg;
        int32_t mx;
        int f = qt_qvol_check(&m, qf(q), &mg), x = qt_qvol_checkx(&m, qx(q), &mx);
        wrong_f += f != want, wrong_x += x != want;
        inside += want;
        if (want) {
            /* margin against the true distance to the boundary: min(30 - swing, 20 - |twist|) */
            double truth = fmin(30 - sw, 20 - fabs(tw));
            worst_margin = fmax(worst_margin, fabs(mg - truth));
            CHECK(fabs(mx / 64.0 - mg) < 0.1, "fixed margin %.3f vs float %.3f", mx / 64.0, mg);
        }
    }
    CHECK(wrong_f == 0 && wrong_x == 0, "cone decisions: %d float, %d fixed wrong", wrong_f, wrong_x);
    CHECK(inside > 10000, "enough inside samples");
    CHECK(worst_margin < 3.0, "cone margin within 3 deg of the true distance (worst %.2f)", worst_margin);
    printf("cone: margin vs true distance to the boundary: worst %.2f deg\n", worst_margin);
}

/* grid, axis z, N = 10, version 1: the cells whose centre lies within 55 deg of +z (over five
 * faces) allow the twist bins whose centre is in [-60 + 30 dx, 45 + 20 dy] deg (dx, dy: the
 * centre's x and y), the rest none: a boundary stepped in swing and in twist, across faces */
static size_t make_grid_stepped(void)
{
    static const int nx[3] = {1, 2, 0};
    int N = 10;
    memset(blob, 0, sizeof blob);
    common(2, N, 32);
    for (int f = 0; f < 6; f++)
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++) {
                int fa = f / 2, fb = nx[fa], fc = nx[fb];
                double c[3];
                c[fa] = f & 1 ? 1 : -1, c[fb] = -1 + (2 * i + 1.0) / N, c[fc] = -1 + (2 * j + 1.0) / N;
                double n = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
                uint32_t mask = 0;
                if (acos(c[2] / n) < 55 * QT_RAD_PER_DEG)
                    for (int b = 0; b < 32; b++) {
                        double t = -180 + 11.25 * (b + 0.5);
                        if (t >= -60 + 30 * c[0] / n && t <= 45 + 20 * c[1] / n) mask |= 1u << b;
                    }
                put32(blob + 36 + 4 * ((f * N + i) * N + j), mask);
            }
    return seal(1, 20 + 6 * N * N * 4);
}

static double grid_distance(const qt_qvol_t *m, qt_quatd_t q, double lim) { return qvs_distance(m, q, lim, 0); }

/* The grid's margin is the distance to the boundary, continuous (no steps of whole cells or
 * bins), and the same in float and in fixed point. */
static void test_grid_margin(void)
{
    qt_qvol_t m;
    size_t len = make_grid_stepped();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "stepped grid");
    uint64_t r = 8;
    int n = 0, nin = 0, within1 = 0, distinct = 0;
    double sum = 0, worst = 0, worst_fx = 0, lim = 17;
    static int seen[64 * 64];
    for (int it = 0; it < 400; it++) {
        /* poses over the model's region and around it: swing up to 75 deg from +z, any twist */
        qt_quatd_t q = rand_swing_within(&r, 75);
        float mg;
        int32_t mx;
        int in = qt_qvol_check(&m, qf(q), &mg), inx = qt_qvol_checkx(&m, qx(q), &mx);
        double ref = grid_distance(&m, q, lim + 1);
        CHECK(in == inx && (mg > 0) == in && (mx > 0) == in, "decision and margin sign, float and fixed");
        worst_fx = fmax(worst_fx, fabs(mx / 64.0 - mg));
        double e = fabs(mg) - ref;
        if (ref < lim) {
            n++, nin += in, sum += fabs(e), within1 += fabs(e) <= 1.0;
            worst = fmax(worst, fabs(e));
            int key = (int)(fabs(mg) * 64) & (64 * 64 - 1);
            distinct += !seen[key], seen[key] = 1;
            CHECK(fabs(mg) <= ref + 2.5, "the margin %.2f never far beyond the distance %.2f", mg, ref);
        }
    }
    printf("grid margin vs the searched distance to the boundary (%d poses within %.0f deg of it, %d inside): "
           "mean error %.2f deg, %d within 1 deg, worst %.2f; fixed vs float worst %.3f deg; %d distinct margins\n",
           n, lim, nin, sum / n, within1, worst, worst_fx, distinct);
    CHECK(n >= 100 && nin >= 30 && n - nin >= 30, "poses on both sides: %d, %d inside", n, nin);
    CHECK(sum / n <= 0.5, "mean margin error %.2f deg", sum / n);
    CHECK(within1 >= 0.9 * n, "%d of %d margins within 1 deg of the distance", within1, n);
    CHECK(worst <= 2.5, "worst margin error %.2f deg", worst);
    CHECK(worst_fx <= 0.25, "fixed and float margins within 0.25 deg (worst %.3f)", worst_fx);
    CHECK(distinct >= 0.9 * n, "continuous: %d distinct margins of %d", distinct, n);
}

/* A model's margin against the geodesic search on poses exp(sd * gauss + off) within 30 deg of its
 * boundary, split by side: counts, mean and worst |error| (deg); with fixed, the fixed check
 * is held to the float one (decision, and margin within 0.1 deg). */
typedef struct {
    int n[2];             /* outside, inside */
    double sum[2], worst[2];
} margin_err_t;

static margin_err_t margin_errors(const qt_qvol_t *m, uint64_t seed, int poses, const double sd[3], double off_x,
                                  int fixed, const char *what)
{
    margin_err_t e = {{0, 0}, {0, 0}, {0, 0}};
    uint64_t r = seed;
    for (int it = 0; it < poses; it++) {
        qt_quatd_t q = qt_quatd_from_rotvec(qt_vec3d_make(sd[0] * qt_rng_gauss(&r) + off_x, sd[1] * qt_rng_gauss(&r),
                                                          sd[2] * qt_rng_gauss(&r)));
        float mg;
        int in = qt_qvol_check(m, qf(q), &mg);
        if (fixed) {
            int32_t mx;
            int inx = qt_qvol_checkx(m, qx(q), &mx);
            CHECK(in == inx && fabs(mx / 64.0 - mg) < 0.1, "%s: fixed %d %.2f vs float %d %.2f", what, inx, mx / 64.0, in, mg);
        }
        double ref = qvs_distance(m, q, 31, 1);
        if (ref >= 30) continue;
        double err = fabs(fabs(mg) - ref);
        e.n[in]++, e.sum[in] += err, e.worst[in] = fmax(e.worst[in], err);
    }
    printf("%s margin vs the searched distance (poses within 30 deg): inside %d, mean %.2f, worst %.2f deg; outside %d, "
           "mean %.2f, worst %.2f deg\n", what, e.n[1], e.n[1] ? e.sum[1] / e.n[1] : 0, e.worst[1], e.n[0],
           e.n[0] ? e.sum[0] / e.n[0] : 0, e.worst[0]);
    return e;
}

/* The cone's margin against the same search, on both sides of the boundary, within 2 deg (a
 * pose outside both the swing and the twist: the two together); float = fixed. */
static void test_cone_margin(void)
{
    qt_qvol_t m;
    size_t len = make_cone();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "cone");
    static const double sd[3] = {0.5, 0.5, 0.45};
    margin_err_t e = margin_errors(&m, 12, 200, sd, 0, 1, "cone");
    CHECK(e.n[1] >= 20 && e.worst[1] <= 2.0, "cone margin inside within 2 deg of the distance (worst %.2f)", e.worst[1]);
    CHECK(e.n[0] >= 20 && e.worst[0] <= 2.0, "cone margin outside within 2 deg of the distance (worst %.2f)", e.worst[0]);
    /* an eccentric cone with an uneven twist range (swing half-angles 80 and 20 deg about z,
     * twist in [-30, 50] deg): the nearest point of its ellipse lies far from the pose's own
     * direction, and the edges' feet matter */
    int32_t v[8] = {q30(sin(40 * QT_RAD_PER_DEG)), q30(sin(10 * QT_RAD_PER_DEG)), q30(cos(-15 * QT_RAD_PER_DEG)),
                    q30(sin(-15 * QT_RAD_PER_DEG)), q30(cos(25 * QT_RAD_PER_DEG)), q30(sin(25 * QT_RAD_PER_DEG)), 80 << 16, 20 << 16};
    for (int k = 0; k < 8; k++) put32(blob + 36 + 4 * k, (uint32_t)v[k]);
    CHECK(qt_qvol_load(&m, blob, seal(2, 20 + 32)) == QT_OK, "eccentric cone");
    static const double sd2[3] = {0.9, 0.4, 0.5};
    e = margin_errors(&m, 13, 300, sd2, 0, 1, "eccentric cone");
    CHECK(e.n[1] >= 20 && e.worst[1] <= 2.0, "eccentric cone margin inside within 2 deg (worst %.2f)", e.worst[1]);
    CHECK(e.n[0] >= 20 && e.worst[0] <= 2.0, "eccentric cone margin outside within 2 deg (worst %.2f)", e.worst[0]);
    /* a distance is 1-Lipschitz: poses a small turn apart (6e-5 a component, about 0.01 deg)
     * have margins no farther apart than that turn and the 1/64 deg steps, within 32 deg of
     * the boundary, across it as well (the polygon's own distance stepped by twice its sag
     * there, and where a face's foot gave way to an edge) */
    uint64_t rl = 21;
    double lip = 0;
    int pairs = 0;
    for (int it = 0; it < 200000; it++) {
        qt_quatd_t q = qt_quatd_from_rotvec(qt_vec3d_make(0.9 * qt_rng_gauss(&rl), 0.4 * qt_rng_gauss(&rl), 0.5 * qt_rng_gauss(&rl)));
        qt_quatd_t q2 = qt_quatd_normalize(qt_quatd_make(q.w + 6e-5 * qt_rng_gauss(&rl), q.x + 6e-5 * qt_rng_gauss(&rl),
                                                         q.y + 6e-5 * qt_rng_gauss(&rl), q.z + 6e-5 * qt_rng_gauss(&rl)));
        float m1, m2;
        (void)qt_qvol_check(&m, qf(q), &m1), (void)qt_qvol_check(&m, qf(q2), &m2);
        if (fabs(m1) > 32 || fabs(m2) > 32) continue;
        double turn = 2 * acos(fmin(1.0, fabs(q.w * q2.w + q.x * q2.x + q.y * q2.y + q.z * q2.z))) / QT_RAD_PER_DEG;
        lip = fmax(lip, fabs(m1 - m2) - turn);
        pairs++;
    }
    CHECK(pairs > 50000 && lip <= 4.0 / 64, "eccentric cone margin 1-Lipschitz within 4/64 deg (worst excess %.3f, %d pairs)",
          lip, pairs);
    printf("eccentric cone: margins of %d pose pairs within the turn between them + %.3f deg\n", pairs, lip);
    len = make_cone();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "cone");
    /* poses that are not rotations (a NaN from a broken filter, zero, far from unit, the
     * extremes of Q1.30): an answer, outside, with a margin within half a turn (the sanitizers
     * watch the integer margin's arithmetic) */
    const float nan = NAN;
    qt_quat_t bad_f[5] = {{nan, 0, 0, 0}, {0, 0, 0, 0}, {3, -3, 3, -3}, {1e30f, 1e30f, -1e30f, 1e30f}, {0, nan, 1, 0}};
    for (int i = 0; i < 5; i++) {
        float mg = 0;
        (void)qt_qvol_check(&m, bad_f[i], &mg);
        CHECK(mg >= -180 && mg <= 180, "cone margin on a bad float pose %d: %.2f", i, mg);
    }
    qt_qfix_t bad_x[4] = {{INT32_MIN, INT32_MIN, INT32_MIN, INT32_MIN}, {INT32_MAX, INT32_MAX, INT32_MAX, INT32_MAX},
                          {0, 0, 0, 0}, {INT32_MAX, INT32_MIN, INT32_MAX, INT32_MIN}};
    for (int i = 0; i < 4; i++) {
        int32_t mx = 0;
        (void)qt_qvol_checkx(&m, bad_x[i], &mx);
        CHECK(mx >= -180 * 64 && mx <= 180 * 64, "cone margin on a bad fixed pose %d: %d", i, (int)mx);
    }
    /* a bound whose (cos, sin) is not a unit vector is refused */
    uint8_t keep[4];
    memcpy(keep, blob + 36 + 12, 4);
    put32(blob + 36 + 12, (uint32_t)q30(0.9));
    CHECK(qt_qvol_load(&m, blob, seal(2, 20 + 32)) == QT_E_MODEL_PARAM, "cone with a non-unit twist bound refused");
    memcpy(blob + 36 + 12, keep, 4);
}

/* implicit, K = 2 isotropic primitives of 40 deg radius (A = I / sin^2 20, tau = 1), one at the
 * identity and one turned 50 deg about x: a union of two balls of rotations. scale: the
 * degrees per unit of sqrt(m) at the boundary, 2 sin 20 / cos 20 rad. */
static size_t make_implicit2(void)
{
    memset(blob, 0, sizeof blob);
    common(0, 2, 0);
    uint8_t *p = blob + 36;
    put32(p, 1u << 16);
    double sg = sin(20 * QT_RAD_PER_DEG), a = 1 / (sg * sg), scale = 2 * sg / cos(20 * QT_RAD_PER_DEG) / QT_RAD_PER_DEG;
    for (int k = 0; k < 2; k++) {
        uint8_t *pr = p + 4 + 44 * k;
        double h = k ? 25 * QT_RAD_PER_DEG : 0;
        int32_t c[4] = {q30(cos(h)), q30(sin(h)), 0, 0};
        for (int i = 0; i < 4; i++) put32(pr + 4 * i, (uint32_t)c[i]);
        int32_t A[6] = {(int32_t)lround(a * 524288), 0, 0, (int32_t)lround(a * 524288), 0, (int32_t)lround(a * 524288)};
        for (int i = 0; i < 6; i++) put32(pr + 16 + 4 * i, (uint32_t)A[i]);
        put32(pr + 40, (uint32_t)lround(scale * 65536));
    }
    return seal(3, 20 + 4 + 2 * 44);
}

/* The implicit kind's margin against the geodesic search, within 30 deg of the boundary, within
 * 2 deg either side: (tau - sqrt m) scale of the primitive with the least m, and where the pose
 * lies in two primitives, the union of the two as balls (inside where the balls overlap the
 * union reaches farther than either: the largest of the primitives' own margins measured 2.54
 * deg there); the fixed check held to the float one. */
static void test_implicit_margin(void)
{
    qt_qvol_t m;
    size_t len = make_implicit2();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "implicit");
    static const double sd[3] = {0.7, 0.5, 0.5};
    margin_err_t e = margin_errors(&m, 13, 200, sd, 0.4, 1, "implicit (two 40-deg balls)");
    CHECK(e.n[1] >= 20 && e.n[0] >= 20 && e.worst[1] <= 2 && e.worst[0] <= 2, "implicit: poses on both sides (%d, %d), "
          "margin within 2 deg of the distance (worst %.2f inside, %.2f outside)", e.n[1], e.n[0], e.worst[1], e.worst[0]);
}

/* field, axis z, N = 10: s the angle to a 55-deg cap about +z (the exact distance on the
 * sphere), twist range [-60 + 30 dx, 45 + 20 dy] deg (dx, dy: the direction's x and y) as
 * middle and half-width -- the stepped grid's region made smooth, its twist bounds sloped,
 * across five faces. */
static size_t make_field(int N)
{
    static const int nx[3] = {1, 2, 0};
    int W = N + 1, V = 6 * W * W;
    memset(blob, 0, sizeof blob);
    common(2, N, 0);
    uint8_t *S = blob + 36, *C = S + V, *H = C + V;
    for (int f = 0; f < 6; f++)
        for (int i = 0; i < W; i++)
            for (int j = 0; j < W; j++) {
                int fa = f / 2, fb = nx[fa], fc = nx[fb], k = (f * W + i) * W + j;
                double c[3];
                c[fa] = f & 1 ? 1 : -1, c[fb] = -1 + 2.0 * i / N, c[fc] = -1 + 2.0 * j / N;
                double n = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), dx = c[0] / n, dy = c[1] / n;
                double sd = 55 - acos(c[2] / n) / QT_RAD_PER_DEG, lo = -60 + 30 * dx, hi = 45 + 20 * dy;
                S[k] = (uint8_t)(int8_t)lround(fmax(-127, fmin(127, sd / 0.5)));
                C[k] = (uint8_t)(int8_t)lround((lo + hi) / 2 / 1.5);
                H[k] = (uint8_t)lround((hi - lo) / 2 / 0.75);
            }
    return seal(4, 20 + 3 * (size_t)V);
}


/* A field blob: every truncation and a wrong N or p2 refused; any bytes in its three arrays
 * (resealed, so that they load) checked on any pose, unit or not, without undefined
 * behaviour (UBSan in host-asan) and with a margin whose sign is the decision. */
static void test_field_loader(void)
{
    qt_qvol_t m;
    size_t len = make_field(4);
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK && m.kind == QT_QVOL_FIELD && m.p1 == 4, "valid field loads");
    for (size_t l = 0; l < len; l++) CHECK(qt_qvol_load(&m, blob, l) != QT_OK, "field truncated to %zu accepted", l);
    blob[33] = 5; /* N against the payload */
    put32(blob + 12, qt_crc32(qt_crc32(0, blob, 12), blob + 16, len - 16));
    CHECK(qt_qvol_load(&m, blob, len) == QT_E_MODEL_SIZE, "field N inconsistent with its size");
    len = make_field(4);
    blob[34] = 32; /* p2 must be 0 */
    put32(blob + 12, qt_crc32(qt_crc32(0, blob, 12), blob + 16, len - 16));
    CHECK(qt_qvol_load(&m, blob, len) == QT_E_MODEL_PARAM, "field p2 not 0");
    uint64_t r = 31;
    int bad = 0;
    for (int it = 0; it < 300; it++) {
        len = make_field(1 + it % 6);
        for (size_t k = 36; k < len; k++) blob[k] = (uint8_t)qt_rng_next(&r);
        blob[32] = (uint8_t)(it % 3);
        put32(blob + 12, qt_crc32(qt_crc32(0, blob, 12), blob + 16, len - 16));
        if (qt_qvol_load(&m, blob, len) != QT_OK) {
            bad++;
            continue;
        }
        for (int k = 0; k < 40; k++) {
            qt_quatd_t q = rand_q(&r);
            float mg;
            int32_t mx;
            int in = qt_qvol_check(&m, qf(q), &mg), inx = qt_qvol_checkx(&m, qx(q), &mx);
            if ((mg > 0) != in || (mx > 0) != inx || !(fabsf(mg) < 400)) bad++;
        }
        static const int32_t ex[] = {INT32_MIN, -QT_Q30_ONE, 0, QT_Q30_ONE, INT32_MAX};
        for (int k = 0; k < 25; k++) {
            qt_qfix_t qq = {ex[k % 5], ex[(k / 5) % 5], ex[(k + 2) % 5], ex[(k + 3) % 5]};
            int32_t mx;
            int inx = qt_qvol_checkx(&m, qq, &mx);
            if ((mx > 0) != inx) bad++;
        }
    }
    CHECK(bad == 0, "random field contents: %d loads refused or margins off their decision", bad);
}

/* The field's margin against the geodesic search, poses within 30 deg of the boundary on
 * either side: |error| <= 2 deg (the bound), continuous, float = fixed. */
static void test_field_margin(void)
{
    qt_qvol_t m;
    size_t len = make_field(10);
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "field");
    uint64_t r = 21;
    int n[2] = {0, 0}, distinct = 0, far = 0;
    double sum[2] = {0, 0}, worst[2] = {0, 0}, worst_fx[2] = {0, 0}, worst_fx_all = 0, lim = 30;
    static int seen[1 << 14];
    for (int it = 0; it < 400; it++) {
        qt_quatd_t q = rand_swing_within(&r, 90);
        float mg;
        int32_t mx;
        int in = qt_qvol_check(&m, qf(q), &mg), inx = qt_qvol_checkx(&m, qx(q), &mx);
        CHECK(in == inx && (mg > 0) == in && (mx > 0) == in, "field: decision and margin sign, float and fixed");
        worst_fx_all = fmax(worst_fx_all, fabs(mx / 64.0 - mg));
        double ref = qvs_distance(&m, q, lim + 1, 1);
        if (ref >= lim) continue;
        worst_fx[in] = fmax(worst_fx[in], fabs(mx / 64.0 - mg));
        double e = fabs(fabs(mg) - ref);
        n[in]++, sum[in] += e, worst[in] = fmax(worst[in], e), far += ref > 18;
        int key = (int)(fabs(mg) * 64) & ((1 << 14) - 1);
        distinct += !seen[key], seen[key] = 1;
    }
    printf("field margin vs the searched distance (poses within %.0f deg, %d of them beyond 18): inside %d, mean %.2f, "
           "worst %.2f deg; outside %d, mean %.2f, worst %.2f deg; fixed vs float worst %.3f inside, %.3f outside (%.3f "
           "at any distance); %d distinct\n", lim, far, n[1], sum[1] / n[1], worst[1], n[0], sum[0] / n[0], worst[0],
           worst_fx[1], worst_fx[0], worst_fx_all, distinct);
    CHECK(n[1] >= 40 && n[0] >= 40 && far >= 30, "poses on both sides (%d, %d), %d beyond 18 deg", n[1], n[0], far);
    CHECK(worst[1] <= 2.0 && worst[0] <= 2.0, "field margin within 2 deg (worst %.2f inside, %.2f outside)", worst[1],
          worst[0]);
    /* outside, the margin takes a second look at its linearized foot, located again: the two
     * paths' located poses (2^-15 apart) part there by up to 0.19 deg (20000 poses) */
    CHECK(worst_fx[1] <= 0.05 && worst_fx[0] <= 0.25, "fixed and float margins within 0.05 deg inside, 0.25 outside "
          "(worst %.3f, %.3f)", worst_fx[1], worst_fx[0]);
    CHECK(worst_fx_all <= 0.5, "fixed and float margins within 0.5 deg anywhere (worst %.3f)", worst_fx_all);
    CHECK(distinct >= 0.9 * (n[0] + n[1]), "continuous: %d distinct margins of %d", distinct, n[0] + n[1]);
}

/* Any Q1.30 quaternion, unit or not, down to the saturated corners: the fixed check answers
 * 0 or 1 with a finite margin and without undefined behaviour (this test also runs under
 * UBSan in the host-asan preset). */
static void test_extreme_inputs(void)
{
    static const int32_t v[] = {INT32_MIN, INT32_MIN + 1, -QT_Q30_ONE, -1, 0, 1, QT_Q30_ONE, INT32_MAX};
    size_t (*make[2])(void) = {make_grid, make_cone};
    int bad = 0, n = 0;
    for (int k = 0; k < 2; k++) {
        qt_qvol_t m;
        size_t len = make[k]();
        CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "model %d", k);
        for (int a = 0; a < 8; a++)
            for (int b = 0; b < 8; b++)
                for (int c = 0; c < 8; c++)
                    for (int d = 0; d < 8; d++, n++) {
                        qt_qfix_t q = {v[a], v[b], v[c], v[d]};
                        int32_t mg = INT32_MIN;
                        int in = qt_qvol_checkx(&m, q, &mg);
                        int wrong = (in != 0 && in != 1) || mg == INT32_MIN || (mg > 0) != in;
                        if (wrong && getenv("QVOL_DEBUG"))
                            printf("model %d q %d %d %d %d: in %d margin %d\n", k, q.w, q.x, q.y, q.z, in, mg);
                        bad += wrong;
                    }
    }
    CHECK(bad == 0, "extreme Q1.30 inputs: %d of %d answers malformed", bad, n);
    /* half-turns about axes perpendicular to the cone's (z): w = 0 and no z part, the swing is
     * 180 degrees and the swing-twist split degenerate; outside a 30-degree cone, both paths */
    qt_qvol_t m;
    size_t len = make_cone();
    CHECK(qt_qvol_load(&m, blob, len) == QT_OK, "cone");
    for (int k = 0; k < 12; k++) {
        double a = k * 30 * QT_RAD_PER_DEG;
        qt_quatd_t q = qt_quatd_make(0, cos(a), sin(a), 0);
        float mg;
        int32_t mx;
        int f = qt_qvol_check(&m, qf(q), &mg), x = qt_qvol_checkx(&m, qx(q), &mx);
        CHECK(!f && !x && mg < 0 && mx < 0, "half-turn about (%.2f, %.2f, 0): outside (float %d %.1f, fixed %d %d)",
              cos(a), sin(a), f, mg, x, mx);
    }
}

int main(void)
{
    test_loader();
    test_extreme_inputs();
    test_grid_semantics();
    test_cone_semantics();
    test_grid_margin();
    test_cone_margin();
    test_implicit_margin();
    test_field_loader();
    test_field_margin();
    /* the description (version 2): written, read back, checked; version 1 still loads */
    {
        size_t l1 = make_cone();
        qt_qvol_t v1m, v2m;
        CHECK(qt_qvol_load(&v1m, blob, l1) == QT_OK && v1m.meta == NULL, "a version-1 model loads, no description");
        qt_qvol_meta_t d = {QT_QVOL_POSE_RELATIVE, QT_QVOL_SEG_UPPER_ARM, QT_QVOL_REL_THORAX, 2890, 123456,
                            "rw,rx,ry,rz", "left shoulder"}, back;
        qt_qvol_meta_put(&d, blob + l1);
        blob[4] = 2;
        put32(blob + 8, (uint32_t)(l1 - 16 + QT_QVOL_META_LEN));
        put32(blob + 12, qt_crc32(qt_crc32(0, blob, 12), blob + 16, l1 - 16 + QT_QVOL_META_LEN));
        size_t l2 = l1 + QT_QVOL_META_LEN;
        CHECK(qt_qvol_load(&v2m, blob, l2) == QT_OK && qt_qvol_meta(&v2m, &back) == 0 && back.pose == d.pose &&
                  back.segment == d.segment && back.relative_to == d.relative_to && back.share_1e4 == 2890 &&
                  back.training == 123456 && !strcmp(back.columns, "rw,rx,ry,rz") && !strcmp(back.name, "left shoulder"),
              "the description round trip");
        CHECK(v2m.part_len == v1m.part_len && qt_qvol_meta(&v1m, &back) == QT_ENOENT, "the kind's part unchanged");
        qt_quat_t q = qt_quat_make(0.9f, 0.1f, 0.3f, -0.2f);
        float m1, m2;
        q = qt_quat_normalize(q);
        CHECK(qt_qvol_check(&v1m, q, &m1) == qt_qvol_check(&v2m, q, &m2) && m1 == m2, "both versions check alike");
        static const struct { int off; uint8_t v; const char *what; } bad[] = {
            {0, 2, "meta version"}, {1, 2, "pose"}, {3, 0x28, "share past 10000"}, {8 + 3, 0x07, "control character in columns"},
            {24 + 20, 0x80, "byte 128 in the name"}, {56, 3, "segment"}, {57, 3, "relative to"}, {60, 1, "reserved byte"},
            {8 + 15, 'x', "columns without their NUL... then text after it"}};
        for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
            static uint8_t b2[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
            memcpy(b2, blob, l2);
            uint8_t *md = b2 + l1;
            md[bad[k].off] = bad[k].v;
            if (bad[k].off == 8 + 15) md[8 + 11] = 0; /* a NUL, then text again */
            put32(b2 + 12, qt_crc32(qt_crc32(0, b2, 12), b2 + 16, l2 - 16));
            qt_qvol_t t;
            CHECK(qt_qvol_load(&t, b2, l2) == QT_E_MODEL_PARAM, "description refused: %s", bad[k].what);
        }
    }
    return check_report("test_qvol");
}
