/* Scenarios of the simulator (see sim_scenario.h). */
#include "sim_scenario.h"

#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "sim_motion.h"
#include "qtrack/err.h"
#include "qtrack/rng.h"
#include "qtrack/quat.h"


/* ---- profiles ---- */

void sim_profile_eval(const sim_profile_t *p, double t, double *v, double *dv)
{
    double a = p->c0 + p->c1 * t, d = p->c1;
    for (int i = 0; i < p->nsin; i++) {
        double ph = p->freq[i] * t + p->phase[i];
        a += p->amp[i] * sin(ph);
        d += p->amp[i] * p->freq[i] * cos(ph);
    }
    int n = p->nknots;
    if (n > 0) {
        if (t <= p->kt[0]) {
            a += p->kv[0];
        } else if (t >= p->kt[n - 1]) {
            a += p->kv[n - 1];
        } else {
            int lo = 0, hi = n - 1; /* kt[lo] <= t < kt[hi] */
            while (hi - lo > 1) {
                int mid = (lo + hi) / 2;
                if (p->kt[mid] <= t) lo = mid;
                else hi = mid;
            }
            double T = p->kt[hi] - p->kt[lo], s = (t - p->kt[lo]) / T, dvv = p->kv[hi] - p->kv[lo];
            double s2 = s * s, s3 = s2 * s;
            a += p->kv[lo] + dvv * s3 * (10 - 15 * s + 6 * s2);
            d += dvv / T * 30 * s2 * (1 - 2 * s + s2);
        }
    }
    *v = a;
    if (dv) *dv = d;
}

int sim_profile_knot(sim_profile_t *p, double t, double v)
{
    if (p->nknots >= SIM_MAX_KNOTS) return QT_ENOSPC;
    if (p->nknots && !(t > p->kt[p->nknots - 1])) return QT_EINVAL;
    p->kt[p->nknots] = t;
    p->kv[p->nknots] = v;
    p->nknots++;
    return 0;
}

/* ---- chains ---- */

static qt_quatd_t elem_q(const sim_elem_t *e, double t, double *rate)
{
    double a;
    sim_profile_eval(&e->angle, t, &a, rate);
    return qt_quatd_from_rotvec(qt_vec3d_scale(e->axis, a));
}

static qt_quatd_t chain_q(const sim_scenario_t *s, int from, double t)
{
    qt_quatd_t q = qt_quatd_identity();
    for (int i = from; i < s->n; i++) q = qt_quatd_mul(q, elem_q(&s->e[i], t, NULL));
    return q;
}

/* replay: index i of the piece [rt[i], rt[i+1]] holding t (clamped) */
static int replay_piece(const sim_scenario_t *s, double t)
{
    int lo = 0, hi = s->rn - 1;
    if (t <= s->rt[0]) return 0;
    if (t >= s->rt[hi]) return hi - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (s->rt[mid] <= t) lo = mid;
        else hi = mid;
    }
    return lo;
}

/* body rate on piece i: 2 log(q_i* q_{i+1}) / dt */
static qt_vec3d_t replay_rate(const sim_scenario_t *s, int i)
{
    qt_quatd_t d = qt_quatd_mul(qt_quatd_conj(s->rq[i]), s->rq[i + 1]);
    return qt_vec3d_scale(qt_quatd_to_rotvec(d), 1 / (s->rt[i + 1] - s->rt[i]));
}

static qt_quatd_t replay_q(const sim_scenario_t *s, double t)
{
    int i = replay_piece(s, t);
    double u = (t - s->rt[i]) / (s->rt[i + 1] - s->rt[i]);
    if (u < 0) u = 0;
    if (u > 1) u = 1;
    return qt_quatd_mul(s->rq[i], qt_quatd_from_rotvec(qt_vec3d_scale(replay_rate(s, i), u * (s->rt[i + 1] - s->rt[i]))));
}

/* scenario time: the rest before it reads as its start */
static double st(const sim_scenario_t *s, double t) { return s->rest > 0 && t < s->rest ? 0 : t - s->rest; }
static int resting(const sim_scenario_t *s, double t) { return s->rest > 0 && t < s->rest; }

qt_quatd_t sim_scenario_q(const sim_scenario_t *s, double t)
{
    t = st(s, t);
    if (s->rn) return replay_q(s, t);
    return qt_quatd_normalize(chain_q(s, 0, t));
}
qt_quatd_t sim_scenario_q_rel(const sim_scenario_t *s, double t)
{
    t = st(s, t);
    if (s->rn) return replay_q(s, t);
    return qt_quatd_normalize(chain_q(s, s->rel_start, t));
}

qt_vec3d_t sim_scenario_rate(const sim_scenario_t *s, double t)
{
    if (resting(s, t)) return qt_vec3d_make(0, 0, 0);
    t = st(s, t);
    if (s->rn) {
        /* the rate over the piece that ends at t (the convention's interval (t-h, t]) */
        int i = replay_piece(s, t);
        if (i > 0 && t == s->rt[i]) i--;
        if (t < s->rt[0] || t > s->rt[s->rn - 1]) return qt_vec3d_make(0, 0, 0);
        return replay_rate(s, i);
    }
    /* from the right: w += P* (theta_i' n_i) P, P = product of the elements right of i */
    qt_vec3d_t w = qt_vec3d_make(0, 0, 0);
    qt_quatd_t P = qt_quatd_identity();
    for (int i = s->n - 1; i >= 0; i--) {
        double rate;
        qt_quatd_t qi = elem_q(&s->e[i], t, &rate);
        if (rate != 0) w = qt_vec3d_add(w, qt_quatd_rotate(qt_quatd_conj(P), qt_vec3d_scale(s->e[i].axis, rate)));
        P = qt_quatd_mul(qi, P);
    }
    return w;
}

