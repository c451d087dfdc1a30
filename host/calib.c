/* Calibration on the host (calib.h). */
#include "calib.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "csv.h"
#include "link.h"
#include "magcal.h"
#include "stream.h"
#include "qtrack/err.h"

void host_imu_free(host_imu_log_t *log)
{
    free(log->t), free(log->g), free(log->a), free(log->m);
    memset(log, 0, sizeof *log);
}

int host_imu_read(const char *path, unsigned need, host_imu_log_t *log, const char *cmd)
{
    static const char *names[3][3] = {{"gx", "gy", "gz"}, {"ax", "ay", "az"}, {"mx", "my", "mz"}};
    memset(log, 0, sizeof *log);
    host_csv_t c;
    int rc = host_csv_open(&c, path), col[10];
    for (int k = 0; k < 10; k++) col[k] = -1;
    if (rc == 0) {
        col[0] = host_csv_col(&c, "t");
        if (col[0] < 0) rc = host_csv_fail(&c, -1, "need a column t");
        for (int s = 0; s < 3 && rc == 0; s++)
            for (int i = 0; i < 3 && rc == 0 && (need & (1u << s)); i++)
                if ((col[1 + 3 * s + i] = host_csv_col(&c, names[s][i])) < 0)
                    rc = host_csv_fail(&c, -1, "need columns %s,%s,%s", names[s][0], names[s][1], names[s][2]);
    }
    size_t cap = 0;
    while (rc == 0 && (rc = host_csv_next(&c)) == 1) {
        rc = 0;
        if (log->n == cap) {
            cap = cap ? 2 * cap : 4096;
            void *t = realloc(log->t, cap * sizeof *log->t), *g = need & HOST_IMU_G ? realloc(log->g, cap * sizeof *log->g) : NULL,
                 *a = need & HOST_IMU_A ? realloc(log->a, cap * sizeof *log->a) : NULL,
                 *m = need & HOST_IMU_M ? realloc(log->m, cap * sizeof *log->m) : NULL;
            if (t) log->t = t;
            if (g) log->g = g;
            if (a) log->a = a;
            if (m) log->m = m;
            if (!t || (need & HOST_IMU_G && !g) || (need & HOST_IMU_A && !a) || (need & HOST_IMU_M && !m)) {
                fprintf(stderr, "qtrack %s: out of memory\n", cmd);
                host_csv_close(&c), host_imu_free(log);
                return 1;
            }
        }
        size_t k = log->n;
        rc = host_csv_num(&c, col[0], &log->t[k], 0);
        double (*dst[3])[3] = {log->g, log->a, log->m};
        for (int s = 0; s < 3 && rc == 0; s++)
            for (int i = 0; i < 3 && rc == 0 && dst[s]; i++) rc = host_csv_num(&c, col[1 + 3 * s + i], &dst[s][k][i], 0);
        if (rc == 0 && k && !(log->t[k] > log->t[k - 1])) rc = host_csv_fail(&c, col[0], "time does not increase");
        if (rc == 0) log->n++;
    }
    if (rc < 0) {
        fprintf(stderr, "qtrack %s: %s\n", cmd, c.err);
        host_csv_close(&c), host_imu_free(log);
        return rc == -EIO ? 1 : 2;
    }
    host_csv_close(&c);
    return 0;
}

static double dist3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/* the stretch [i0, i1) trimmed and averaged into out; 1 when long enough */
static int still_close(const host_imu_log_t *log, size_t i0, size_t i1, double min_s, host_still_t *out)
{
    if (i1 <= i0 + 1 || log->t[i1 - 1] - log->t[i0] < min_s) return 0;
    const double trim = 0.25;
    size_t a = i0, b = i1;
    while (a < b && log->t[a] < log->t[i0] + trim) a++;
    while (b > a && log->t[b - 1] > log->t[i1 - 1] - trim) b--;
    if (b <= a) return 0;
    memset(out, 0, sizeof *out);
    out->t0 = log->t[a], out->t1 = log->t[b - 1], out->n = b - a;
    for (size_t k = a; k < b; k++)
        for (int i = 0; i < 3; i++) out->g[i] += log->g[k][i], out->a[i] += log->a[k][i];
    for (int i = 0; i < 3; i++) out->g[i] /= (double)out->n, out->a[i] /= (double)out->n;
    return 1;
}

