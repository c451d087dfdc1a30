/* Quaternion-volume joint limits: model loader and the float / fixed-point checks. */
#include "qtrack/qvol.h"

#include <math.h>

#include "qtrack/crc.h"
#include "qtrack/le.h"
#include "qtrack/err.h"

static int32_t get_i32(const uint8_t *p) { return (int32_t)qt_le_get32(p); }
static int meta_check(const uint8_t *d);

qt_err_t qt_qvol_load(qt_qvol_t *m, const uint8_t *b, size_t len)
{
    if (!b || len < QT_QVOL_HEADER_LEN) return QT_E_MODEL_SHORT;
    if (b[0] != 'Q' || b[1] != 'V' || b[2] != 'O' || b[3] != 'L') return QT_E_MODEL_MAGIC;
    if (b[4] != QT_QVOL_VERSION && b[4] != QT_QVOL_VERSION_BARE) return QT_E_MODEL_VERSION;
    uint32_t meta_len = b[4] == QT_QVOL_VERSION ? QT_QVOL_META_LEN : 0;
    uint8_t kind = b[5];
    if (kind < QT_QVOL_GRID || kind > QT_QVOL_IMPLICIT) return QT_E_MODEL_KIND;
    if (b[6] || b[7]) return QT_E_MODEL_PARAM;
    uint32_t plen = qt_le_get32(b + 8);
    if (plen > QT_QVOL_MAX_LEN || plen > len - QT_QVOL_HEADER_LEN) return QT_E_MODEL_SHORT;
    if (plen != len - QT_QVOL_HEADER_LEN) return QT_E_MODEL_SIZE;
    const uint8_t *pl = b + QT_QVOL_HEADER_LEN;
    uint32_t crc = qt_crc32(qt_crc32(0, b, 12), pl, plen);
    if (crc != qt_le_get32(b + 12)) return QT_E_MODEL_CRC;
    if (plen < QT_QVOL_COMMON_LEN + meta_len) return QT_E_MODEL_SIZE;
    qt_qfix_t ref = {get_i32(pl), get_i32(pl + 4), get_i32(pl + 8), get_i32(pl + 12)};
    uint8_t axis = pl[16], p1 = pl[17], p2 = pl[18], p3 = pl[19];
    int64_t n2 = ((int64_t)ref.w * ref.w >> 2) + ((int64_t)ref.x * ref.x >> 2) + ((int64_t)ref.y * ref.y >> 2) +
                 ((int64_t)ref.z * ref.z >> 2); /* Q58 */
    int64_t one = (int64_t)1 << 58, tol = (int64_t)1 << 48;
    if (axis > 2 || n2 < one - tol || n2 > one + tol) return QT_E_MODEL_PARAM;
    const uint8_t *part = pl + QT_QVOL_COMMON_LEN;
    uint32_t part_len = plen - QT_QVOL_COMMON_LEN - meta_len;
    const uint8_t *meta = meta_len ? part + part_len : NULL;
    if (meta && meta_check(meta)) return QT_E_MODEL_PARAM;
    switch (kind) {
    case QT_QVOL_GRID:
        if (p1 < 1 || p1 > QT_QVOL_GRID_MAX_N || p2 != QT_QVOL_GRID_BINS) return QT_E_MODEL_PARAM;
        if (part_len != 6u * p1 * p1 * 4u) return QT_E_MODEL_SIZE;
        break;
    case QT_QVOL_CONE: {
        if (part_len != QT_QVOL_CONE_LEN) return QT_E_MODEL_SIZE;
        int32_t a1 = get_i32(part), a2 = get_i32(part + 4), clo = get_i32(part + 8), chi = get_i32(part + 16);
        if (a1 <= 0 || a2 <= 0 || a1 > QT_Q30_ONE || a2 > QT_Q30_ONE || clo < 0 || chi < 0) return QT_E_MODEL_PARAM;
        break;
    }
    case QT_QVOL_IMPLICIT:
        if (p1 < 1 || p1 > QT_QVOL_IMPLICIT_MAX_K) return QT_E_MODEL_PARAM;
        if (part_len != 4u + (uint32_t)p1 * QT_QVOL_IMPLICIT_PRIM_LEN) return QT_E_MODEL_SIZE;
        for (int k = 0; k < p1; k++) {
            const uint8_t *pr = part + 4 + k * QT_QVOL_IMPLICIT_PRIM_LEN;
            if (get_i32(pr + 16) <= 0 || get_i32(pr + 28) <= 0 || get_i32(pr + 36) <= 0) return QT_E_MODEL_PARAM;
        }
        if (get_i32(part) <= 0) return QT_E_MODEL_PARAM;
        break;
    }
    m->kind = (qt_qvol_kind_t)kind;
    m->axis = axis, m->p1 = p1, m->p2 = p2, m->p3 = p3;
    m->ref = ref;
    m->ref_conj = qt_qfix_conj(ref);
    m->part = part;
    m->part_len = part_len;
    m->len = (uint32_t)len;
    m->crc = crc;
    m->meta = meta;
    return QT_OK;
}