static const double gl_x[8] = {-0.96028985649753618, -0.79666647741362673, -0.52553240991632899,
                               -0.18343464249564978, 0.18343464249564978,  0.52553240991632899,
                               0.79666647741362673,  0.96028985649753618};
static const double gl_w[8] = {0.10122853629037669, 0.22238103445337434, 0.31370664587788705,
                               0.36268378337836177, 0.36268378337836177, 0.31370664587788705,
                               0.22238103445337434, 0.10122853629037669};

qt_vec3d_t sim_scenario_inc(const sim_scenario_t *s, double t0, double t1)
{
    if (s->rn && !(s->rest > 0)) {
        /* piecewise-constant rate: sum of rate * overlap over the pieces */
        qt_vec3d_t sum = qt_vec3d_make(0, 0, 0);
        for (int i = replay_piece(s, t0); i < s->rn - 1 && s->rt[i] < t1; i++) {
            double a = fmax(t0, s->rt[i]), b = fmin(t1, s->rt[i + 1]);
            if (b > a) sum = qt_vec3d_add(sum, qt_vec3d_scale(replay_rate(s, i), b - a));
        }
        return sum;
    }
    /* 8-point Gauss-Legendre on pieces of at most 2 ms: exact to rounding for these
     * smooth rates (degree-15 polynomials are integrated exactly). */
    int m = (int)ceil((t1 - t0) / 0.002);
    if (m < 1) m = 1;
    double h = (t1 - t0) / m;
    qt_vec3d_t sum = qt_vec3d_make(0, 0, 0);
    for (int j = 0; j < m; j++) {
        double a = t0 + j * h, c = a + h / 2;
        for (int k = 0; k < 8; k++)
            sum = qt_vec3d_add(sum, qt_vec3d_scale(sim_scenario_rate(s, c + gl_x[k] * h / 2), gl_w[k] * h / 2));
    }
    return sum;
}

qt_vec3d_t sim_scenario_pos(const sim_scenario_t *s, double t)
{
    qt_vec3d_t p = qt_quatd_rotate(sim_scenario_q(s, t), s->lever); /* sim_scenario_q takes the rest off itself */
    t = st(s, t);
    if (s->pivot.x != 0 || s->pivot.y != 0 || s->pivot.z != 0) {
        qt_quatd_t pre = qt_quatd_identity();
        for (int i = 0; i < s->rel_start; i++) pre = qt_quatd_mul(pre, elem_q(&s->e[i], t, NULL));
        p = qt_vec3d_add(p, qt_quatd_rotate(pre, s->pivot));
    }
    double tr[3];
    for (int k = 0; k < 3; k++) tr[k] = s->tr_amp[k] * sin(s->tr_freq[k] * t + s->tr_phase[k]);
    return qt_vec3d_add(p, qt_vec3d_make(tr[0], tr[1], tr[2]));
}

qt_vec3d_t sim_scenario_acc(const sim_scenario_t *s, double t)
{
    if (resting(s, t)) return qt_vec3d_make(0, 0, 0);
    /* central second difference of a closed form: h = 1e-4 s keeps truncation (h^2/12
     * p'''') and rounding (eps |p| / h^2) both below 1e-5 m/s^2 for these motions */
    const double h = 1e-4;
    if (s->rest > 0 && t < s->rest + h) t = s->rest + h; /* not across the start after the rest */
    qt_vec3d_t a = sim_scenario_pos(s, t + h), b = sim_scenario_pos(s, t), c = sim_scenario_pos(s, t - h);
    return qt_vec3d_scale(qt_vec3d_add(qt_vec3d_sub(a, qt_vec3d_scale(b, 2)), c), 1 / (h * h));
}

double sim_scenario_extra(const sim_scenario_t *s, int k, double t)
{
    t = st(s, t);
    double v;
    sim_profile_eval(&s->e[s->extra_elem[k]].angle, t, &v, NULL);
    return s->extra_sign[k] * v / QT_RAD_PER_DEG + s->extra_offset[k];
}

int sim_scenario_param(const sim_scenario_info_t *info, const char *opt, const char *arg, double vals[][3])
{
    for (int i = 0; i < info->nparams; i++) {
        const sim_param_def_t *p = &info->params[i];
        if (opt[0] != '-' || opt[1] != '-' || strcmp(opt + 2, p->name)) continue;
        if (!arg) return 0;
        double v[3];
        const char *c = arg;
        for (int k = 0; k < p->n; k++) {
            char *end;
            v[k] = strtod(c, &end);
            if (end == c || !isfinite(v[k]) || *end != (k + 1 < p->n ? ',' : '\0')) return -2;
            c = end + 1;
        }
        memcpy(vals[i], v, sizeof(double) * (size_t)p->n);
        return 1;
    }
    return -1;
}

