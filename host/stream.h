/* Decoding the sample stream on the host: sequence gaps, time unwrapping, the log.
 * Prefix host_. */
#ifndef QTRACK_HOST_STREAM_H
#define QTRACK_HOST_STREAM_H

#include <stdint.h>
#include <stdio.h>

#include "link.h"

typedef struct {
    double t;       /* s, device time unwrapped */
    uint16_t seq;
    double q[4];    /* w, x, y, z */
    int inside, model;
    double margin;  /* deg */
    uint8_t flags;  /* QT_PROTO_F_* */
    uint16_t status; /* the report's QT_PROTO_S_* */
    /* with raw: the reading the device fused (its body frame, calibration not applied) */
    int has_raw;
    double g[3], a[3], m[3]; /* rad/s, m/s^2, uT */
    /* with segments (a two-sensor device): each segment's world orientation, its sensor's flags */
    int has_seg;
    double qr[4], qm[4];     /* reference, moving: w, x, y, z */
    uint8_t fr, fm;          /* QT_PROTO_F_* */
} host_sample_t;

/* raw samples waiting for their orientation (or the other way round), by seq */
#define HOST_JOIN 64
typedef struct {
    int have; /* bit 0 orientation, bit 1 raw, bit 2 segments */
    uint16_t seq;
    host_sample_t s;          /* the orientation half */
    double g[3], a[3], m[3];  /* the raw half */
    double qr[4], qm[4];      /* the segments' half */
    uint8_t fr, fm;
} host_join_t;

typedef struct {
    FILE *log;
    unsigned long n, lost, bad, n_model, n_inside;
    uint16_t last_seq;
    uint32_t last_t_us, t_wraps;
    double t_first; /* s, the first sample's time */
    host_sample_t last;
    /* the status line: when it was last shown (monotonic s), the device time and count then */
    double st_wall, st_t;
    unsigned long st_n;
    int st_tty;  /* its file is a terminal (asked once, at the first call) */
    int st_open; /* a line rewritten in place is on the terminal */
    /* raw, seg (HOST_STREAM_*): each row joins a RAW and a SEGMENTS sample to the orientation
     * of the same seq */
    int raw, seg;
    unsigned long n_seglost;  /* samples flagged QT_PROTO_F_SEGLOST */
    uint16_t lost_bits;       /* QT_PROTO_S_REF_LOST | MOV_LOST as last told (stream_warn) */
    unsigned long unjoined; /* samples that came on one side only (the other report lost) */
    host_join_t join[HOST_JOIN];
} host_stream_t;

/* Monotonic seconds (for the status line, stalls, timing). */
double host_mono_s(void);

typedef void (*host_sample_cb)(void *ctx, const host_sample_t *s);

/* One log row (the columns host_stream_init names), with a last column session when >= 0. */
void host_stream_row(FILE *f, const host_sample_t *hs, long session);
/* A sample from the numbers a report or the device's log carries (Q1.14, 1/64 degree). */
void host_sample_set(host_sample_t *hs, double t, uint16_t seq, const int16_t q[4], int16_t margin, uint8_t flags);
/* Writes the log header: t,seq,qw,qx,qy,qz,inside,margin_deg,flags, with HOST_STREAM_RAW the
 * sensor columns gx..mz after seq, with HOST_STREAM_SEG (a two-sensor device) each segment's
 * world orientation tw,tx,ty,tz (reference) and uw,ux,uy,uz (moving) and their sensors' flags
 * flags_ref,flags_mov at the end. */
#define HOST_STREAM_RAW 1
#define HOST_STREAM_SEG 2
void host_stream_init(host_stream_t *s, FILE *log, int what);
/* Decodes one input report (SAMPLES, RAW or SEGMENTS as asked): every sample to the log and to
 * cb (once all its parts are in). 0 or a QT_PROTO_ERR. */
int host_stream_report(host_stream_t *s, const uint8_t *rep, host_sample_cb cb, void *ctx);
/* The live status line on f: on a terminal rewritten in place at most every 0.25 s, else a
 * line every 10 s (a log stays readable). The rate is samples per second of device time
 * since the last line (0 when none came). Call it as often as convenient. */
void host_stream_status(host_stream_t *s, FILE *f);
void host_stream_status_end(host_stream_t *s, FILE *f); /* ends a line left in place */
/* A two-sensor device's sensor lost or back (the report status's REF_LOST / MOV_LOST): a line
 * on f each time it changes. */
void host_stream_warn(host_stream_t *s, uint16_t status, FILE *f);
/* The device's settings and calibration (GET CONFIG, CALIB; either may be NULL): 0, or
 * QT_EIO after "qtrack CMD: cannot read the device's settings: why" on stderr. */
int host_device_settings(host_link_t *l, const char *cmd, qt_proto_config_t *cf, qt_proto_calib_t *cal);
/* Sets what the device streams (the CONFIG report's stream bits, QT_PROTO_STREAM_*; its
 * settings otherwise as they are), the bits it had in *old (may be NULL): 0, or 1 after
 * "qtrack CMD: why" on stderr. */
int host_stream_bits(host_link_t *l, const char *cmd, uint8_t bits, uint8_t *old);
/* Sets a calibration: 0 taken (and read back equal); QT_EINVAL refused (msg: the device's
 * reason), QT_EIO no answer. */
int host_calib_set(host_link_t *l, const qt_proto_calib_t *c, char *msg, size_t msglen);
/* Uploads a model in chunks and reads its CRC back: 0; QT_EIO when the device does not answer,
 * QT_EINVAL when it refuses (msg names the step and the device's reason). */
int host_upload(host_link_t *l, const uint8_t *blob, uint32_t len, char *msg, size_t msglen);

#endif