/* printable ASCII, then NUL to the end of the field */
static int text_ok(const uint8_t *p, int n)
{
    int i = 0;
    for (; i < n && p[i]; i++)
        if (p[i] < 0x20 || p[i] > 0x7E) return 0;
    for (; i < n; i++)
        if (p[i]) return 0;
    return 1;
}

/* the description: 0 meta version 1, 1 pose, 2 u16 share (1e-4), 4 u32 training poses,
 * 8 columns[16], 24 name[32], 56 segment, 57 relative to, 58..63 zero */
static int meta_check(const uint8_t *d)
{
    if (d[0] != 1 || d[1] > QT_QVOL_POSE_RELATIVE || qt_le_get16(d + 2) > 10000 || !text_ok(d + 8, 16) ||
        !text_ok(d + 24, 32) || d[56] > QT_QVOL_SEG_STICK || d[57] > QT_QVOL_REL_BASE)
        return 1;
    for (int i = 58; i < QT_QVOL_META_LEN; i++)
        if (d[i]) return 1;
    return 0;
}

int qt_qvol_meta(const qt_qvol_t *m, qt_qvol_meta_t *o)
{
    if (!m->meta) return QT_ENOENT;
    const uint8_t *d = m->meta;
    o->pose = d[1], o->share_1e4 = qt_le_get16(d + 2), o->training = qt_le_get32(d + 4);
    o->segment = d[56], o->relative_to = d[57];
    for (int i = 0; i < 16; i++) o->columns[i] = (char)d[8 + i];
    for (int i = 0; i < 32; i++) o->name[i] = (char)d[24 + i];
    o->columns[16] = o->name[32] = '\0';
    return 0;
}

void qt_qvol_meta_put(const qt_qvol_meta_t *s, uint8_t d[QT_QVOL_META_LEN])
{
    for (int i = 0; i < QT_QVOL_META_LEN; i++) d[i] = 0;
    d[0] = 1, d[1] = s->pose;
    qt_le_put16(d + 2, s->share_1e4 > 10000 ? 10000 : s->share_1e4);
    qt_le_put32(d + 4, s->training);
    for (int i = 0; i < 16 && s->columns[i]; i++) d[8 + i] = (uint8_t)s->columns[i];
    for (int i = 0; i < 32 && s->name[i]; i++) d[24 + i] = (uint8_t)s->name[i];
    d[56] = s->segment, d[57] = s->relative_to;
}

/* ---- shared integer logic ---- */

/* Half-twist bin boundaries phi_k = -pi/2 + k pi/32, k = 1..31, as cos/sin in Q1.30. */
static const int32_t tw_cos[31] = {105245103,  209476638,  311690799,  410903207,  506158392,  596538995,  681174602,
                                   759250125,  830013654,  892783698,  946955747,  992008094,  1027506862, 1053110176,
                                   1068571464, 1073741824, 1068571464, 1053110176, 1027506862, 992008094,  946955747,
                                   892783698,  830013654,  759250125,  681174602,  596538995,  506158392,  410903207,
                                   311690799,  209476638,  105245103};
static const int32_t tw_sin[31] = {-1068571464, -1053110176, -1027506862, -992008094, -946955747, -892783698,
                                   -830013654,  -759250125,  -681174602,  -596538995, -506158392, -410903207,
                                   -311690799,  -209476638,  -105245103,  0,          105245103,  209476638,
                                   311690799,   410903207,   506158392,   596538995,  681174602,  759250125,
                                   830013654,   892783698,   946955747,   992008094,  1027506862, 1053110176,
                                   1068571464};