int sim_scenario_reference(const sim_scenario_t *s, qt_vec3d_t lever, sim_scenario_t *out)
{
    if (s->rel_start <= 0 || s->rn) return -1;
    *out = *s;
    out->n = out->rel_start = s->rel_start;
    out->lever = lever;
    out->pivot = qt_vec3d_make(0, 0, 0);
    out->nextra = 0;
    return 0;
}

/* ---- building helpers ---- */

static sim_elem_t *add_elem(sim_scenario_t *s, qt_vec3d_t axis)
{
    sim_elem_t *e = &s->e[s->n++];
    memset(e, 0, sizeof *e);
    e->axis = qt_vec3d_normalize(axis);
    return e;
}

static void add_const(sim_scenario_t *s, qt_quatd_t q)
{
    qt_vec3d_t ax;
    double ang = qt_quatd_to_axis_angle(q, &ax);
    add_elem(s, ax)->angle.c0 = ang;
}

static const qt_vec3d_t X = {1, 0, 0}, Y = {0, 1, 0}, Z = {0, 0, 1};

static double urand(uint64_t *r, double lo, double hi) { return lo + (hi - lo) * qt_rng_uniform(r); }

/* Knot-time cursor for minimum-jerk move sequences on several profiles at once. */
typedef struct {
    double t;
    sim_profile_t *p[6];
    int np;
    double cur[6];
    int overflow;
} moves_t;

static void moves_init(moves_t *m, int np, sim_profile_t **p)
{
    memset(m, 0, sizeof *m);
    m->np = np;
    for (int i = 0; i < np; i++) {
        m->p[i] = p[i];
        if (sim_profile_knot(p[i], 0, 0) != 0) m->overflow = 1;
    }
}

/* Moves the profiles listed in `which` (bit mask) to targets over dur seconds; the
 * others hold. */
static void moves_to(moves_t *m, unsigned which, const double *target, double dur)
{
    m->t += dur;
    for (int i = 0; i < m->np; i++) {
        if (which & (1u << i)) m->cur[i] = target[i];
        if (sim_profile_knot(m->p[i], m->t, m->cur[i]) != 0) m->overflow = 1;
    }
}

static void moves_hold(moves_t *m, double dur)
{
    double dummy[6] = {0};
    moves_to(m, 0, dummy, dur);
}

/* ---- the scenarios ---- */

#define NP(a) ((int)(sizeof a / sizeof a[0]))

static const sim_param_def_t p_spin[] = {
    {"turn-rate", 1, {90}, "deg/s", "turn rate", -5000, 5000, 0},
    {"axis", 3, {0, 0, 1}, "", "rotation axis in the body frame", 0, 0, 0},
};
static const sim_param_def_t p_belt[] = {
    {"turn-time", 1, {4}, "s", "time of the turn", 0, 3600, 1},
    {"rest", 1, {1}, "s", "rest before and after", 0, 3600, 0},
    {"axis", 3, {0, 0, 1}, "", "turn axis in the body frame", 0, 0, 0},
};
static const sim_param_def_t p_ball[] = {
    {"ball-radius", 1, {0.1}, "m", "radius of the ball", 0, 10, 1},
    {"circle-radius", 1, {0.08}, "m", "radius of the hand's circles on top of the ball (0.08: the notes' epicycles show)", 0, 10, 1},
    {"freq", 1, {1}, "Hz", "circles per second (counterclockwise seen from above)", 0, 100, 1},
};
static const sim_param_def_t p_gimbal[] = {
    {"sweep", 1, {60}, "deg", "amplitude of the theta and psi sweeps", 0, 180, 1},
    {"near", 1, {0.5}, "deg", "how close the last phi comes to 90 deg", 0, 90, 1},
    {"seg-time", 1, {2}, "s", "time of each move", 0, 3600, 1},
};
static const sim_param_def_t p_coning[] = {
    {"half-angle", 1, {1}, "deg", "cone half-angle", 0, 90, 1},
    {"freq", 1, {10}, "Hz", "coning frequency", 0, 1000, 1},
};
static const sim_param_def_t p_shoulder[] = {
    {"sway", 1, {2}, "deg", "torso sway amplitude (0 = still)", 0, 45, 0},
    {"speed", 1, {1}, "", "movement speed factor", 0, 10, 1},
    {"lever", 1, {0.15}, "m", "sensor distance from the shoulder along the upper arm", 0, 1, 0},
    {"trunk-turn", 1, {0}, "deg", "largest heading of the trunk turning in place (0 = facing one way)", 0, 720, 0},
    {"bend", 1, {0}, "deg", "largest forward bend of the trunk (reaching; 0 = upright)", 0, 90, 0},
    {"walk", 1, {0}, "steps/s", "walking in place: the trunk bobs and rocks at this step rate (0 = seated)", 0, 4, 0},
};
static const sim_param_def_t p_joystick[] = {
    {"half-angle", 1, {30}, "deg", "cone half-angle the stick stays in", 0, 90, 1},
    {"twist", 1, {10}, "deg", "twist bound about the stick axis (+-)", 0, 180, 0},
    {"move-time", 1, {0.8}, "s", "mean time of a move", 0, 60, 1},
};
static const sim_param_def_t p_sixface[] = {
    {"hold", 1, {5}, "s", "time each face is held still", 0, 3600, 1},
    {"move-time", 1, {2}, "s", "time of each turn to the next face", 0, 60, 1},
    {"tilt", 1, {4}, "deg", "largest random tilt of a pose off its face (a hand is not a jig)", 0, 30, 0},
    {"rounds", 1, {1}, "", "times round the six faces (the turns between them calibrate the gyro)", 1, 20, 0},
};
static const sim_param_def_t p_random[] = {
    {"rms", 1, {90}, "deg/s", "RMS angular rate per angle", 0, 5000, 0},
    {"bandwidth", 1, {2}, "Hz", "highest motion frequency", 0, 100, 1},
    {"translation", 1, {0.05}, "m", "amplitude of the sensor's translation", 0, 10, 0},
};

