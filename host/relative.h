/* Two single-sensor devices as one joint: the moving segment's pose relative to the reference
 * segment's, q_rel = q_ref* q_mov (the upper arm to the thorax, a stick to its base), from two
 * streams with their own clocks. Each device's clock is mapped onto the host's by a running
 * minimum of (host receive time - device time), which follows a clock drift of up to 100 ppm;
 * each moving sample is paired with the reference orientation interpolated (slerp) at the same
 * host-mapped instant. docs/host.md ("Two devices, one joint"). Prefix host_rel_. */
#ifndef QTRACK_HOST_RELATIVE_H
#define QTRACK_HOST_RELATIVE_H

#include <stddef.h>
#include <stdint.h>

#include "qtrack/quat.h"

#define HOST_REL_REF 512     /* reference samples kept for pairing (5 s at 100 Hz, 0.5 s at 1 kHz) */
#define HOST_REL_PEND 1200   /* moving samples waiting for their reference (HOST_REL_WAIT at 4 kHz) */
#define HOST_REL_WAIT 0.25   /* s a moving sample waits for the reference to pass its instant */
#define HOST_REL_GAP 0.1     /* s: a reference sample farther than this from the instant is none */
#define HOST_REL_CREEP 1e-4  /* s per s the offsets may grow (a clock 100 ppm slower than the host's) */

typedef struct {
    double t;      /* s, device time */
    double h;      /* s, host-mapped time */
    qt_quatd_t q;
    uint16_t seq;
    uint8_t flags;
} host_rel_sample_t;

typedef struct {
    double t;             /* s, the moving device's time (the reference's when mov_ok is 0) */
    uint16_t seq;         /* the moving sample's (the reference's when mov_ok is 0) */
    int ref_ok, mov_ok;   /* which segments this row has */
    qt_quatd_t ref, mov;  /* world orientations: the reference interpolated at the instant, the moving one */
    qt_quatd_t rel;       /* ref* mov, each row in the hemisphere of the one before (when both are there) */
    double t_ref;         /* s, the reference device's time at the instant */
    uint8_t flags_ref, flags_mov;
} host_rel_out_t;

typedef struct {
    double off[2], off_h[2]; /* per segment (0 reference, 1 moving): host - device offset, and when it was updated */
    int have_off[2];
    double last_h[2];        /* host time of the newest sample from each */
    host_rel_sample_t ref[HOST_REL_REF];
    size_t nref, ref0;       /* ring: count and oldest index */
    host_rel_sample_t pend[HOST_REL_PEND];
    size_t npend, pend0;
    double last_T;           /* host instant of the last moving row given */
    qt_quatd_t prev;         /* the last relative pose given */
    int have_prev;
    int ref_gone, mov_gone;  /* the segment's device ended: rows go on without it */
    unsigned long paired, unpaired, ref_only, overflow;
} host_rel_t;

void host_rel_init(host_rel_t *r);
/* A sample of segment seg (0 reference, 1 moving): device time t (s), received at host time
 * h (s, monotonic). */
void host_rel_push(host_rel_t *r, int seg, double t, double h, qt_quatd_t q, uint16_t seq, uint8_t flags);
/* Marks a segment's device gone: its rows stop waiting for it. */
void host_rel_gone(host_rel_t *r, int seg);
/* The next row that is ready at host time now: 1 (out filled) or 0. Rows come in the moving
 * samples' order; a moving sample without a reference within HOST_REL_GAP of its instant after
 * HOST_REL_WAIT is given alone (ref_ok 0); with the moving device gone, each reference sample
 * is given alone (mov_ok 0). */
int host_rel_next(host_rel_t *r, double now, host_rel_out_t *out);

#endif
