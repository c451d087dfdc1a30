/* qtrack learn -d DEVICE --session shoulder: the guided range-of-motion session (session.h). */
#define _POSIX_C_SOURCE 200809L
#include "session.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "link.h"
#include "magcal.h"
#include "out.h"
#include "qtrack/crc.h"
#include "qtrack/err.h"
#include "qtrack/qvol.h"
#include "stream.h"

#define DEG (180.0 / QT_PI)
#define STILL_S 1.5      /* the neutral pose: held this long ... */
#define STILL_DEG 2.0    /* ... within this of the newest sample */
#define PLANE_DEG 20.0   /* a pose measures a plane's movement within this of the plane */
#define LEVEL_DEG 10.0   /* horizontal ab/adduction: the arm within this of shoulder height */
#define NEAR_DEG 30.0    /* rotation: the arm within this of hanging or of 90 deg abduction */
#define GIVE_UP_S 60.0   /* s of device time a movement is asked for without growing, then passed */
#define AXIS_DEG 40.0    /* flexion / abduction: the turn's axis within this of the movement's */

typedef struct {
    const char *name, *abbr, *how;
    double normal; /* deg: normal values as goniometry tables give them after the AAOS (flexion and
                      abduction 180, extension 60, ER 90, IR 70; horizontal 135 / 45; adduction 50:
                      the tables vary, 30-50); a joystick's: 0, none */
    double least;  /* deg (circles) reached before a movement counts as made */
    double growth; /* deg (circles): what counts as the range growing */
} move_t;

static const move_t shoulder_moves[HOST_SESSION_N] = {
    {"flexion", "flex", "raise the arm straight forward and up as high as it goes, then lower it", 180, 45, 2},
    {"extension", "ext", "swing the straight arm backward as far as it goes", 60, 15, 2},
    {"abduction", "abd", "raise the arm out to the side and up as high as it goes, palm forward", 180, 45, 2},
    {"adduction", "add", "bring the straight arm across the front of the body", 50, 12.5, 2},
    {"horizontal adduction", "hadd", "arm out to the side at shoulder height, sweep it forward and across the chest", 135, 34, 2},
    {"horizontal abduction", "habd", "arm out to the side at shoulder height, sweep it backward", 45, 11, 2},
    {"external rotation", "er", "elbow bent 90 deg, upper arm still: turn the forearm outward (at the side, then with the arm out to the side)", 90, 22.5, 2},
    {"internal rotation", "ir", "the same, turning the forearm inward", 70, 17.5, 2},
    {"circumduction, one way", "circ", "draw big circles with the straight arm, one way", 0, 1, 0.1},
    {"circumduction, the other way", "circ2", "and the other way", 0, 1, 0.1},
};
static const move_t joystick_moves[HOST_JOY_N] = {
    {"forward", "fwd", "push the stick forward as far as it goes (this sets what forward is)", 0, 5, 2},
    {"back", "back", "pull it back as far as it goes", 0, 5, 2},
    {"left", "left", "push it to the left as far as it goes", 0, 5, 2},
    {"right", "right", "push it to the right as far as it goes", 0, 5, 2},
    {"twist left", "twl", "twist it anticlockwise (seen from above) as far as it goes", 0, 2, 2},
    {"twist right", "twr", "twist it clockwise as far as it goes", 0, 2, 2},
};

static const move_t *tab(const host_session_meas_t *s) { return s->joystick ? joystick_moves : shoulder_moves; }
int host_session_moves(const host_session_meas_t *s) { return s->joystick ? HOST_JOY_N : HOST_SESSION_N; }