static const sim_scenario_info_t infos[] = {
    {"spin", "constant rate about a fixed axis", 10, p_spin, NP(p_spin), NULL},
    {"belt360", "belt trick: end frame turned through 360 deg; the quaternion ends at -q0", 6, p_belt, NP(p_belt),
     NULL},
    {"belt720", "belt trick: end frame turned through 720 deg; the quaternion ends at +q0", 6, p_belt, NP(p_belt),
     NULL},
    {"rolling-ball", "hand circling on a ball; the ball turns about the vertical against the circles", 10, p_ball,
     NP(p_ball), NULL},
    {"gimbal", "R(theta,x) R(phi,y) R(psi,z) sweeps at phi = 0, 30 deg and -> 90 deg (gimbal lock)", 42, p_gimbal,
     NP(p_gimbal), "theta_deg,phi_deg,psi_deg"},
    {"coning", "classic coning: half-angle a at frequency f (strapdown closed form)", 10, p_coning, NP(p_coning),
     NULL},
    {"shoulder", "shoulder range-of-motion session, seated or with the trunk moving (upper arm relative to torso in rw..rz)", 120, p_shoulder,
     NP(p_shoulder), "rw,rx,ry,rz,flex_deg,abd_deg,hor_deg,rot_deg"},
    {"joystick", "stick on a base moving inside a cone with bounded twist (stick in base in rw..rz)", 60, p_joystick,
     NP(p_joystick), "rw,rx,ry,rz"},
    {"random", "smooth band-limited random motion, for long runs", 60, p_random, NP(p_random), NULL},
    {"six-face", "the sensor held still on each of its six faces in turn (accelerometer calibration)", 40, p_sixface,
     NP(p_sixface), NULL},
};

int sim_scenario_count(void) { return NP(infos); }
const sim_scenario_info_t *sim_scenario_info(int i) { return i >= 0 && i < NP(infos) ? &infos[i] : NULL; }
const sim_scenario_info_t *sim_scenario_find(const char *name)
{
    for (int i = 0; i < NP(infos); i++)
        if (!strcmp(infos[i].name, name)) return &infos[i];
    return NULL;
}

static int build_belt(sim_scenario_t *s, const double v[][3], int turns)
{
    /* a visible start orientation q0, then the turn about the body axis */
    add_const(s, qt_quatd_from_axis_angle(qt_vec3d_make(1, 1, 0), 30 * QT_RAD_PER_DEG));
    sim_elem_t *e = add_elem(s, qt_vec3d_make(v[2][0], v[2][1], v[2][2]));
    sim_profile_knot(&e->angle, v[1][0], 0);
    sim_profile_knot(&e->angle, v[1][0] + v[0][0], 2 * QT_PI * turns);
    s->end_time = 2 * v[1][0] + v[0][0];
    return 0;
}

static int build_ball(sim_scenario_t *s, const double v[][3])
{
    double R = v[0][0], r = v[1][0], W = 2 * QT_PI * v[2][0];
    double a = r * W / (2 * R); /* rolling on a table: the centre moves at half the top's speed */
    /* world rate (-a cos Wt, -a sin Wt, 0) = exp(Wt z/2) exp(t c/2), c = (-a, 0, -W) */
    sim_elem_t *e = add_elem(s, Z);
    e->angle.c1 = W;
    qt_vec3d_t c = qt_vec3d_make(-a, 0, -W);
    e = add_elem(s, c);
    e->angle.c1 = qt_vec3d_norm(c);
    s->tr_amp[0] = s->tr_amp[1] = r / 2;
    s->tr_freq[0] = s->tr_freq[1] = W;
    s->tr_phase[0] = QT_PI / 2;
    return 0;
}

static int build_gimbal(sim_scenario_t *s, const double v[][3])
{
    sim_elem_t *ex = add_elem(s, X), *ey = add_elem(s, Y), *ez = add_elem(s, Z);
    sim_profile_t *p[3] = {&ex->angle, &ey->angle, &ez->angle};
    moves_t m;
    moves_init(&m, 3, p);
    double sw = v[0][0] * QT_RAD_PER_DEG, T = v[2][0];
    double phis[3] = {0, 30 * QT_RAD_PER_DEG, (90 - v[1][0]) * QT_RAD_PER_DEG};
    for (int k = 0; k < 3; k++) {
        double tg[3] = {0, phis[k], 0};
        moves_to(&m, 2, tg, T);
        for (int which = 0; which < 3; which += 2) { /* theta, then psi */
            double seq[3] = {sw, -sw, 0};
            for (int j = 0; j < 3; j++) {
                tg[which] = seq[j];
                moves_to(&m, 1u << which, tg, T);
            }
        }
    }
    s->end_time = m.t;
    s->nextra = 3;
    for (int k = 0; k < 3; k++) s->extra_elem[k] = k, s->extra_sign[k] = 1;
    return m.overflow ? -1 : 0;
}

