#include "poses.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "csv.h"
#include "qtrack/err.h"

static const char *const default_cols[4] = {"qw", "qx", "qy", "qz"};

int host_quat_fields(const double v[4], qt_quatd_t *q)
{
    double m = 0;
    for (int k = 0; k < 4; k++) {
        if (!isfinite(v[k])) return QT_EINVAL;
        if (fabs(v[k]) > m) m = fabs(v[k]);
    }
    /* far from unit: scale by the largest component first, so that the sum of squares
     * neither overflows (1e300) nor underflows; in between, as qt_quatd_normalize does */
    double s = m > 1e100 || m < 1e-100 ? 1 / m : 1;
    if (!(m > 0) || !isfinite(s)) return QT_EINVAL;
    qt_quatd_t r = qt_quatd_make(v[0] * s, v[1] * s, v[2] * s, v[3] * s);
    double n2 = r.w * r.w + r.x * r.x + r.y * r.y + r.z * r.z;
    if (n2 < 1e-6 * s * s) return QT_EINVAL; /* |q| < 1e-3: no rotation to speak of */
    *q = qt_quatd_normalize(r);
    return 0;
}

int host_poses_read(host_poses_t *p, const char *path, const char *const *cols, int need_t, const char *who)
{
    if (!cols) cols = default_cols;
    host_csv_t c;
    int rc = host_csv_open(&c, path);
    int ct = rc ? -1 : host_csv_col(&c, "t");
    int cq[4];
    for (int k = 0; k < 4; k++) cq[k] = rc ? -1 : host_csv_col(&c, cols[k]);
    if (rc == 0 && (cq[0] < 0 || cq[1] < 0 || cq[2] < 0 || cq[3] < 0 || (need_t && ct < 0)))
        rc = host_csv_fail(&c, -1, "missing column: need %s%s,%s,%s,%s", need_t ? "t," : "", cols[0], cols[1], cols[2],
                           cols[3]);
    size_t first = p->n;
    long row = 0;
    while (rc == 0 && (rc = host_csv_next(&c)) == 1) {
        double t = (double)row++, v[4];
        rc = 0;
        if (ct >= 0 && (rc = host_csv_num(&c, ct, &t, 0)) != 0) break;
        for (int k = 0; k < 4 && rc == 0; k++) rc = host_csv_num(&c, cq[k], &v[k], 1);
        if (rc) break;
        if (isnan(v[0]) || isnan(v[1]) || isnan(v[2]) || isnan(v[3])) {
            p->skipped++;
            continue;
        }
        qt_quatd_t q;
        if (host_quat_fields(v, &q)) {
            rc = host_csv_fail(&c, cq[0], "not a rotation: the quaternion is zero (or nearly)");
            break;
        }
        if (ct >= 0 && p->n > first && !(t > p->t[p->n - 1])) {
            rc = host_csv_fail(&c, ct, "t not increasing: %.17g after %.17g", t, p->t[p->n - 1]);
            break;
        }
        if (p->n == p->cap) {
            size_t nc = p->cap ? 2 * p->cap : 4096;
            double *nt = realloc(p->t, nc * sizeof *nt);
            if (nt) p->t = nt;
            qt_quatd_t *nq = nt ? realloc(p->q, nc * sizeof *nq) : NULL;
            if (!nt || !nq) {
                host_csv_close(&c);
                host_poses_free(p);
                fprintf(stderr, "%s: out of memory\n", who);
                return 1;
            }
            p->q = nq, p->cap = nc;
        }
        p->t[p->n] = t;
        p->q[p->n] = q;
        p->n++;
    }
    if (rc < 0) {
        fprintf(stderr, "%s: %s\n", who, c.err);
        host_csv_close(&c);
        host_poses_free(p);
        return rc == -EIO ? 1 : 2;
    }
    host_csv_close(&c);
    return 0;
}

int host_parse_cols(const char *s, char buf[4][32], const char *cols[4])
{
    const char *p = s;
    for (int k = 0; k < 4; k++) {
        const char *e = strchr(p, ',');
        size_t len = e ? (size_t)(e - p) : strlen(p);
        if (len == 0 || len >= 32 || (k < 3 && !e) || (k == 3 && e)) return QT_EINVAL;
        memcpy(buf[k], p, len);
        buf[k][len] = '\0';
        cols[k] = buf[k];
        for (int j = 0; j < k; j++)
            if (!strcmp(buf[j], buf[k])) return QT_EINVAL; /* four different columns */
        p = e ? e + 1 : p + len;
    }
    return 0;
}

qt_quat_t host_pose_f(qt_quatd_t q) { return qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z); }

qt_qfix_t host_pose_q30(qt_quatd_t q)
{
    qt_qfix_t r = {(int32_t)nearbyint(q.w * 1073741824.0), (int32_t)nearbyint(q.x * 1073741824.0),
                   (int32_t)nearbyint(q.y * 1073741824.0), (int32_t)nearbyint(q.z * 1073741824.0)};
    return r;
}

void host_poses_free(host_poses_t *p)
{
    free(p->t);
    free(p->q);
    p->t = NULL, p->q = NULL, p->n = p->cap = 0;
}
