/* Decoding the sample stream on the host, and the model upload (stream.h). */
#define _POSIX_C_SOURCE 200809L
#include "stream.h"

#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "qtrack/crc.h"
#include "qtrack/err.h"
#include "qtrack/quat.h"

double host_mono_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

void host_stream_init(host_stream_t *s, FILE *log, int what)
{
    memset(s, 0, sizeof *s);
    s->log = log;
    s->raw = (what & HOST_STREAM_RAW) != 0, s->seg = (what & HOST_STREAM_SEG) != 0;
    if (log)
        fprintf(log, "t,seq,%sqw,qx,qy,qz,inside,margin_deg,flags%s\n", s->raw ? "gx,gy,gz,ax,ay,az,mx,my,mz," : "",
                s->seg ? ",tw,tx,ty,tz,uw,ux,uy,uz,flags_ref,flags_mov" : "");
}

void host_stream_row(FILE *f, const host_sample_t *hs, long session)
{
    fprintf(f, "%.6f,%u,", hs->t, hs->seq);
    if (hs->has_raw)
        fprintf(f, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,", hs->g[0], hs->g[1], hs->g[2], hs->a[0], hs->a[1],
                hs->a[2], hs->m[0], hs->m[1], hs->m[2]);
    fprintf(f, "%.5f,%.5f,%.5f,%.5f,%d,%.3f,%u", hs->q[0], hs->q[1], hs->q[2], hs->q[3], hs->model ? hs->inside : -1,
            hs->margin, hs->flags);
    if (hs->has_seg)
        fprintf(f, ",%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%.5f,%u,%u", hs->qr[0], hs->qr[1], hs->qr[2], hs->qr[3], hs->qm[0],
                hs->qm[1], hs->qm[2], hs->qm[3], hs->fr, hs->fm);
    if (session >= 0) fprintf(f, ",%ld", session);
    fputc('\n', f);
}

void host_sample_set(host_sample_t *hs, double t, uint16_t seq, const int16_t q[4], int16_t margin, uint8_t flags)
{
    memset(hs, 0, sizeof *hs); /* no raw half (has_raw 0) until a join adds it */
    hs->t = t, hs->seq = seq;
    for (int i = 0; i < 4; i++) hs->q[i] = q[i] / 16384.0;
    hs->inside = flags & QT_PROTO_F_INSIDE ? 1 : 0;
    hs->model = flags & QT_PROTO_F_MODEL ? 1 : 0;
    hs->margin = margin / 64.0;
    hs->flags = flags;
}

static void emit(host_stream_t *s, const host_sample_t *hs, host_sample_cb cb, void *ctx)
{
    if (s->log) host_stream_row(s->log, hs, -1);
    if (cb) cb(ctx, hs);
}

/* one part of a joined row (have: 1 orientation, 2 raw, 4 segments); the row goes out when
 * every part asked for is in */
static void join(host_stream_t *s, uint16_t seq, int have, const host_sample_t *part, host_sample_cb cb, void *ctx)
{
    host_join_t *j = &s->join[seq % HOST_JOIN];
    if (j->have && j->seq != seq) s->unjoined++, j->have = 0; /* its other part never came */
    j->seq = seq;
    if (have == 1) j->s = *part;
    else if (have == 2) memcpy(j->g, part->g, sizeof j->g), memcpy(j->a, part->a, sizeof j->a), memcpy(j->m, part->m, sizeof j->m);
    else memcpy(j->qr, part->qr, sizeof j->qr), memcpy(j->qm, part->qm, sizeof j->qm), j->fr = part->fr, j->fm = part->fm;
    j->have |= have;
    int need = 1 | (s->raw ? 2 : 0) | (s->seg ? 4 : 0);
    if (j->have == need) {
        if (s->raw) memcpy(j->s.g, j->g, sizeof j->g), memcpy(j->s.a, j->a, sizeof j->a), memcpy(j->s.m, j->m, sizeof j->m);
        if (s->seg) memcpy(j->s.qr, j->qr, sizeof j->qr), memcpy(j->s.qm, j->qm, sizeof j->qm), j->s.fr = j->fr, j->s.fm = j->fm;
        j->s.has_raw = s->raw, j->s.has_seg = s->seg;
        emit(s, &j->s, cb, ctx);
        j->have = 0;
    }
}

