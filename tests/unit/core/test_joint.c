/* firmware/core/joint.c: the joint constraint on the relative heading, against a closed-form
 * motion. A thorax turns back and forth about the vertical through a seat pivot; the upper
 * arm hangs from the shoulder and swings; each sensor's reading is made from the positions'
 * second derivative and the orientations' derivative (double precision, central differences),
 * and the moving sensor's world is turned 40 deg about the vertical from the reference's (two
 * 6D filters that aligned apart). The heading the module finds must be that 40 deg; it must hold
 * where the motion tells nothing (at rest; the arm turning about the shoulder with the thorax
 * still), skip non-finite readings, and say how far wrong lever arms take it. */
#include <math.h>
#include <string.h>

#include "check.h"
#include "qtrack/joint.h"
#include "qtrack/quat.h"

static const qt_vec3d_t SENSOR_T = {0, 0.35, 0.1}, SHOULDER_T = {0.18, 0.45, 0}, SENSOR_A = {0.15, 0, 0};

typedef struct {
    int trunk, arm; /* which parts move */
} motion_t;

static qt_quatd_t rz(double a) { return qt_quatd_make(cos(a / 2), 0, 0, sin(a / 2)); }
static qt_quatd_t rx(double a) { return qt_quatd_make(cos(a / 2), sin(a / 2), 0, 0); }

static qt_quatd_t thorax(const motion_t *m, double t)
{
    double psi = m->trunk ? 1.2 * sin(1.3 * t) + 0.4 * sin(2.9 * t) : 0.3;
    return qt_quatd_mul(rz(psi), rx(QT_PI / 2));
}
static qt_quatd_t arm(const motion_t *m, double t)
{
    qt_quatd_t rel = qt_quatd_mul(m->arm ? qt_quatd_mul(rz(0.5 * sin(1.7 * t)), rx(0.6 * sin(0.9 * t))) : qt_quatd_identity(),
                                  rz(-QT_PI / 2)); /* swinging about the hanging pose */
    return qt_quatd_mul(thorax(m, t), rel);
}
static qt_vec3d_t pos(const motion_t *m, int which, double t)
{
    qt_vec3d_t sh = qt_quatd_rotate(thorax(m, t), SHOULDER_T);
    return which ? qt_vec3d_add(sh, qt_quatd_rotate(arm(m, t), SENSOR_A)) : qt_quatd_rotate(thorax(m, t), SENSOR_T);
}
static qt_quatd_t orient(const motion_t *m, int which, double t) { return which ? arm(m, t) : thorax(m, t); }

/* a sensor's reading at t: body rate and specific force */
static void reading(const motion_t *m, int which, double t, qt_vec3_t *w, qt_vec3_t *f)
{
    const double h = 1e-4;
    qt_quatd_t a = orient(m, which, t - h), b = orient(m, which, t + h), q = orient(m, which, t);
    qt_vec3d_t wb = qt_vec3d_scale(qt_quatd_to_rotvec(qt_quatd_mul(qt_quatd_conj(a), b)), 1 / (2 * h));
    qt_vec3d_t acc = qt_vec3d_scale(qt_vec3d_add(qt_vec3d_sub(pos(m, which, t + h), qt_vec3d_scale(pos(m, which, t), 2)),
                                                  pos(m, which, t - h)),
                                    1 / (h * h));
    acc.z += 9.81;
    qt_vec3d_t fb = qt_quatd_rotate(qt_quatd_conj(q), acc);
    *w = qt_vec3_make((float)wb.x, (float)wb.y, (float)wb.z), *f = qt_vec3_make((float)fb.x, (float)fb.y, (float)fb.z);
}

static qt_quat_t qf(qt_quatd_t q) { return qt_quat_make((float)q.w, (float)q.x, (float)q.y, (float)q.z); }

/* the heading of h, deg */
static double heading(const qt_joint_t *j)
{
    qt_quat_t h = qt_joint_heading(j);
    return 2 * atan2(h.z, h.w) / QT_RAD_PER_DEG;
}

