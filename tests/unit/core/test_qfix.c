/* firmware/core/qfix.c against scipy on inputs that lie on the Q1.30 grid
 * (tests/ref/quat_ref.py, ops "fix*"): every component within 4 * 2^-30 per operation. */
#include <stdint.h>

/* This file's copy of the inline qt_fix_mul64 is the split (four 16-bit partial products)
 * form that ARMv6-M builds use without GCC; it is checked against the plain product. (The
 * Cortex-M0 assembly form is checked on target: the QEMU micro:bit's traces must equal the
 * host's bit for bit, tests/host/test_qemu_board.py.) */
#define QT_FIX_MUL64_SPLIT
#include "check.h"
#include "qtrack/qfix.h"

#define LSB (1.0 / 1073741824.0)
#define TOL (4 * LSB)

static int32_t q30(double v)
{
    double s = v * 1073741824.0;
    if (s != nearbyint(s) || s > 2147483647.0 || s < -2147483648.0) {
        fprintf(stderr, "reference input %.17g is not on the Q1.30 grid\n", v);
        exit(2);
    }
    return (int32_t)s;
}
static qt_qfix_t qx(const double *v)
{
    qt_qfix_t q = {q30(v[0]), q30(v[1]), q30(v[2]), q30(v[3])};
    return q;
}
static void put_q(double *o, qt_qfix_t q) { o[0] = q.w * LSB, o[1] = q.x * LSB, o[2] = q.y * LSB, o[3] = q.z * LSB; }

static double worst[8];
static const char *names[8] = {"fixmul", "fixrotate", "fixto_mat", "fixfrom_mat", "fixnormalize", "fixfrom_rotvec"};

static void check_case(const ref_case_t *c)
{
    double o[REF_MAX];
    int n = -1, which = -1, sign_free = 0;
    const double *in = c->in;
    if (!strcmp(c->op, "fixmul")) {
        put_q(o, qt_qfix_mul(qx(in), qx(in + 4))), n = 4, which = 0;
    } else if (!strcmp(c->op, "fixrotate")) {
        qt_vfix_t v = {q30(in[4]), q30(in[5]), q30(in[6])};
        qt_vfix_t r = qt_qfix_rotate(qx(in), v);
        o[0] = r.x * LSB, o[1] = r.y * LSB, o[2] = r.z * LSB, n = 3, which = 1;
    } else if (!strcmp(c->op, "fixto_mat")) {
        qt_mfix_t m = qt_qfix_to_mat(qx(in));
        for (int i = 0; i < 9; i++) o[i] = m.m[i / 3][i % 3] * LSB;
        n = 9, which = 2;
    } else if (!strcmp(c->op, "fixfrom_mat")) {
        qt_mfix_t m;
        for (int i = 0; i < 9; i++) m.m[i / 3][i % 3] = q30(in[i]);
        put_q(o, qt_qfix_from_mat(m)), n = 4, which = 3, sign_free = 1;
    } else if (!strcmp(c->op, "fixnormalize")) {
        qt_qfix_t r;
        CHECK(qt_qfix_normalize(qx(in), &r) == 0, "line %lu: normalize failed", c->line);
        put_q(o, r), n = 4, which = 4;
    } else if (!strcmp(c->op, "fixfrom_rotvec")) {
        qt_vfix_t v = {q30(in[0]), q30(in[1]), q30(in[2])};
        qt_qfix_t r;
        CHECK(qt_qfix_from_rotvec(v, &r) == 0, "line %lu: from_rotvec range", c->line);
        put_q(o, r), n = 4, which = 5, sign_free = 1;
    }
    CHECK(n == c->nout, "line %lu: %s: unknown op or output count", c->line, c->op);
    if (n != c->nout) return;
    double d = 0, dn = 0;
    for (int i = 0; i < n; i++) {
        d = fmax(d, fabs(o[i] - c->out[i]));
        dn = fmax(dn, fabs(o[i] + c->out[i]));
    }
    if (sign_free) d = fmin(d, dn);
    if (d > worst[which]) worst[which] = d;
    CHECK(d <= TOL, "line %lu: %s off by %.2f LSB", c->line, c->op, d / LSB);
}

int main(int argc, char **argv)
{
    FILE *f = ref_open(argc, argv);
    ref_case_t c = {0};
    unsigned long cases = 0;
    while (ref_next(f, &c)) {
        if (strncmp(c.op, "fix", 3)) continue;
        check_case(&c);
        cases++;
    }
    fclose(f);
    CHECK(cases > 1500, "only %lu fixed-point cases", cases);

    /* edges without a scipy counterpart */
    qt_qfix_t z = {0, 0, 0, 0}, r;
    CHECK(qt_qfix_normalize(z, &r) != 0 && r.w == QT_Q30_ONE, "normalize(0) reports and gives identity");
    qt_qfix_t big = {INT32_MAX, INT32_MAX, INT32_MIN, INT32_MAX};
    CHECK(qt_qfix_normalize(big, &r) == 0, "normalize of extreme components");
    CHECK_NEAR(r.w * LSB, 0.5, TOL, "extreme normalize w %d", r.w);
    qt_vfix_t huge = {INT32_MAX, INT32_MAX, INT32_MAX};
    CHECK(qt_qfix_from_rotvec(huge, &r) != 0, "rotvec beyond 2 rad is reported");
    uint64_t s = (uint64_t)r.w * (uint64_t)r.w + (uint64_t)((int64_t)r.x * r.x) * 3;
    CHECK(s > ((uint64_t)1 << 60) - ((uint64_t)1 << 34) && s < ((uint64_t)1 << 60) + ((uint64_t)1 << 34),
          "clamped rotvec still unit");
    CHECK_NEAR(r.w * LSB, cos(1.0), TOL, "clamped to 2 rad: w %.9f", r.w * LSB);
    CHECK(qt_fix_isqrt64(UINT64_MAX) == 0xFFFFFFFFu && qt_fix_isqrt64(99) == 9 && qt_fix_isqrt64(0) == 0, "isqrt64");
    CHECK(qt_fix_mul30(INT32_MIN, INT32_MIN) == INT32_MAX, "mul30 saturates");
    static const int32_t edge[] = {0, 1, -1, 2, -2, 0x7FFF, -0x7FFF, 0x8000, -0x8000, 0xFFFF, -0xFFFF, 0x10000,
                                   -0x10000, 0x10001, QT_Q30_ONE, -QT_Q30_ONE, INT32_MAX, INT32_MIN, INT32_MIN + 1};
    long bad = 0, n = 0;
    for (size_t i = 0; i < sizeof edge / sizeof edge[0]; i++)
        for (size_t j = 0; j < sizeof edge / sizeof edge[0]; j++, n++) bad += qt_fix_mul64(edge[i], edge[j]) != (int64_t)edge[i] * edge[j];
    uint64_t x = 88172645463325252ull;
    for (long k = 0; k < 2000000; k++, n++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        int32_t a = (int32_t)(uint32_t)x, b = (int32_t)(uint32_t)(x >> 32);
        if (k & 1) a >>= (x >> 40) & 31; /* small magnitudes too */
        bad += qt_fix_mul64(a, b) != (int64_t)a * b;
    }
    CHECK(bad == 0, "split 32x32->64 product: %ld of %ld differ from the plain product", bad, n);
    qt_qfix_t m = {INT32_MIN, 0, 0, 0};
    CHECK(qt_qfix_neg(m).w == INT32_MAX, "neg saturates");

    for (int i = 0; i < 6; i++) printf("worst %-15s %.2f LSB\n", names[i], worst[i] / LSB);
    return check_report("test_qfix");
}