int host_still_find(const host_imu_log_t *log, double min_s, host_still_t *out, int max)
{
    int n = 0;
    size_t i0 = 0;
    double sg[3] = {0}, sa[3] = {0};
    for (size_t k = 0; k <= log->n && n < max; k++) {
        int brk = k == log->n;
        if (!brk && k > i0) {
            double mg[3], ma[3], c = (double)(k - i0);
            for (int i = 0; i < 3; i++) mg[i] = sg[i] / c, ma[i] = sa[i] / c;
            brk = dist3(log->g[k], mg) > HOST_STILL_GYRO || dist3(log->a[k], ma) > HOST_STILL_ACC;
        }
        if (brk) {
            if (still_close(log, i0, k, min_s, &out[n])) n++;
            i0 = k;
            memset(sg, 0, sizeof sg), memset(sa, 0, sizeof sa);
        }
        if (k < log->n)
            for (int i = 0; i < 3; i++) sg[i] += log->g[k][i], sa[i] += log->a[k][i];
    }
    return n;
}

int host_solve(double *a, double *b, int n)
{
    double big = 0;
    for (int k = 0; k < n * n; k++) big = fmax(big, fabs(a[k]));
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(a[r * n + c]) > fabs(a[p * n + c])) p = r;
        if (!(fabs(a[p * n + c]) > 1e-14 * big)) return QT_EINVAL;
        for (int k = 0; k < n; k++) {
            double t = a[c * n + k];
            a[c * n + k] = a[p * n + k], a[p * n + k] = t;
        }
        double t = b[c];
        b[c] = b[p], b[p] = t;
        for (int r = c + 1; r < n; r++) {
            double f = a[r * n + c] / a[c * n + c];
            for (int k = c; k < n; k++) a[r * n + k] -= f * a[c * n + k];
            b[r] -= f * b[c];
        }
    }
    for (int c = n - 1; c >= 0; c--) {
        for (int k = c + 1; k < n; k++) b[c] -= a[c * n + k] * b[k];
        b[c] /= a[c * n + c];
    }
    return 0;
}

int host_faces(const host_still_t *p, int n, int want, const char *sep, char *names, size_t len)
{
    int seen_n = 0;
    if (names && len) names[0] = '\0';
    for (int i = 0; i < 3; i++)
        for (int sg = 1; sg >= -1; sg -= 2) {
            int seen = 0;
            for (int k = 0; k < n && !seen; k++) {
                double na = sqrt(p[k].a[0] * p[k].a[0] + p[k].a[1] * p[k].a[1] + p[k].a[2] * p[k].a[2]);
                seen = na > 0 && sg * p[k].a[i] / na > 0.7071;
            }
            seen_n += seen;
            if (names && seen == want) {
                size_t l = strlen(names);
                snprintf(names + l, len - l, "%s%c%c", l ? sep : "", sg > 0 ? '+' : '-', "xyz"[i]);
            }
        }
    return seen_n;
}

