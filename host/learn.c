/* Joint-limit learning (see learn.h and docs/limits.md). */
#include "learn.h"
#include "poses.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/crc.h"
#include "qtrack/rng.h"
#include "qtrack/quat.h"
#include "qtrack/le.h"
#include "qtrack/err.h"


void host_learn_defaults(host_learn_opts_t *o)
{
    memset(o, 0, sizeof *o);
    o->kind = QT_QVOL_FIELD;
    o->axis = -1;
    o->pose = -1;
    o->ref = qt_quatd_identity();
    o->max_share = 0.29;
    o->fill_share = 0.2975;
    o->twist_slope = 0;
    o->grid_n = 10;
    o->dilate_deg = 10;
    o->pool_deg = 19;
    o->twist_margin = 2;
    o->coverage = 0.999;
    o->k = 32;
    o->growth = 1.0;
    o->min_sigma_deg = 3;
}

int host_qvol_read(const char *path, uint8_t *buf, size_t cap, size_t *len, qt_qvol_t *m, int unchecked,
                   const char *who)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "%s: %s: cannot open: %s\n", who, path, strerror(errno));
        return QT_EIO;
    }
    size_t n = fread(buf, 1, cap, f);
    int more = fgetc(f) != EOF, err = ferror(f);
    fclose(f);
    if (err) {
        fprintf(stderr, "%s: %s: cannot read it (a directory?)\n", who, path);
        return QT_EIO;
    }
    if (more) {
        fprintf(stderr, "%s: %s: refused, not a valid model: larger than any model (%zu bytes at most)\n", who, path, cap);
        return QT_EINVAL;
    }
    *len = n;
    int e = qt_qvol_load(m, buf, n);
    if (e != QT_OK && !unchecked) {
        char why[200];
        host_qvol_explain(buf, n, e, why, sizeof why);
        fprintf(stderr, "%s: %s: refused, not a valid model: %s\n", who, path, why);
        return QT_EINVAL;
    }
    return 0;
}

void host_qvol_explain(const uint8_t *b, size_t len, int e, char *out, size_t n)
{
    const char *what = qt_err_str(e);
    uint32_t plen = len >= 12 ? qt_le_get32(b + 8) : 0;
    size_t after = len > QT_QVOL_HEADER_LEN ? len - QT_QVOL_HEADER_LEN : 0;
    switch (e) {
    case QT_E_MODEL_SHORT:
        if (len == 0) snprintf(out, n, "%s: an empty file (0 bytes)", what);
        else if (len < QT_QVOL_HEADER_LEN) snprintf(out, n, "%s: %zu bytes, the header alone is %d", what, len, QT_QVOL_HEADER_LEN);
        else snprintf(out, n, "%s: the header's payload length is %u, %zu bytes follow it", what, plen, after);
        return;
    case QT_E_MODEL_MAGIC:
        snprintf(out, n, "%s: it starts %02x %02x %02x %02x, a model starts 'QVOL'", what, b[0], b[1], b[2], b[3]);
        return;
    case QT_E_MODEL_VERSION:
        snprintf(out, n, "%s: version %u, this build reads version %d", what, b[4], QT_QVOL_VERSION);
        return;
    case QT_E_MODEL_KIND:
        snprintf(out, n, "%s: kind %u (1 grid, 2 cone, 3 implicit)", what, b[5]);
        return;
    case QT_E_MODEL_SIZE:
        if (plen != after) snprintf(out, n, "%s: the header's payload length is %u, %zu bytes follow it", what, plen, after);
        else snprintf(out, n, "%s: %u payload bytes do not fit the kind's parameters (%s)", what, plen,
                      host_qvol_kind_name((qt_qvol_kind_t)b[5]));
        return;
    case QT_E_MODEL_CRC:
        snprintf(out, n, "%s: the header says CRC-32 %08x, the contents have %08x", what, qt_le_get32(b + 12),
                 qt_crc32(qt_crc32(0, b, 12), b + QT_QVOL_HEADER_LEN, plen));
        return;
    case QT_E_MODEL_PARAM:
        if (b[6] || b[7]) snprintf(out, n, "%s: reserved header bytes 6-7 are %02x %02x, must be 0", what, b[6], b[7]);
        else if (after >= QT_QVOL_COMMON_LEN && b[QT_QVOL_HEADER_LEN + 16] > 2)
            snprintf(out, n, "%s: twist axis %u (0 x, 1 y, 2 z)", what, b[QT_QVOL_HEADER_LEN + 16]);
        else snprintf(out, n, "%s: the reference is not a unit quaternion, or a size parameter (cells, bins, "
                              "primitives) or a semi-axis is out of range", what);
        return;
    default: snprintf(out, n, "%s", what);
    }
}

const char *host_qvol_kind_name(qt_qvol_kind_t k)
{
    return k == QT_QVOL_GRID ? "grid" : k == QT_QVOL_CONE ? "cone" : k == QT_QVOL_IMPLICIT ? "implicit" : k == QT_QVOL_FIELD ? "field" : "?";
}

int host_qvol_kind_parse(const char *s, qt_qvol_kind_t *k)
{
    if (!strcmp(s, "grid")) *k = QT_QVOL_GRID;
    else if (!strcmp(s, "cone")) *k = QT_QVOL_CONE;
    else if (!strcmp(s, "implicit")) *k = QT_QVOL_IMPLICIT;
    else if (!strcmp(s, "field")) *k = QT_QVOL_FIELD;
    else return QT_EINVAL;
    return 0;
}

size_t host_hemi_chain(qt_quatd_t *q, size_t n, const qt_quatd_t *ref)
{
    size_t flips = 0;
    for (size_t i = 0; i < n; i++) {
        qt_quatd_t want = i ? q[i - 1] : ref ? *ref : q[0];
        if (qt_quatd_dot(q[i], want) < 0) q[i] = qt_quatd_neg(q[i]), flips++;
    }
    return flips;
}

static void seal(uint8_t *b, qt_qvol_kind_t kind, uint32_t plen, int version)
{
    memcpy(b, "QVOL", 4);
    b[4] = (uint8_t)version;
    b[5] = (uint8_t)kind;
    b[6] = b[7] = 0;
    qt_le_put32(b + 8, plen);
    qt_le_put32(b + 12, qt_crc32(qt_crc32(0, b, 12), b + QT_QVOL_HEADER_LEN, plen));
}

void host_qvol_seal(uint8_t *b, qt_qvol_kind_t kind, uint32_t plen) { seal(b, kind, plen, QT_QVOL_VERSION_BARE); }

int host_pose_kind_parse(const char *s)
{
    return !strcmp(s, "sensor") ? HOST_POSE_SENSOR : !strcmp(s, "arm-thorax") ? HOST_POSE_ARM_THORAX
           : !strcmp(s, "stick-base")                 ? HOST_POSE_STICK_BASE
                                                      : -1;
}

void host_pose_kind_meta(int k, qt_qvol_meta_t *d)
{
    d->pose = k == HOST_POSE_SENSOR ? QT_QVOL_POSE_SENSOR : QT_QVOL_POSE_RELATIVE;
    d->segment = k == HOST_POSE_ARM_THORAX ? QT_QVOL_SEG_UPPER_ARM : k == HOST_POSE_STICK_BASE ? QT_QVOL_SEG_STICK
                                                                                             : QT_QVOL_SEG_UNSPECIFIED;
    d->relative_to = k == HOST_POSE_ARM_THORAX ? QT_QVOL_REL_THORAX : k == HOST_POSE_STICK_BASE ? QT_QVOL_REL_BASE
                                                                                              : QT_QVOL_REL_WORLD;
}

