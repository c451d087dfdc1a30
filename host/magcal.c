/* qtrack calibrate-mag and the fusion settings file (host/magcal.h). */
#include "magcal.h"

#include "calib.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cmd.h"
#include "csv.h"
#include "opt.h"
#include "out.h"
#include "qtrack/err.h"

void host_eig3(const double m[3][3], double e[3], double v[3][3])
{
    double a[3][3];
    memcpy(a, m, sizeof a);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) v[i][j] = i == j;
    for (int sweep = 0; sweep < 50; sweep++) {
        double off = fabs(a[0][1]) + fabs(a[0][2]) + fabs(a[1][2]);
        if (off < 1e-15 * (fabs(a[0][0]) + fabs(a[1][1]) + fabs(a[2][2]))) break;
        for (int p = 0; p < 2; p++)
            for (int q = p + 1; q < 3; q++) {
                if (a[p][q] == 0) continue;
                double th = (a[q][q] - a[p][p]) / (2 * a[p][q]);
                double t = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1)), c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 3; k++) {
                    double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq, a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; k++) {
                    double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk, a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; k++) {
                    double vkp = v[k][p], vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq, v[k][q] = s * vkp + c * vkq;
                }
            }
    }
    for (int i = 0; i < 3; i++) e[i] = a[i][i];
}

/* |S (m - h)| - radius of one sample under a fit */
static double residual(const host_magcal_t *c, const double m[3])
{
    double d[3], v[3] = {0, 0, 0};
    for (int i = 0; i < 3; i++) d[i] = m[i] - c->hard[i];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) v[i] += c->soft[i][j] * d[j];
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - c->radius;
}