int host_accal_fit(const host_still_t *p, int n, double gravity, host_accal_t *out, char *msg, size_t msglen)
{
    memset(out, 0, sizeof *out);
    char missing[32];
    if (host_faces(p, n, 0, ", ", missing, sizeof missing) < 6) {
        snprintf(msg, msglen,
                 "%d still poses, but none with %s up: hold the sensor still for 2 s or more on each of its six faces",
                 n, missing);
        return QT_EINVAL;
    }
    double x[6] = {0, 0, 0, 1, 1, 1}; /* offset, scale */
    for (int it = 0; it < 50; it++) {
        double A[6][6] = {{0}}, b[6] = {0}, step = 0;
        for (int k = 0; k < n; k++) {
            double u[3], d[3], nu = 0;
            for (int i = 0; i < 3; i++) d[i] = p[k].a[i] - x[i], u[i] = x[3 + i] * d[i], nu += u[i] * u[i];
            nu = sqrt(nu);
            double r = nu - gravity, J[6];
            for (int i = 0; i < 3; i++) J[i] = -u[i] * x[3 + i] / nu, J[3 + i] = u[i] * d[i] / nu;
            for (int a = 0; a < 6; a++) {
                b[a] -= J[a] * r;
                for (int c = 0; c < 6; c++) A[a][c] += J[a] * J[c];
            }
        }
        if (host_solve(&A[0][0], b, 6)) {
            snprintf(msg, msglen, "the poses do not determine offset and scale (turn the sensor to other faces)");
            return QT_EINVAL;
        }
        for (int a = 0; a < 6; a++) x[a] += b[a], step += fabs(b[a]);
        if (step < 1e-12) break;
    }
    double ss = 0, worst = 0;
    for (int k = 0; k < n; k++) {
        double nu = 0;
        for (int i = 0; i < 3; i++) nu += pow(x[3 + i] * (p[k].a[i] - x[i]), 2);
        double r = fabs(sqrt(nu) - gravity) / 9.80665e-3; /* mg */
        ss += r * r, worst = fmax(worst, r);
    }
    for (int i = 0; i < 3; i++) out->offset[i] = x[i], out->scale[i] = x[3 + i];
    out->rms_mg = sqrt(ss / n), out->worst_mg = worst, out->poses = n;
    return 0;
}

/* ---- the gyro's axes from the turns between still poses ---- */
#define AX_N 18 /* offset 3, A's diagonal 3 and cross terms 3, G 9 */
#define AX_TURN_MAX_S 20.0 /* a longer gap between poses integrates too much bias drift */
typedef struct {
    const host_imu_log_t *log;
    const host_still_t *p;
    int n, turns;
    int k[HOST_AX_TURNS];          /* the pose each turn starts from */
    size_t i0[HOST_AX_TURNS], i1[HOST_AX_TURNS]; /* its samples (i0, i1]: each the mean rate over (t[i-1], t[i]] */
    double gravity;
} ax_t;

/* the pose's gravity in the sensor, A (a - o) */
static qt_vec3d_t ax_acc(const double *x, const double a[3])
{
    double d[3] = {a[0] - x[0], a[1] - x[1], a[2] - x[2]};
    const double *k = x + 3, *c = x + 6;
    return qt_vec3d_make(k[0] * d[0] + c[0] * d[1] + c[1] * d[2], c[0] * d[0] + k[1] * d[1] + c[2] * d[2],
                         c[1] * d[0] + c[2] * d[1] + k[2] * d[2]);
}

/* the residuals: each pose's norm (fraction of gravity), then each turn's predicted gravity
 * direction minus the measured (3, rad); returns how many */
