/* Two devices as one joint (relative.h). */
#include "relative.h"

#include <math.h>
#include <string.h>

void host_rel_init(host_rel_t *r) { memset(r, 0, sizeof *r); }

void host_rel_push(host_rel_t *r, int seg, double t, double h, qt_quatd_t q, uint16_t seq, uint8_t flags)
{
    /* the offset: the least (host - device) seen, allowed to grow slowly (a device clock that
     * runs slow against the host's); a late report (USB, scheduling) only adds to it, so the
     * minimum is the report that came soonest */
    double o = h - t;
    if (!r->have_off[seg]) r->off[seg] = o, r->have_off[seg] = 1;
    else r->off[seg] = fmin(r->off[seg] + HOST_REL_CREEP * fmax(0, h - r->off_h[seg]), o);
    r->off_h[seg] = h, r->last_h[seg] = h;
    host_rel_sample_t s = {t, 0, q, seq, flags};
    if (seg == 0) {
        if (r->nref == HOST_REL_REF) r->ref0 = (r->ref0 + 1) % HOST_REL_REF, r->nref--;
        if (r->nref && t <= r->ref[(r->ref0 + r->nref - 1) % HOST_REL_REF].t) return; /* not after the last: a restart */
        r->ref[(r->ref0 + r->nref++) % HOST_REL_REF] = s;
    } else {
        if (r->npend == HOST_REL_PEND) r->pend0 = (r->pend0 + 1) % HOST_REL_PEND, r->npend--, r->overflow++;
        r->pend[(r->pend0 + r->npend++) % HOST_REL_PEND] = s;
    }
}

void host_rel_gone(host_rel_t *r, int seg)
{
    if (seg == 0) r->ref_gone = 1;
    else r->mov_gone = 1;
}

static const host_rel_sample_t *ref_at(const host_rel_t *r, size_t k) { return &r->ref[(r->ref0 + k) % HOST_REL_REF]; }

static void finish(host_rel_t *r, host_rel_out_t *o)
{
    if (o->ref_ok && o->mov_ok) {
        qt_quatd_t rel = qt_quatd_normalize(qt_quatd_mul(qt_quatd_conj(o->ref), o->mov));
        if (r->have_prev && qt_quatd_dot(rel, r->prev) < 0) rel = qt_quatd_neg(rel);
        r->prev = rel, r->have_prev = 1;
        o->rel = rel;
    }
}

int host_rel_next(host_rel_t *r, double now, host_rel_out_t *o)
{
    memset(o, 0, sizeof *o);
    if (r->npend) {
        const host_rel_sample_t *p = &r->pend[r->pend0];
        double T = p->t + r->off[1]; /* its instant on the host's clock */
        /* the first reference sample at or after T (the ring is in time order) */
        size_t lo = 0, hi = r->nref;
        while (lo < hi) {
            size_t mid = (lo + hi) / 2;
            if (ref_at(r, mid)->t + r->off[0] < T) lo = mid + 1;
            else hi = mid;
        }
        int after = lo < r->nref;
        if (!after && !r->ref_gone && now - T < HOST_REL_WAIT) return 0; /* the reference has not passed T yet */
        o->t = p->t, o->seq = p->seq, o->mov = p->q, o->mov_ok = 1, o->flags_mov = p->flags;
        const host_rel_sample_t *a = lo ? ref_at(r, lo - 1) : NULL, *b = after ? ref_at(r, lo) : NULL;
        double ta = a ? a->t + r->off[0] : 0, tb = b ? b->t + r->off[0] : 0;
        if (a && b && tb - ta <= 2 * HOST_REL_GAP) { /* between two: slerp */
            double u = tb > ta ? (T - ta) / (tb - ta) : 0;
            o->ref = qt_quatd_slerp(a->q, b->q, u), o->ref_ok = 1, o->flags_ref = a->flags | b->flags;
            o->t_ref = a->t + u * (b->t - a->t);
        } else if (a && T - ta <= HOST_REL_GAP) { /* the newest before, close enough */
            o->ref = a->q, o->ref_ok = 1, o->flags_ref = a->flags, o->t_ref = a->t;
        } else if (b && tb - T <= HOST_REL_GAP) {
            o->ref = b->q, o->ref_ok = 1, o->flags_ref = b->flags, o->t_ref = b->t;
        }
        r->pend0 = (r->pend0 + 1) % HOST_REL_PEND, r->npend--;
        r->last_T = T;
        if (o->ref_ok) r->paired++;
        else r->unpaired++;
        /* reference samples well before this instant are not needed again */
        while (r->nref > 2 && ref_at(r, 1)->t + r->off[0] < T - 1.0) r->ref0 = (r->ref0 + 1) % HOST_REL_REF, r->nref--;
        finish(r, o);
        return 1;
    }
    /* the moving device is gone: the reference alone, each sample once, after the last row */
    while (r->mov_gone && r->nref && (r->paired + r->unpaired) && ref_at(r, 0)->t + r->off[0] <= r->last_T)
        r->ref0 = (r->ref0 + 1) % HOST_REL_REF, r->nref--;
    if (r->mov_gone && r->nref) {
        const host_rel_sample_t *a = ref_at(r, 0);
        o->t = a->t, o->t_ref = a->t, o->seq = a->seq, o->ref = a->q, o->ref_ok = 1, o->flags_ref = a->flags;
        r->ref0 = (r->ref0 + 1) % HOST_REL_REF, r->nref--;
        r->ref_only++;
        return 1;
    }
    return 0;
}
