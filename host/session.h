/* The guided range-of-motion session: qtrack learn -d DEVICE --session shoulder. It streams
 * the device's orientation, finds the thorax's frame from a still neutral pose and the first
 * flexion (a joystick's base: the stick at rest and its first tilt), measures the clinical angles of every movement as the person makes them, prompts
 * for the next one when the current stops growing, then learns a personal model from the
 * session's poses, shows its ranges beside published normal ones, and uploads it.
 * Prefix host_session_. */
#ifndef QTRACK_HOST_SESSION_H
#define QTRACK_HOST_SESSION_H

#include <stddef.h>
#include <stdint.h>

#include "learn.h"
#include "qtrack/quat.h"

/* The movements, in the order the session asks for them. */
enum {
    HOST_SESSION_FLEX, /* flexion: forward and up in the sagittal plane */
    HOST_SESSION_EXT,  /* extension: backward */
    HOST_SESSION_ABD,  /* abduction: out to the side and up in the frontal plane */
    HOST_SESSION_ADD,  /* adduction: across the front of the body */
    HOST_SESSION_HADD, /* horizontal adduction: from the side forward and across, arm level */
    HOST_SESSION_HABD, /* horizontal abduction: from the side backward, arm level */
    HOST_SESSION_ER,   /* external rotation about the arm's axis (at the side or at 90 abduction) */
    HOST_SESSION_IR,   /* internal rotation */
    HOST_SESSION_CIRC1, /* circumduction one way: circles the arm's direction drew around its */
    HOST_SESSION_CIRC2, /* running centre, and the other way (circles, not degrees) */
    HOST_SESSION_N
};
/* A joystick's: the tilt toward each direction of its base (forward: the first tilt's), the
 * twist about the stick either way. */
enum { HOST_JOY_FWD, HOST_JOY_BACK, HOST_JOY_LEFT, HOST_JOY_RIGHT, HOST_JOY_TWL, HOST_JOY_TWR, HOST_JOY_N };

/* The session's measure of a stream of world orientations (what the device sends): the
 * thorax's frame, the arm's axis in the sensor, and each movement's range. */
typedef struct {
    int joystick;                       /* a stick on its base, else a shoulder */
    int have_neutral, have_frame, side; /* side: +1 the lateral side is the thorax's +x (left arm), -1 */
    qt_quatd_t neutral;                 /* the sensor's world orientation, arm hanging still */
    double arm[3];                      /* the arm's long axis (distal), or the stick's (up), sensor frame */
    double lat[3], up[3], fwd[3];       /* the thorax's axes in the world: x left, y up, z forward */
    double range[HOST_SESSION_N];       /* deg, the largest reached (NAN: not yet) */
    double grown_t[HOST_SESSION_N];     /* device time (s) the range last grew by 2 deg ... */
    double grown_v[HOST_SESSION_N];     /* ... and what it was then */
    int side_votes;
    /* the movement under way: the arm's directions between 25 and 150 deg of elevation, for
     * the plane they sweep (a flexion's normal: the thorax's lateral axis; an abduction's:
     * its forward one) */
    double fs[3], fss[3][3];
    size_t fn;
    int flex_up;  /* the arm has passed 60 deg in this movement */
    /* circumduction: the arm's direction (thorax frame) about its running centre c (3 s
     * average): the winding W (rad) of a bout, its lowest and highest, the last angle */
    double c[3], t_last, psi, wind, wmin, wmax;
    int have_c, have_psi;
    double heading0; /* rad, the forward axis's heading in the world when the frame was first set */
} host_session_meas_t;

void host_session_meas_init(host_session_meas_t *s, int joystick);
/* Takes the newest of the samples so far (device times t[0..n), the sensor's world
 * orientations q, cal: the device knew its gyro's bias), looking for the still neutral pose, then the first flexion's plane.
 * Returns 1 when it set the neutral pose or the frame (the caller then measures what it kept
 * again, through host_session_angles), else 0. */
int host_session_feed(host_session_meas_t *s, const double *t, const qt_quatd_t *q, const uint8_t *cal, size_t n);
/* The clinical angles of one orientation (deg, NAN where the pose does not measure them),
 * once the frame is known; updates the ranges when upd. */
void host_session_angles(host_session_meas_t *s, double t, qt_quatd_t q, int upd, double out[HOST_SESSION_N]);

int host_session_moves(const host_session_meas_t *s); /* how many movements */

typedef struct {
    const char *dev, *out, *poses; /* model, and the session's poses (t,qw,qx,qy,qz) */
    double duration;               /* s of device time at most (0: until done or Ctrl-C) */
    double settle;                 /* s without growth that ends a movement (default 8) */
    int upload;                    /* upload the model when learned */
    int joystick;                  /* --session joystick */
    host_learn_opts_t learn;
} host_session_opts_t;

/* qtrack learn -d DEVICE --session shoulder|joystick: exit code. */
int host_session_run(const host_session_opts_t *o);

#endif