static int ax_resid(const ax_t *m, const double *x, double *r)
{
    int nr = 0;
    for (int k = 0; k < m->n; k++) r[nr++] = qt_vec3d_norm(ax_acc(x, m->p[k].a)) / m->gravity - 1;
    const double *G = x + 9;
    for (int j = 0; j < m->turns; j++) {
        const host_still_t *a = &m->p[m->k[j]], *b = a + 1;
        double bias[3];
        for (int i = 0; i < 3; i++) bias[i] = 0.5 * (a->g[i] + b->g[i]);
        qt_quatd_t q = qt_quatd_identity();
        for (size_t i = m->i0[j] + 1; i <= m->i1[j]; i++) {
            double h = m->log->t[i] - m->log->t[i - 1], w[3];
            for (int c = 0; c < 3; c++) w[c] = m->log->g[i][c] - bias[c];
            qt_vec3d_t v = qt_vec3d_make(G[0] * w[0] + G[1] * w[1] + G[2] * w[2], G[3] * w[0] + G[4] * w[1] + G[5] * w[2],
                                         G[6] * w[0] + G[7] * w[1] + G[8] * w[2]);
            q = qt_quatd_mul(q, qt_quatd_from_rotvec(qt_vec3d_scale(v, h)));
        }
        /* the body turned by q: a vector fixed in the world reads q* v q after it */
        qt_vec3d_t u0 = qt_vec3d_normalize(ax_acc(x, a->a)), u1 = qt_vec3d_normalize(ax_acc(x, b->a));
        qt_vec3d_t e = qt_vec3d_sub(qt_quatd_rotate(qt_quatd_conj(q), u0), u1);
        r[nr++] = e.x, r[nr++] = e.y, r[nr++] = e.z;
    }
    return nr;
}

static size_t ax_index(const host_imu_log_t *log, double t) /* the last sample at or before t */
{
    size_t lo = 0, hi = log->n;
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (log->t[mid] <= t) lo = mid;
        else hi = mid;
    }
    return lo;
}