void host_session_meas_init(host_session_meas_t *s, int joystick)
{
    memset(s, 0, sizeof *s);
    s->side = 1, s->joystick = joystick;
    for (int k = 0; k < HOST_SESSION_N; k++) s->range[k] = s->grown_v[k] = NAN, s->grown_t[k] = 0;
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void normalize3(double v[3])
{
    double n = sqrt(dot3(v, v));
    if (n > 0) v[0] /= n, v[1] /= n, v[2] /= n;
}

/* R(q) v */
static void rotate(qt_quatd_t q, const double v[3], double out[3])
{
    qt_vec3d_t r = qt_quatd_rotate(q, qt_vec3d_make(v[0], v[1], v[2]));
    out[0] = r.x, out[1] = r.y, out[2] = r.z;
}

static double qangle_deg(qt_quatd_t a, qt_quatd_t b)
{
    double d = fabs(a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z);
    return 2 * acos(d > 1 ? 1 : d) * DEG;
}

/* The plane an elevation movement swept (the arm's directions between 25 and 150 deg from
 * hanging): its normal, horizontal, when the directions lie on a vertical plane (a flexion's
 * or an abduction's, also with a scaption offset: an arc about one axis lies on a plane, not
 * always through the centre); 0 for a cone (circumduction), a still arm or mixed movements. */
static int plane_normal(const host_session_meas_t *s, double nrm[3], double mean[3])
{
    double c[3][3], e[3], v[3][3];
    for (int i = 0; i < 3; i++) mean[i] = s->fs[i] / (double)s->fn;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) c[i][j] = s->fss[i][j] / (double)s->fn - mean[i] * mean[j];
    host_eig3(c, e, v);
    int lo = 0, hi = 0;
    for (int i = 1; i < 3; i++) {
        if (e[i] < e[lo]) lo = i;
        if (e[i] > e[hi]) hi = i;
    }
    int mid = 3 - lo - hi;
    for (int i = 0; i < 3; i++) nrm[i] = v[i][lo];
    /* an arc of 60 deg and more, flat to 1% of its spread, on a vertical plane */
    if (e[hi] < 0.05 || e[lo] > 0.01 * e[mid] || fabs(nrm[2]) > sin(15 / DEG)) return 0;
    nrm[2] = 0;
    normalize3(nrm);
    return 1;
}

/* lat x up = fwd, up x fwd = lat (x left, y up, z forward: z = x cross y) */
static void cross_up(const double a[3], int a_is_lat, double out[3])
{
    if (a_is_lat) out[0] = a[1], out[1] = -a[0]; /* (ax, ay, 0) x (0, 0, 1) */
    else out[0] = -a[1], out[1] = a[0];          /* (0, 0, 1) x (ax, ay, 0) */
    out[2] = 0;
}

/* A movement up past 60 deg and back: the first sets the thorax's frame (a flexion, its
 * plane's normal the lateral axis, forward where the arm went); each later one in a vertical
 * plane sets the heading again (a flexion's normal is the lateral axis, an abduction's the
 * forward one: whichever the current frame is nearer), so that a 6D filter's heading drift
 * does not turn the planes over the session. Returns 1 when the frame was first set. */
static int movement_done(host_session_meas_t *s)
{
    double n[3], m[3];
    if (!plane_normal(s, n, m)) return 0;
    if (!s->have_frame) {
        memcpy(s->lat, n, sizeof n);
        cross_up(s->lat, 1, s->fwd);
        if (s->fwd[0] * m[0] + s->fwd[1] * m[1] < 0)
            for (int i = 0; i < 3; i++) s->fwd[i] = -s->fwd[i], s->lat[i] = -s->lat[i];
        s->up[0] = s->up[1] = 0, s->up[2] = 1;
        s->heading0 = atan2(s->fwd[1], s->fwd[0]);
        s->have_frame = 1;
        return 1;
    }
    double cl = dot3(n, s->lat), cf = dot3(n, s->fwd);
    if (fabs(cl) >= fabs(cf)) { /* a sagittal movement */
        if (fabs(cl) < cos(20 / DEG)) return 0;  /* more than 20 deg off: not trusted */
        for (int i = 0; i < 3; i++) s->lat[i] = cl < 0 ? -n[i] : n[i];
        cross_up(s->lat, 1, s->fwd);
    } else {
        if (fabs(cf) < cos(20 / DEG)) return 0;
        for (int i = 0; i < 3; i++) s->fwd[i] = cf < 0 ? -n[i] : n[i];
        cross_up(s->fwd, 0, s->lat);
    }
    return 0;
}