const char *host_qvol_pose_text(const qt_qvol_meta_t *d)
{
    if (d->pose == QT_QVOL_POSE_SENSOR) return "one sensor's orientation in the world (tared on the device)";
    if (d->segment == QT_QVOL_SEG_UPPER_ARM && d->relative_to == QT_QVOL_REL_THORAX) return "the upper arm relative to the thorax";
    if (d->segment == QT_QVOL_SEG_STICK && d->relative_to == QT_QVOL_REL_BASE) return "the stick relative to its base";
    return "one segment relative to another";
}

/* the description after the model's payload: version 2 */
static long describe(uint8_t *b, long len, size_t cap, const host_learn_opts_t *o, size_t n, char *msg, size_t msglen)
{
    qt_qvol_t m;
    if (len < 0) return len;
    if ((size_t)len + QT_QVOL_META_LEN > cap || qt_qvol_load(&m, b, (size_t)len) != QT_OK) {
        snprintf(msg, msglen, "no room for the model's description");
        return QT_EINVAL;
    }
    qt_qvol_meta_t d;
    memset(&d, 0, sizeof d);
    const char *cols = o->columns ? o->columns : "qw,qx,qy,qz";
    int pk = o->pose >= 0 ? o->pose : cols[0] == 'r' ? HOST_POSE_ARM_THORAX : HOST_POSE_SENSOR;
    host_pose_kind_meta(pk, &d);
    double share = m.kind == QT_QVOL_GRID    ? host_qvol_grid_share(&m)
                   : m.kind == QT_QVOL_FIELD ? host_qvol_field_share(&m)
                                             : host_qvol_accept_fraction(&m, 50000, 11);
    d.share_1e4 = (uint16_t)lround(share * 1e4);
    d.training = n > 0xFFFFFFFFu ? 0xFFFFFFFFu : (uint32_t)n;
    snprintf(d.columns, sizeof d.columns, "%s", cols);
    snprintf(d.name, sizeof d.name, "%s", o->name ? o->name : "");
    qt_qvol_meta_put(&d, b + len);
    seal(b, m.kind, (uint32_t)(len - QT_QVOL_HEADER_LEN + QT_QVOL_META_LEN), QT_QVOL_VERSION);
    return len + QT_QVOL_META_LEN;
}

static int32_t q30(double v)
{
    double s = nearbyint(v * 1073741824.0);
    return s > 2147483647.0 ? INT32_MAX : s < -2147483648.0 ? INT32_MIN : (int32_t)s;
}
static int32_t q16(double v) { return q30(v / 16384.0); } /* Q16.16 */
static int32_t q19(double v) { return q30(v / 2048.0); }  /* Q12.19 */

static qt_vec3d_t axis_vec(int a) { return qt_vec3d_make(a == 0, a == 1, a == 2); }
static double comp(qt_quatd_t q, int a) { return a == 0 ? q.x : a == 1 ? q.y : q.z; }

/* The common part: reference, axis, parameters. */
static void put_common(uint8_t *p, qt_quatd_t ref, int axis, int p1, int p2, int p3)
{
    ref = qt_quatd_normalize(ref);
    int32_t v[4] = {q30(ref.w), q30(ref.x), q30(ref.y), q30(ref.z)};
    for (int k = 0; k < 4; k++) qt_le_put32(p + 4 * k, (uint32_t)v[k]);
    p[16] = (uint8_t)axis, p[17] = (uint8_t)p1, p[18] = (uint8_t)p2, p[19] = (uint8_t)p3;
}

/* Resultant length of each body axis's direction: the twist axis is the one that moves
 * least (the humerus of a shoulder moves a lot, but its own twist spins the others). */
static int pick_axis(const qt_quatd_t *q, size_t n, const host_learn_opts_t *o, qt_vec3d_t *mean)
{
    double best = -1;
    int axis = o->axis;
    for (int a = 0; a < 3; a++) {
        qt_vec3d_t s = qt_vec3d_make(0, 0, 0);
        for (size_t i = 0; i < n; i++) s = qt_vec3d_add(s, qt_quatd_rotate(q[i], axis_vec(a)));
        double len = qt_vec3d_norm(s) / (double)n;
        if ((o->axis < 0 && len > best) || o->axis == a) {
            best = len, axis = a;
            *mean = qt_vec3d_normalize(s);
        }
    }
    return axis;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double quantile(double *v, size_t n, double p)
{
    qsort(v, n, sizeof *v, cmp_double);
    double idx = p * (double)(n - 1);
    size_t i = (size_t)idx;
    if (i + 1 >= n) return v[n - 1];
    return v[i] + (v[i + 1] - v[i]) * (idx - (double)i);
}

/* ---- grid ---- */

static qt_vec3d_t cell_center(int f, int i, int j, int n)
{
    int fa = f / 2;
    double sgn = (f & 1) ? 1 : -1, d[3];
    d[fa] = sgn;
    d[(fa + 1) % 3] = (2.0 * i + 1) / n - 1;
    d[(fa + 2) % 3] = (2.0 * j + 1) / n - 1;
    return qt_vec3d_normalize(qt_vec3d_make(d[0], d[1], d[2]));
}

static uint32_t rotl32(uint32_t v, int k) { return k ? (v << k) | (v >> (32 - k)) : v; }

/* solid angle of the gnomonic rectangle [u0,u1] x [v0,v1] on a cube face at distance 1 */
static double rect_solid_angle(double u0, double u1, double v0, double v1)
{
#define F(u, v) atan((u) * (v) / sqrt(1 + (u) * (u) + (v) * (v)))
    return F(u1, v1) - F(u0, v1) - F(u1, v0) + F(u0, v0);
#undef F
}

double host_qvol_grid_share(const qt_qvol_t *m)
{
    int N = m->p1;
    double s = 0;
    for (int f = 0; f < 6; f++)
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++) {
                uint32_t mask = qt_le_get32(m->part + 4u * (uint32_t)((f * N + i) * N + j));
                int bits = 0;
                for (int b = 0; b < 32; b++) bits += (mask >> b) & 1u;
                if (bits)
                    s += rect_solid_angle(2.0 * i / N - 1, 2.0 * (i + 1) / N - 1, 2.0 * j / N - 1, 2.0 * (j + 1) / N - 1) *
                         bits / 32.0;
            }
    return s / (4 * QT_PI);
}

/* --cells in range (grid and field), else a message */
static int cells_ok(int n, char *msg, size_t msglen)
{
    if (n >= 1 && n <= QT_QVOL_GRID_MAX_N) return 1;
    snprintf(msg, msglen, "grid cells per face edge must be 1..%d", QT_QVOL_GRID_MAX_N);
    return 0;
}

