/* firmware/core/quat.c against scipy.spatial.transform (tests/ref/quat_ref.py):
 * double to 1e-12, float to 1e-6 per component. Outputs whose conditioning is worse than
 * 1 (Euler outer angles near gimbal lock) get the bound divided by the distance to lock,
 * and are checked in addition through the rotation they describe. */
#include <stdint.h>

#include "check.h"
#include "qtrack/quat.h"

#define TOL_D 1e-12
#define TOL_F 1e-6

typedef enum { CMP_EXACT, CMP_QUAT_SIGN, CMP_ANGLES, CMP_ROTVEC } cmp_t;

static qt_quatd_t qd(const double *v) { return qt_quatd_make(v[0], v[1], v[2], v[3]); }
static qt_quat_t qf(const double *v) { return qt_quat_make((float)v[0], (float)v[1], (float)v[2], (float)v[3]); }
static qt_vec3d_t vd(const double *v) { return qt_vec3d_make(v[0], v[1], v[2]); }
static qt_vec3_t vf(const double *v) { return qt_vec3_make((float)v[0], (float)v[1], (float)v[2]); }
static void put_qd(double *o, qt_quatd_t q) { o[0] = q.w, o[1] = q.x, o[2] = q.y, o[3] = q.z; }
static void put_qf(double *o, qt_quat_t q) { o[0] = q.w, o[1] = q.x, o[2] = q.y, o[3] = q.z; }
static void put_vd(double *o, qt_vec3d_t v) { o[0] = v.x, o[1] = v.y, o[2] = v.z; }
static void put_vf(double *o, qt_vec3_t v) { o[0] = v.x, o[1] = v.y, o[2] = v.z; }

static double wrap(double a)
{
    while (a > QT_PI) a -= 2 * QT_PI;
    while (a < -QT_PI) a += 2 * QT_PI;
    return a;
}

/* Largest component difference under the comparison mode. */
static double diff(cmp_t mode, const double *a, const double *b, int n)
{
    double d = 0, dn = 0;
    for (int i = 0; i < n; i++) {
        double e = mode == CMP_ANGLES ? fabs(wrap(a[i] - b[i])) : fabs(a[i] - b[i]);
        double en = fabs(a[i] + b[i]);
        if (e > d) d = e;
        if (en > dn) dn = en;
    }
    if (mode == CMP_QUAT_SIGN && dn < d) d = dn;
    if (mode == CMP_ROTVEC) {
        /* at exactly pi, r and -r are the same rotation */
        double na = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        if (na > QT_PI - 1e-5 && dn < d) d = dn;
    }
    return d;
}

static int parse_seq(const char *op, const char *prefix, qt_euler_seq_t *seq)
{
    size_t n = strlen(prefix);
    return strncmp(op, prefix, n) == 0 && qt_euler_seq_parse(op + n, seq) == 0;
}

/* Runs one case in double (prec 0) or float (prec 1). Returns the number of outputs
 * and the comparison mode, or -1 for an op this test does not know. */