int host_session_feed(host_session_meas_t *s, const double *t, const qt_quatd_t *q, const uint8_t *cal, size_t n)
{
    if (!n) return 0;
    size_t last = n - 1;
    if (!s->have_neutral) {
        /* held still: every sample of the last STILL_S within STILL_DEG of the newest, with the
         * gyro's bias known (before that the filter is still settling and its pose moves) */
        size_t k = last;
        while (k > 0 && cal[k - 1] && t[last] - t[k - 1] <= STILL_S + 0.2 && qangle_deg(q[k - 1], q[last]) <= STILL_DEG)
            k--;
        if (!cal[last]) return 0;
        if (t[last] - t[k] < STILL_S) return 0;
        s->neutral = q[last], s->have_neutral = 1;
        /* the arm hangs: its long axis (distal) is the world's down, seen from the sensor; a
         * stick at rest stands up */
        double axis[3] = {0, 0, s->joystick ? 1 : -1};
        rotate(qt_quatd_conj(q[last]), axis, s->arm);
        return 1;
    }
    if (s->joystick) { /* forward: where the first tilt past 15 deg went */
        if (s->have_frame) return 0;
        double d[3];
        rotate(q[last], s->arm, d);
        if (acos(fmax(-1, fmin(1, d[2]))) * DEG < 15) return 0;
        s->fwd[0] = d[0], s->fwd[1] = d[1], s->fwd[2] = 0;
        normalize3(s->fwd);
        cross_up(s->fwd, 0, s->lat);
        s->up[0] = s->up[1] = 0, s->up[2] = 1;
        s->heading0 = atan2(s->fwd[1], s->fwd[0]);
        s->have_frame = 1;
        return 1;
    }
    double d[3];
    rotate(q[last], s->arm, d);
    double elev = acos(fmax(-1, fmin(1, -d[2]))) * DEG; /* from hanging */
    if (elev >= 25 && elev <= 150) {
        for (int i = 0; i < 3; i++) {
            s->fs[i] += d[i];
            for (int j = 0; j < 3; j++) s->fss[i][j] += d[i] * d[j];
        }
        s->fn++;
    }
    if (elev > 60) s->flex_up = 1;
    if (elev < 15) {
        int first = s->flex_up && s->fn >= 10 && movement_done(s);
        s->fn = 0, s->flex_up = 0;
        memset(s->fs, 0, sizeof s->fs), memset(s->fss, 0, sizeof s->fss);
        return first;
    }
    return 0;
}

static void grow(host_session_meas_t *s, int k, double v, double t)
{
    if (isnan(v)) return;
    if (isnan(s->range[k]) || v > s->range[k]) {
        /* grown: the movement's growth past the range when it last grew (small steps add up) */
        if (isnan(s->range[k]) || v >= s->grown_v[k] + tab(s)[k].growth) s->grown_t[k] = t, s->grown_v[k] = v;
        s->range[k] = v;
    }
}

/* Circumduction: the angle of the arm's direction about its running centre (the average of
 * the last CIRC_TAU s), counted while the arm is at least CIRC_RHO from the centre and
 * CIRC_ELEV up from hanging; the winding's largest rise and fall within one such bout are the
 * circles drawn each way (a movement to and fro winds back and counts for little). */