static long grid_once(const qt_quatd_t *q, size_t n, int axis, qt_quatd_t ref, const host_learn_opts_t *o,
                      uint8_t *out, size_t cap, char *msg, size_t msglen)
{
    int N = o->grid_n;
    if (!cells_ok(N, msg, msglen)) return QT_EINVAL;
    size_t cells = 6u * (size_t)N * (size_t)N, plen = QT_QVOL_COMMON_LEN + 4 * cells;
    if (QT_QVOL_HEADER_LEN + plen > cap) {
        snprintf(msg, msglen, "model too large");
        return QT_EINVAL;
    }
    memset(out, 0, QT_QVOL_HEADER_LEN + plen);
    put_common(out + QT_QVOL_HEADER_LEN, ref, axis, N, QT_QVOL_GRID_BINS, 0);
    host_qvol_seal(out, QT_QVOL_GRID, (uint32_t)plen);
    qt_qvol_t m;
    if (qt_qvol_load(&m, out, QT_QVOL_HEADER_LEN + plen) != QT_OK) {
        snprintf(msg, msglen, "internal: empty grid does not load");
        return QT_EINVAL;
    }
    uint32_t *occ = calloc(cells, sizeof *occ), *pool = calloc(cells, sizeof *pool);
    qt_vec3d_t *ctr = malloc(cells * sizeof *ctr);
    if (!occ || !pool || !ctr) {
        free(occ), free(pool), free(ctr);
        snprintf(msg, msglen, "out of memory");
        return QT_EINVAL;
    }
    for (size_t s = 0; s < n; s++) {
        int f, i, j, b;
        qt_qvol_grid_locate(&m, qt_quat_make((float)q[s].w, (float)q[s].x, (float)q[s].y, (float)q[s].z), &f, &i, &j, &b);
        occ[(f * N + i) * N + j] |= 1u << b;
    }
    for (int f = 0; f < 6; f++)
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++) ctr[(f * N + i) * N + j] = cell_center(f, i, j, N);
    double cd = cos(o->dilate_deg * QT_RAD_PER_DEG), cp = cos(o->pool_deg * QT_RAD_PER_DEG);
    for (size_t c = 0; c < cells; c++) {
        int near_data = 0;
        uint32_t pm = 0;
        for (size_t e = 0; e < cells; e++) {
            if (!occ[e]) continue;
            double dot = qt_vec3d_dot(ctr[c], ctr[e]);
            if (dot >= cd - 1e-12) near_data = 1;
            if (dot >= cp - 1e-12) pm |= occ[e];
        }
        uint32_t mask = pm;
        for (int k = 1; k <= o->twist_margin; k++) mask |= rotl32(pm, k) | rotl32(pm, 32 - k);
        pool[c] = near_data ? mask : 0;
    }
    for (size_t c = 0; c < cells; c++) qt_le_put32(out + QT_QVOL_HEADER_LEN + QT_QVOL_COMMON_LEN + 4 * c, pool[c]);
    host_qvol_seal(out, QT_QVOL_GRID, (uint32_t)plen);
    free(occ), free(pool), free(ctr);
    return (long)(QT_QVOL_HEADER_LEN + plen);
}

/* Growth schedule (dilate deg, pool deg, twist-margin bins), each level looser than the
 * one before: the learner takes the loosest level whose share of rotation space stays
 * within max_share, so a tight training set is grown further to generalize to new people
 * (docs/limits.md has the measurements behind it). */
static const double grid_levels[][3] = {{6, 12, 1},  {8, 15, 1},  {9, 17, 2},  {10, 19, 2}, {12, 22, 2},
                                        {14, 24, 3}, {16, 26, 3}, {18, 28, 3}, {20, 30, 3}, {20, 40, 2}};

/* Closing the model's notches (a morphological closing, bounded by the budget): an entry
 * (cell, twist bin) outside the model that has at least FILL_MIN of its ten neighbours
 * inside — the eight cells around it (centres within 1.6 cell widths) at its twist bin, and
 * its own cell at the two next bins — is added, the most surrounded first, three passes,
 * while the exact share stays within max_share. A new person's poses that the dilation
 * misses lie one cell or one bin outside it (docs/limits.md); the notches are where those
 * are likeliest, and cost far less than a whole further level of dilation. */
#define FILL_MIN 5
/* Returns the model's share afterwards (-1: out of memory, the model unchanged). */
static double grid_fill(uint8_t *out, size_t len, double max_share)
{
    qt_qvol_t m;
    if (qt_qvol_load(&m, out, len) != QT_OK) return QT_EINVAL;
    int N = m.p1, B = QT_QVOL_GRID_BINS;
    size_t cells = 6u * (size_t)N * (size_t)N;
    double share = host_qvol_grid_share(&m);
    uint32_t *mask = malloc(cells * sizeof *mask);
    qt_vec3d_t *ctr = malloc(cells * sizeof *ctr);
    double *sa = malloc(cells * sizeof *sa);
    int *score = malloc(cells * (size_t)B * sizeof *score);
    size_t *first = malloc((cells + 1) * sizeof *first), *nb = NULL;
    if (!mask || !ctr || !sa || !score || !first) goto fail;
    for (int f = 0; f < 6; f++)
        for (int i = 0; i < N; i++)
            for (int j = 0; j < N; j++) {
                size_t c = (size_t)(f * N + i) * N + j;
                mask[c] = qt_le_get32(m.part + 4u * (uint32_t)c);
                ctr[c] = cell_center(f, i, j, N);
                sa[c] = rect_solid_angle(2.0 * i / N - 1, 2.0 * (i + 1) / N - 1, 2.0 * j / N - 1, 2.0 * (j + 1) / N - 1);
            }
    /* each cell's neighbours, once (their number varies across a face and at its edges) */
    double near = cos(1.6 * (QT_PI / 2) / N);
    size_t total = 0;
    for (int pass = 0; pass < 2; pass++) {
        total = 0;
        for (size_t c = 0; c < cells; c++) {
            first[c] = total;
            for (size_t e = 0; e < cells; e++)
                if (e != c && qt_vec3d_dot(ctr[c], ctr[e]) >= near) {
                    if (nb) nb[total] = e;
                    total++;
                }
        }
        first[cells] = total;
        if (!nb && !(nb = malloc((total ? total : 1) * sizeof *nb))) goto fail;
    }
    for (int pass = 0; pass < 3; pass++) {
        int best = 0;
        for (size_t c = 0; c < cells; c++)
            for (int b = 0; b < B; b++) {
                int sc = 0;
                if (!((mask[c] >> b) & 1u)) {
                    sc += (int)((mask[c] >> ((b + 1) % B)) & 1u) + (int)((mask[c] >> ((b + B - 1) % B)) & 1u);
                    for (size_t k = first[c]; k < first[c + 1]; k++) sc += (int)((mask[nb[k]] >> b) & 1u);
                }
                score[c * (size_t)B + (size_t)b] = sc;
                if (sc > best) best = sc;
            }
        for (int want = best; want >= FILL_MIN; want--)
            for (size_t c = 0; c < cells; c++)
                for (int b = 0; b < B; b++) {
                    if (score[c * (size_t)B + (size_t)b] != want) continue;
                    double add = sa[c] / (4 * QT_PI * B);
                    if (share + add > max_share) continue;
                    mask[c] |= 1u << b, share += add;
                }
    }
    for (size_t c = 0; c < cells; c++) qt_le_put32(out + QT_QVOL_HEADER_LEN + QT_QVOL_COMMON_LEN + 4 * c, mask[c]);
    host_qvol_seal(out, QT_QVOL_GRID, (uint32_t)(len - QT_QVOL_HEADER_LEN));
    free(mask), free(ctr), free(sa), free(score), free(first), free(nb);
    return share;
fail:
    free(mask), free(ctr), free(sa), free(score), free(first), free(nb);
    return QT_EINVAL;
}

