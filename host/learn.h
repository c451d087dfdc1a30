/* Learning joint-limit models (quaternion volumes) from pose samples, and writing the
 * blob the device loads (include/qtrack/qvol.h, docs/model-format.md). Prefix host_. */
#ifndef QTRACK_HOST_LEARN_H
#define QTRACK_HOST_LEARN_H

#include <stddef.h>
#include <stdint.h>

#include "qtrack/qvol.h"
#include "qtrack/quat.h"

typedef struct {
    qt_qvol_kind_t kind;  /* default QT_QVOL_FIELD */
    int axis;             /* twist axis 0..2, or -1: the body axis whose direction varies least */
    int have_ref;
    qt_quatd_t ref;       /* reference; default: the shortest arc from the axis to its mean direction */
    /* grid */
    double max_share;     /* grow the dilation through a schedule up to this share of
                             rotation space (default 0.29); 0: use the three values below */
    double fill_share;    /* then fill the grid's notches up to this share (default 0.2975; 0 none) */
    int grid_n;           /* cells per cube-face edge (default 10) */
    double dilate_deg;    /* directions within this of a sample's cell are kept (default 10) */
    double pool_deg;      /* twist ranges are pooled from cells within this (default 19) */
    int twist_margin;     /* twist bins added on each side (default 2) */
    /* field */
    double twist_slope;   /* the twist bounds change by at most this many degrees of twist a degree
                             of the arm's direction (e.g. 1; default 0: as the cells give them) */
    /* cone */
    double coverage;      /* fraction of training samples the cone holds (default 0.999) */
    /* implicit */
    int k;                /* primitives (default 32) */
    double growth;        /* threshold factor beyond the training coverage (default 1.0) */
    double min_sigma_deg; /* smallest primitive spread (default 3) */
    /* the description written with the model (qvol.h qt_qvol_meta_t) */
    const char *columns;  /* the CSV columns the poses came from (default "qw,qx,qy,qz") */
    const char *name;     /* default "" */
    int pose;             /* host_pose_kind_t, or -1: from the columns (r..: the arm to the thorax) */
} host_learn_opts_t;

/* What a model's poses are, as learn's --pose names them. */
typedef enum { HOST_POSE_SENSOR = 0, HOST_POSE_ARM_THORAX = 1, HOST_POSE_STICK_BASE = 2 } host_pose_kind_t;
int host_pose_kind_parse(const char *s);            /* -1 unknown */
void host_pose_kind_meta(int kind, qt_qvol_meta_t *d); /* pose, segment, relative_to */
/* "the sensor's orientation in the world", "the upper arm relative to the thorax", ... */
const char *host_qvol_pose_text(const qt_qvol_meta_t *d);

void host_learn_defaults(host_learn_opts_t *o);

/* Makes samples hemisphere-consistent in place: each into the hemisphere of its
 * predecessor, the first into that of ref when given. Returns the number flipped. */
size_t host_hemi_chain(qt_quatd_t *q, size_t n, const qt_quatd_t *ref);

/* Fits a model of o->kind to q[0..n) and writes its blob into out (cap bytes).
 * Returns the blob length, or QT_EINVAL with msg. */
long host_learn(const qt_quatd_t *q, size_t n, const host_learn_opts_t *o, uint8_t *out, size_t cap, char *msg,
                size_t msglen);

/* Finalizes a blob without a description (version 1): header (magic, version, kind, payload
 * length) and CRC; host_learn then adds the description (version 2). */
void host_qvol_seal(uint8_t *blob, qt_qvol_kind_t kind, uint32_t payload_len);

const char *host_qvol_kind_name(qt_qvol_kind_t k);
/* Reads a model file into buf (cap bytes: a file larger than any model is refused) and loads
 * it into m; with unchecked, a file that does not load is kept (its bytes in buf, *len set) for
 * a device to judge. 0; QT_EIO when it cannot be opened or read; QT_EINVAL when it is no model
 * -- after a message "who: path: why", for a bad model naming the field and the values. */
int host_qvol_read(const char *path, uint8_t *buf, size_t cap, size_t *len, qt_qvol_t *m, int unchecked,
                   const char *who);
/* Why a blob does not load (qt_qvol_load's code e), naming the field and the values seen:
 * "kind 9 (1 grid, 2 cone, 3 implicit)", "16 bytes after the header, the header says 2420". */
void host_qvol_explain(const uint8_t *b, size_t len, int e, char *out, size_t n);
int host_qvol_kind_parse(const char *s, qt_qvol_kind_t *k);

/* Exact share of rotation space a grid model accepts: sum over cells of the cell's solid
 * angle times its allowed twist fraction, over 4 pi (the swing direction and the twist
 * of a uniformly random rotation are uniform and independent). */
double host_qvol_grid_share(const qt_qvol_t *m);
/* The same for a field model, by the device's own interpolation over a fine subdivision. */
double host_qvol_field_share(const qt_qvol_t *m);

/* Fraction of n uniformly random rotations (seeded) the model accepts. */
double host_qvol_accept_fraction(const qt_qvol_t *m, long n, uint64_t seed);
/* Fraction of n uniformly random rotations (seeded) on which the fixed-point check
 * (qt_qvol_checkx) says what the float one says: the whole space, not only the poses a
 * model was learned for. */
double host_qvol_fixed_agreement(const qt_qvol_t *m, long n, uint64_t seed);
/* The same on n random rotations whose float margin reads within deg of the boundary (where
 * the two checks' located poses, a few bits apart, can fall on either side): drawn until n are
 * found or 200 n drawn; *found gets how many were. */
double host_qvol_fixed_agreement_near(const qt_qvol_t *m, long n, double deg, uint64_t seed, long *found);

#endif