#define CIRC_TAU 2.0
#define CIRC_RHO 10.0
#define CIRC_ELEV 20.0
static void circles(host_session_meas_t *s, double t, double dx, double dy, double dz, double elev)
{
    double d[3] = {dx, dy, dz};
    if (!s->have_c) {
        memcpy(s->c, d, sizeof d), s->have_c = 1, s->t_last = t;
        return;
    }
    double al = fmin(1, fmax(0, (t - s->t_last) / CIRC_TAU));
    s->t_last = t;
    for (int i = 0; i < 3; i++) s->c[i] += al * (d[i] - s->c[i]);
    normalize3(s->c);
    double rho = acos(fmax(-1, fmin(1, dot3(d, s->c)))) * DEG;
    /* about c: e1 the thorax's up across c, e2 = c x e1 */
    double e1[3] = {-s->c[1] * s->c[0], 1 - s->c[1] * s->c[1], -s->c[1] * s->c[2]};
    double n1 = sqrt(dot3(e1, e1));
    if (rho < CIRC_RHO || elev < CIRC_ELEV || n1 < 0.2) {
        s->have_psi = 0; /* the bout ends */
        return;
    }
    for (int i = 0; i < 3; i++) e1[i] /= n1;
    double e2[3] = {s->c[1] * e1[2] - s->c[2] * e1[1], s->c[2] * e1[0] - s->c[0] * e1[2], s->c[0] * e1[1] - s->c[1] * e1[0]};
    double psi = atan2(dot3(d, e2), dot3(d, e1));
    if (!s->have_psi) s->wind = s->wmin = s->wmax = 0, s->have_psi = 1;
    else {
        s->wind += remainder(psi - s->psi, 2 * QT_PI);
        if (s->wind < s->wmin) s->wmin = s->wind;
        if (s->wind > s->wmax) s->wmax = s->wind;
    }
    s->psi = psi;
}