int host_magcal_fit(const double (*m)[3], size_t n, host_magcal_t *out, char *msg, size_t msglen)
{
    if (n < 50) {
        snprintf(msg, msglen, "need at least 50 magnetometer samples, have %zu", n);
        return QT_EINVAL;
    }
    /* centre the data for conditioning */
    double c[3] = {0, 0, 0};
    for (size_t k = 0; k < n; k++)
        for (int i = 0; i < 3; i++) c[i] += m[k][i] / (double)n;
    /* general quadric a x^2 + b y^2 + c z^2 + 2d xy + 2e xz + 2f yz + 2g x + 2h y + 2i z = 1,
     * least squares through the normal equations */
    double A[81] = {0}, B[9] = {0};
    for (size_t k = 0; k < n; k++) {
        double x = m[k][0] - c[0], y = m[k][1] - c[1], z = m[k][2] - c[2];
        double r[9] = {x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, 2 * x, 2 * y, 2 * z};
        for (int i = 0; i < 9; i++) {
            B[i] += r[i];
            for (int j = 0; j < 9; j++) A[i * 9 + j] += r[i] * r[j];
        }
    }
    if (host_solve(A, B, 9)) {
        snprintf(msg, msglen, "the samples do not span an ellipsoid (turn the sensor through all directions)");
        return QT_EINVAL;
    }
    double M[3][3] = {{B[0], B[3], B[4]}, {B[3], B[1], B[5]}, {B[4], B[5], B[2]}}, g[3] = {B[6], B[7], B[8]};
    /* centre h = -M^-1 g; then (x - h)' M (x - h) = 1 + h' M h */
    double Mi[9] = {M[0][0], M[0][1], M[0][2], M[1][0], M[1][1], M[1][2], M[2][0], M[2][1], M[2][2]};
    double h[3] = {-g[0], -g[1], -g[2]};
    if (host_solve(Mi, h, 3)) {
        snprintf(msg, msglen, "degenerate fit");
        return QT_EINVAL;
    }
    double k = 1;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) k += h[i] * M[i][j] * h[j];
    double e[3], V[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) M[i][j] /= k;
    host_eig3(M, e, V);
    if (!(e[0] > 0 && e[1] > 0 && e[2] > 0)) {
        snprintf(msg, msglen, "the fit is not an ellipsoid (too little rotation, or a disturbance in the recording)");
        return QT_EINVAL;
    }
    /* soft iron: the symmetric square root of M, scaled to keep the field's mean radius so
     * that the calibrated values stay in uT */
    double radius = 1 / cbrt(sqrt(e[0] * e[1] * e[2]));
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int l = 0; l < 3; l++) s += V[i][l] * sqrt(e[l]) * V[j][l];
            out->soft[i][j] = s * radius;
        }
    for (int i = 0; i < 3; i++) out->hard[i] = h[i] + c[i];
    out->radius = radius;
    /* residual: RMS of |S (m - h)| - radius */
    double ss = 0;
    for (size_t q = 0; q < n; q++) {
        double r = residual(out, m[q]);
        ss += r * r;
    }
    out->rms = sqrt(ss / (double)n);
    out->n = n, out->dropped = 0;
    return 0;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int host_magcal_fit_robust(const double (*m)[3], size_t n, host_magcal_t *out, char *msg, size_t msglen)
{
    if (n < 50) return host_magcal_fit(m, n, out, msg, msglen);
    double (*keep)[3] = malloc(n * sizeof *keep), *d = malloc(2 * n * sizeof *d), *ds = d ? d + n : NULL;
    if (!keep || !d) {
        free(keep), free(d);
        snprintf(msg, msglen, "out of memory");
        return QT_ENOMEM;
    }
    /* screen: distance from the coordinate-wise median, against three times its median (a
     * glitch of hundreds of uT is far outside; the ellipsoid's own eccentricity is not) */
    double med[3];
    for (int i = 0; i < 3; i++) {
        for (size_t k = 0; k < n; k++) d[k] = m[k][i];
        med[i] = median(d, n);
    }
    for (size_t k = 0; k < n; k++)
        d[k] = sqrt(pow(m[k][0] - med[0], 2) + pow(m[k][1] - med[1], 2) + pow(m[k][2] - med[2], 2));
    memcpy(ds, d, n * sizeof *d);
    double r0 = median(ds, n);
    size_t nk = 0;
    for (size_t k = 0; k < n; k++)
        if (d[k] < 3 * r0 + 1) memcpy(keep[nk++], m[k], sizeof keep[0]);
    /* fit, then drop what lies beyond 6 robust sigmas of the fit's residuals, twice */
    int rc = 0;
    for (int pass = 0; pass < 3; pass++) {
        if ((rc = host_magcal_fit((const double(*)[3])keep, nk, out, msg, msglen)) != 0) break;
        if (pass == 2) break;
        for (size_t k = 0; k < nk; k++) ds[k] = fabs(residual(out, keep[k]));
        memcpy(d, ds, nk * sizeof *d);
        double s = 1.4826 * median(d, nk), lim = 6 * s + 0.002 * out->radius;
        size_t w = 0;
        for (size_t k = 0; k < nk; k++)
            if (ds[k] <= lim) memmove(keep[w++], keep[k], sizeof keep[0]);
        if (w == nk) break;
        nk = w;
    }
    free(keep), free(d);
    if (rc) return rc;
    out->dropped = n - out->n;
    if (out->dropped * 20 > n) {
        snprintf(msg, msglen, "%zu of %zu samples (more than 5%%) lie off the ellipsoid: a disturbance or iron near the "
                              "sensor during the recording; record again away from it", out->dropped, n);
        return QT_EINVAL;
    }
    if (out->rms > 0.05 * out->radius) {
        snprintf(msg, msglen, "the residual (%.2f uT RMS) is more than 5%% of the field (%.1f uT): the recording does not "
                              "fit an ellipsoid (a moving disturbance?); record again", out->rms, out->radius);
        return QT_EINVAL;
    }
    return 0;
}

void host_magcal_settings(const host_magcal_t *c, qt_fusion_settings_t *s)
{
    for (int i = 0; i < 3; i++) s->mag_calib[i] = (float)c->hard[i];
    for (int i = 0; i < 9; i++) s->mag_calib[3 + i] = (float)c->soft[i / 3][i % 3];
}

