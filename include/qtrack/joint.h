/* qtrack joint constraint: the relative heading of two 6D filters on either side of a ball
 * joint (a shoulder, a joystick's pivot), kept from drifting by the joint itself.
 *
 * Without a magnetometer each filter's heading is its own: it starts where the filter
 * aligned and drifts with its gyro's bias and scale errors (a trunk that turns back and forth
 * drifts by the difference of the two gyros' scale errors times the angle turned). Both
 * sensors sit on segments that meet at one point, the joint centre, so each accelerometer,
 * carried to that point,
 *   f_j = f + w' x r + w x (w x r)        (r: the joint centre from the sensor, its body frame)
 * reads the same specific force there (Seel, Schauer & Raisch 2012, the joint position
 * constraint). In each filter's world the two agree in their vertical part and differ in the
 * horizontal part by the turn about the vertical between the two worlds: the relative heading.
 * Only the horizontal parts in each world are used (gravity is vertical in both), high-passed
 * (tau_hp): an inclination error leaks gravity into the horizontal as a slowly
 * varying offset, while the joint centre's accelerations average out (its position is bounded).
 * Their cross and dot products, low-passed over tau_ev (each instant weighted by its energy),
 * give the angle between the two worlds directly -- the measurement does not go through the
 * correction, so no loop forms -- and the correction h (a turn about the vertical from the
 * reference's world to the moving sensor's) follows that angle with time constant tau while
 * the energy is enough on both sides (min_acc, RMS) and the two agree but for the turn
 * (coherence min_corr: noise, or a constraint that does not hold, does not steer); at rest or in motion that carries no horizontal
 * acceleration at the joint (pure rotation about it) h holds. No calibration pose is needed: h
 * starts at identity and acquires the filters' heading difference, whatever it is, with
 * tau_acq at first.
 *
 * Failure cases (docs/joint.md): lever arms r that are wrong (the joint centre elsewhere) bias
 * the angle by what the extra lever's accelerations add; joints that translate (the shoulder
 * girdle shrugging) break the constraint for a while; a sensor that slips on its segment changes
 * r. The rate derivative w' is a central difference over two periods: both sensors' samples
 * must be of one instant, and each instant is judged one period late.
 *
 * Units: s, m, rad/s, m/s^2. Float, no allocation. Prefix qt_joint_. */
#ifndef QTRACK_JOINT_H
#define QTRACK_JOINT_H

#include <stdint.h>

#include "qtrack/quat.h"

typedef struct {
    qt_vec3_t r_ref, r_mov; /* m: the joint centre from each sensor, in that sensor's body frame */
    float tau;              /* s: how fast the heading follows the evidence (4): a 6D filter's own
                               heading moves by its gyro's scale error times each turn (1% of a
                               180 deg trunk turn is 1.8 deg within seconds), so the pair's
                               difference must be followed within seconds, not minutes */
    float tau_acq, t_acq;   /* s: faster at first (2), for the first t_acq s of steering (10): the
                               filters' own headings may differ by anything at the start */
    float tau_hp;           /* s: the high-pass of the horizontal joint-centre forces (2) */
    float tau_ev;           /* s: the low-pass of their cross and dot products (2) */
    float min_acc;          /* m/s^2: the least RMS horizontal acceleration that steers (0.2) */
    float min_corr;         /* the least coherence of the two, |<a x b, a . b>| / (|a| |b|) (0.7) */
} qt_joint_settings_t;

void qt_joint_defaults(qt_joint_settings_t *s, qt_vec3_t r_ref, qt_vec3_t r_mov);

typedef struct {
    qt_joint_settings_t set;
    qt_quat_t h;            /* the correction: reference world -> moving world, about z */
    /* the last two samples of each sensor (central difference of the rate) */
    qt_quat_t q[2];
    qt_vec3_t w[2], w_prev[2], f[2];
    int n;                  /* samples seen (0, 1, 2+) */
    float mx[2], my[2];     /* the horizontal forces' means (the high-pass), m/s^2 */
    float cr, dt_;          /* low-passed cross and dot, (m/s^2)^2 */
    float ea, eb;           /* low-passed |a|^2, |b|^2, (m/s^2)^2 */
    uint32_t used;          /* samples that steered h */
    float t_steered;        /* s of steering so far (acquisition while below t_acq) */
} qt_joint_t;

void qt_joint_init(qt_joint_t *j, const qt_joint_settings_t *s);
/* One instant of both sensors: each orientation (body -> its own world, as its filter has it),
 * gyro rate (bias removed) and specific force, body frame; dt the sample period (s). Returns 1
 * when the instant steered the heading. Non-finite input is skipped (0) and changes nothing. */
int qt_joint_update(qt_joint_t *j, qt_quat_t q_ref, qt_quat_t q_mov, qt_vec3_t w_ref, qt_vec3_t w_mov, qt_vec3_t f_ref,
                    qt_vec3_t f_mov, float dt);
/* The heading correction h: the reference's orientation in the moving sensor's world is h q_ref. */
qt_quat_t qt_joint_heading(const qt_joint_t *j);
/* Sets h (a calibration pose told the relative heading); the evidence starts again. */
void qt_joint_set_heading(qt_joint_t *j, qt_quat_t h);

#endif