static int bit(uint32_t mask, int b) { return (int)((mask >> (b & 31)) & 1u); }

/* mask rotated right by b (0..31): bit b of mask becomes bit 0 */
static uint32_t rotr(uint32_t mask, int b) { return b ? mask >> b | mask << (32 - b) : mask; }

/* Steps from bin b (bit 0 of rot) up and down until a bit differs from bit 0, each capped
 * at lim (<= 31): the first s = 1.. with bit (b +- s) != bit b, lim if none. Counted with
 * ctz/clz (RBIT and CLZ on the M4, short library routines on the M0) instead of stepping
 * through up to 2 x 16 bits. */
static int twist_steps(uint32_t rot, int lim)
{
    uint32_t same = rot & 1u ? rot : ~rot; /* ones where the bin equals bin b */
    uint32_t up = ~(same >> 1), down = ~same | 1u; /* first one: the nearest differing bin */
    int ku = 1 + __builtin_ctz(up | 0x80000000u), kd = 1 + __builtin_clz(down);
    int k = ku < kd ? ku : kd;
    return k < lim ? k : lim;
}

/* Cells (1..3) from the mask at p, stepping by stride bytes, to the first whose bit b
 * differs from want; room cells are left before the face's edge. None within 3: 4. The
 * edge itself counts as a differing cell for an inside sample (the margin stays on the
 * safe side) and as nothing for an outside one (no inside cell seen). Only the byte that
 * holds bit b is read (little-endian masks: bit b is bit b % 8 of byte b / 8). */
static int cell_steps(const uint8_t *p, int stride, int room, int b, int want)
{
    const uint8_t *pb = p + (b >> 3);
    int sh = b & 7, lim = room < 3 ? room : 3;
    for (int s = 1; s <= lim; s++)
        if (((pb[s * stride] >> sh) & 1) != want) return s;
    return want && room < 3 ? room + 1 : 4;
}

/* Margin of a grid sample in 1/64 degree: cell (f, i, j), twist bin b. The margin counts
 * whole bins and cells: the nearest differing twist bin (11.25 deg each) and the nearest
 * differing cell along the face's rows and columns (90/N deg each), 2k - 1 half-widths. */
static int grid_judge(const qt_qvol_t *m, int f, int i, int j, int b, int32_t *margin)
{
    static const int16_t half_cell64[QT_QVOL_GRID_MAX_N] = {2880, 1440, 960, 720, 576, 480, 411, 360,
                                                            320,  288,  261, 240, 221, 205, 192, 180};
    int n = m->p1;
    const uint8_t *p = m->part + 4u * (uint32_t)((f * n + i) * n + j);
    uint32_t mask = qt_le_get32(p);
    int inside = bit(mask, b);
    int32_t cell64 = half_cell64[n - 1]; /* half a cell, 90/N deg, in 1/64 deg */
    int kd = cell_steps(p, 4 * n, n - 1 - i, b, inside), k;
    if ((k = cell_steps(p, -4 * n, i, b, inside)) < kd) kd = k;
    if ((k = cell_steps(p, 4, n - 1 - j, b, inside)) < kd) kd = k;
    if ((k = cell_steps(p, -4, j, b, inside)) < kd) kd = k;
    if (inside) {
        int kt = twist_steps(rotr(mask, b), 16);
        int32_t mt = (2 * kt - 1) * 360, md = (2 * kd - 1) * cell64;
        if (margin) *margin = mt < md ? mt : md;
        return 1;
    }
    int32_t best = (2 * kd - 1) * cell64; /* kd = 4: nothing near, beyond 3.5 cells */
    if (kd == 4) best = 4 * 2 * cell64;
    if (mask) {
        int32_t mt = (2 * twist_steps(rotr(mask, b), 17) - 1) * 360;
        if (mt < best) best = mt;
    }
    if (margin) *margin = -best;
    return 0;
}

/* ---- fixed point ---- */


static int32_t comp(qt_qfix_t q, int a) { return a == 0 ? q.x : a == 1 ? q.y : q.z; }