int host_settings_write(FILE *f, const host_magcal_t *c)
{
    fprintf(f, "# qtrack fusion settings (qtrack calibrate-mag), for qtrack fuse --settings\n");
    fprintf(f, "# field radius %.3f uT, residual %.3f uT RMS over %zu samples\n", c->radius, c->rms, c->n);
    fprintf(f, "mag_hard %.9g,%.9g,%.9g\n", c->hard[0], c->hard[1], c->hard[2]);
    fprintf(f, "mag_soft %.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", c->soft[0][0], c->soft[0][1], c->soft[0][2],
            c->soft[1][0], c->soft[1][1], c->soft[1][2], c->soft[2][0], c->soft[2][1], c->soft[2][2]);
    return ferror(f) ? -1 : 0;
}

int host_settings_read(const char *path, qt_fusion_settings_t *s, unsigned *found, char *msg, size_t msglen)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        snprintf(msg, msglen, "%s: cannot open: %s", path, strerror(errno));
        return QT_EINVAL;
    }
    static const struct {
        const char *key;
        size_t off;
    } keys[] = {
#define K(n) {#n, offsetof(qt_fusion_settings_t, n)}
        K(tau_acc),      K(tau_mag),     K(tau_bias),     K(bias_max),     K(rest_gyro), K(rest_acc),
        K(rest_time),    K(rest_tau),    K(mag_norm_tol), K(mag_dip_tol), K(mag_new_time), K(mag_ref_tau),
        K(corr_rate),    K(acc_min),     K(acc_max),      K(gyro_max),  K(bias_sigma0), K(bias_drift),
        K(bias_sigma_rest), K(bias_sigma_motion), K(hi_sigma),   K(hi_sigma0),    K(hi_sigma_new), K(hi_turn),
#undef K
    };
    /* the calibration's vectors (HOST_SET_*): name, length, where, may be negative */
    static const struct {
        const char *key;
        int n;
        size_t off;
        unsigned bit;
    } vecs[] = {
        {"mag_hard", 3, offsetof(qt_fusion_settings_t, mag_calib), HOST_SET_MAG_HARD},
        {"mag_soft", 9, offsetof(qt_fusion_settings_t, mag_calib) + 3 * sizeof(float), HOST_SET_MAG_SOFT},
        {"acc_offset", 3, offsetof(qt_fusion_settings_t, acc_offset), HOST_SET_ACC_OFFSET},
        {"acc_scale", 3, offsetof(qt_fusion_settings_t, acc_scale), HOST_SET_ACC_SCALE},
        {"gyro_bias", 3, offsetof(qt_fusion_settings_t, gyro_bias), HOST_SET_GYRO_BIAS},
        {"acc_cross", 3, offsetof(qt_fusion_settings_t, acc_cross), HOST_SET_ACC_CROSS},
        {"gyro_matrix", 9, offsetof(qt_fusion_settings_t, gyro_matrix), HOST_SET_GYRO_MATRIX},
    };
    char line[512];
    int ln = 0, rc = 0;
    if (found) *found = 0;
    while (fgets(line, sizeof line, f)) {
        ln++;
        char *p = line;
        while (*p == ' ' || *p == '\t') p++;
        if (*p == '#' || *p == '\n' || *p == '\0') continue;
        char key[32], val[400];
        if (sscanf(p, "%31s %399s", key, val) != 2) {
            snprintf(msg, msglen, "%s:%d: expected 'key value'", path, ln);
            rc = -1;
            break;
        }
        size_t vi = 0;
        for (; vi < sizeof vecs / sizeof vecs[0]; vi++)
            if (!strcmp(vecs[vi].key, key)) break;
        if (vi < sizeof vecs / sizeof vecs[0]) {
            int n = vecs[vi].n;
            double v[9];
            char *q = val;
            for (int i = 0; i < n; i++) {
                char *end;
                v[i] = strtod(q, &end);
                if (end == q || !isfinite(v[i]) || (i < n - 1 && *end != ',') || (i == n - 1 && *end)) {
                    snprintf(msg, msglen, "%s:%d: %s wants %d comma-separated numbers", path, ln, key, n);
                    fclose(f);
                    return QT_EINVAL;
                }
                q = end + 1;
            }
            float *dst = (float *)((char *)s + vecs[vi].off);
            for (int i = 0; i < n; i++) dst[i] = (float)v[i];
            if (found) *found |= vecs[vi].bit;
            continue;
        }
        size_t i = 0;
        for (; i < sizeof keys / sizeof keys[0]; i++)
            if (!strcmp(keys[i].key, key)) break;
        char *end;
        double d = strtod(val, &end);
        if (i == sizeof keys / sizeof keys[0] || *end || !isfinite(d) || d < 0) {
            snprintf(msg, msglen, "%s:%d: %s '%s'", path, ln,
                     i == sizeof keys / sizeof keys[0] ? "unknown setting" : "bad value for", key);
            rc = -1;
            break;
        }
        *(float *)((char *)s + keys[i].off) = (float)d;
    }
    fclose(f);
    return rc;
}

