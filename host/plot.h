/* qtrack plot's drawing, callable without a command line (qtrack demo draws its log).
 * Prefix host_plot_. */
#ifndef QTRACK_HOST_PLOT_H
#define QTRACK_HOST_PLOT_H

typedef struct {
    const char *in;       /* LOG.csv: t and a quaternion per row */
    const char *out;      /* FILE.png, .svg or .pdf */
    const char *model;    /* MODEL.qvol or NULL */
    const char *cols[4];  /* quaternion columns; cols[0] NULL: qw,qx,qy,qz */
    char colbuf[4][32];
    int raw;                /* draw the samples as given (no hemisphere chaining) */
    const char *euler;      /* the angle panel's sequence, NULL: ZYX */
    const char *primitives; /* where to list what was drawn, or NULL */
    double view[2];         /* the ball's azimuth, elevation, deg (with view_set) */
    int view_set;
    int comps[3], comps_set; /* the second view: across, tick, up (0 w .. 3 z) */
    int panel;              /* 0 all, 1 ball, 2 view, 3 components, 4 euler */
    double width, height;   /* output size (0: the layout's) */
    double font_scale;      /* 0: 1 */
    double gimbal;          /* deg: draw the gimbal surfaces with this sweep (0: none) */
    const char *tube;       /* CURVE.csv of the frames in `in`: the framed ribbon (NULL: none) */
} host_plot_opts_t;

/* Draws the pictures; the process exit code (0, 1 I/O, 2 bad input), messages on stderr. */
int host_plot_run(const host_plot_opts_t *o);

#endif