void host_session_angles(host_session_meas_t *s, double t, qt_quatd_t q, int upd, double a[HOST_SESSION_N])
{
    for (int k = 0; k < HOST_SESSION_N; k++) a[k] = NAN;
    if (!s->have_frame) return;
    double d[3];
    rotate(q, s->arm, d);
    if (s->joystick) {
        /* the tilt from upright toward its azimuth (0 forward, 90 left), within 30 deg of each
         * direction; the twist about the stick's axis from the rest pose (left positive) */
        double tilt = acos(fmax(-1, fmin(1, d[2]))) * DEG, az = atan2(dot3(d, s->lat), dot3(d, s->fwd)) * DEG;
        static const double dir[4] = {0, 180, 90, -90};
        for (int k = 0; k < 4; k++) {
            double off = fabs(remainder(az - dir[k], 360));
            if (off <= 30 || tilt < 2) a[k] = tilt;
        }
        qt_quatd_t r = qt_quatd_mul(qt_quatd_conj(s->neutral), q);
        if (r.w < 0) r = qt_quatd_neg(r);
        double tw = 2 * atan2(r.x * s->arm[0] + r.y * s->arm[1] + r.z * s->arm[2], r.w) * DEG;
        if (tilt <= 45) a[HOST_JOY_TWL] = tw, a[HOST_JOY_TWR] = -tw;
        if (upd)
            for (int k = 0; k < HOST_JOY_N; k++) grow(s, k, a[k], t);
        return;
    }
    double dx = s->side * dot3(d, s->lat), dy = dot3(d, s->up), dz = dot3(d, s->fwd);
    double pl = sin(PLANE_DEG / DEG), elev = acos(fmax(-1, fmin(1, -dy))) * DEG;
    if (upd && fabs(dz) <= pl && elev >= 70) {
        /* the side: where the arm goes high in the frontal plane is lateral */
        s->side_votes += s->side * dx > 0 ? 1 : -1;
        s->side = s->side_votes >= 0 ? 1 : -1;
        dx = s->side * dot3(d, s->lat);
    }
    /* flexion and abduction by the turn from the neutral pose: about the lateral axis, or about
     * the forward one (within AXIS_DEG). The arm's direction alone cannot tell them apart near
     * the vertical, where a full flexion and a full abduction point the same way and differ by
     * a turn about the arm (Codman's paradox). */
    qt_quatd_t dw = qt_quatd_mul(q, qt_quatd_conj(s->neutral)); /* world frame */
    double ax[3] = {dw.x, dw.y, dw.z}, an = sqrt(dot3(ax, ax)), ca = cos(AXIS_DEG / DEG);
    int small = 2 * atan2(an, fabs(dw.w)) * DEG < 10;
    if (an > 0) ax[0] /= an, ax[1] /= an, ax[2] /= an;
    if ((small || fabs(dot3(ax, s->lat)) >= ca) && fabs(dx) <= pl) { /* sagittal */
        double f = atan2(dz, -dy) * DEG;
        a[HOST_SESSION_FLEX] = f, a[HOST_SESSION_EXT] = -f;
    }
    if ((small || fabs(dot3(ax, s->fwd)) >= ca) && fabs(dz) <= pl) /* frontal */
        a[HOST_SESSION_ABD] = atan2(dx, -dy) * DEG;
    /* adduction: across the midline, the arm well below the shoulder (and in front of the
     * body, as it must be to pass the trunk): the angle from the sagittal plane */
    if (dx < 0 && elev < 60) a[HOST_SESSION_ADD] = asin(fmin(1, -dx)) * DEG;
    if (fabs(dy) <= sin(LEVEL_DEG / DEG)) { /* horizontal, from the arm out to the side */
        double h = atan2(dz, dx) * DEG;
        a[HOST_SESSION_HADD] = h, a[HOST_SESSION_HABD] = -h;
    }
    int at_side = elev <= NEAR_DEG, at_90 = acos(fmax(-1, fmin(1, dx))) * DEG <= NEAR_DEG;
    if (at_side || at_90) {
        /* the turn about the arm's axis from the reference pose: the neutral one at the side;
         * at 90 deg abduction the neutral one abducted (turned 90 deg about the forward axis),
         * so that a horizontal swing there is no turn. The twist of ref* q about the arm's axis
         * in the sensor frame (q = swing twist); external positive (for the left arm the turn
         * is negative about the distal axis, mirrored for the right) */
        /* the neutral pose as the frame's heading now sees it: a 6D filter's heading drifts,
         * and the movements that set the frame again measured how far (session.h, heading0) */
        double dh = atan2(s->fwd[1], s->fwd[0]) - s->heading0;
        qt_quatd_t ref = qt_quatd_mul(qt_quatd_from_axis_angle(qt_vec3d_make(0, 0, 1), dh), s->neutral);
        if (at_90)
            ref = qt_quatd_mul(qt_quatd_from_axis_angle(qt_vec3d_make(s->fwd[0], s->fwd[1], s->fwd[2]), s->side * QT_PI / 2),
                               ref);
        qt_quatd_t r = qt_quatd_mul(qt_quatd_conj(ref), q);
        if (r.w < 0) r = qt_quatd_neg(r);
        double tw = 2 * atan2(r.x * s->arm[0] + r.y * s->arm[1] + r.z * s->arm[2], r.w) * DEG;
        a[HOST_SESSION_ER] = -s->side * tw, a[HOST_SESSION_IR] = s->side * tw;
    }
    if (upd) {
        circles(s, t, dx, dy, dz, elev);
        a[HOST_SESSION_CIRC1] = s->wind - s->wmin > 0 ? (s->wind - s->wmin) / (2 * QT_PI) : 0;
        a[HOST_SESSION_CIRC2] = s->wmax - s->wind > 0 ? (s->wmax - s->wind) / (2 * QT_PI) : 0;
        for (int k = 0; k < HOST_SESSION_N; k++) grow(s, k, a[k], t);
    }
}

/* ---- the session ---- */

static volatile sig_atomic_t stop_flag;
static void on_sigint(int sg) { (void)sg, stop_flag = 1; }

typedef struct {
    double *t;
    qt_quatd_t *q;
    uint8_t *cal; /* the device knew its gyro's bias (QT_PROTO_S_GYRO_CAL) */
    size_t n, cap;
    int oom;
} samples_t;