static const char magcal_help[] =
    "usage: qtrack calibrate-mag IN.csv [-o SETTINGS.txt] [-d DEVICE]\n"
    "\n"
    "Fits the hard-iron offset and soft-iron matrix of the magnetometer from a recording\n"
    "(mx,my,mz, uT) in which the sensor was turned through all directions, away from iron:\n"
    "an ellipsoid by least squares, mapped back to a sphere of the same mean radius. Writes a\n"
    "settings file (mag_hard, mag_soft) that `qtrack fuse --settings` reads and `qtrack config\n"
    "--calib` uploads to a device (which applies it from then on and keeps it); `qtrack calibrate\n"
    "--mag -d DEVICE` does both steps live.\n"
    "  -d DEVICE      also upload it to that device (qtrack config -d DEVICE shows it)\n";

int cmd_calibrate_mag(int argc, char **argv)
{
    const char *in = NULL, *out = NULL, *dev = NULL;
    int np = 0;
    const host_opt_t opts[] = {HOST_STR("--output", "-o", &out), HOST_STR("--device", "-d", &dev), HOST_OPT_END};
    host_cmd_t cmd = {.cmd = "calibrate-mag", .help = magcal_help, .opts = opts, .pos = &in, .pos_max = 1, .npos = &np};
    int prc = host_opt_parse(&cmd, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (!in) {
        fprintf(stderr, "qtrack calibrate-mag: need IN.csv\n\n%s", magcal_help);
        return 2;
    }
    if (host_out_check(out, &in, 1, "qtrack calibrate-mag")) return 2;
    host_imu_log_t log;
    int rc = host_imu_read(in, HOST_IMU_M, &log, "calibrate-mag");
    if (rc) return rc;
    host_magcal_t cal;
    char msg[200];
    rc = host_magcal_fit_robust((const double(*)[3])log.m, log.n, &cal, msg, sizeof msg);
    host_imu_free(&log);
    if (rc) {
        fprintf(stderr, "qtrack calibrate-mag: %s: %s\n", in, msg);
        return 2;
    }
    FILE *say = out || dev ? stdout : stderr;
    if (out || !dev) { /* with -d alone the device takes it; else the file (or standard output) */
        host_out_t o;
        if (host_out_open(&o, out)) return 1;
        if (host_settings_write(o.f, &cal) < 0) {
            host_out_abort(&o);
            fprintf(stderr, "qtrack calibrate-mag: cannot write %s\n", out ? out : "standard output");
            return 1;
        }
        if (host_out_commit(&o)) return 1;
    }
    fprintf(say, "hard iron %.2f, %.2f, %.2f uT; field radius %.2f uT; residual %.3f uT RMS (%zu samples)\n",
            cal.hard[0], cal.hard[1], cal.hard[2], cal.radius, cal.rms, cal.n);
    if (cal.dropped)
        fprintf(stderr, "qtrack calibrate-mag: warning: %zu sample%s far off the ellipsoid left out (glitches?)\n", cal.dropped,
                cal.dropped > 1 ? "s" : "");
    if (!dev) return 0;
    qt_fusion_settings_t s;
    qt_fusion_defaults(&s);
    host_magcal_settings(&cal, &s);
    return host_calib_upload("calibrate-mag", dev, &s, HOST_SET_MAG_HARD | HOST_SET_MAG_SOFT);
}