static long learn_grid(const qt_quatd_t *q, size_t n, int axis, qt_quatd_t ref, const host_learn_opts_t *o,
                       uint8_t *out, size_t cap, char *msg, size_t msglen)
{
    if (!(o->max_share > 0)) return grid_once(q, n, axis, ref, o, out, cap, msg, msglen);
    host_learn_opts_t t = *o;
    int nl = (int)(sizeof grid_levels / sizeof grid_levels[0]), best = 0;
    double best_share = -1;
    for (int l = 0; l < nl; l++) {
        t.dilate_deg = grid_levels[l][0], t.pool_deg = grid_levels[l][1], t.twist_margin = (int)grid_levels[l][2];
        long len = grid_once(q, n, axis, ref, &t, out, cap, msg, msglen);
        qt_qvol_t m;
        if (len < 0 || qt_qvol_load(&m, out, (size_t)len) != QT_OK) return QT_EINVAL;
        double sh = host_qvol_grid_share(&m);
        if ((sh <= o->max_share && sh > best_share) || (l == 0 && sh > o->max_share)) best = l, best_share = sh;
    }
    t.dilate_deg = grid_levels[best][0], t.pool_deg = grid_levels[best][1], t.twist_margin = (int)grid_levels[best][2];
    long len = grid_once(q, n, axis, ref, &t, out, cap, msg, msglen);
    double filled = best_share;
    if (len >= 0 && o->fill_share > best_share) {
        filled = grid_fill(out, (size_t)len, o->fill_share);
        if (filled < 0) {
            snprintf(msg, msglen, "out of memory");
            return QT_EINVAL;
        }
    }
    if (len >= 0)
        snprintf(msg, msglen,
                 "grid: dilate %.0f deg, pool %.0f deg, twist margin %d bins: %.1f%% of rotation space, %.1f%% with "
                 "its notches filled",
                 t.dilate_deg, t.pool_deg, t.twist_margin, 100 * best_share, 100 * filled);
    return len;
}


/* ---- field: the grid made smooth, with its distance (qvol.c) ----
 *
 * Learned as the grid is (the same schedule and fill), then sampled at the cells' corners:
 * each corner's twist range is the mean of those of the cells around it that hold any (a
 * cell's range: its allowed bins less their largest gap), the corners with none take their
 * neighbours' (outward, ring by ring); s, the angle to the swing boundary, starts as +1 / 0 /
 * -1 (all cells around the corner held, some, none) -- whose bilinear zero line is the held
 * cells' boundary -- and is then made the angle to that line, sampled FIELD_SUB times a cell
 * side as the device interpolates it (FIELD_ROUNDS passes; a second one moved cmu005's
 * held-out TPR from 0.9906 to 0.9895 and is not made). */
#define FIELD_SUB 16
#define FIELD_ROUNDS 1

/* a cell's twist range: middle c and half-width h (deg); 0 when it allows no twist */
static int mask_range(uint32_t mask, double *c, double *h)
{
    if (!mask) return 0;
    if (mask == 0xFFFFFFFFu) {
        *c = 0, *h = 180;
        return 1;
    }
    int gap = 0, gap_start = 0;
    for (int b = 0; b < 32; b++) {
        if ((mask >> b) & 1u || !((mask >> ((b + 31) % 32)) & 1u)) continue; /* a gap starts at b */
        int len = 0;
        while (!((mask >> ((b + len) % 32)) & 1u)) len++;
        if (len > gap) gap = len, gap_start = b;
    }
    int first = (gap_start + gap) % 32;
    double width = 11.25 * (32 - gap), lo = -180 + 11.25 * first;
    *h = width / 2, *c = remainder(lo + width / 2, 360.0);
    return 1;
}

/* v unwrapped to within half a turn of ref (deg) */
static double near_turn(double v, double ref) { return ref + remainder(v - ref, 360.0); }

typedef struct {
    int N, W, nv, nu;  /* cells a face edge, corners a face edge, corners stored, distinct corners */
    int *uid;          /* stored corner -> distinct corner */
    int *first;        /* distinct corner -> its first stored copy */
    qt_vec3d_t *dir;   /* distinct corner's direction */
    int (*adj)[8];     /* distinct corner's cells (-1 ends) */
} field_net_t;

static void field_net_free(field_net_t *t) { free(t->uid), free(t->first), free(t->dir), free(t->adj); }

/* the distinct corners of distinct corner u's cells other than u, into nb (at most 8 cells of 4
 * corners; a corner two cells share is listed for each); returns the count */
static int field_corner_nbrs(const field_net_t *t, int u, int nb[32])
{
    int N = t->N, k = 0;
    for (int a = 0; a < 8 && t->adj[u][a] >= 0; a++) {
        int cell = t->adj[u][a], f = cell / (N * N), ci = cell / N % N, cj = cell % N;
        for (int di = 0; di <= 1; di++)
            for (int dj = 0; dj <= 1; dj++) {
                int w = t->uid[(f * (N + 1) + ci + di) * (N + 1) + cj + dj];
                if (w != u) nb[k++] = w;
            }
    }
    return k;
}

static int field_net(field_net_t *t, int N)
{
    int W = N + 1, E = 2 * N + 1;
    t->N = N, t->W = W, t->nv = 6 * W * W, t->nu = 0;
    t->uid = malloc((size_t)t->nv * sizeof *t->uid), t->dir = malloc((size_t)t->nv * sizeof *t->dir);
    t->first = malloc((size_t)t->nv * sizeof *t->first);
    t->adj = malloc((size_t)t->nv * sizeof *t->adj);
    int *key = malloc((size_t)E * E * E * sizeof *key);
    if (!t->uid || !t->first || !t->dir || !t->adj || !key) {
        free(key), field_net_free(t);
        return -1;
    }
    for (int k = 0; k < E * E * E; k++) key[k] = -1;
    for (int f = 0; f < 6; f++)
        for (int i = 0; i < W; i++)
            for (int j = 0; j < W; j++) {
                int fa = f / 2, p[3];
                p[fa] = (f & 1) ? N : -N, p[(fa + 1) % 3] = 2 * i - N, p[(fa + 2) % 3] = 2 * j - N;
                int kk = ((p[0] + N) * E + p[1] + N) * E + p[2] + N, u = key[kk];
                if (u < 0) {
                    u = key[kk] = t->nu++;
                    t->first[u] = (f * W + i) * W + j;
                    t->dir[u] = qt_vec3d_normalize(qt_vec3d_make(p[0], p[1], p[2]));
                    for (int a = 0; a < 8; a++) t->adj[u][a] = -1;
                }
                t->uid[(f * W + i) * W + j] = u;
                for (int di = -1; di <= 0; di++)
                    for (int dj = -1; dj <= 0; dj++) {
                        int ci = i + di, cj = j + dj;
                        if (ci < 0 || cj < 0 || ci >= N || cj >= N) continue;
                        int cell = (f * N + ci) * N + cj, a = 0;
                        while (a < 8 && t->adj[u][a] >= 0 && t->adj[u][a] != cell) a++;
                        if (a < 8 && t->adj[u][a] < 0) t->adj[u][a] = cell;
                    }
            }
    free(key);
    return 0;
}

/* the corners' values into the blob's three arrays (s in 0.5 deg, c in 1.5 deg, h in 0.75 deg) */
static void field_put(uint8_t *part, const field_net_t *t, const double *sd, const double *c, const double *h)
{
    for (int k = 0; k < t->nv; k++) {
        int u = t->uid[k];
        long q = lround(fmax(-127, fmin(127, sd[u] / 0.5)));
        if (q == 0 && sd[u] < 0) q = -1; /* a corner outside stays outside: no drift of the boundary */
        part[k] = (uint8_t)(int8_t)q;
        part[t->nv + k] = (uint8_t)(int8_t)lround(fmax(-120, fmin(120, c[u] / 1.5)));
        part[2 * t->nv + k] = (uint8_t)lround(fmax(0, fmin(255, h[u] / 0.75)));
    }
}