static int build_coning(sim_scenario_t *s, const double v[][3])
{
    double W = 2 * QT_PI * v[1][0];
    add_elem(s, Z)->angle.c1 = W;
    add_elem(s, X)->angle.c0 = v[0][0] * QT_RAD_PER_DEG;
    add_elem(s, Z)->angle.c1 = -W;
    return 0;
}

/* Six still poses, each body axis up and then down (z up, y up, x up, z down, y down, x down:
 * q = Rx(a) Ry(b) with (a, b) = (0,0), (90,0), (0,-90), (180,0), (-90,0), (0,90)), each a
 * little tilted, with minimum-jerk turns between them. */
static int build_sixface(sim_scenario_t *s, const double v[][3], uint64_t seed)
{
    uint64_t r = seed * 0x9E3779B97F4A7C15ull + 29;
    sim_elem_t *ex = add_elem(s, X), *ey = add_elem(s, Y);
    sim_profile_t *p[2] = {&ex->angle, &ey->angle};
    moves_t m;
    moves_init(&m, 2, p);
    static const double faces[6][2] = {{0, 0}, {90, 0}, {0, -90}, {180, 0}, {-90, 0}, {0, 90}};
    double hold = v[0][0], mt = v[1][0], tilt = v[2][0];
    int rounds = (int)v[3][0];
    for (int k = 0; k < 6 * rounds; k++) {
        double tg[2] = {(faces[k % 6][0] + urand(&r, -tilt, tilt)) * QT_RAD_PER_DEG,
                        (faces[k % 6][1] + urand(&r, -tilt, tilt)) * QT_RAD_PER_DEG};
        if (!k) ex->angle.c0 = tg[0], ey->angle.c0 = tg[1]; /* the first pose from the start */
        tg[0] -= ex->angle.c0, tg[1] -= ey->angle.c0;          /* the moves add to it */
        if (k) moves_to(&m, 3, tg, mt);
        moves_hold(&m, hold);
    }
    s->end_time = m.t;
    return m.overflow ? -1 : 0;
}

/* Thorax frame (x left, y up, z forward, as ../shared/data/shoulder) in ENU, facing north. */
static qt_quatd_t thorax_in_enu(void)
{
    qt_mat3d_t m = {{{-1, 0, 0}, {0, 0, 1}, {0, 1, 0}}};
    return qt_quatd_from_mat(m);
}

/* The trunk moving (trunk-turn, bend, walk): turns about the vertical and forward bends to
 * random targets, minimum-jerk moves of 1.5-5 s with holds of 0.5-4 s; walking (on the spot,
 * as on a treadmill) bobs the trunk 3 cm at the step rate, surges it to and fro at the step rate
 * (1.5 m/s^2) and sways it sideways at half of it (1 m/s^2), the trunk accelerations measured
 * in gait (about 2, 1.5 and 1 m/s^2 RMS vertically, forward and sideways), and rocks it 2 deg
 * at half the step rate. Its own random numbers, so that the arm's session is the same with
 * and without it. */
static void trunk_moves(sim_scenario_t *s, const double v[][3], uint64_t seed, double duration)
{
    uint64_t r = seed * 0xD1B54A32D192ED03ull + 29;
    double turn = v[3][0] * QT_RAD_PER_DEG, bend = v[4][0] * QT_RAD_PER_DEG, steps = v[5][0];
    sim_elem_t *yaw = add_elem(s, Z), *fwd = add_elem(s, X), *rock = add_elem(s, Y);
    sim_profile_t *p[2] = {&yaw->angle, &fwd->angle};
    moves_t m;
    moves_init(&m, 2, p);
    while ((turn > 0 || bend > 0) && m.t < duration && !m.overflow) {
        double tg[2] = {turn > 0 ? urand(&r, -turn, turn) : 0, bend > 0 ? urand(&r, 0, bend) : 0};
        if (turn > 0 && qt_rng_uniform(&r) < 0.3) tg[0] = turn * (qt_rng_uniform(&r) < 0.5 ? -1 : 1); /* the extremes too */
        unsigned which = (turn > 0 ? 1u : 0) | (bend > 0 && qt_rng_uniform(&r) < 0.5 ? 2u : 0);
        if (!(which & 2)) tg[1] = m.cur[1];
        double span = fabs(tg[0] - m.cur[0]) + fabs(tg[1] - m.cur[1]);
        moves_to(&m, which ? which : 2u, tg, 1.5 + 3.5 * fmin(1, span / QT_PI));
        moves_hold(&m, urand(&r, 0.5, 4));
    }
    if (steps > 0) {
        rock->angle.nsin = 1;
        rock->angle.amp[0] = 2 * QT_RAD_PER_DEG, rock->angle.freq[0] = QT_PI * steps;
        double w2 = 2 * QT_PI * steps, w1 = QT_PI * steps;
        s->tr_amp[2] = 0.03, s->tr_freq[2] = w2;
        s->tr_amp[1] = 1.5 / (w2 * w2), s->tr_freq[1] = w2, s->tr_phase[1] = QT_PI / 2; /* north: forward */
        s->tr_amp[0] = 1.0 / (w1 * w1), s->tr_freq[0] = w1;                               /* east: sideways */
    }
}