/* r = ref* q with w >= 0, components in [-(2^31 - 1), 2^31 - 1]: then a sum of two squares
 * or products stays below 2^63 even for a far-from-unit input that saturated */
static qt_qfix_t rel_fix(const qt_qvol_t *m, qt_qfix_t q)
{
    qt_qfix_t r = qt_qfix_mul(m->ref_conj, q);
    if (r.w < 0) r = qt_qfix_neg(r);
    if (r.x == INT32_MIN) r.x++;
    if (r.y == INT32_MIN) r.y++;
    if (r.z == INT32_MIN) r.z++;
    return r;
}

/* sign of ra cos_k - w sin_k (k = 0..30): first from the top 16 bits of each factor in 32-bit
 * products, whose error is below 2^49 of the Q60 value, i.e. below 2^17 in the Q28 sum
 * (w, ra < 2 in Q1.30 and |cos, sin| <= 1: 2^47 + 2^46 + 2^32 per product); only when the
 * rough value is within that of zero (within 2^-11 of a bin edge), the exact 64-bit products,
 * which on the M0 cost about 40 instructions each. */
static int twist_above_fix(int32_t w, int32_t ra, int k)
{
    int32_t rough = (ra >> 16) * (tw_cos[k] >> 16) - (w >> 16) * (tw_sin[k] >> 16); /* Q28, |.| < 2^30 */
    if (rough >= (1 << 17)) return 1;
    if (rough <= -(1 << 17)) return 0;
    return qt_fix_mul64(ra, tw_cos[k]) - qt_fix_mul64(w, tw_sin[k]) > 0;
}

static int twist_bin_fix(int32_t w, int32_t ra)
{
    int lo = 0, hi = 31; /* largest k with phi > phi_k, 0 if none */
    while (lo < hi) {
        int k = (lo + hi + 1) / 2;
        if (twist_above_fix(w, ra, k - 1)) lo = k;
        else hi = k - 1;
    }
    return lo;
}

/* floor((o / mx + 1) n / 2) clamped to [0, n-1]: the largest k with (o + mx) n >= 2 k mx,
 * by bisection (no division). o, mx in Q1.25 (|o| <= mx < 2^26), so that with n <= 16 every
 * product fits 32 bits (a 32x32->32 MULS on the M0). */
static int cell_coord_fix(int32_t o, int32_t mx, int n)
{
    uint32_t u = (uint32_t)(o + mx) * (uint32_t)n, m2 = 2u * (uint32_t)mx;
    int lo = 0, hi = n - 1;
    while (lo < hi) {
        int k = (lo + hi + 1) / 2;
        if (u >= (uint32_t)k * m2) lo = k;
        else hi = k - 1;
    }
    return lo;
}

static const uint8_t next3[3] = {1, 2, 0};

/* Column a of R(r), d = r e_a r*, Q1.30, rounded as qt_qfix_to_mat rounds it: six products
 * instead of the whole matrix's nine. */
static void axis_dir_fix(qt_qfix_t r, int a, int32_t d[3])
{
    int b = next3[a], c = next3[b];
    int32_t u[3] = {r.x, r.y, r.z};
    d[a] = qt_fix_sat32(((int64_t)1 << 30) - qt_fix_rshr(qt_fix_mul64(u[b], u[b]) + qt_fix_mul64(u[c], u[c]), 29));
    d[b] = qt_fix_sat32(qt_fix_rshr(qt_fix_mul64(u[a], u[b]) + qt_fix_mul64(r.w, u[c]), 29));
    d[c] = qt_fix_sat32(qt_fix_rshr(qt_fix_mul64(u[a], u[c]) - qt_fix_mul64(r.w, u[b]), 29));
}

static int grid_checkx(const qt_qvol_t *m, qt_qfix_t q, int32_t *margin)
{
    qt_qfix_t r = rel_fix(m, q);
    int a = m->axis;
    int32_t d[3];
    axis_dir_fix(r, a, d);
    for (int k = 0; k < 3; k++) d[k] >>= 5; /* Q1.25: negation and sums stay in range */
    int fa = 0;
    for (int k = 1; k < 3; k++)
        if ((d[k] < 0 ? -d[k] : d[k]) > (d[fa] < 0 ? -d[fa] : d[fa])) fa = k;
    int32_t mx = d[fa] < 0 ? -d[fa] : d[fa];
    int f = 2 * fa + (d[fa] > 0);
    int n = m->p1, fb = next3[fa];
    int i = cell_coord_fix(d[fb], mx, n), j = cell_coord_fix(d[next3[fb]], mx, n);
    return grid_judge(m, f, i, j, twist_bin_fix(r.w, comp(r, a)), margin);
}