static qt_vec3d_t face_dir(int f, double u, double v)
{
    int fa = f / 2;
    double d[3];
    d[fa] = (f & 1) ? 1 : -1, d[(fa + 1) % 3] = u, d[(fa + 2) % 3] = v;
    return qt_vec3d_normalize(qt_vec3d_make(d[0], d[1], d[2]));
}

static int32_t to_q14(double x) { return (int32_t)lround(x * 16384.0); }

/* the points where the model's s crosses zero, FIELD_SUB a cell side; returns the count
 * (*pts grown as needed), -1 out of memory */
static long field_zero_line(const qt_qvol_t *m, qt_vec3d_t **pts, long *cap)
{
    int N = m->p1, K = FIELD_SUB, G = N * K + 1;
    long np = 0;
    int32_t *row = malloc((size_t)G * 2 * sizeof *row);
    if (!row) return -1;
    for (int f = 0; f < 6; f++)
        for (int a = 0; a < G; a++)
            for (int b = 0; b < G; b++) {
                double u = 2.0 * a / (G - 1) - 1, v = 2.0 * b / (G - 1) - 1;
                qt_qvol_field_t F;
                qt_qvol_field_at(m, f, to_q14(u), to_q14(v), &F);
                int32_t s = F.s, *cur = row + (a & 1) * G, *prev = row + ((a + 1) & 1) * G;
                cur[b] = s;
                double du = 2.0 / (G - 1);
                for (int e = 0; e < 2; e++) {
                    if (e == 0 && b == 0) continue;
                    if (e == 1 && a == 0) continue;
                    int32_t o = e == 0 ? cur[b - 1] : prev[b];
                    if ((o >= 0) == (s >= 0)) continue;
                    double t = (double)o / (double)(o - s); /* from the other sample toward this one */
                    double uu = e == 0 ? u : u - du * (1 - t), vv = e == 0 ? v - du * (1 - t) : v;
                    if (np == *cap) {
                        long nc = *cap ? 2 * *cap : 4096;
                        qt_vec3d_t *g = realloc(*pts, (size_t)nc * sizeof *g);
                        if (!g) {
                            free(row);
                            return -1;
                        }
                        *pts = g, *cap = nc;
                    }
                    (*pts)[np++] = face_dir(f, uu, vv);
                }
            }
    free(row);
    return np;
}

/* Exact for the device's interpolation up to the sampling: each cell split FIELD_SUB / 2 ways
 * a side, each part's solid angle times the twist fraction at its middle. */
double host_qvol_field_share(const qt_qvol_t *m)
{
    int N = m->p1, K = FIELD_SUB / 2, G = N * K;
    double sum = 0;
    for (int f = 0; f < 6; f++)
        for (int a = 0; a < G; a++)
            for (int b = 0; b < G; b++) {
                double u0 = 2.0 * a / G - 1, u1 = 2.0 * (a + 1) / G - 1, v0 = 2.0 * b / G - 1, v1 = 2.0 * (b + 1) / G - 1;
                qt_qvol_field_t F;
                qt_qvol_field_at(m, f, to_q14((u0 + u1) / 2), to_q14((v0 + v1) / 2), &F);
                if (F.s < 0) continue;
                double frac = F.h >= 180 * 64 ? 1.0 : (F.h > 0 ? 2.0 * F.h / (360.0 * 64) : 0);
                sum += rect_solid_angle(u0, u1, v0, v1) * frac;
            }
    return sum / (4 * QT_PI);
}

/* The twist bounds H = c + h and L = c - h held to a slope of k (deg of twist a deg of the
 * arm's direction) between neighbouring corners, by raising H and lowering L only (the region
 * grows, no pose it held is lost): H(u) >= H(w) - k angle(u, w) over the corners w of u's cells,
 * relaxed until none moves (each pass only raises, so it ends). Why: a cell's range comes from its
 * pooled masks and may sit next to a much wider or narrower one, a wall of the bound within a
 * cell; the margin's first-order distance to such a bound is wrong by up to 20 deg 10-30 deg
 * inside (docs/limits.md), and no arm's twist range turns by tens of degrees within 9 deg of its
 * direction. Corners that allow any twist are left so and do not pull their neighbours. */
static void field_twist_slope(const field_net_t *t, double *c, double *h, double k)
{
    for (int pass = 0, moved = 1; moved && pass < 1000; pass++) {
        moved = 0;
        for (int u = 0; u < t->nu; u++) {
            if (h[u] >= 180) continue;
            double hi = c[u] + h[u], lo = c[u] - h[u];
            int nb[32], nn = field_corner_nbrs(t, u, nb);
            for (int e = 0; e < nn; e++) {
                int w = nb[e];
                if (h[w] >= 180) continue;
                double run = k * acos(fmax(-1, fmin(1, qt_vec3d_dot(t->dir[u], t->dir[w])))) / QT_RAD_PER_DEG;
                double cw = near_turn(c[w], c[u]);
                if (cw + h[w] - run > hi + 1e-6) hi = cw + h[w] - run, moved = 1;
                if (cw - h[w] + run < lo - 1e-6) lo = cw - h[w] + run, moved = 1;
            }
            if (hi - lo >= 360) c[u] = 0, h[u] = 180;
            else c[u] = remainder((hi + lo) / 2, 360.0), h[u] = (hi - lo) / 2;
        }
    }
}

/* The field of grid g's cells into out (its header, common part and corners); 0, or -1 out
 * of memory. */
static int field_build(const qt_qvol_t *g, const field_net_t *t, qt_quatd_t ref, int axis, double twist_slope,
                       uint8_t *out, size_t plen)
{
    int N = t->N, nu = t->nu, ret = -1;
    double *sd = calloc((size_t)nu, sizeof *sd), *c = calloc((size_t)nu, sizeof *c), *h = calloc((size_t)nu, sizeof *h);
    int *set = calloc((size_t)nu, sizeof *set), *nxt = calloc((size_t)nu, sizeof *nxt);
    qt_vec3d_t *pts = NULL;
    long np = 0, pcap = 0;
    qt_qvol_t m;
    if (!sd || !c || !h || !set || !nxt) goto done;
    /* the corners' twist ranges and their first s */
    for (int u = 0; u < nu; u++) {
        int held = 0, cells = 0;
        double cs = 0, hs = 0, c0 = 0;
        for (int a = 0; a < 8 && t->adj[u][a] >= 0; a++) {
            double cc, hh;
            cells++;
            if (!mask_range(qt_le_get32(g->part + 4u * (uint32_t)t->adj[u][a]), &cc, &hh)) continue;
            if (!held) c0 = cc;
            cs += near_turn(cc, c0), hs += hh, held++;
        }
        sd[u] = held == cells ? 1 : held ? 0 : -1;
        if (held) c[u] = remainder(cs / held, 360.0), h[u] = hs / held, set[u] = 1;
    }
    /* corners with no held cell around: their neighbours' ranges, ring by ring outward */
    for (int changed = 1; changed;) {
        changed = 0;
        for (int u = 0; u < nu; u++) {
            nxt[u] = 0;
            if (set[u]) continue;
            int k = 0, nb[32], nn = field_corner_nbrs(t, u, nb);
            double cs = 0, hs = 0, c0 = 0;
            for (int e = 0; e < nn; e++) {
                int w = nb[e];
                if (!set[w]) continue;
                if (!k) c0 = c[w];
                cs += near_turn(c[w], c0), hs += h[w], k++;
            }
            if (k) c[u] = remainder(cs / k, 360.0), h[u] = hs / k, nxt[u] = 1, changed = 1;
        }
        for (int u = 0; u < nu; u++)
            if (nxt[u]) set[u] = 1;
    }
    if (twist_slope > 0) field_twist_slope(t, c, h, twist_slope);
    memset(out, 0, QT_QVOL_HEADER_LEN + plen);
    put_common(out + QT_QVOL_HEADER_LEN, ref, axis, N, 0, 0);
    uint8_t *part = out + QT_QVOL_HEADER_LEN + QT_QVOL_COMMON_LEN;
    for (int round = 0; round <= FIELD_ROUNDS; round++) {
        field_put(part, t, sd, c, h);
        host_qvol_seal(out, QT_QVOL_FIELD, (uint32_t)plen);
        if (round == FIELD_ROUNDS) break;
        if (qt_qvol_load(&m, out, QT_QVOL_HEADER_LEN + plen) != QT_OK) goto done;
        np = field_zero_line(&m, &pts, &pcap);
        if (np < 0) goto done;
        for (int u = 0; u < nu; u++) {
            double best = -2;
            for (long k = 0; k < np; k++) {
                double d = qt_vec3d_dot(t->dir[u], pts[k]);
                if (d > best) best = d;
            }
            double ang = np ? acos(fmax(-1, fmin(1, best))) / QT_RAD_PER_DEG : 180;
            sd[u] = (int8_t)part[t->first[u]] >= 0 ? ang : -ang; /* the sign the device gives the corner now */
        }
    }
    ret = 0;
done:
    free(sd), free(c), free(h), free(set), free(nxt), free(pts);
    return ret;
}

