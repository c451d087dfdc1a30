/* qtrack view: a local web page that shows the stream live (docs/view.md). The tool serves the
 * page and three.js (libjs-three) over HTTP and the samples over a WebSocket (libwebsockets);
 * one thread per source (a device or a replayed log) reads, logs and checks, the server thread
 * only formats and sends. Prefix host_view_. */
#ifndef QTRACK_HOST_VIEW_H
#define QTRACK_HOST_VIEW_H

#include <stddef.h>
#include <stdint.h>

#include "qtrack/qvol.h"

#define HOST_VIEW_MAX_SRC 4      /* devices on one page */
#define HOST_VIEW_MSG_MAX 32768  /* bytes a message from the page may have (an upload's base64) */
#define HOST_VIEW_MESH_N 40      /* the boundary's voxels along each axis of the unit ball */

/* What a page may ask (docs/view.md, "Messages"). */
typedef enum {
    HOST_VIEW_TARE = 1, /* {"t":"tare","d":0}: the device's current pose becomes its reference */
    HOST_VIEW_UNTARE,   /* {"t":"untare","d":0} */
    HOST_VIEW_REC,      /* {"t":"rec","on":true}: start/stop the CSV of every source */
    HOST_VIEW_UPLOAD,   /* {"t":"upload","d":0,"model":"BASE64"}: a model file for the view and the device */
    HOST_VIEW_PAUSE,    /* {"t":"pause","on":true}: a replay stops where it is (a live stream never does) */
    HOST_VIEW_SEEK,     /* {"t":"seek","s":12.5}: a replay's position, s from its start */
} host_view_op_t;

typedef struct {
    host_view_op_t op;
    int dev;      /* source index, 0 when the message names none */
    int on;       /* REC, PAUSE */
    double s;     /* SEEK, s (finite, >= 0) */
    size_t len;   /* UPLOAD: bytes decoded into the caller's blob */
} host_view_msg_t;

/* Parses and validates one text message from a page: a JSON object whose "t" names an op, with
 * exactly the fields that op takes, each of its type and range (d < nsrc; a model's base64
 * decoding to at most cap bytes into blob). 0, or QT_EINVAL with err saying what is wrong. */
int host_view_parse(const char *txt, size_t n, int nsrc, host_view_msg_t *m, uint8_t *blob, size_t cap, char *err,
                    size_t errlen);

/* Standard base64 (RFC 4648, padded) into out: the byte count, or -1 on any character outside
 * the alphabet, bad padding or more than cap bytes. */
long host_view_b64dec(const char *s, size_t n, uint8_t *out, size_t cap);

/* The boundary of model m's accepted region in the ball of vector parts (qx, qy, qz) of the
 * hemisphere w >= 0: the faces between an accepted voxel and a refused one (or the ball's
 * outside) on an n x n x n grid over [-1, 1]^3, a voxel judged at its centre. Each face is 4
 * bytes (i, j, k, dir: 0 +x, 1 -x, 2 +y, 3 -y, 4 +z, 5 -z) into faces (cap faces at most).
 * Returns the number of faces (more than cap: the count, only cap written). */
long host_view_mesh(const qt_qvol_t *m, int n, uint8_t *faces, size_t cap);

typedef struct {
    const char *dev[HOST_VIEW_MAX_SRC]; /* device URIs */
    int ndev;
    int relative;        /* two devices: also the second's pose relative to the first's (relative.h) */
    const char *replay;  /* a log (qtrack stream's columns) to play instead of devices */
    const char *model;   /* a model file: drawn, uploaded on request, checked on the host when a device has none */
    const char *listen;  /* address to bind (default 127.0.0.1) */
    int port;            /* default 8700 */
    int open;            /* start a browser when a display is there */
    const char *rec_dir; /* where recordings go (default .) */
    double duration;     /* s of wall time, then end (0: until Ctrl-C) */
    const char *assets;  /* the page's folder (default: beside the tool, else the sources') */
} host_view_opts_t;

/* qtrack view: exit code. */
int host_view_run(const host_view_opts_t *o);

#endif