int host_axcal_fit(const host_imu_log_t *log, const host_still_t *p, int n, double gravity, host_accal_t *out,
                   char *msg, size_t msglen)
{
    static ax_t m;
    memset(&m, 0, sizeof m);
    m.log = log, m.p = p, m.n = n > HOST_AX_TURNS ? HOST_AX_TURNS : n, m.gravity = gravity;
    for (int k = 0; k + 1 < m.n; k++) {
        if (p[k + 1].t0 - p[k].t1 > AX_TURN_MAX_S || p[k + 1].t0 <= p[k].t1) continue;
        m.k[m.turns] = k, m.i0[m.turns] = ax_index(log, p[k].t1), m.i1[m.turns] = ax_index(log, p[k + 1].t0);
        if (m.i1[m.turns] > m.i0[m.turns]) m.turns++;
    }
    if (m.n < 9 || m.turns < 8) {
        snprintf(msg, msglen, "%d still poses and %d turns between them: too few for the gyro's axes (nine poses or "
                 "more: round the six faces twice)", m.n, m.turns);
        return 0;
    }
    static double x[AX_N], J[(HOST_AX_TURNS * 4) * AX_N], r[HOST_AX_TURNS * 4], r1[HOST_AX_TURNS * 4];
    double JJ[AX_N * AX_N], Jr[AX_N], A[AX_N * AX_N], g[AX_N], lambda = 1e-3;
    memset(x, 0, sizeof x);
    for (int i = 0; i < 3; i++) x[i] = out->offset[i], x[3 + i] = out->scale[i], x[9 + 4 * i] = 1;
    int nr = ax_resid(&m, x, r);
    double cost = 0;
    for (int i = 0; i < nr; i++) cost += r[i] * r[i];
    for (int it = 0; it < 40; it++) {
        for (int c = 0; c < AX_N; c++) { /* forward differences: the residuals are smooth */
            double keep = x[c], h = 1e-7 * (c < 3 ? gravity : 1);
            x[c] = keep + h;
            ax_resid(&m, x, r1);
            x[c] = keep;
            for (int i = 0; i < nr; i++) J[i * AX_N + c] = (r1[i] - r[i]) / h;
        }
        /* the normal equations J'J dx = -J'r, once an iteration; each try only damps them */
        for (int a = 0; a < AX_N; a++) {
            Jr[a] = 0;
            for (int i = 0; i < nr; i++) Jr[a] -= J[i * AX_N + a] * r[i];
            for (int c = 0; c <= a; c++) {
                double v = 0;
                for (int i = 0; i < nr; i++) v += J[i * AX_N + a] * J[i * AX_N + c];
                JJ[a * AX_N + c] = JJ[c * AX_N + a] = v;
            }
        }
        int better = 0;
        for (int tries = 0; tries < 10 && !better; tries++) {
            memcpy(A, JJ, sizeof A), memcpy(g, Jr, sizeof g);
            for (int a = 0; a < AX_N; a++) A[a * AX_N + a] *= 1 + lambda;
            if (host_solve(A, g, AX_N)) {
                snprintf(msg, msglen, "the turns between the poses do not determine the gyro's axes (turn the sensor "
                         "about each of its axes: round the six faces twice)");
                return 0;
            }
            double xn[AX_N], c1 = 0;
            for (int a = 0; a < AX_N; a++) xn[a] = x[a] + g[a];
            ax_resid(&m, xn, r1);
            for (int i = 0; i < nr; i++) c1 += r1[i] * r1[i];
            if (c1 <= cost) {
                memcpy(x, xn, sizeof xn), memcpy(r, r1, sizeof(double) * (size_t)nr);
                better = cost - c1 < 1e-12 * (cost + 1e-30) ? 2 : 1;
                cost = c1, lambda *= 0.3;
            } else {
                lambda *= 10;
            }
        }
        if (better != 1) break;
    }
    /* standard errors: the residual's variance times the diagonal of (J'J)^-1 (the last J'J) */
    double var = cost / (nr > AX_N ? nr - AX_N : 1), sig = 0;
    for (int e = 6; e < AX_N; e++) {
        double col[AX_N] = {0};
        memcpy(A, JJ, sizeof A);
        col[e] = 1;
        if (host_solve(A, col, AX_N)) return snprintf(msg, msglen, "the gyro's axes are not determined"), 0;
        sig = fmax(sig, sqrt(fmax(col[e], 0) * var));
    }
    int finite = 1;
    for (int a = 0; a < AX_N; a++) finite &= isfinite(x[a]) != 0;
    if (!finite || !(sig < 0.005)) { /* no better than half a MEMS gyro's own scale tolerance (1% sigma) */
        snprintf(msg, msglen, "the turns determine the gyro's axes only to %.2f%% (want 0.5%%): turn the sensor about "
                 "each of its axes between still poses (round the six faces twice)", 100 * sig);
        return 0;
    }
    double ss = 0, worst = 0, st = 0;
    for (int k = 0; k < m.n; k++) {
        double d = fabs(r[k]) * gravity / 9.80665e-3;
        ss += d * d, worst = fmax(worst, d);
    }
    for (int i = m.n; i < nr; i++) st += r[i] * r[i];
    for (int i = 0; i < 3; i++) out->offset[i] = x[i], out->scale[i] = x[3 + i], out->cross[i] = x[6 + i];
    memcpy(out->gyro, x + 9, sizeof out->gyro);
    out->rms_mg = sqrt(ss / m.n), out->worst_mg = worst, out->poses = m.n;
    out->axes = 1, out->turns = m.turns, out->sigma = sig;
    out->turn_rms_deg = sqrt(st / m.turns) * QT_DEG_PER_RAD;
    return 0;
}

double host_calib_round(double v, double lsb) { return lsb * nearbyint(v / lsb); }

static int16_t q16(double v, double lsb)
{
    double k = nearbyint(v / lsb);
    return (int16_t)(k > 32767 ? 32767 : k < -32768 ? -32768 : k);
}
/* an i8 field; *over set when v is beyond its range */
static int8_t q8(double v, double lsb, int *over)
{
    double k = nearbyint(v / lsb);
    if (k > 127 || k < -128) *over = 1;
    return (int8_t)(k > 127 ? 127 : k < -128 ? -128 : k);
}

