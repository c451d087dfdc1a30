/* qtrack quaternion-volume joint limits: the device-side model and check.
 *
 * A model is one binary blob (docs/model-format.md), the same bytes on host and device:
 *
 *   offset size  field
 *   0      4     magic "QVOL"
 *   4      1     version (QT_QVOL_VERSION)
 *   5      1     kind (qt_qvol_kind_t)
 *   6      2     reserved, 0
 *   8      4     payload length in bytes (u32, little-endian)
 *   12     4     CRC-32 (qt_crc32) of bytes 0..11 followed by the payload
 *   16     ...   payload: common part, then the kind's part
 *
 * Version 2 (written now) ends the payload with a 64-byte description of what the model checks
 * (docs/model-format.md); version 1, without it, still loads.
 *
 * Common part (20 bytes): reference orientation ref (4 x i32, Q1.30, unit), then u8 axis
 * (the twist axis in the body: 0 x, 1 y, 2 z), u8 p1, u8 p2, u8 p3 (kind parameters).
 * Every kind judges r = ref* q (w >= 0), decomposed into swing and twist about the axis:
 * the swing carries the body axis to d = r e_axis, the twist turns about it by tau.
 *
 * Kinds (all little-endian i32/u32 after the common part):
 *   GRID     p1 = N (1..QT_QVOL_GRID_MAX_N), p2 = 32 twist bins. 6 N^2 u32 masks: cube-map
 *            cell of d (face = largest |component| and its sign, N x N cells uniform in
 *            the gnomonic coordinates), bit b set = twist bin b allowed (bin b covers
 *            tau in [-180 + 11.25 b, -180 + 11.25 (b + 1)) degrees).
 *   CONE     swing ellipse semi-axes a1, a2 (Q1.30, sin of half the swing angle, along the
 *            body axes axis+1 and axis+2), half-twist bounds cos/sin lo, cos/sin hi (Q1.30),
 *            semi-axes in degrees (Q16.16) for the margin.
 *   FIELD    p1 = N (1..QT_QVOL_GRID_MAX_N), p2 = p3 = 0. The grid's smooth successor: three
 *            fields sampled at the cube map's cell corners, V = 6 (N + 1)^2 vertices (face f,
 *            row i, column j at index (f (N + 1) + i)(N + 1) + j; a corner on a face's edge is
 *            stored on each face that holds it, with the same values), as three arrays of V
 *            bytes: s (i8, 0.5 deg) the signed angle from d to the swing boundary, positive
 *            inside; c (i8, 1.5 deg) the middle of the allowed twist range; h (u8, 0.75 deg)
 *            its half-width (>= 180 deg: any twist). Between corners each field is bilinear in
 *            the gnomonic (u, v) of its face; inside when s >= 0 and tau lies within c +- h.
 *   IMPLICIT p1 = K primitives (1..QT_QVOL_IMPLICIT_MAX_K), i32 tau (Q16.16), then per
 *            primitive: centre c (4 x Q1.30), A (6 x Q12.19: a00 a01 a02 a11 a12 a22), scale
 *            (Q16.16 degrees per unit). Field m_k = v' A_k v, v = vec(c_k* q) (sign of
 *            c_k* q made w >= 0); inside when min_k sqrt(m_k) <= tau.
 *
 * The check returns inside (1) or outside (0) and a signed margin, approximate degrees to
 * the boundary (positive inside). Float (qt_qvol_check) and Q1.30 (qt_qvol_checkx) run the
 * same integer logic after locating the sample; bounded time, no allocation, no libm on
 * the fixed path. Prefix qt_qvol_.
 */
#ifndef QTRACK_QVOL_H
#define QTRACK_QVOL_H

#include <stddef.h>
#include <stdint.h>

#include "qtrack/err.h"
#include "qtrack/qfix.h"
#include "qtrack/quat.h"

#define QT_QVOL_VERSION 2      /* written: the model and its description */
#define QT_QVOL_VERSION_BARE 1 /* also read: no description */
#define QT_QVOL_META_LEN 64
#define QT_QVOL_HEADER_LEN 16
#define QT_QVOL_COMMON_LEN 20
#define QT_QVOL_MAX_LEN 16384
#define QT_QVOL_GRID_MAX_N 16
#define QT_QVOL_GRID_BINS 32
#define QT_QVOL_IMPLICIT_MAX_K 64
#define QT_QVOL_CONE_LEN 32
#define QT_QVOL_CONE_K 24 /* vertices of the cone's swing boundary kept for its margin */
#define QT_QVOL_IMPLICIT_PRIM_LEN 44

typedef enum { QT_QVOL_GRID = 1, QT_QVOL_CONE = 2, QT_QVOL_IMPLICIT = 3, QT_QVOL_FIELD = 4 } qt_qvol_kind_t;
#define QT_QVOL_KIND_MAX QT_QVOL_FIELD