static int build_shoulder(sim_scenario_t *s, const double v[][3], uint64_t seed, double duration)
{
    uint64_t r = seed * 0x9E3779B97F4A7C15ull + 17;
    if (v[3][0] > 0 || v[4][0] > 0 || v[5][0] > 0) trunk_moves(s, v, seed, duration);
    /* torso sway: two slow sinusoids about the world's north and east axes */
    sim_elem_t *sw1 = add_elem(s, Y), *sw2 = add_elem(s, X);
    double sway = v[0][0] * QT_RAD_PER_DEG;
    if (sway > 0) {
        for (int k = 0; k < 2; k++) {
            sim_profile_t *p = k ? &sw2->angle : &sw1->angle;
            p->nsin = 2;
            for (int j = 0; j < 2; j++) {
                p->amp[j] = sway * urand(&r, 0.3, 0.7);
                p->freq[j] = 2 * QT_PI * urand(&r, 0.1, 0.4);
                p->phase[j] = urand(&r, 0, 2 * QT_PI);
            }
        }
    }
    add_const(s, thorax_in_enu());
    s->rel_start = s->n;
    /* q_rel = Ry(-hor) Rx(-flex) Rz(abd) Rz(-90) Rx(-rot): identity is the T-pose (arm
     * along +x), Rz(-90) hangs the arm down; rot > 0 is external rotation */
    const qt_vec3d_t mX = {-1, 0, 0}, mY = {0, -1, 0};
    sim_elem_t *eh = add_elem(s, mY), *ef = add_elem(s, mX), *ea = add_elem(s, Z);
    add_elem(s, Z)->angle.c0 = -90 * QT_RAD_PER_DEG;
    sim_elem_t *er = add_elem(s, mX);
    sim_profile_t *p[4] = {&ef->angle, &ea->angle, &eh->angle, &er->angle};
    moves_t m;
    moves_init(&m, 4, p);
    /* this person's ranges (deg): inside the published normal ranges */
    double flex = urand(&r, 150, 178), ext = urand(&r, 40, 58), abd = urand(&r, 150, 178), add = urand(&r, 15, 30);
    double hadd = urand(&r, 100, 130), habd = urand(&r, 25, 45), er_max = urand(&r, 65, 88),
           ir_max = urand(&r, 50, 68);
    double speed = v[1][0] > 0 ? v[1][0] : 1;
    /* one-way move time grows with the angle covered, as people move at ~60-120 deg/s */
    double degps = urand(&r, 60, 120) * speed;
#define MT(deg) (fabs((double)(deg)) / degps + 0.4)
    double tg[4];
    const unsigned F = 1, A = 2, H = 4, RT = 8;
    while (m.t < duration && !m.overflow) {
        int reps = 2 + (int)(qt_rng_next(&r) % 3);
        double twist = urand(&r, -10, 10); /* a little axial rotation during the moves */
        /* flexion / extension (sagittal plane, with a small random scaption offset) */
        for (int k = 0; k < reps; k++) {
            double f = flex * urand(&r, 0.9, 1.0), e = ext * urand(&r, 0.85, 1.0), pl = urand(&r, 0, 10);
            tg[0] = f * QT_RAD_PER_DEG, tg[1] = pl * QT_RAD_PER_DEG, tg[3] = twist * QT_RAD_PER_DEG;
            moves_to(&m, F | A | RT, tg, MT(f));
            moves_hold(&m, urand(&r, 0.2, 0.8));
            tg[0] = 0, tg[1] = 0, tg[3] = 0;
            moves_to(&m, F | A | RT, tg, MT(f));
            tg[0] = -e * QT_RAD_PER_DEG;
            moves_to(&m, F, tg, MT(e));
            tg[0] = 0;
            moves_to(&m, F, tg, MT(e));
        }
        /* abduction / adduction (adduction slightly in front of the body) */
        for (int k = 0; k < reps; k++) {
            double a = abd * urand(&r, 0.9, 1.0), d = add * urand(&r, 0.8, 1.0);
            tg[1] = a * QT_RAD_PER_DEG, tg[3] = -twist * QT_RAD_PER_DEG;
            moves_to(&m, A | RT, tg, MT(a));
            moves_hold(&m, urand(&r, 0.2, 0.8));
            tg[1] = 0, tg[3] = 0;
            moves_to(&m, A | RT, tg, MT(a));
            tg[1] = -d * QT_RAD_PER_DEG, tg[0] = 15 * QT_RAD_PER_DEG;
            moves_to(&m, A | F, tg, MT(d) + 0.3);
            tg[1] = 0, tg[0] = 0;
            moves_to(&m, A | F, tg, MT(d) + 0.3);
        }
        /* horizontal adduction / abduction from the T-pose */
        tg[1] = 90 * QT_RAD_PER_DEG;
        moves_to(&m, A, tg, MT(90));
        for (int k = 0; k < reps; k++) {
            double h1 = hadd * urand(&r, 0.9, 1.0), h2 = habd * urand(&r, 0.85, 1.0);
            tg[2] = h1 * QT_RAD_PER_DEG;
            moves_to(&m, H, tg, MT(h1));
            tg[2] = -h2 * QT_RAD_PER_DEG;
            moves_to(&m, H, tg, MT(h1 + h2));
            tg[2] = 0;
            moves_to(&m, H, tg, MT(h2));
        }
        /* external / internal rotation, in 90 deg abduction and then with the arm at the side */
        for (int pos = 0; pos < 2; pos++) {
            if (pos == 1) {
                tg[1] = 0;
                moves_to(&m, A, tg, MT(90));
            }
            for (int k = 0; k < reps; k++) {
                double e1 = er_max * urand(&r, 0.9, 1.0), i1 = ir_max * urand(&r, 0.85, 1.0);
                tg[3] = e1 * QT_RAD_PER_DEG;
                moves_to(&m, RT, tg, MT(e1));
                tg[3] = -i1 * QT_RAD_PER_DEG;
                moves_to(&m, RT, tg, MT(e1 + i1));
                tg[3] = 0;
                moves_to(&m, RT, tg, MT(i1));
            }
        }
        /* circumduction: the arm circles a cone in front-side (both directions) */
        double cf = urand(&r, 40, 60), ca = urand(&r, 20, 40), cr = urand(&r, 25, 35);
        double start[4] = {cf * QT_RAD_PER_DEG, (ca + cr) * QT_RAD_PER_DEG, 0, 0};
        moves_to(&m, F | A, start, MT(cf + ca));
        for (int dir = -1; dir <= 1; dir += 2)
            for (int k = 0; k < 8 * reps; k++) {
                double ang = dir * 2 * QT_PI * (k + 1) / 8.0;
                tg[0] = (cf + cr * sin(ang)) * QT_RAD_PER_DEG, tg[1] = (ca + cr * cos(ang)) * QT_RAD_PER_DEG;
                moves_to(&m, F | A, tg, 2 * QT_PI * cr / 8 / degps + 0.15);
            }
        tg[0] = 0, tg[1] = 0;
        moves_to(&m, F | A, tg, MT(cf + ca));
        moves_hold(&m, urand(&r, 0.5, 2));
    }
#undef MT
    if (m.overflow) return QT_ENOSPC;
    s->lever = qt_vec3d_make(v[2][0], 0, 0);
    s->pivot = qt_vec3d_make(0.18, 0.45, 0); /* shoulder above and lateral of the seat pivot */
    s->nextra = 4;
    int idx[4] = {s->rel_start + 1, s->rel_start + 2, s->rel_start, s->rel_start + 4};
    double sg[4] = {1, 1, 1, 1}; /* the profiles hold the anatomical angles */
    for (int k = 0; k < 4; k++) s->extra_elem[k] = idx[k], s->extra_sign[k] = sg[k];
    return 0;
}

