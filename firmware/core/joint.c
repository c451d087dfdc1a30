/* The joint constraint on the relative heading (joint.h). */
#include "qtrack/joint.h"

#include <math.h>
#include <string.h>

void qt_joint_defaults(qt_joint_settings_t *s, qt_vec3_t r_ref, qt_vec3_t r_mov)
{
    s->r_ref = r_ref, s->r_mov = r_mov;
    s->tau = 4, s->tau_hp = 2, s->tau_ev = 2, s->min_acc = 0.2f, s->min_corr = 0.7f;
    s->tau_acq = 2, s->t_acq = 10;
}

void qt_joint_init(qt_joint_t *j, const qt_joint_settings_t *s)
{
    memset(j, 0, sizeof *j);
    j->set = *s;
    j->h = qt_quat_identity();
}

qt_quat_t qt_joint_heading(const qt_joint_t *j) { return j->h; }

void qt_joint_set_heading(qt_joint_t *j, qt_quat_t h)
{
    j->h = h;
    j->t_steered = j->set.t_acq; /* told: no acquisition */
    j->n = 0, j->cr = j->dt_ = j->ea = j->eb = 0; /* the evidence starts again */
    j->mx[0] = j->mx[1] = j->my[0] = j->my[1] = 0;
}

static int finite3(qt_vec3_t v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }


int qt_joint_update(qt_joint_t *j, qt_quat_t q_ref, qt_quat_t q_mov, qt_vec3_t w_ref, qt_vec3_t w_mov, qt_vec3_t f_ref,
                    qt_vec3_t f_mov, float dt)
{
    if (!finite3(w_ref) || !finite3(w_mov) || !finite3(f_ref) || !finite3(f_mov) || !(dt > 0 && dt < 0.1f)) return 0;
    const qt_joint_settings_t *s = &j->set;
    int steered = 0;
    if (j->n >= 2) { /* the previous instant, with the rate's central difference */
        float a_hp = dt / (s->tau_hp + dt), a_ev = dt / (s->tau_ev + dt);
        float hx[2], hy[2];
        const qt_vec3_t wn[2] = {w_ref, w_mov};
        const qt_vec3_t r[2] = {s->r_ref, s->r_mov};
        for (int k = 0; k < 2; k++) {
            qt_vec3_t wd = qt_vec3_scale(qt_vec3_sub(wn[k], j->w_prev[k]), 0.5f / dt);
            qt_vec3_t dj = qt_vec3_add(j->f[k], qt_vec3_add(qt_vec3_cross(wd, r[k]), qt_vec3_cross(j->w[k], qt_vec3_cross(j->w[k], r[k]))));
            qt_vec3_t v = qt_quat_rotate(j->q[k], dj); /* in that sensor's own world: gravity on z, unused */
            j->mx[k] += a_hp * (v.x - j->mx[k]), j->my[k] += a_hp * (v.y - j->my[k]);
            hx[k] = v.x - j->mx[k], hy[k] = v.y - j->my[k];
        }
        /* b = Rz(angle) a: the cross and dot of a (reference) and b (moving), energy-weighted */
        j->cr += a_ev * ((hx[0] * hy[1] - hy[0] * hx[1]) - j->cr);
        j->dt_ += a_ev * ((hx[0] * hx[1] + hy[0] * hy[1]) - j->dt_);
        j->ea += a_ev * ((hx[0] * hx[0] + hy[0] * hy[0]) - j->ea);
        j->eb += a_ev * ((hx[1] * hx[1] + hy[1] * hy[1]) - j->eb);
        /* enough acceleration on both sides, and the two coherent (one turned onto the other):
         * noise, or a constraint that does not hold, correlates poorly */
        float energy = sqrtf(j->cr * j->cr + j->dt_ * j->dt_), both = sqrtf(j->ea * j->eb);
        if (both >= s->min_acc * s->min_acc && energy >= s->min_corr * both) {
            /* the measured turn m = (dot, cross) / energy against h's own, c = (cos, sin) of twice
             * h's half angle: the sine of their difference steers (its sign beyond 90 deg), no
             * trigonometric function (the same bits from every libm: the QEMU images match the
             * host's build to the bit) */
            float mx = j->dt_ / energy, my = j->cr / energy, hw = j->h.w, hz = j->h.z;
            float cx = hw * hw - hz * hz, cy = 2 * hw * hz;
            float sn = cx * my - cy * mx, cs = cx * mx + cy * my;
            float tau = j->t_steered < s->t_acq ? s->tau_acq : s->tau;
            float step = (cs >= 0 ? sn : sn >= 0 ? 1.0f : -1.0f) * dt / tau;
            /* h <- Rz(step) h to first order (z (x) h = (-h.z, 0, 0, h.w)), renormalized */
            j->h = qt_quat_normalize(qt_quat_make(hw - 0.5f * step * hz, 0, 0, hz + 0.5f * step * hw));
            j->t_steered += dt;
            j->used++, steered = 1;
        }
    }
    j->w_prev[0] = j->w[0], j->w_prev[1] = j->w[1];
    j->q[0] = q_ref, j->q[1] = q_mov, j->w[0] = w_ref, j->w[1] = w_mov, j->f[0] = f_ref, j->f[1] = f_mov;
    if (j->n < 2) j->n++;
    return steered;
}