/* The grid's schedule and fill, then the field; the field's smooth boundary takes a little
 * more or less than the cells it comes from, so the grid's fill budget (or, when that is
 * used up, its max_share) is moved by the difference (twice at most) to keep the field's
 * share within fill_share. */
static long learn_field(const qt_quatd_t *q, size_t n, int axis, qt_quatd_t ref, const host_learn_opts_t *o,
                        uint8_t *out, size_t cap, char *msg, size_t msglen)
{
    int N = o->grid_n;
    if (!cells_ok(N, msg, msglen)) return QT_EINVAL;
    size_t gcap = QT_QVOL_HEADER_LEN + QT_QVOL_COMMON_LEN + 4u * 6u * (size_t)N * (size_t)N;
    size_t nv = 6u * (size_t)(N + 1) * (size_t)(N + 1), plen = QT_QVOL_COMMON_LEN + 3 * nv;
    if (QT_QVOL_HEADER_LEN + plen > cap) {
        snprintf(msg, msglen, "model too large");
        return QT_EINVAL;
    }
    uint8_t *grid = malloc(gcap);
    field_net_t t;
    if (!grid || field_net(&t, N)) {
        free(grid);
        snprintf(msg, msglen, "out of memory");
        return QT_EINVAL;
    }
    host_learn_opts_t tg = *o;
    double target = o->fill_share > 0 ? o->fill_share : o->max_share, share = 0, best = -1, last = -1;
    char grid_msg[240] = "", best_msg[240] = "";
    long ret = QT_EINVAL;
    size_t blen = QT_QVOL_HEADER_LEN + plen;
    uint8_t *keep = malloc(blen);
    if (!keep) {
        snprintf(msg, msglen, "out of memory");
        goto done;
    }
    for (int pass = 0; pass < 5; pass++) {
        qt_qvol_t g, m;
        long gl = learn_grid(q, n, axis, ref, &tg, grid, gcap, msg, msglen);
        if (gl < 0 || qt_qvol_load(&g, grid, (size_t)gl) != QT_OK) goto done;
        snprintf(grid_msg, sizeof grid_msg, "%s", msg);
        if (field_build(&g, &t, ref, axis, o->twist_slope, out, plen)) {
            snprintf(msg, msglen, "out of memory");
            goto done;
        }
        if (qt_qvol_load(&m, out, blen) != QT_OK) goto done;
        share = host_qvol_field_share(&m);
        double excess = share - target;
        /* the largest field within the target is kept (or, when none is, the last) */
        if (excess <= 0.0005 && share > best)
            best = share, memcpy(keep, out, blen), snprintf(best_msg, sizeof best_msg, "%s", grid_msg);
        if (!(target > 0) || o->max_share <= 0 || fabs(excess) <= 0.0005 || share == last) break; /* or nothing moved */
        last = share;
        /* the grid's share moved by the field's excess (the slope limit takes share of its own,
         * the smooth boundary a little more or less than the cells): the notches' fill first, and
         * the schedule a level tighter when even the unfilled grid is more than that (max_share
         * follows the fill down, never above what was asked) */
        double want = host_qvol_grid_share(&g) - excess;
        if (!(want > 0)) break;
        tg.fill_share = o->fill_share > 0 ? want : 0;
        tg.max_share = want < o->max_share ? want : o->max_share;
    }
    if (best < 0) best = share, memcpy(keep, out, blen), snprintf(best_msg, sizeof best_msg, "%s", grid_msg);
    memcpy(out, keep, blen), share = best, snprintf(grid_msg, sizeof grid_msg, "%s", best_msg);
    snprintf(msg, msglen, "field from the %s: %.1f%% of rotation space", grid_msg, 100 * share);
    ret = (long)(QT_QVOL_HEADER_LEN + plen);
done:
    free(grid), free(keep);
    field_net_free(&t);
    return ret;
}

/* ---- cone ---- */