static int build_joystick(sim_scenario_t *s, const double v[][3], uint64_t seed, double duration)
{
    uint64_t r = seed * 0x9E3779B97F4A7C15ull + 29;
    /* swing = Rz(phi) Ry(theta) Rz(-phi): tilt theta toward azimuth phi; then twist */
    sim_elem_t *e1 = add_elem(s, Z), *e2 = add_elem(s, Y), *e3 = add_elem(s, Z), *e4 = add_elem(s, Z);
    sim_profile_t *p[4] = {&e1->angle, &e2->angle, &e3->angle, &e4->angle};
    moves_t m;
    moves_init(&m, 4, p);
    double half = v[0][0] * QT_RAD_PER_DEG, tw = v[1][0] * QT_RAD_PER_DEG, mt = v[2][0] > 0.05 ? v[2][0] : 0.05;
    double phi = 0, tg[4] = {0, 0, 0, 0};
    while (m.t < duration && !m.overflow) {
        double u = qt_rng_uniform(&r);
        double th = u < 0.45 ? half : half * sqrt(qt_rng_uniform(&r)); /* often pushed to the rim */
        phi += urand(&r, -QT_PI, QT_PI);
        tg[0] = phi, tg[1] = th, tg[2] = -phi, tg[3] = urand(&r, -tw, tw);
        moves_to(&m, 15, tg, mt * urand(&r, 0.6, 1.4));
        if (th == half && qt_rng_uniform(&r) < 0.5) {
            /* circle along the rim */
            double dir = qt_rng_uniform(&r) < 0.5 ? -1 : 1;
            for (int k = 0; k < 8; k++) {
                phi += dir * QT_PI / 4;
                tg[0] = phi, tg[2] = -phi;
                moves_to(&m, 5, tg, mt * 0.3);
            }
        }
        if (qt_rng_uniform(&r) < 0.3) moves_hold(&m, urand(&r, 0.1, 0.6));
    }
    s->lever = qt_vec3d_make(0, 0, 0.05);
    s->rel_start = 0;
    return m.overflow ? -1 : 0;
}