static int seg_report(host_stream_t *s, const uint8_t *rep, host_sample_cb cb, void *ctx)
{
    qt_proto_segments_t r;
    int e = qt_proto_dec_segments(rep, QT_PROTO_REPORT_LEN, &r);
    if (e) {
        s->bad++;
        return e;
    }
    for (int k = 0; k < r.count; k++) {
        host_sample_t h;
        memset(&h, 0, sizeof h);
        for (int i = 0; i < 4; i++) h.qr[i] = r.s[k].q_ref[i] / 16384.0, h.qm[i] = r.s[k].q_mov[i] / 16384.0;
        h.fr = r.s[k].flags_ref, h.fm = r.s[k].flags_mov;
        join(s, (uint16_t)(r.seq + k), 4, &h, cb, ctx);
    }
    return 0;
}

static int raw_report(host_stream_t *s, const uint8_t *rep, host_sample_cb cb, void *ctx)
{
    qt_proto_raw_t r;
    int e = qt_proto_dec_raw(rep, QT_PROTO_REPORT_LEN, &r);
    if (e) {
        s->bad++;
        return e;
    }
    const double gl = QT_PROTO_RAW_GYRO_DPS * QT_RAD_PER_DEG, al = QT_PROTO_RAW_ACCEL_G * QT_PROTO_G0;
    for (int k = 0; k < r.count; k++) {
        host_sample_t h;
        memset(&h, 0, sizeof h);
        for (int i = 0; i < 3; i++)
            h.g[i] = r.s[k].g[i] * gl, h.a[i] = r.s[k].a[i] * al, h.m[i] = r.s[k].m[i] * QT_PROTO_RAW_MAG_UT;
        join(s, (uint16_t)(r.seq + k), 2, &h, cb, ctx);
    }
    return 0;
}

int host_stream_report(host_stream_t *s, const uint8_t *rep, host_sample_cb cb, void *ctx)
{
    if (s->raw && rep[0] == QT_PROTO_ID_RAW) return raw_report(s, rep, cb, ctx);
    if (!s->raw && rep[0] == QT_PROTO_ID_RAW) return 0; /* another tool asked for them */
    if (rep[0] == QT_PROTO_ID_SEGMENTS) return s->seg ? seg_report(s, rep, cb, ctx) : 0;
    qt_proto_samples_t r;
    int e = qt_proto_dec_samples(rep, QT_PROTO_REPORT_LEN, &r);
    if (e) {
        s->bad++;
        return e;
    }
    for (int k = 0; k < r.count; k++) {
        uint16_t seq = (uint16_t)(r.seq + k);
        if (s->n && seq != (uint16_t)(s->last_seq + 1)) s->lost += (uint16_t)(seq - s->last_seq - 1);
        s->last_seq = seq;
        uint32_t t_us = r.t0_us + r.s[k].dt_us;
        if (s->n && t_us < s->last_t_us) s->t_wraps++;
        s->last_t_us = t_us;
        host_sample_t hs;
        host_sample_set(&hs, ((double)s->t_wraps * 4294967296.0 + t_us) * 1e-6, seq, r.s[k].q, r.s[k].margin,
                        r.s[k].flags);
        hs.status = r.status;
        if (!s->n) s->t_first = hs.t;
        s->n++;
        if (hs.model) s->n_model++, s->n_inside += (unsigned long)hs.inside;
        if (hs.flags & QT_PROTO_F_SEGLOST) s->n_seglost++;
        s->last = hs;
        if (s->raw || s->seg) join(s, seq, 1, &hs, cb, ctx);
        else emit(s, &hs, cb, ctx);
    }
    if (s->log) fflush(s->log); /* an unplug loses at most what the OS buffered */
    return 0;
}