static int32_t isqrt_q30(int64_t v) { return v <= 0 ? 0 : (int32_t)qt_fix_isqrt64((uint64_t)v << 30); }

static int cone_checkx(const qt_qvol_t *m, qt_qfix_t q, int32_t *margin)
{
    const uint8_t *p = m->part;
    int64_t a1 = get_i32(p), a2 = get_i32(p + 4);
    int64_t clo = get_i32(p + 8), slo = get_i32(p + 12), chi = get_i32(p + 16), shi = get_i32(p + 20);
    int64_t ang1 = get_i32(p + 24), ang2 = get_i32(p + 28); /* Q16.16 deg */
    qt_qfix_t r = rel_fix(m, q);
    int a = m->axis, b1 = (a + 1) % 3, b2 = (a + 2) % 3;
    int64_t w = r.w, ra = comp(r, a), r1 = comp(r, b1), r2 = comp(r, b2);
    int64_t n2 = qt_fix_rshr(w * w + ra * ra, 30);                 /* |twist part|^2, Q30 */
    int64_t s1 = qt_fix_rshr(w * r1 - ra * r2, 30), s2 = qt_fix_rshr(w * r2 + ra * r1, 30); /* swing * n, Q30 */
    int64_t x = qt_fix_rshr(s1 * a2, 30), y = qt_fix_rshr(s2 * a1, 30), pa = qt_fix_rshr(a1 * a2, 30);
    int64_t lhs = x * x + y * y, rhs = n2 * qt_fix_rshr(pa * pa, 30); /* Q60 */
    int inside_s = n2 > 0 && lhs <= rhs; /* n2 = 0: a 180-degree swing, outside every cone */
    /* rho = sqrt(lhs / rhs) in Q16 (capped at 256: far outside) */
    int64_t den = rhs >> 16, ratio16 = den > 0 ? lhs / den : ((int64_t)1 << 32);
    if (ratio16 > ((int64_t)1 << 32)) ratio16 = (int64_t)1 << 32;
    int64_t rho16 = (int64_t)qt_fix_isqrt64((uint64_t)ratio16 << 16);
    int64_t angmin = ang1 < ang2 ? ang1 : ang2;
    int64_t ms = ((65536 - rho16) * angmin) >> 16;          /* Q16.16 deg */
    int64_t elo = qt_fix_rshr(ra * clo - w * slo, 30), ehi = qt_fix_rshr(w * shi - ra * chi, 30); /* n sin(.), Q30 */
    int inside_t = elo >= 0 && ehi >= 0;
    int64_t n = isqrt_q30(n2), e = elo < ehi ? elo : ehi;
    /* twist margin ~ 2 e / n rad = 114.59 e / n deg */
    int64_t mt = n > 0 ? (e * 7509842) / n : 0;            /* 114.59 deg in Q16.16 = 7509842 */
    int64_t mg = ms < mt ? ms : mt;
    if (margin) *margin = (int32_t)(mg >> 10);               /* Q16.16 -> 1/64 deg */
    return inside_s && inside_t;
}