static void keep(void *ctx, const host_sample_t *p)
{
    samples_t *a = ctx;
    if (p->flags & QT_PROTO_F_BADIN) return; /* a held estimate is not a pose */
    if (a->n == a->cap) {
        size_t nc = a->cap ? 2 * a->cap : 4096;
        double *t = realloc(a->t, nc * sizeof *t);
        if (t) a->t = t;
        qt_quatd_t *q = t ? realloc(a->q, nc * sizeof *q) : NULL;
        if (q) a->q = q;
        uint8_t *c = q ? realloc(a->cal, nc) : NULL;
        if (!c) {
            a->oom = 1;
            return;
        }
        a->cal = c, a->cap = nc;
    }
    a->t[a->n] = p->t, a->q[a->n] = qt_quatd_make(p->q[0], p->q[1], p->q[2], p->q[3]);
    a->cal[a->n] = (p->status & QT_PROTO_S_GYRO_CAL) != 0;
    a->n++;
}

/* every kept sample since the neutral pose, through the measure again (the frame or the
 * side changed) */
static void replay(host_session_meas_t *s, const samples_t *a, size_t from)
{
    double ang[HOST_SESSION_N];
    for (int k = 0; k < HOST_SESSION_N; k++) s->range[k] = s->grown_v[k] = NAN, s->grown_t[k] = 0;
    s->have_c = s->have_psi = 0;
    for (size_t i = from; i < a->n; i++) host_session_angles(s, a->t[i], a->q[i], 1, ang);
}

/* the movement to ask for: the first not yet done (reached its least, a quarter of its normal
 * range, and not grown for settle s); host_session_moves(s): all done. One that has not grown
 * for GIVE_UP_S since it was first asked for is passed over (the person cannot make it; its
 * range stays as it is, or "-"). */
static int next_move(const host_session_meas_t *s, double now, double settle, const double *asked)
{
    int n = host_session_moves(s);
    for (int k = 0; k < n; k++) {
        int reached = !isnan(s->range[k]) && s->range[k] >= tab(s)[k].least;
        int stuck = asked[k] >= 0 && now - asked[k] >= GIVE_UP_S && (isnan(s->range[k]) || now - s->grown_t[k] >= GIVE_UP_S);
        if (!stuck && (!reached || now - s->grown_t[k] < settle)) return k;
    }
    return n;
}

static void bar(FILE *f, double v, double normal)
{
    int n = isnan(v) || v <= 0 ? 0 : (int)lround(fmin(1, v / normal) * 10);
    fputc('[', f);
    for (int i = 0; i < 10; i++) fputc(i < n ? '#' : '.', f);
    fputc(']', f);
}