static int run(const ref_case_t *c, int prec, double *o, cmp_t *mode)
{
    const double *in = c->in;
    qt_euler_seq_t seq;
    *mode = CMP_EXACT;
    if (!strcmp(c->op, "mul")) {
        if (prec) put_qf(o, qt_quat_mul(qf(in), qf(in + 4)));
        else put_qd(o, qt_quatd_mul(qd(in), qd(in + 4)));
        return 4;
    }
    if (!strcmp(c->op, "conj")) {
        if (prec) put_qf(o, qt_quat_conj(qf(in)));
        else put_qd(o, qt_quatd_conj(qd(in)));
        return 4;
    }
    if (!strcmp(c->op, "rotate")) {
        if (prec) put_vf(o, qt_quat_rotate(qf(in), vf(in + 4)));
        else put_vd(o, qt_quatd_rotate(qd(in), vd(in + 4)));
        return 3;
    }
    if (!strcmp(c->op, "to_mat")) {
        for (int i = 0; i < 9; i++)
            o[i] = prec ? qt_quat_to_mat(qf(in)).m[i / 3][i % 3] : qt_quatd_to_mat(qd(in)).m[i / 3][i % 3];
        return 9;
    }
    if (!strcmp(c->op, "from_mat")) {
        qt_mat3d_t md;
        qt_mat3_t mf;
        for (int i = 0; i < 9; i++) md.m[i / 3][i % 3] = in[i], mf.m[i / 3][i % 3] = (float)in[i];
        if (prec) put_qf(o, qt_quat_from_mat(mf));
        else put_qd(o, qt_quatd_from_mat(md));
        *mode = CMP_QUAT_SIGN;
        return 4;
    }
    if (!strcmp(c->op, "to_rotvec") || !strcmp(c->op, "log")) {
        int lg = c->op[0] == 'l';
        if (prec) put_vf(o, lg ? qt_quat_log(qf(in)) : qt_quat_to_rotvec(qf(in)));
        else put_vd(o, lg ? qt_quatd_log(qd(in)) : qt_quatd_to_rotvec(qd(in)));
        *mode = CMP_ROTVEC;
        return 3;
    }
    if (!strcmp(c->op, "angle")) {
        o[0] = prec ? qt_quat_angle(qf(in)) : qt_quatd_angle(qd(in));
        return 1;
    }
    if (!strcmp(c->op, "dist")) {
        o[0] = prec ? qt_quat_dist(qf(in), qf(in + 4)) : qt_quatd_dist(qd(in), qd(in + 4));
        return 1;
    }
    *mode = CMP_QUAT_SIGN;
    if (!strcmp(c->op, "from_rotvec") || !strcmp(c->op, "exp")) {
        int ex = c->op[0] == 'e';
        if (prec) put_qf(o, ex ? qt_quat_exp(vf(in)) : qt_quat_from_rotvec(vf(in)));
        else put_qd(o, ex ? qt_quatd_exp(vd(in)) : qt_quatd_from_rotvec(vd(in)));
        return 4;
    }
    if (!strcmp(c->op, "from_axis_angle")) {
        if (prec) put_qf(o, qt_quat_from_axis_angle(vf(in), (float)in[3]));
        else put_qd(o, qt_quatd_from_axis_angle(vd(in), in[3]));
        return 4;
    }
    if (!strcmp(c->op, "slerp")) {
        if (prec) put_qf(o, qt_quat_slerp(qf(in), qf(in + 4), (float)in[8]));
        else put_qd(o, qt_quatd_slerp(qd(in), qd(in + 4), in[8]));
        return 4;
    }
    if (!strcmp(c->op, "from_reflections")) {
        if (prec) put_qf(o, qt_quat_from_reflections(vf(in), vf(in + 3)));
        else put_qd(o, qt_quatd_from_reflections(vd(in), vd(in + 3)));
        return 4;
    }
    if (!strcmp(c->op, "from_two_vectors")) {
        if (prec) put_qf(o, qt_quat_from_two_vectors(vf(in), vf(in + 3)));
        else put_qd(o, qt_quatd_from_two_vectors(vd(in), vd(in + 3)));
        return 4;
    }
    if (parse_seq(c->op, "from_euler_", &seq)) {
        float ef[3] = {(float)in[0], (float)in[1], (float)in[2]};
        if (prec) put_qf(o, qt_quat_from_euler(seq, ef));
        else put_qd(o, qt_quatd_from_euler(seq, in));
        return 4;
    }
    if (parse_seq(c->op, "to_euler_", &seq)) {
        *mode = CMP_ANGLES;
        if (prec) {
            float ef[3];
            (void)qt_quat_to_euler(qf(in), seq, ef);
            o[0] = ef[0], o[1] = ef[1], o[2] = ef[2];
        } else {
            (void)qt_quatd_to_euler(qd(in), seq, o);
        }
        return 3;
    }
    return -1;
}

/* Distance of the reference middle Euler angle from its singular values. */
static double lock_distance(const ref_case_t *c)
{
    qt_euler_seq_t seq;
    (void)parse_seq(c->op, "to_euler_", &seq);
    double m = c->out[1];
    if (seq.axis[0] == seq.axis[2]) return fmin(fabs(m), fabs(QT_PI - m));
    return fabs(QT_PI / 2 - fabs(m));
}

static double worst[2];
static struct { char op[64]; int n[2]; } fail_ops[64];
static void fails_by_op(const char *op, int prec)
{
    for (int i = 0; i < 64; i++) {
        if (!fail_ops[i].op[0]) strcpy(fail_ops[i].op, op);
        if (!strcmp(fail_ops[i].op, op)) {
            fail_ops[i].n[prec]++;
            return;
        }
    }
}
static char worst_op[2][64];