void host_stream_warn(host_stream_t *s, uint16_t status, FILE *f)
{
    uint16_t b = status & (QT_PROTO_S_REF_LOST | QT_PROTO_S_MOV_LOST);
    if (b == s->lost_bits) return;
    host_stream_status_end(s, f);
    if (b)
        fprintf(f, "qtrack: the device's %s sensor sends nothing or only refused readings: the pose is not the joint's"
                   " (flag 0x80), the other one streams on, no limit check\n",
                b == (QT_PROTO_S_REF_LOST | QT_PROTO_S_MOV_LOST) ? "reference and moving" : b & QT_PROTO_S_REF_LOST ? "reference" : "moving");
    else
        fprintf(f, "qtrack: both of the device's sensors are back: the joint's pose again\n");
    s->lost_bits = b;
}

void host_stream_status(host_stream_t *s, FILE *f)
{
    double now = host_mono_s();
    if (!s->st_wall) s->st_wall = now, s->st_t = s->t_first, s->st_n = s->n ? 1 : 0, s->st_tty = isatty(fileno(f));
    int tty = s->st_tty;
    if (now - s->st_wall < (tty ? 0.25 : 10.0)) return;
    const host_sample_t *h = &s->last;
    double rate = s->n > s->st_n && h->t > s->st_t ? (double)(s->n - s->st_n) / (h->t - s->st_t) : 0;
    fprintf(f, "%s%8.1f s  %6.0f Hz  lost %lu  q %+.3f %+.3f %+.3f %+.3f  %s%s%s", tty ? "\r" : "", h->t, rate, s->lost,
            h->q[0], h->q[1], h->q[2], h->q[3], !h->model ? "no model" : h->inside ? "inside " : "OUTSIDE",
            h->status & QT_PROTO_S_GYRO_CAL ? "" : "  gyro bias unknown: lay it still", tty ? "   " : "\n");
    fflush(f);
    s->st_wall = now, s->st_t = h->t, s->st_n = s->n, s->st_open = tty;
}

void host_stream_status_end(host_stream_t *s, FILE *f)
{
    if (s->st_open) fputc('\n', f);
    s->st_open = 0;
}

/* The device's reason for refusing an upload step, from the MODEL state it keeps (st NULL:
 * the state could not be read). */
static void say_refusal(const qt_proto_model_state_t *st, const char *step, char *msg, size_t msglen)
{
    if (st && st->last_error)
        snprintf(msg, msglen, "the device refused the upload (%s): %s (error %d); its active model: %u bytes, CRC %08x",
                 step, qt_err_str(st->last_error), st->last_error, st->active_len, st->active_crc);
    else
        snprintf(msg, msglen, "the device refused the upload (%s) without saying why", step);
}

static void refusal(host_link_t *l, const char *step, char *msg, size_t msglen)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_model_state_t st;
    int ok = host_link_get(l, QT_PROTO_ID_MODEL, rep) == 0 && qt_proto_dec_model_state(rep, sizeof rep, &st) == 0;
    say_refusal(ok ? &st : NULL, step, msg, msglen);
}