int host_calib_record(const qt_fusion_settings_t *s, unsigned found, const qt_proto_calib_t *keep,
                      qt_proto_calib_t *out, char *msg, size_t msglen)
{
    qt_proto_calib_t c;
    if (keep) c = *keep;
    else memset(&c, 0, sizeof c);
    c.version = QT_PROTO_CALIB_VERSION, c.last_error = 0;
    if (found & HOST_SET_GYRO_BIAS) {
        c.parts |= QT_PROTO_CAL_GYRO;
        for (int i = 0; i < 3; i++) c.gyro_bias[i] = q16(s->gyro_bias[i], QT_PROTO_CAL_BIAS_LSB);
    }
    if (found & (HOST_SET_ACC_OFFSET | HOST_SET_ACC_SCALE)) {
        c.parts |= QT_PROTO_CAL_ACC;
        for (int i = 0; i < 3; i++) {
            if (found & HOST_SET_ACC_OFFSET) c.acc_offset[i] = q16(s->acc_offset[i], QT_PROTO_CAL_OFFSET_LSB);
            if (found & HOST_SET_ACC_SCALE) c.acc_scale[i] = q16(s->acc_scale[i] - 1.0, QT_PROTO_CAL_SCALE_LSB);
        }
    }
    if (found & (HOST_SET_MAG_HARD | HOST_SET_MAG_SOFT)) {
        if (!(c.parts & QT_PROTO_CAL_MAG))
            for (int i = 0; i < 9; i++) c.mag_soft[i] = (int16_t)(i % 4 ? 0 : QT_PROTO_CAL_SOFT_ONE);
        c.parts |= QT_PROTO_CAL_MAG;
        for (int i = 0; i < 3; i++)
            if (found & HOST_SET_MAG_HARD) c.mag_hard[i] = q16(s->mag_calib[i], QT_PROTO_CAL_HARD_LSB);
        for (int i = 0; i < 9; i++)
            if (found & HOST_SET_MAG_SOFT) c.mag_soft[i] = q16(s->mag_calib[3 + i], 1.0 / QT_PROTO_CAL_SOFT_ONE);
    }
    int over = 0;
    if (found & (HOST_SET_ACC_CROSS | HOST_SET_GYRO_MATRIX)) {
        if (!(c.parts & QT_PROTO_CAL_AXES))
            memset(c.gyro_diag, 0, sizeof c.gyro_diag), memset(c.gyro_off, 0, sizeof c.gyro_off),
                memset(c.acc_cross, 0, sizeof c.acc_cross);
        c.parts |= QT_PROTO_CAL_AXES;
        for (int i = 0; i < 3; i++) {
            if (found & HOST_SET_ACC_CROSS) c.acc_cross[i] = q8(s->acc_cross[i], QT_PROTO_CAL_AXIS_LSB, &over);
            if (found & HOST_SET_GYRO_MATRIX) c.gyro_diag[i] = q16(s->gyro_matrix[4 * i] - 1.0, QT_PROTO_CAL_SCALE_LSB);
        }
        for (int k = 0; k < 6; k++)
            if (found & HOST_SET_GYRO_MATRIX) c.gyro_off[k] = q8(s->gyro_matrix[qt_proto_cal_gyro_off[k]], QT_PROTO_CAL_AXIS_LSB, &over);
    }
    int e = over ? QT_E_CAL_RANGE : qt_proto_calib_check(&c);
    if (e) {
        snprintf(msg, msglen, "%s (gyro bias <= 0.35 rad/s, accelerometer offset <= 2 m/s^2 and scale 0.8..1.2, "
                 "hard iron <= 300 uT, soft iron's determinant 0.25..4, the gyro matrix's diagonal 0.8..1.2 and the "
                 "axes' cross terms within +-0.05)", qt_err_str(e));
        return e;
    }
    *out = c;
    return QT_OK;
}