static int implicit_checkx(const qt_qvol_t *m, qt_qfix_t q, int32_t *margin)
{
    const uint8_t *p = m->part;
    int64_t tau = get_i32(p); /* Q16.16 */
    int64_t best = INT64_MAX, best_scale = 0;
    for (int k = 0; k < m->p1; k++) {
        const uint8_t *pr = p + 4 + k * QT_QVOL_IMPLICIT_PRIM_LEN;
        qt_qfix_t c = {get_i32(pr), get_i32(pr + 4), get_i32(pr + 8), get_i32(pr + 12)};
        qt_qfix_t v = qt_qfix_mul(qt_qfix_conj(c), q);
        if (v.w < 0) v = qt_qfix_neg(v);
        int64_t vx = v.x, vy = v.y, vz = v.z;
        /* products in Q20 so that six of them times A (< 2^31, Q12.19) fit int64 */
        int64_t xx = qt_fix_rshr(vx * vx, 40), xy = qt_fix_rshr(vx * vy, 40), xz = qt_fix_rshr(vx * vz, 40);
        int64_t yy = qt_fix_rshr(vy * vy, 40), yz = qt_fix_rshr(vy * vz, 40), zz = qt_fix_rshr(vz * vz, 40);
        int64_t mk = xx * get_i32(pr + 16) + 2 * xy * get_i32(pr + 20) + 2 * xz * get_i32(pr + 24) +
                     yy * get_i32(pr + 28) + 2 * yz * get_i32(pr + 32) + zz * get_i32(pr + 36); /* Q39 */
        if (mk < best) best = mk, best_scale = get_i32(pr + 40);
    }
    /* sqrt(m) in Q16.16 is the integer root of m in Q32: exact, and no cap is needed (the
     * old Q30 root of a capped m wrapped to a negative int32 beyond m = 4, so every pose far
     * outside read as inside) */
    int64_t m32 = qt_fix_rshr(best, 7); /* Q32, < 2^50 */
    int64_t root16 = (int64_t)qt_fix_isqrt64((uint64_t)m32); /* sqrt(m), Q16.16 */
    int64_t mg = ((tau - root16) * best_scale) >> 16;
    if (margin) *margin = (int32_t)(mg >> 10);
    return root16 <= tau;
}

int qt_qvol_checkx(const qt_qvol_t *m, qt_qfix_t q, int32_t *margin)
{
    switch (m->kind) {
    case QT_QVOL_GRID: return grid_checkx(m, q, margin);
    case QT_QVOL_CONE: return cone_checkx(m, q, margin);
    case QT_QVOL_IMPLICIT: return implicit_checkx(m, q, margin);
    }
    if (margin) *margin = 0;
    return 0;
}

/* ---- float ---- */

#define Q30F(v) ((float)(v) * (1.0f / 1073741824.0f))

static float compf(qt_quat_t q, int a) { return a == 0 ? q.x : a == 1 ? q.y : q.z; }

static qt_quat_t rel_float(const qt_qvol_t *m, qt_quat_t q)
{
    /* from the Q1.30 reference each time: the loader stays free of floating point, so that a
     * fixed-point-only image (tests/cross/fixonly) links no soft-float */
    qt_quat_t ref = qt_quat_make(Q30F(m->ref.w), Q30F(m->ref.x), Q30F(m->ref.y), Q30F(m->ref.z));
    qt_quat_t r = qt_quat_mul(qt_quat_conj(ref), q);
    return r.w < 0 ? qt_quat_neg(r) : r;
}

static int twist_bin_float(float w, float ra)
{
    int lo = 0, hi = 31;
    while (lo < hi) {
        int k = (lo + hi + 1) / 2;
        if (ra * Q30F(tw_cos[k - 1]) - w * Q30F(tw_sin[k - 1]) > 0) lo = k;
        else hi = k - 1;
    }
    return lo;
}

static int cell_coord_float(float o, float mx, int n)
{
    int i = (int)((o / mx + 1.0f) * 0.5f * (float)n);
    return i < 0 ? 0 : i > n - 1 ? n - 1 : i;
}

void qt_qvol_grid_locate(const qt_qvol_t *m, qt_quat_t q, int *face, int *ci, int *cj, int *bin)
{
    qt_quat_t r = rel_float(m, q);
    qt_mat3_t R = qt_quat_to_mat(r);
    int a = m->axis;
    float d[3] = {R.m[0][a], R.m[1][a], R.m[2][a]};
    int fa = 0;
    for (int k = 1; k < 3; k++)
        if ((d[k] < 0 ? -d[k] : d[k]) > (d[fa] < 0 ? -d[fa] : d[fa])) fa = k;
    float mx = d[fa] < 0 ? -d[fa] : d[fa];
    int n = m->p1;
    if (!(mx > 0)) { /* NaN input: a fixed cell */
        *face = *ci = *cj = *bin = 0;
        return;
    }
    *face = 2 * fa + (d[fa] > 0);
    *ci = cell_coord_float(d[(fa + 1) % 3], mx, n);
    *cj = cell_coord_float(d[(fa + 2) % 3], mx, n);
    *bin = twist_bin_float(r.w, compf(r, a));
}