static long learn_cone(const qt_quatd_t *q, size_t n, int axis, qt_quatd_t ref, const host_learn_opts_t *o,
                       uint8_t *out, size_t cap, char *msg, size_t msglen)
{
    size_t plen = QT_QVOL_COMMON_LEN + QT_QVOL_CONE_LEN;
    if (QT_QVOL_HEADER_LEN + plen > cap) {
        snprintf(msg, msglen, "model too large");
        return QT_EINVAL;
    }
    double *s1 = malloc(n * sizeof *s1), *s2 = malloc(n * sizeof *s2), *ph = malloc(n * sizeof *ph),
           *rho = malloc(n * sizeof *rho);
    if (!s1 || !s2 || !ph || !rho) {
        free(s1), free(s2), free(ph), free(rho);
        snprintf(msg, msglen, "out of memory");
        return QT_EINVAL;
    }
    int b1 = (axis + 1) % 3, b2 = (axis + 2) % 3;
    /* centre the cone: the mean direction is pulled by where the samples crowd, so move the
     * reference to the middle of the swing extremes (a few passes) unless one was given */
    for (int pass = 0; pass < (o->have_ref ? 1 : 4); pass++) {
        for (size_t i = 0; i < n; i++) {
            qt_quatd_t r = qt_quatd_mul(qt_quatd_conj(ref), q[i]);
            if (r.w < 0) r = qt_quatd_neg(r);
            double w = r.w, ra = comp(r, axis), r1 = comp(r, b1), r2 = comp(r, b2), nt = hypot(w, ra);
            s1[i] = nt > 0 ? (w * r1 - ra * r2) / nt : r1;
            s2[i] = nt > 0 ? (w * r2 + ra * r1) / nt : r2;
            ph[i] = atan2(ra, w);
        }
        if (o->have_ref || pass == 3) break;
        for (size_t i = 0; i < n; i++) rho[i] = s1[i];
        double c1 = (quantile(rho, n, (1 - o->coverage) / 2) + quantile(rho, n, (1 + o->coverage) / 2)) / 2;
        for (size_t i = 0; i < n; i++) rho[i] = s2[i];
        double c2 = (quantile(rho, n, (1 - o->coverage) / 2) + quantile(rho, n, (1 + o->coverage) / 2)) / 2;
        double v[3] = {0, 0, 0};
        v[b1] = c1, v[b2] = c2;
        double w0 = sqrt(fmax(0, 1 - c1 * c1 - c2 * c2));
        ref = qt_quatd_normalize(qt_quatd_mul(ref, qt_quatd_make(w0, v[0], v[1], v[2])));
    }
    /* axis-aligned ellipse: aspect from the per-axis quantiles, size to hold the coverage */
    double *tmp = rho;
    for (size_t i = 0; i < n; i++) tmp[i] = fabs(s1[i]);
    double a1 = fmax(quantile(tmp, n, o->coverage), 1e-3);
    for (size_t i = 0; i < n; i++) tmp[i] = fabs(s2[i]);
    double a2 = fmax(quantile(tmp, n, o->coverage), 1e-3);
    for (size_t i = 0; i < n; i++) rho[i] = hypot(s1[i] / a1, s2[i] / a2);
    double sc = quantile(rho, n, o->coverage);
    a1 = fmin(a1 * sc, 1.0), a2 = fmin(a2 * sc, 1.0);
    double lo = quantile(ph, n, (1 - o->coverage) / 2), hi = quantile(ph, n, (1 + o->coverage) / 2);
    free(s1), free(s2), free(ph), free(rho);
    uint8_t *p = out + QT_QVOL_HEADER_LEN;
    memset(out, 0, QT_QVOL_HEADER_LEN + plen);
    put_common(p, ref, axis, 0, 0, 0);
    uint8_t *c = p + QT_QVOL_COMMON_LEN;
    int32_t v[8] = {q30(a1), q30(a2), q30(cos(lo)), q30(sin(lo)), q30(cos(hi)), q30(sin(hi)),
                    q16(2 * asin(a1) / QT_RAD_PER_DEG), q16(2 * asin(a2) / QT_RAD_PER_DEG)};
    for (int k = 0; k < 8; k++) qt_le_put32(c + 4 * k, (uint32_t)v[k]);
    host_qvol_seal(out, QT_QVOL_CONE, (uint32_t)plen);
    snprintf(msg, msglen, "cone: swing half-angles %.2f, %.2f deg, twist %.2f .. %.2f deg", 2 * asin(a1) / QT_RAD_PER_DEG,
             2 * asin(a2) / QT_RAD_PER_DEG, 2 * lo / QT_RAD_PER_DEG, 2 * hi / QT_RAD_PER_DEG);
    return (long)(QT_QVOL_HEADER_LEN + plen);
}

/* ---- implicit ---- */

static double d4(qt_quatd_t a, qt_quatd_t b)
{
    double dw = a.w - b.w, dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
    return dw * dw + dx * dx + dy * dy + dz * dz;
}

/* inverse of a symmetric 3x3; 0 if singular */
static int inv3(const double s[3][3], double o[3][3])
{
    double det = s[0][0] * (s[1][1] * s[2][2] - s[1][2] * s[2][1]) - s[0][1] * (s[1][0] * s[2][2] - s[1][2] * s[2][0]) +
                 s[0][2] * (s[1][0] * s[2][1] - s[1][1] * s[2][0]);
    if (!(fabs(det) > 1e-30)) return 0;
    o[0][0] = (s[1][1] * s[2][2] - s[1][2] * s[2][1]) / det;
    o[0][1] = (s[0][2] * s[2][1] - s[0][1] * s[2][2]) / det;
    o[0][2] = (s[0][1] * s[1][2] - s[0][2] * s[1][1]) / det;
    o[1][1] = (s[0][0] * s[2][2] - s[0][2] * s[2][0]) / det;
    o[1][2] = (s[0][2] * s[1][0] - s[0][0] * s[1][2]) / det;
    o[2][2] = (s[0][0] * s[1][1] - s[0][1] * s[1][0]) / det;
    o[1][0] = o[0][1], o[2][0] = o[0][2], o[2][1] = o[1][2];
    return 1;
}

static qt_vec3d_t tangent(qt_quatd_t c, qt_quatd_t q)
{
    qt_quatd_t v = qt_quatd_mul(qt_quatd_conj(c), q);
    if (v.w < 0) v = qt_quatd_neg(v);
    return qt_vec3d_make(v.x, v.y, v.z);
}

static long learn_implicit(const qt_quatd_t *qin, size_t n, qt_quatd_t ref, const host_learn_opts_t *o, uint8_t *out,
                           size_t cap, char *msg, size_t msglen)
{
    int K = o->k;
    if (n == 0) return QT_EINVAL;
    if (K < 1 || K > QT_QVOL_IMPLICIT_MAX_K) {
        snprintf(msg, msglen, "implicit primitives must be 1..%d", QT_QVOL_IMPLICIT_MAX_K);
        return QT_EINVAL;
    }
    if ((size_t)K > n) K = (int)n;
    size_t plen = QT_QVOL_COMMON_LEN + 4 + (size_t)K * QT_QVOL_IMPLICIT_PRIM_LEN;
    if (QT_QVOL_HEADER_LEN + plen > cap) {
        snprintf(msg, msglen, "model too large");
        return QT_EINVAL;
    }
    qt_quatd_t *q = malloc(n * sizeof *q), c[QT_QVOL_IMPLICIT_MAX_K];
    int *lab = malloc(n * sizeof *lab);
    double *dist = malloc(n * sizeof *dist);
    if (!q || !lab || !dist) {
        free(q), free(lab), free(dist);
        snprintf(msg, msglen, "out of memory");
        return QT_EINVAL;
    }
    /* samples in the hemisphere of their mean, then k-means++ in R^4 (seeded) */
    qt_quatd_t mean = qt_quatd_make(0, 0, 0, 0);
    for (size_t i = 0; i < n; i++) {
        q[i] = qt_quatd_hemi(qin[i], qin[0]);
        mean = qt_quatd_make(mean.w + q[i].w, mean.x + q[i].x, mean.y + q[i].y, mean.z + q[i].z);
    }
    mean = qt_quatd_normalize(mean);
    for (size_t i = 0; i < n; i++) q[i] = qt_quatd_hemi(q[i], mean);
    uint64_t rng = 12345;
    c[0] = q[qt_rng_next(&rng) % n];
    for (size_t i = 0; i < n; i++) dist[i] = d4(q[i], c[0]);
    for (int k = 1; k < K; k++) {
        double tot = 0;
        for (size_t i = 0; i < n; i++) tot += dist[i];
        double u = qt_rng_uniform(&rng) * tot;
        size_t pick = n - 1;
        for (size_t i = 0; i < n; i++)
            if ((u -= dist[i]) <= 0) {
                pick = i;
                break;
            }
        c[k] = q[pick];
        for (size_t i = 0; i < n; i++) dist[i] = fmin(dist[i], d4(q[i], c[k]));
    }
    for (int it = 0; it < 30; it++) {
        qt_quatd_t sum[QT_QVOL_IMPLICIT_MAX_K];
        memset(sum, 0, sizeof sum);
        for (size_t i = 0; i < n; i++) {
            int best = 0;
            double bd = 1e9;
            for (int k = 0; k < K; k++) {
                double d = d4(q[i], c[k]);
                if (d < bd) bd = d, best = k;
            }
            lab[i] = best;
            sum[best] = qt_quatd_make(sum[best].w + q[i].w, sum[best].x + q[i].x, sum[best].y + q[i].y, sum[best].z + q[i].z);
        }
        for (int k = 0; k < K; k++)
            if (qt_quatd_norm(sum[k]) > 0) c[k] = qt_quatd_normalize(sum[k]);
    }
    /* per primitive: covariance of the tangent vectors, regularized, inverted */
    double A[QT_QVOL_IMPLICIT_MAX_K][3][3], scale[QT_QVOL_IMPLICIT_MAX_K];
    double s2min = pow(sin(o->min_sigma_deg * QT_RAD_PER_DEG / 2), 2);
    for (int k = 0; k < K; k++) {
        double S[3][3] = {{0}};
        size_t cnt = 0;
        for (size_t i = 0; i < n; i++) {
            if (lab[i] != k) continue;
            qt_vec3d_t v = tangent(c[k], q[i]);
            double vv[3] = {v.x, v.y, v.z};
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) S[a][b] += vv[a] * vv[b];
            cnt++;
        }
        for (int a = 0; a < 3; a++) {
            for (int b = 0; b < 3; b++) S[a][b] = cnt ? S[a][b] / (double)cnt : 0;
            S[a][a] += s2min;
        }
        if (!inv3(S, A[k])) {
            memset(A[k], 0, sizeof A[k]);
            for (int a = 0; a < 3; a++) A[k][a][a] = 1 / s2min;
        }
        scale[k] = 2 * sqrt((S[0][0] + S[1][1] + S[2][2]) / 3) / QT_RAD_PER_DEG; /* deg per unit */
    }
    /* threshold: the coverage quantile of the training field, grown to generalize */
    for (size_t i = 0; i < n; i++) {
        double best = 1e30;
        for (int k = 0; k < K; k++) {
            qt_vec3d_t v = tangent(c[k], q[i]);
            double vv[3] = {v.x, v.y, v.z}, m = 0;
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) m += vv[a] * A[k][a][b] * vv[b];
            best = fmin(best, m);
        }
        dist[i] = sqrt(best);
    }
    double tau = quantile(dist, n, o->coverage) * o->growth;
    uint8_t *p = out + QT_QVOL_HEADER_LEN;
    memset(out, 0, QT_QVOL_HEADER_LEN + plen);
    (void)ref; /* the field lives on S^3 itself: no reference */
    put_common(p, qt_quatd_identity(), 0, K, 0, 0);
    uint8_t *part = p + QT_QVOL_COMMON_LEN;
    qt_le_put32(part, (uint32_t)q16(tau));
    for (int k = 0; k < K; k++) {
        uint8_t *pr = part + 4 + k * QT_QVOL_IMPLICIT_PRIM_LEN;
        int32_t v[11] = {q30(c[k].w),      q30(c[k].x),      q30(c[k].y),      q30(c[k].z),
                         q19(A[k][0][0]),  q19(A[k][0][1]),  q19(A[k][0][2]),  q19(A[k][1][1]),
                         q19(A[k][1][2]),  q19(A[k][2][2]),  q16(scale[k])};
        for (int e = 0; e < 11; e++) qt_le_put32(pr + 4 * e, (uint32_t)v[e]);
    }
    host_qvol_seal(out, QT_QVOL_IMPLICIT, (uint32_t)plen);
    free(q), free(lab), free(dist);
    snprintf(msg, msglen, "implicit: %d primitives, threshold %.3f", K, tau);
    return (long)(QT_QVOL_HEADER_LEN + plen);
}