int host_upload(host_link_t *l, const uint8_t *blob, uint32_t len, char *msg, size_t msglen)
{
    qt_proto_model_t m;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    uint32_t crc = qt_crc32(0, blob, len);
    memset(&m, 0, sizeof m);
    m.op = QT_PROTO_MODEL_BEGIN, m.total = len, m.crc32 = crc;
    qt_proto_enc_model(&m, rep);
    int r = host_link_set(l, rep);
    if (r < 0) {
        snprintf(msg, msglen, "the device did not answer the upload's BEGIN: %s", host_link_error(l));
        return QT_EIO;
    }
    if (r > 0) return refusal(l, "BEGIN", msg, msglen), QT_EINVAL;
    for (uint32_t off = 0; off < len; off += QT_PROTO_CHUNK_MAX) {
        m.op = QT_PROTO_MODEL_CHUNK, m.offset = off;
        m.len = (uint8_t)(len - off < QT_PROTO_CHUNK_MAX ? len - off : QT_PROTO_CHUNK_MAX);
        memcpy(m.data, blob + off, m.len);
        qt_proto_enc_model(&m, rep);
        r = host_link_set(l, rep);
        if (r < 0) {
            snprintf(msg, msglen, "the device did not answer the chunk at %u: %s", off, host_link_error(l));
            return QT_EIO;
        }
        if (r > 0) {
            char step[32];
            snprintf(step, sizeof step, "chunk at %u", off);
            return refusal(l, step, msg, msglen), QT_EINVAL;
        }
    }
    m.op = QT_PROTO_MODEL_COMMIT;
    qt_proto_enc_model(&m, rep);
    r = host_link_set(l, rep);
    if (r < 0) {
        snprintf(msg, msglen, "the device did not answer the COMMIT: %s", host_link_error(l));
        return QT_EIO;
    }
    qt_proto_model_state_t st;
    if (host_link_get(l, QT_PROTO_ID_MODEL, rep) || qt_proto_dec_model_state(rep, sizeof rep, &st)) {
        snprintf(msg, msglen, "cannot read the model state back: %s", host_link_error(l));
        return QT_EIO;
    }
    if (r > 0 || st.active_crc != crc || st.active_len != len) {
        say_refusal(&st, "COMMIT", msg, msglen);
        return QT_EINVAL;
    }
    snprintf(msg, msglen, "%u bytes, CRC %08x read back", len, crc);
    return 0;
}

int host_device_settings(host_link_t *l, const char *cmd, qt_proto_config_t *cf, qt_proto_calib_t *cal)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_config_t c;
    if (host_link_get(l, QT_PROTO_ID_CONFIG, rep) || qt_proto_dec_config(rep, sizeof rep, cf ? cf : &c) ||
        (cal && (host_link_get(l, QT_PROTO_ID_CALIB, rep) || qt_proto_dec_calib(rep, sizeof rep, cal)))) {
        fprintf(stderr, "qtrack %s: cannot read the device's settings: %s\n", cmd, host_link_error(l));
        return QT_EIO;
    }
    return 0;
}

int host_calib_set(host_link_t *l, const qt_proto_calib_t *c, char *msg, size_t msglen)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_calib_t back;
    qt_proto_enc_calib(c, rep);
    int r = host_link_set(l, rep);
    if (r < 0) {
        snprintf(msg, msglen, "the device did not answer: %s", host_link_error(l));
        return QT_EIO;
    }
    int got = host_link_get(l, QT_PROTO_ID_CALIB, rep) == 0 && qt_proto_dec_calib(rep, sizeof rep, &back) == 0;
    if (r > 0) {
        if (got) snprintf(msg, msglen, "the device refused the calibration: %s (error %d); it keeps the one it had",
                          qt_err_str(back.last_error), back.last_error);
        else snprintf(msg, msglen, "the device refused the calibration without saying why");
        return QT_EINVAL;
    }
    /* every field the same, the get-only refusal aside: the two records on the wire compared */
    uint8_t want[QT_PROTO_REPORT_LEN];
    if (got) {
        qt_proto_calib_t sent = *c;
        sent.last_error = back.last_error;
        qt_proto_enc_calib(&sent, want), qt_proto_enc_calib(&back, rep);
    }
    if (!got || memcmp(want, rep, sizeof rep)) {
        snprintf(msg, msglen, got ? "the calibration read back differs from the one sent"
                                  : "the device did not answer the calibration's read-back");
        return QT_EIO;
    }
    return 0;
}

int host_stream_bits(host_link_t *l, const char *cmd, uint8_t bits, uint8_t *old)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_config_t c;
    if (host_device_settings(l, cmd, &c, NULL)) return 1;
    if (old) *old = c.stream;
    if (c.stream == bits) return 0;
    c.stream = bits;
    qt_proto_enc_config(&c, rep);
    if (host_link_set(l, rep)) {
        fprintf(stderr, "qtrack %s: the device does not stream raw readings: %s\n", cmd, host_link_error(l));
        return 1;
    }
    return 0;
}