/* Why a blob was refused: QT_E_MODEL_* (err.h). */

/* What a model checks (the description of version 2). */
enum {
    QT_QVOL_POSE_SENSOR = 0,   /* one sensor's orientation in the world (as the device tares it) */
    QT_QVOL_POSE_RELATIVE = 1, /* a segment relative to another (the arm to the thorax, a stick to its base) */
};
enum { QT_QVOL_SEG_UNSPECIFIED = 0, QT_QVOL_SEG_UPPER_ARM = 1, QT_QVOL_SEG_STICK = 2 };
enum { QT_QVOL_REL_WORLD = 0, QT_QVOL_REL_THORAX = 1, QT_QVOL_REL_BASE = 2 };
typedef struct {
    uint8_t pose;        /* QT_QVOL_POSE_* */
    uint8_t segment;     /* QT_QVOL_SEG_*: the moving segment */
    uint8_t relative_to; /* QT_QVOL_REL_*: what its pose is relative to */
    uint16_t share_1e4;  /* share of rotation space the model accepts, 1e-4 (0..10000) */
    uint32_t training;   /* poses it was learned from */
    char columns[17];    /* the CSV columns it was learned from, e.g. "rw,rx,ry,rz" */
    char name[33];       /* printable, may be empty */
} qt_qvol_meta_t;

/* A validated view of a blob; the blob must outlive it. */
/* What the cone's check keeps from its part (firmware/core/qvol.c, made at load): Q15 copies for
 * 32-bit products, and its swing boundary as a polygon for the margin */
typedef struct {
    int16_t v[QT_QVOL_CONE_K][8]; /* at 15 deg steps of the ellipse's parametric angle: the twist
                                     axis's image d_b (3), the swing's cos(swing / 2), p1, p2
                                     (Q14); of the polygon's side to the next, 1 / sin (Q8) and
                                     the sag, how far inside the curve it cuts (1/64 deg) */
    int32_t a[2];                 /* the ellipse's semi-axes, sin of the half-angles, Q15 */
    int32_t ia[2];                /* 1 / a, Q(15 - sh) */
    int32_t c[2], s[2];           /* cos, sin of half the twist bounds (lo, hi), Q15 */
    uint8_t sh[2];
} qt_qvol_cone_t;

typedef struct {
    qt_qvol_kind_t kind;
    uint8_t axis, p1, p2, p3;
    qt_qfix_t ref;            /* Q1.30 */
    qt_qfix_t ref_conj;       /* ref*, Q1.30: each fixed-point check starts with ref* q */
    const uint8_t *part;      /* the kind's part of the payload */
    uint32_t part_len;
    uint32_t len;             /* whole blob, bytes */
    uint32_t crc;             /* the header's CRC field (header and payload); the number tools
                                 show is the whole file's CRC-32 (qt_crc32 of the blob) */
    const uint8_t *meta;      /* the description (QT_QVOL_META_LEN bytes), NULL in version 1 */
    qt_qvol_cone_t cone;      /* a cone's constants for its check, made at load */
} qt_qvol_t;

/* Validates blob[0..len) completely (header, sizes, CRC, parameters) before filling m;
 * on error m is untouched. Never reads outside blob[0..len). */
qt_err_t qt_qvol_load(qt_qvol_t *m, const uint8_t *blob, size_t len);

/* The description of a loaded model: 0, or QT_ENOENT for a version-1 model (none). */
int qt_qvol_meta(const qt_qvol_t *m, qt_qvol_meta_t *out);
/* Writes a description into out[QT_QVOL_META_LEN] (strings cut to their fields). */
void qt_qvol_meta_put(const qt_qvol_meta_t *d, uint8_t out[QT_QVOL_META_LEN]);

/* 1 inside, 0 outside; margin in degrees (float) or 1/64 degree (fixed), may be NULL. */
int qt_qvol_check(const qt_qvol_t *m, qt_quat_t q, float *margin_deg);
int qt_qvol_checkx(const qt_qvol_t *m, qt_qfix_t q, int32_t *margin_64ths);

/* The grid cell (face 0..5, row i, column j) and twist bin (0..31) of q under model m's
 * reference and axis (m->p1 = N); the learner uses it so that learning and checking
 * locate a pose identically. */
void qt_qvol_grid_locate(const qt_qvol_t *m, qt_quat_t q, int *face, int *i, int *j, int *bin);

/* A field model's fields at (u, v) (Q14, [-1, 1]) on face f: what the check interpolates,
 * exported so that the learner measures the model the device runs. Values in 1/64 degree,
 * slopes in 1/64 degree per unit of u or v. */
typedef struct {
    int32_t s, c, h;
    int32_t su, sv, cu, cv, hu, hv;
} qt_qvol_field_t;
void qt_qvol_field_at(const qt_qvol_t *m, int face, int32_t u, int32_t v, qt_qvol_field_t *out);

#endif