/* runs the motion from t0 for secs at 100 Hz into j, the moving world turned by delta deg */
static int run(qt_joint_t *j, const motion_t *m, double t0, double secs, double delta)
{
    int steered = 0;
    qt_quatd_t d = rz(delta * QT_RAD_PER_DEG);
    for (int k = 0; k < (int)lrint(secs * 100); k++) {
        double t = t0 + k * 0.01;
        qt_vec3_t wr, fr, wm, fm;
        reading(m, 0, t, &wr, &fr), reading(m, 1, t, &wm, &fm);
        steered += qt_joint_update(j, qf(thorax(m, t)), qf(qt_quatd_mul(d, arm(m, t))), wr, wm, fr, fm, 0.01f);
    }
    return steered;
}

int main(void)
{
    qt_joint_settings_t s;
    /* the joint centre from each sensor, in its frame */
    qt_vec3d_t rt = qt_vec3d_sub(SHOULDER_T, SENSOR_T);
    qt_joint_defaults(&s, qt_vec3_make((float)rt.x, (float)rt.y, (float)rt.z),
                      qt_vec3_make((float)-SENSOR_A.x, (float)-SENSOR_A.y, (float)-SENSOR_A.z));
    qt_joint_t j;
    const motion_t both = {1, 1}, still = {0, 0}, arm_only = {0, 1};

    qt_joint_init(&j, &s);
    int n = run(&j, &both, 0, 30, 40);
    CHECK(fabs(heading(&j) - 40) < 1.0, "acquired from identity: the worlds 40 deg apart, found %.3f deg after 30 s (%d samples steered)",
          heading(&j), n);
    run(&j, &both, 30, 90, 40);
    CHECK(fabs(heading(&j) - 40) < 0.2, "tracking after 120 s: %.4f deg", heading(&j));
    /* another offset later (one filter's heading drifted 5 deg): followed with tau */
    run(&j, &both, 120, 90, 45);
    CHECK(fabs(heading(&j) - 45) < 0.5, "a 5 deg drift followed within 90 s (3 tau): %.3f deg", heading(&j));
    /* motion that says nothing about the heading: it holds (the history restarted: these runs
     * jump from one motion to another, which no body does) */
    qt_joint_set_heading(&j, qt_joint_heading(&j));
    double h0 = heading(&j);
    n = run(&j, &still, 300, 30, 10);
    CHECK(n == 0 && fabs(heading(&j) - h0) < 1e-4, "at rest: no step, the heading held (%.4f -> %.4f deg, %d steered)", h0,
          heading(&j), n);
    qt_joint_set_heading(&j, qt_quat_make(cosf(0.5f * 0.3f), 0, 0, sinf(0.5f * 0.3f)));
    h0 = heading(&j);
    run(&j, &arm_only, 400, 60, 80);
    CHECK(fabs(heading(&j) - h0) < 0.5,
          "the arm turning about the shoulder, the thorax still (no acceleration at the joint): held within 0.5 deg (%.3f -> %.3f)",
          h0, heading(&j));
    /* non-finite readings: skipped, nothing changed */
    qt_joint_t k = j;
    qt_vec3_t bad = qt_vec3_make(NAN, 0, 0), ok = qt_vec3_make(0, 0, 9.81f);
    CHECK(qt_joint_update(&j, qt_quat_identity(), qt_quat_identity(), bad, ok, ok, ok, 0.01f) == 0 &&
              qt_joint_update(&j, qt_quat_identity(), qt_quat_identity(), ok, ok, ok, ok, NAN) == 0 && !memcmp(&j, &k, sizeof j),
          "a NaN reading or period: skipped, the state unchanged");
    /* lever arms 3 cm wrong: the bias that leaves (failure case, docs) */
    qt_joint_settings_t w = s;
    w.r_ref.x += 0.03f, w.r_mov.x -= 0.03f;
    qt_joint_init(&j, &w);
    run(&j, &both, 0, 120, 40);
    CHECK(fabs(heading(&j) - 40) < 5, "lever arms 3 cm wrong: %.2f deg off (a bias, bounded here)", heading(&j) - 40);
    return check_report("test_joint");
}