int host_session_run(const host_session_opts_t *o)
{
    const char *cmd = "learn --session";
    signal(SIGINT, on_sigint), signal(SIGTERM, on_sigint), signal(SIGHUP, on_sigint);
    int orc;
    host_link_t *l = host_link_open_for("learn", o->dev, &orc);
    if (!l) return orc;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_info_t in;
    if (host_link_get(l, QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &in)) {
        fprintf(stderr, "qtrack %s: %s does not answer (%s): is it a qtrack device?\n", cmd,
                o->dev ? o->dev : "the USB device", host_link_error(l));
        host_link_close(l);
        return 1;
    }
    /* the orientation stream, set even when it is: the SET also starts a board that waits for
     * its first tool (sim-device --start-paused) */
    qt_proto_config_t cf;
    if (host_device_settings(l, cmd, &cf, NULL)) {
        host_link_close(l);
        return 1;
    }
    cf.stream = QT_PROTO_STREAM_ORIENT;
    qt_proto_enc_config(&cf, rep);
    if (host_link_set(l, rep)) {
        fprintf(stderr, "qtrack %s: the device refused its settings: %s\n", cmd, host_link_error(l));
        host_link_close(l);
        return 1;
    }
    int tty = isatty(fileno(stderr));
    int joy = o->joystick;
    fprintf(stderr, "qtrack %s: %s, IMU %s, %u Hz. A %s range-of-motion session: the sensor on the %s; follow the "
                    "prompts, Ctrl-C ends it early.\n", cmd, in.board, in.imu, in.rate_hz, joy ? "joystick" : "shoulder",
            joy ? "stick" : "upper arm");
    fprintf(stderr, "  first: %s\n", joy ? "leave the stick centred, upright, and hold still"
                                        : "stand or sit upright, let the arm hang at your side, palm to the thigh, and hold still");
    host_stream_t st;
    host_stream_init(&st, NULL, 0);
    host_session_meas_t s;
    host_session_meas_init(&s, joy);
    const move_t *mv = tab(&s);
    int nm = host_session_moves(&s);
    samples_t a = {0};
    size_t from = 0, fed = 0;
    int asked = -2, gone = 0, stalled = 0, rc = 0;
    double asked_t[HOST_SESSION_N]; /* device time each movement was first asked for, -1 not yet */
    for (int m = 0; m < HOST_SESSION_N; m++) asked_t[m] = -1;
    double last_rep = host_mono_s(), last_line = 0, t_neutral = 0;
    double stall = fmax(10, in.rate_hz ? 32.0 / in.rate_hz : 0);
    while (!stop_flag) {
        int r = host_link_input(l, rep, 500);
        if (r < 0) {
            gone = 1;
            break;
        }
        if (r == 1) last_rep = host_mono_s(), host_stream_report(&st, rep, keep, &a);
        else if (host_mono_s() - last_rep > stall) {
            stalled = 1;
            break;
        }
        if (a.oom) {
            fprintf(stderr, "qtrack %s: out of memory after %zu samples\n", cmd, a.n);
            rc = 1;
            break;
        }
        double ang[HOST_SESSION_N];
        for (; fed < a.n; fed++) {
            int had_frame = s.have_frame, side = s.side;
            if (host_session_feed(&s, a.t, a.q, a.cal, fed + 1)) {
                if (!had_frame && !s.have_frame) {
                    from = fed, t_neutral = a.t[fed];
                    fprintf(stderr, "  neutral pose taken at %.1f s\n", a.t[fed]);
                } else {
                    replay(&s, &a, from);
                    if (joy) fprintf(stderr, "  forward: the first tilt's direction\n");
                    else fprintf(stderr, "  the thorax's frame found from the first flexion (%zu poses)\n", s.fn);
                }
                continue;
            }
            host_session_angles(&s, a.t[fed], a.q[fed], 1, ang);
            if (s.side != side) replay(&s, &a, from); /* the arm is the other one: measured again */
        }
        double now = a.n ? a.t[a.n - 1] : 0;
        int k = !s.have_neutral ? -1 : !s.have_frame ? 0 : next_move(&s, now, o->settle, asked_t);
        if (s.have_frame && k == nm) break; /* every movement done */
        if (k != asked && k >= 0) {
            if (tty && asked != -2) fputc('\n', stderr);
            fprintf(stderr, "  now: %s: %s\n", mv[k].name, mv[k].how);
            asked = k;
            if (k < nm && asked_t[k] < 0) asked_t[k] = now;
        }
        double wall = host_mono_s();
        if (s.have_frame && wall - last_line >= (tty ? 0.5 : 5.0)) {
            last_line = wall;
            fprintf(stderr, "%s  %.0f s", tty ? "\r" : "", now - t_neutral);
            for (int m = 0; m < nm; m++) {
                fprintf(stderr, mv[m].growth < 1 ? " %s %.1f" : " %s %3.0f", mv[m].abbr, isnan(s.range[m]) ? 0 : s.range[m]);
                if (m == k) bar(stderr, s.range[m], mv[m].normal > 0 ? mv[m].normal : 4 * mv[m].least);
            }
            fputs(tty ? "  " : "\n", stderr);
        }
        if (o->duration > 0 && s.have_neutral && now - t_neutral >= o->duration) break;
    }
    if (tty) fputc('\n', stderr);
    int ended = gone && host_link_sim_ended(l);
    if (gone && !ended) fprintf(stderr, "qtrack %s: the device went away (%s)\n", cmd, host_link_error(l));
    if (stalled) fprintf(stderr, "qtrack %s: the device sent nothing for %.0f s\n", cmd, stall);
    if (!s.have_frame) {
        fprintf(stderr, "qtrack %s: no %s yet (%zu samples): nothing learned\n", cmd,
                !s.have_neutral ? "still neutral pose"
                : joy           ? "first tilt (past 15 deg)"
                                : "first flexion (up past 60 deg and back down)",
                a.n);
        free(a.t), free(a.q), free(a.cal);
        host_link_close(l);
        return 1;
    }
    /* the ranges */
    if (joy) printf("joystick range of motion (%.0f s, %zu poses):\n", a.t[a.n - 1] - t_neutral, a.n - from);
    else
        printf("shoulder range of motion (%s arm, %.0f s, %zu poses):\n", s.side > 0 ? "left" : "right",
               a.t[a.n - 1] - t_neutral, a.n - from);
    printf("  %-30s %8s %8s\n", "movement", "session", joy ? "" : "normal");
    for (int m = 0; m < nm; m++) {
        char v[16] = "-", nv[16] = "";
        if (!isnan(s.range[m])) snprintf(v, sizeof v, mv[m].growth < 1 ? "%.1f x" : "%.1f°", s.range[m]); /* circles */
        if (mv[m].normal > 0) snprintf(nv, sizeof nv, "%.0f°", mv[m].normal);
        printf("  %-30s %8s %8s\n", mv[m].name, v, nv);
    }
    if (!joy) printf("  (normal: goniometry tables after the AAOS; rotation measured at the side or at 90 deg abduction)\n");
    /* the model, from every pose since the neutral one */
    size_t np = a.n - from;
    qt_quatd_t *pq = malloc(np * sizeof *pq);
    static uint8_t blob[QT_QVOL_HEADER_LEN + QT_QVOL_MAX_LEN];
    char msg[200];
    long len = -1;
    if (pq) {
        memcpy(pq, a.q + from, np * sizeof *pq);
        host_hemi_chain(pq, np, NULL);
        len = host_learn(pq, np, &o->learn, blob, sizeof blob, msg, sizeof msg);
        free(pq);
    } else snprintf(msg, sizeof msg, "out of memory");
    if (len < 0) {
        fprintf(stderr, "qtrack %s: %s\n", cmd, msg);
        rc = 1;
    } else {
        host_out_t f;
        if (host_out_open(&f, o->out) == 0) {
            fwrite(blob, 1, (size_t)len, f.f);
            if (host_out_commit(&f)) rc = 1;
        } else rc = 1;
        qt_qvol_t lm;
        qt_qvol_meta_t md;
        if (rc == 0 && qt_qvol_load(&lm, blob, (size_t)len) == QT_OK && qt_qvol_meta(&lm, &md) == 0)
            printf("%s: %s model, %ld bytes, CRC-32 %08x, from %zu poses: %.1f%% of rotation space\n", o->out,
                   host_qvol_kind_name(o->learn.kind), len, (unsigned)qt_crc32(0, blob, (size_t)len), np,
                   md.share_1e4 / 100.0);
    }
    if (rc == 0 && o->poses) {
        host_out_t f;
        if (host_out_open(&f, o->poses) == 0) {
            fputs("t,qw,qx,qy,qz\n", f.f);
            for (size_t i = from; i < a.n; i++)
                fprintf(f.f, "%.6f,%.7f,%.7f,%.7f,%.7f\n", a.t[i], a.q[i].w, a.q[i].x, a.q[i].y, a.q[i].z);
            if (host_out_commit(&f)) rc = 1;
        } else rc = 1;
    }
    if (rc == 0 && o->upload) {
        if (gone) {
            fprintf(stderr, "qtrack %s: not uploaded: the device is gone (qtrack upload %s)\n", cmd, o->out);
            rc = 1;
        } else if (host_upload(l, blob, (uint32_t)len, msg, sizeof msg)) {
            fprintf(stderr, "qtrack %s: upload: %s (the model is in %s)\n", cmd, msg, o->out);
            rc = 1;
        } else
            printf("uploaded: the device checks against it now (CRC-32 %08x)\n", (unsigned)qt_crc32(0, blob, (size_t)len));
    }
    free(a.t), free(a.q), free(a.cal);
    host_link_close(l);
    return rc;
}