static void check_case(const ref_case_t *c)
{
    for (int prec = 0; prec < 2; prec++) {
        double o[REF_MAX];
        cmp_t mode;
        int n = run(c, prec, o, &mode);
        CHECK(n == c->nout, "line %lu: %s: unknown op or %d outputs, reference has %d", c->line, c->op, n, c->nout);
        if (n != c->nout) return;
        double tol = prec ? TOL_F : TOL_D;
        int euler = !strncmp(c->op, "to_euler_", 9);
        if (euler) {
            /* The middle angle is well conditioned everywhere. The outer ones are not near
             * lock: their error grows as 1/(distance to lock); within the lock threshold only
             * their sum or difference exists, so they are judged by the rotation below. */
            CHECK_NEAR(o[1], c->out[1], tol, "line %lu %s prec %d: middle %.17g vs %.17g", c->line, c->op, prec,
                       o[1], c->out[1]);
            double ld = lock_distance(c);
            if (ld > (prec ? 1e-2 : 1e-6)) {
                double t = tol / fmin(1.0, sin(ld));
                for (int k = 0; k < 3; k += 2)
                    CHECK(fabs(wrap(o[k] - c->out[k])) <= t, "line %lu %s prec %d: angle %d %.17g vs %.17g", c->line,
                          c->op, prec, k, o[k], c->out[k]);
            }
            /* the angles must describe the input rotation (from_euler is checked
             * against scipy on its own lines) */
            qt_euler_seq_t seq;
            (void)parse_seq(c->op, "to_euler_", &seq);
            qt_quatd_t back = qt_quatd_from_euler(seq, o);
            double d = qt_quatd_dist(back, qd(c->in));
            CHECK(d <= (prec ? 4 * TOL_F : 4 * TOL_D), "line %lu %s prec %d: angles rotate %.3g away", c->line, c->op,
                  prec, d);
            continue;
        }
        /* Vector outputs scale with the input vector: the bound is relative to |v|. The
         * axis of the arc between two nearly opposite vectors is determined by the inputs
         * only to (rounding / sin angle): the bound carries that condition number. */
        if (!strcmp(c->op, "rotate")) tol *= fmax(1.0, sqrt(c->in[4] * c->in[4] + c->in[5] * c->in[5] + c->in[6] * c->in[6]));
        if (!strcmp(c->op, "from_two_vectors")) {
            qt_vec3d_t a = qt_vec3d_normalize(vd(c->in)), b = qt_vec3d_normalize(vd(c->in + 3));
            tol /= fmin(1.0, qt_vec3d_norm(qt_vec3d_cross(a, b)) + (qt_vec3d_dot(a, b) > 0));
        }
        double d = diff(mode, o, c->out, n);
        if (d > tol) fails_by_op(c->op, prec);
        if (d > worst[prec]) worst[prec] = d, strcpy(worst_op[prec], c->op);
        CHECK(d <= tol, "line %lu: %s (%s) off by %.3g", c->line, c->op, prec ? "float" : "double", d);
    }
}

int main(int argc, char **argv)
{
    FILE *f = ref_open(argc, argv);
    ref_case_t c = {0};
    unsigned long cases = 0;
    while (ref_next(f, &c)) {
        if (!strncmp(c.op, "fix", 3)) continue; /* test_qfix */
        check_case(&c);
        cases++;
    }
    fclose(f);
    CHECK(cases > 5000, "only %lu reference cases", cases);

    /* properties without a scipy counterpart */
    qt_euler_seq_t seq;
    CHECK(qt_euler_seq_parse("XyZ", &seq) != 0, "mixed case accepted");
    CHECK(qt_euler_seq_parse("xxy", &seq) != 0, "repeated axis accepted");
    CHECK(qt_euler_seq_parse("xyzx", &seq) != 0, "long name accepted");
    double e[3] = {0.3, QT_PI / 2, -0.7}, back[3];
    CHECK(qt_euler_seq_parse("XYZ", &seq) == 0, "XYZ");
    CHECK(qt_quatd_to_euler(qt_quatd_from_euler(seq, e), seq, back) == 1, "gimbal lock not reported");
    qt_quatd_t z = qt_quatd_normalize(qt_quatd_make(0, 0, 0, 0));
    CHECK(z.w == 1 && z.x == 0, "normalize(0) is identity");
    qt_quatd_t h = qt_quatd_hemi(qt_quatd_make(-1, 0, 0, 0), qt_quatd_identity());
    CHECK(h.w == 1, "hemi flips into the reference hemisphere");
    /* slerp at a tiny angle stays exact (no 0/0): 1e-15 rad apart */
    qt_quatd_t a = qt_quatd_identity(), b = qt_quatd_from_rotvec(qt_vec3d_make(1e-15, 0, 0));
    qt_quatd_t mid = qt_quatd_slerp(a, b, 0.5);
    CHECK_NEAR(mid.x, 2.5e-16, 1e-30, "slerp tiny: %.17g", mid.x);

    for (int i = 0; i < 64 && fail_ops[i].op[0]; i++)
        printf("failures in %s: double %d, float %d\n", fail_ops[i].op, fail_ops[i].n[0], fail_ops[i].n[1]);
    printf("worst |error|: double %.3g (%s), float %.3g (%s) over %lu cases\n", worst[0], worst_op[0], worst[1],
           worst_op[1], cases);
    return check_report("test_quat");
}