long host_learn(const qt_quatd_t *q, size_t n, const host_learn_opts_t *o, uint8_t *out, size_t cap, char *msg,
                size_t msglen)
{
    msg[0] = '\0';
    if (n < 1) {
        snprintf(msg, msglen, "no poses to learn from");
        return QT_EINVAL;
    }
    qt_vec3d_t mean = qt_vec3d_make(1, 0, 0);
    int axis = pick_axis(q, n, o, &mean);
    if ((o->kind == QT_QVOL_CONE || o->kind == QT_QVOL_GRID || o->kind == QT_QVOL_FIELD) && o->axis < 0) {
        /* the axis whose model takes the least rotation space: for a cone as fitted, for a
         * grid at the schedule's middle level (its share is exact, a cone's sampled) */
        host_learn_opts_t t = *o;
        t.max_share = 0, t.dilate_deg = 10, t.pool_deg = 19, t.twist_margin = 2;
        double best = 2;
        for (int a = 0; a < 3; a++) {
            qt_vec3d_t mn;
            t.axis = a;
            (void)pick_axis(q, n, &t, &mn);
            qt_quatd_t r = o->have_ref ? qt_quatd_normalize(o->ref) : qt_quatd_from_two_vectors(axis_vec(a), mn);
            qt_qvol_t m;
            long len = o->kind == QT_QVOL_CONE ? learn_cone(q, n, a, r, &t, out, cap, msg, msglen)
                                               : grid_once(q, n, a, r, &t, out, cap, msg, msglen);
            if (len < 0 || qt_qvol_load(&m, out, (size_t)len) != QT_OK) return QT_EINVAL;
            double sh = o->kind == QT_QVOL_CONE ? host_qvol_accept_fraction(&m, 20000, 7) : host_qvol_grid_share(&m);
            if (sh < best) best = sh, axis = a, mean = mn;
        }
    }
    /* reference: given, or the shortest arc carrying the axis to its mean direction, so
     * that the swing-twist singularity (the axis turned half a turn) lies opposite the data */
    qt_quatd_t ref = o->have_ref ? qt_quatd_normalize(o->ref) : qt_quatd_from_two_vectors(axis_vec(axis), mean);
    switch (o->kind) {
    case QT_QVOL_GRID: return describe(out, learn_grid(q, n, axis, ref, o, out, cap, msg, msglen), cap, o, n, msg, msglen);
    case QT_QVOL_CONE: return describe(out, learn_cone(q, n, axis, ref, o, out, cap, msg, msglen), cap, o, n, msg, msglen);
    case QT_QVOL_IMPLICIT: return describe(out, learn_implicit(q, n, ref, o, out, cap, msg, msglen), cap, o, n, msg, msglen);
    case QT_QVOL_FIELD: return describe(out, learn_field(q, n, axis, ref, o, out, cap, msg, msglen), cap, o, n, msg, msglen);
    }
    snprintf(msg, msglen, "unknown kind");
    return QT_EINVAL;
}

double host_qvol_fixed_agreement(const qt_qvol_t *m, long n, uint64_t seed)
{
    uint64_t rng = seed;
    long same = 0;
    for (long i = 0; i < n; i++) {
        qt_quatd_t q = qt_rng_rotation(&rng);
        same += qt_qvol_check(m, host_pose_f(q), NULL) == qt_qvol_checkx(m, host_pose_q30(q), NULL);
    }
    return (double)same / (double)n;
}

double host_qvol_fixed_agreement_near(const qt_qvol_t *m, long n, double deg, uint64_t seed, long *found)
{
    uint64_t rng = seed;
    long same = 0, k = 0;
    for (long i = 0; i < 200 * n && k < n; i++) {
        qt_quatd_t q = qt_rng_rotation(&rng);
        float mg;
        int a = qt_qvol_check(m, host_pose_f(q), &mg);
        if (!(fabsf(mg) <= deg)) continue;
        k++, same += a == qt_qvol_checkx(m, host_pose_q30(q), NULL);
    }
    *found = k;
    return k ? (double)same / (double)k : 1;
}

double host_qvol_accept_fraction(const qt_qvol_t *m, long n, uint64_t seed)
{
    uint64_t rng = seed;
    long in = 0;
    for (long i = 0; i < n; i++) {
        in += qt_qvol_check(m, host_pose_f(qt_rng_rotation(&rng)), NULL);
    }
    return (double)in / (double)n;
}