static int build_random(sim_scenario_t *s, const double v[][3], uint64_t seed)
{
    uint64_t r = seed * 0x9E3779B97F4A7C15ull + 41;
    double rms = v[0][0] * QT_RAD_PER_DEG, bw = v[1][0];
    qt_vec3d_t axes[3] = {Z, X, Z};
    for (int k = 0; k < 3; k++) {
        sim_elem_t *e = add_elem(s, axes[k]);
        e->angle.c0 = urand(&r, -QT_PI, QT_PI);
        e->angle.c1 = rms * urand(&r, -0.5, 0.5);
        e->angle.nsin = 5;
        for (int j = 0; j < 5; j++) {
            double f = 2 * QT_PI * bw * urand(&r, 0.05, 1.0);
            e->angle.freq[j] = f;
            e->angle.amp[j] = rms / f * urand(&r, 0.2, 0.8); /* rate amplitude ~ rms */
            e->angle.phase[j] = urand(&r, 0, 2 * QT_PI);
        }
    }
    for (int k = 0; k < 3; k++) {
        s->tr_amp[k] = v[2][0] * urand(&r, 0.5, 1.0);
        s->tr_freq[k] = 2 * QT_PI * urand(&r, 0.2, 1.0);
        s->tr_phase[k] = urand(&r, 0, 2 * QT_PI);
    }
    return 0;
}

static const sim_param_def_t p_replay[] = {{"_", 0, {0}, "", "", 0, 0, 0}};
const sim_scenario_info_t sim_replay_info = {
    "replay", "replay FILE: a recorded CSV (t,qw,qx,qy,qz) played back through the sensor model", 0, p_replay, 0,
    NULL};

int sim_scenario_build_replay(sim_scenario_t *s, const double *t, qt_quatd_t *q, int n, char *msg, int msglen)
{
    memset(s, 0, sizeof *s);
    s->info = &sim_replay_info;
    if (n < 2) {
        snprintf(msg, (size_t)msglen, "replay: need at least two orientations");
        return QT_EINVAL;
    }
    for (int i = 0; i < n; i++) {
        if (i && !(t[i] > t[i - 1])) {
            snprintf(msg, (size_t)msglen, "replay: times not increasing at sample %d", i);
            return QT_EINVAL;
        }
        q[i] = qt_quatd_normalize(q[i]);
        if (i) q[i] = qt_quatd_hemi(q[i], q[i - 1]);
    }
    s->rt = t;
    s->rq = q;
    s->rn = n;
    s->end_time = t[n - 1];
    return 0;
}

int sim_scenario_build(sim_scenario_t *s, const sim_scenario_info_t *info, const double vals[][3],
                       uint64_t seed, double duration, char *msg, int msglen)
{
    for (int i = 0; i < info->nparams; i++) {
        const sim_param_def_t *p = &info->params[i];
        double x = vals[i][0];
        if (p->n == 1 && p->lo != p->hi && !((p->excl_lo ? x > p->lo : x >= p->lo) && x <= p->hi)) {
            snprintf(msg, (size_t)msglen, "%s: --%s %g out of range (want %s%g .. %g%s%s)", info->name, p->name, x,
                     p->excl_lo ? "above " : "", p->lo, p->hi, p->unit[0] ? " " : "", p->unit);
            return QT_ERANGE;
        }
    }
    memset(s, 0, sizeof *s);
    s->info = info;
    int rc = 0;
    const char *n = info->name;
    if (!strcmp(n, "spin")) {
        sim_elem_t *e = add_elem(s, qt_vec3d_make(vals[1][0], vals[1][1], vals[1][2]));
        e->angle.c1 = vals[0][0] * QT_RAD_PER_DEG;
        if (qt_vec3d_norm(qt_vec3d_make(vals[1][0], vals[1][1], vals[1][2])) == 0) rc = QT_ERANGE;
    } else if (!strcmp(n, "belt360") || !strcmp(n, "belt720")) {
        rc = build_belt(s, vals, n[4] == '3' ? 1 : 2);
        if (qt_vec3d_norm(qt_vec3d_make(vals[2][0], vals[2][1], vals[2][2])) == 0) rc = QT_ERANGE;
    } else if (!strcmp(n, "rolling-ball")) {
        rc = vals[0][0] > 0 && vals[1][0] > 0 ? build_ball(s, vals) : QT_ERANGE;
    } else if (!strcmp(n, "gimbal")) {
        rc = vals[2][0] > 0 ? build_gimbal(s, vals) : QT_ERANGE;
    } else if (!strcmp(n, "coning")) {
        rc = build_coning(s, vals);
    } else if (!strcmp(n, "shoulder")) {
        rc = build_shoulder(s, vals, seed, duration);
    } else if (!strcmp(n, "joystick")) {
        rc = vals[0][0] > 0 && vals[0][0] < 90 ? build_joystick(s, vals, seed, duration) : QT_ERANGE;
    } else if (!strcmp(n, "six-face")) {
        rc = build_sixface(s, vals, seed);
    } else if (!strcmp(n, "random")) {
        rc = build_random(s, vals, seed);
    } else {
        rc = QT_ENOENT;
    }
    if (rc == QT_ENOSPC) snprintf(msg, (size_t)msglen, "%s: duration too long for the scenario's %d moves", n, SIM_MAX_KNOTS);
    else if (rc == QT_ERANGE || rc == QT_EINVAL) snprintf(msg, (size_t)msglen, "%s: parameter out of range (zero axis, radius or time)", n);
    else if (rc) snprintf(msg, (size_t)msglen, "%s: unknown scenario", n);
    return rc ? rc : 0;
}