void host_calib_print(FILE *f, const qt_proto_calib_t *c, const char *in)
{
    if (!c->parts) fprintf(f, "%scalibration: none (the gyro bias is learned at rest and in motion)\n", in);
    if (c->parts & QT_PROTO_CAL_GYRO)
        fprintf(f, "%sgyro_bias %.4f,%.4f,%.4f\n", in, c->gyro_bias[0] * QT_PROTO_CAL_BIAS_LSB,
                c->gyro_bias[1] * QT_PROTO_CAL_BIAS_LSB, c->gyro_bias[2] * QT_PROTO_CAL_BIAS_LSB);
    if (c->parts & QT_PROTO_CAL_ACC) {
        fprintf(f, "%sacc_offset %.3f,%.3f,%.3f\n", in, c->acc_offset[0] * QT_PROTO_CAL_OFFSET_LSB,
                c->acc_offset[1] * QT_PROTO_CAL_OFFSET_LSB, c->acc_offset[2] * QT_PROTO_CAL_OFFSET_LSB);
        fprintf(f, "%sacc_scale %.5f,%.5f,%.5f\n", in, 1 + c->acc_scale[0] * QT_PROTO_CAL_SCALE_LSB,
                1 + c->acc_scale[1] * QT_PROTO_CAL_SCALE_LSB, 1 + c->acc_scale[2] * QT_PROTO_CAL_SCALE_LSB);
    }
    if (c->parts & QT_PROTO_CAL_MAG) {
        fprintf(f, "%smag_hard %.2f,%.2f,%.2f\n", in, c->mag_hard[0] * QT_PROTO_CAL_HARD_LSB,
                c->mag_hard[1] * QT_PROTO_CAL_HARD_LSB, c->mag_hard[2] * QT_PROTO_CAL_HARD_LSB);
        fprintf(f, "%smag_soft", in);
        for (int i = 0; i < 9; i++) fprintf(f, "%c%.5f", i ? ',' : ' ', c->mag_soft[i] / (double)QT_PROTO_CAL_SOFT_ONE);
        fputc('\n', f);
    }
    if (c->parts & QT_PROTO_CAL_AXES) {
        fprintf(f, "%sacc_cross %.4f,%.4f,%.4f\n", in, c->acc_cross[0] * QT_PROTO_CAL_AXIS_LSB,
                c->acc_cross[1] * QT_PROTO_CAL_AXIS_LSB, c->acc_cross[2] * QT_PROTO_CAL_AXIS_LSB);
        double G[9] = {0};
        for (int i = 0; i < 3; i++) G[4 * i] = 1 + c->gyro_diag[i] * QT_PROTO_CAL_SCALE_LSB;
        for (int k = 0; k < 6; k++) G[qt_proto_cal_gyro_off[k]] = c->gyro_off[k] * QT_PROTO_CAL_AXIS_LSB;
        fprintf(f, "%sgyro_matrix", in);
        for (int i = 0; i < 9; i++) fprintf(f, "%c%.5f", i ? ',' : ' ', G[i]);
        fputc('\n', f);
    }
}

int host_calib_upload(const char *cmd, const char *dev, const qt_fusion_settings_t *s, unsigned found)
{
    int orc;
    host_link_t *l = host_link_open_for(cmd, dev, &orc);
    if (!l) return orc;
    qt_proto_calib_t cur, nc;
    char msg[300];
    int rc = host_device_settings(l, cmd, NULL, &cur) ? 1 : 0;
    if (!rc && host_calib_record(s, found, &cur, &nc, msg, sizeof msg)) {
        fprintf(stderr, "qtrack %s: the fit is out of the device's range: %s\n", cmd, msg);
        rc = 2;
    }
    if (!rc && host_calib_set(l, &nc, msg, sizeof msg)) {
        fprintf(stderr, "qtrack %s: %s\n", cmd, msg);
        rc = 1;
    }
    if (!rc) {
        printf("uploaded to %s; the device applies now:\n", dev);
        host_calib_print(stdout, &nc, "  ");
    }
    host_link_close(l);
    return rc;
}