static int grid_check(const qt_qvol_t *m, qt_quat_t q, int32_t *margin)
{
    int f, i, j, b;
    qt_qvol_grid_locate(m, q, &f, &i, &j, &b);
    return grid_judge(m, f, i, j, b, margin);
}

static int cone_check(const qt_qvol_t *m, qt_quat_t q, float *margin)
{
    const uint8_t *p = m->part;
    float a1 = Q30F(get_i32(p)), a2 = Q30F(get_i32(p + 4));
    float clo = Q30F(get_i32(p + 8)), slo = Q30F(get_i32(p + 12)), chi = Q30F(get_i32(p + 16)),
          shi = Q30F(get_i32(p + 20));
    float ang1 = (float)get_i32(p + 24) / 65536.0f, ang2 = (float)get_i32(p + 28) / 65536.0f;
    qt_quat_t r = rel_float(m, q);
    int a = m->axis;
    float w = r.w, ra = compf(r, a), r1 = compf(r, (a + 1) % 3), r2 = compf(r, (a + 2) % 3);
    float n2 = w * w + ra * ra, n = sqrtf(n2);
    float s1 = w * r1 - ra * r2, s2 = w * r2 + ra * r1;
    float x = s1 * a2, y = s2 * a1, pa = a1 * a2;
    float lhs = x * x + y * y, rhs = n2 * pa * pa;
    int inside_s = n2 > 0 && lhs <= rhs; /* n2 = 0: a 180-degree swing, outside every cone */
    float rho = rhs > 0 ? sqrtf(lhs / rhs) : 16.0f;
    float ms = (1.0f - rho) * (ang1 < ang2 ? ang1 : ang2);
    float elo = ra * clo - w * slo, ehi = w * shi - ra * chi;
    int inside_t = elo >= 0 && ehi >= 0;
    float e = elo < ehi ? elo : ehi;
    float mt = n > 0 ? e / n * 114.591559f : 0;
    if (margin) *margin = ms < mt ? ms : mt;
    return inside_s && inside_t;
}

static int implicit_check(const qt_qvol_t *m, qt_quat_t q, float *margin)
{
    const uint8_t *p = m->part;
    float tau = (float)get_i32(p) / 65536.0f, best = 3.4e38f, scale = 0;
    const float qa = 1.0f / 524288.0f; /* Q12.19 */
    for (int k = 0; k < m->p1; k++) {
        const uint8_t *pr = p + 4 + k * QT_QVOL_IMPLICIT_PRIM_LEN;
        qt_quat_t c = qt_quat_make(Q30F(get_i32(pr)), Q30F(get_i32(pr + 4)), Q30F(get_i32(pr + 8)), Q30F(get_i32(pr + 12)));
        qt_quat_t v = qt_quat_mul(qt_quat_conj(c), q);
        if (v.w < 0) v = qt_quat_neg(v);
        float mk = qa * (v.x * v.x * (float)get_i32(pr + 16) + 2 * v.x * v.y * (float)get_i32(pr + 20) +
                         2 * v.x * v.z * (float)get_i32(pr + 24) + v.y * v.y * (float)get_i32(pr + 28) +
                         2 * v.y * v.z * (float)get_i32(pr + 32) + v.z * v.z * (float)get_i32(pr + 36));
        if (mk < best) best = mk, scale = (float)get_i32(pr + 40) / 65536.0f;
    }
    float root = sqrtf(best > 0 ? best : 0);
    if (margin) *margin = (tau - root) * scale;
    return root <= tau;
}

int qt_qvol_check(const qt_qvol_t *m, qt_quat_t q, float *margin)
{
    int32_t m64 = 0;
    int in = 0;
    switch (m->kind) {
    case QT_QVOL_GRID:
        in = grid_check(m, q, &m64);
        if (margin) *margin = (float)m64 / 64.0f;
        return in;
    case QT_QVOL_CONE: return cone_check(m, q, margin);
    case QT_QVOL_IMPLICIT: return implicit_check(m, q, margin);
    }
    if (margin) *margin = 0;
    return 0;
}
