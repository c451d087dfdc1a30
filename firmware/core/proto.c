/* qtrack link protocol: report encoding and checking, model upload, COBS (proto.h). */
#include "qtrack/proto.h"

#include <string.h>

#include "qtrack/crc.h"
#include "qtrack/le.h"
#include "qtrack/err.h"
#include "qtrack/log.h"

/* the last part of a log block on the link */
enum { LOG_LAST = QT_LOG_BLOCK - (QT_PROTO_LOG_PARTS - 1) * QT_PROTO_LOG_PART };

uint16_t qt_proto_crc16(const uint8_t *p, size_t n)
{
    uint16_t c = 0xFFFF;
    while (n--) {
        c ^= (uint16_t)(*p++ << 8);
        for (int b = 0; b < 8; b++) c = (uint16_t)(c & 0x8000 ? (c << 1) ^ 0x1021 : c << 1);
    }
    return c;
}


static int begin(uint8_t *out, uint8_t id)
{
    memset(out, 0, QT_PROTO_REPORT_LEN);
    out[0] = id;
    return 0;
}

static int finish(uint8_t *out)
{
    qt_le_put16(out + 62, qt_proto_crc16(out, 62));
    return QT_PROTO_REPORT_LEN;
}

/* length, ID, CRC, and zero bytes in [zero_from, 62) */
static int check(const uint8_t *in, size_t len, uint8_t id, int zero_from)
{
    if (!in || len != QT_PROTO_REPORT_LEN) return QT_E_LEN;
    if (in[0] != id) return QT_E_ID;
    if (qt_le_get16(in + 62) != qt_proto_crc16(in, 62)) return QT_E_CRC;
    for (int i = zero_from; i < 62; i++)
        if (in[i]) return QT_E_FIELD;
    return QT_OK;
}

/* a unit quaternion in Q1.14: |q|^2 = 2^28 (+- rounding) */
static int unit14(const int16_t q[4])
{
    int32_t n2 = 0;
    for (int i = 0; i < 4; i++) n2 += (int32_t)q[i] * q[i];
    return n2 >= (1 << 28) - (1 << 18) && n2 <= (1 << 28) + (1 << 18);
}

/* ---- 0x01 samples ---- */

int qt_proto_enc_samples(const qt_proto_samples_t *r, uint8_t *out)
{
    if (r->count < 1 || r->count > QT_PROTO_SAMPLES_MAX) return QT_E_FIELD;
    begin(out, QT_PROTO_ID_SAMPLES);
    out[1] = r->count;
    qt_le_put16(out + 2, r->seq);
    qt_le_put32(out + 4, r->t0_us);
    qt_le_put16(out + 8, r->status);
    for (int k = 0; k < r->count; k++) {
        uint8_t *p = out + 10 + 13 * k;
        qt_le_put16(p, r->s[k].dt_us);
        for (int i = 0; i < 4; i++) qt_le_put16(p + 2 + 2 * i, (uint16_t)r->s[k].q[i]);
        qt_le_put16(p + 10, (uint16_t)r->s[k].margin);
        p[12] = r->s[k].flags;
    }
    return finish(out);
}

int qt_proto_dec_samples(const uint8_t *in, size_t len, qt_proto_samples_t *r)
{
    int e = check(in, len, QT_PROTO_ID_SAMPLES, 62);
    if (e) return e;
    uint8_t n = in[1];
    if (n < 1 || n > QT_PROTO_SAMPLES_MAX) return QT_E_FIELD;
    for (int i = 10 + 13 * n; i < 62; i++)
        if (in[i]) return QT_E_FIELD;
    qt_proto_samples_t t;
    memset(&t, 0, sizeof t);
    t.count = n;
    t.seq = qt_le_get16(in + 2);
    t.t0_us = qt_le_get32(in + 4);
    t.status = qt_le_get16(in + 8);
    uint16_t prev = 0;
    for (int k = 0; k < n; k++) {
        const uint8_t *p = in + 10 + 13 * k;
        t.s[k].dt_us = qt_le_get16(p);
        for (int i = 0; i < 4; i++) t.s[k].q[i] = (int16_t)qt_le_get16(p + 2 + 2 * i);
        t.s[k].margin = (int16_t)qt_le_get16(p + 10);
        t.s[k].flags = p[12];
        if (!unit14(t.s[k].q)) return QT_E_FIELD; /* times increase: */
        if ((k > 0 && t.s[k].dt_us <= prev) || (k == 0 && t.s[k].dt_us != 0))
            return QT_E_FIELD;
        prev = t.s[k].dt_us;
    }
    *r = t;
    return QT_OK;
}

/* ---- 0x02 raw ---- */

int qt_proto_enc_raw(const qt_proto_raw_t *r, uint8_t *out)
{
    if (r->count < 1 || r->count > QT_PROTO_RAW_MAX) return QT_E_FIELD;
    begin(out, QT_PROTO_ID_RAW);
    out[1] = r->count;
    qt_le_put16(out + 2, r->seq);
    qt_le_put32(out + 4, r->t0_us);
    for (int k = 0; k < r->count; k++) {
        uint8_t *p = out + 8 + 20 * k;
        qt_le_put16(p, r->s[k].dt_us);
        for (int i = 0; i < 3; i++) {
            qt_le_put16(p + 2 + 2 * i, (uint16_t)r->s[k].g[i]);
            qt_le_put16(p + 8 + 2 * i, (uint16_t)r->s[k].a[i]);
            qt_le_put16(p + 14 + 2 * i, (uint16_t)r->s[k].m[i]);
        }
    }
    return finish(out);
}

int qt_proto_dec_raw(const uint8_t *in, size_t len, qt_proto_raw_t *r)
{
    int e = check(in, len, QT_PROTO_ID_RAW, 48);
    if (e) return e;
    uint8_t n = in[1];
    if (n < 1 || n > QT_PROTO_RAW_MAX) return QT_E_FIELD;
    for (int i = 8 + 20 * n; i < 48; i++)
        if (in[i]) return QT_E_FIELD;
    qt_proto_raw_t t;
    memset(&t, 0, sizeof t);
    t.count = n, t.seq = qt_le_get16(in + 2), t.t0_us = qt_le_get32(in + 4);
    for (int k = 0; k < n; k++) {
        const uint8_t *p = in + 8 + 20 * k;
        t.s[k].dt_us = qt_le_get16(p);
        if ((k == 0 && t.s[k].dt_us) || (k > 0 && t.s[k].dt_us <= t.s[k - 1].dt_us)) return QT_E_FIELD;
        for (int i = 0; i < 3; i++) {
            t.s[k].g[i] = (int16_t)qt_le_get16(p + 2 + 2 * i);
            t.s[k].a[i] = (int16_t)qt_le_get16(p + 8 + 2 * i);
            t.s[k].m[i] = (int16_t)qt_le_get16(p + 14 + 2 * i);
        }
    }
    *r = t;
    return QT_OK;
}

/* ---- 0x03 segments ---- */

int qt_proto_enc_segments(const qt_proto_segments_t *r, uint8_t *out)
{
    if (r->count < 1 || r->count > QT_PROTO_SEGMENTS_MAX) return QT_E_FIELD;
    begin(out, QT_PROTO_ID_SEGMENTS);
    out[1] = r->count;
    qt_le_put16(out + 2, r->seq);
    qt_le_put32(out + 4, r->t0_us);
    for (int k = 0; k < r->count; k++) {
        uint8_t *p = out + 8 + 20 * k;
        qt_le_put16(p, r->s[k].dt_us);
        for (int i = 0; i < 4; i++)
            qt_le_put16(p + 2 + 2 * i, (uint16_t)r->s[k].q_ref[i]), qt_le_put16(p + 10 + 2 * i, (uint16_t)r->s[k].q_mov[i]);
        p[18] = r->s[k].flags_ref, p[19] = r->s[k].flags_mov;
    }
    return finish(out);
}

int qt_proto_dec_segments(const uint8_t *in, size_t len, qt_proto_segments_t *r)
{
    int e = check(in, len, QT_PROTO_ID_SEGMENTS, 48);
    if (e) return e;
    uint8_t n = in[1];
    if (n < 1 || n > QT_PROTO_SEGMENTS_MAX) return QT_E_FIELD;
    for (int i = 8 + 20 * n; i < 48; i++)
        if (in[i]) return QT_E_FIELD;
    qt_proto_segments_t t;
    memset(&t, 0, sizeof t);
    t.count = n, t.seq = qt_le_get16(in + 2), t.t0_us = qt_le_get32(in + 4);
    /* sensor flags only: the model's bits belong to the SAMPLES report */
    const uint8_t sensor_bits = (uint8_t) ~(QT_PROTO_F_INSIDE | QT_PROTO_F_MODEL);
    for (int k = 0; k < n; k++) {
        const uint8_t *p = in + 8 + 20 * k;
        t.s[k].dt_us = qt_le_get16(p);
        if ((k == 0 && t.s[k].dt_us) || (k > 0 && t.s[k].dt_us <= t.s[k - 1].dt_us)) return QT_E_FIELD;
        for (int i = 0; i < 4; i++)
            t.s[k].q_ref[i] = (int16_t)qt_le_get16(p + 2 + 2 * i), t.s[k].q_mov[i] = (int16_t)qt_le_get16(p + 10 + 2 * i);
        t.s[k].flags_ref = p[18], t.s[k].flags_mov = p[19];
        if (!unit14(t.s[k].q_ref) || !unit14(t.s[k].q_mov) || (t.s[k].flags_ref & ~sensor_bits) ||
            (t.s[k].flags_mov & ~sensor_bits))
            return QT_E_FIELD;
    }
    *r = t;
    return QT_OK;
}

/* ---- 0x20 info ---- */

static void put_str(uint8_t *p, const char *s, int n)
{
    int i = 0;
    for (; i < n && s && s[i]; i++) p[i] = (uint8_t)s[i];
}

/* printable ASCII then NUL padding */
static int get_str(const uint8_t *p, int n, char *out)
{
    int i = 0;
    for (; i < n && p[i]; i++) {
        if (p[i] < 0x20 || p[i] > 0x7E) return QT_E_FIELD;
        out[i] = (char)p[i];
    }
    out[i] = '\0';
    for (; i < n; i++)
        if (p[i]) return QT_E_FIELD;
    return 0;
}

int qt_proto_enc_info(const qt_proto_info_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_INFO);
    out[1] = r->proto, out[2] = r->fw[0], out[3] = r->fw[1], out[4] = r->fw[2], out[5] = r->mode;
    qt_le_put16(out + 6, r->rate_hz);
    qt_le_put16(out + 8, r->max_rate_hz);
    put_str(out + 10, r->board, 16);
    put_str(out + 26, r->imu, 12);
    put_str(out + 38, r->serial, 16);
    out[54] = r->stream, out[55] = r->flags;
    return finish(out);
}

int qt_proto_dec_info(const uint8_t *in, size_t len, qt_proto_info_t *r)
{
    int e = check(in, len, QT_PROTO_ID_INFO, 56);
    if (e) return e;
    qt_proto_info_t t;
    memset(&t, 0, sizeof t);
    t.proto = in[1], t.fw[0] = in[2], t.fw[1] = in[3], t.fw[2] = in[4], t.mode = in[5];
    t.rate_hz = qt_le_get16(in + 6), t.max_rate_hz = qt_le_get16(in + 8);
    t.stream = in[54], t.flags = in[55];
    if (get_str(in + 10, 16, t.board) || get_str(in + 26, 12, t.imu) || get_str(in + 38, 16, t.serial) ||
        t.mode > QT_PROTO_MODE_9D || t.stream > QT_PROTO_STREAM_ALL ||
        (t.flags & ~(QT_PROTO_INFO_FIXED | QT_PROTO_INFO_TWO_IMU)))
        return QT_E_FIELD;
    *r = t;
    return QT_OK;
}

/* ---- 0x21 config ---- */

int qt_proto_mount_ok(const int8_t m[9])
{
    int det = 0;
    for (int i = 0; i < 3; i++) {
        int nr = 0, nc = 0;
        for (int j = 0; j < 3; j++) {
            if (m[3 * i + j] < -1 || m[3 * i + j] > 1) return 0;
            nr += m[3 * i + j] != 0, nc += m[3 * j + i] != 0;
        }
        if (nr != 1 || nc != 1) return 0;
    }
    for (int j = 0; j < 3; j++) /* expansion along the first row */
        det += m[j] * (m[3 + (j + 1) % 3] * m[6 + (j + 2) % 3] - m[3 + (j + 2) % 3] * m[6 + (j + 1) % 3]);
    return det == 1;
}

int qt_proto_enc_config(const qt_proto_config_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_CONFIG);
    qt_le_put16(out + 1, r->rate_hz);
    out[3] = r->mode, out[4] = r->stream;
    for (int i = 0; i < 9; i++) out[5 + i] = (uint8_t)r->mount[i];
    out[14] = r->log;
    out[15] = r->ref;
    for (int i = 0; i < 9; i++) out[16 + i] = (uint8_t)r->ref_mount[i];
    for (int i = 0; i < 6; i++) qt_le_put16(out + 25 + 2 * i, (uint16_t)r->joint_mm[i]);
    return finish(out);
}

int qt_proto_dec_config(const uint8_t *in, size_t len, qt_proto_config_t *r)
{
    int e = check(in, len, QT_PROTO_ID_CONFIG, 37);
    if (e) return e;
    qt_proto_config_t t = {qt_le_get16(in + 1), in[3], in[4], QT_PROTO_MOUNT_IDENTITY, in[14], in[15], {0}, {0}};
    for (int i = 0; i < 6; i++) t.joint_mm[i] = (int16_t)qt_le_get16(in + 25 + 2 * i);
    int ref_zero = 1;
    for (int i = 0; i < 9; i++) {
        t.mount[i] = (int8_t)in[5 + i], t.ref_mount[i] = (int8_t)in[16 + i];
        ref_zero &= !t.ref_mount[i];
    }
    if (t.rate_hz < 1 || t.rate_hz > QT_PROTO_MAX_RATE_HZ || t.mode > QT_PROTO_MODE_9D ||
        t.stream > QT_PROTO_STREAM_ALL || !qt_proto_mount_ok(t.mount) ||
        t.log > (QT_PROTO_LOG_WRAP | QT_PROTO_LOG_POWERUP) || t.ref > 1 ||
        !(qt_proto_mount_ok(t.ref_mount) || (ref_zero && !t.ref)))
        return QT_E_FIELD;
    *r = t;
    return QT_OK;
}

/* ---- 0x22 tare ---- */

int qt_proto_enc_tare(const qt_proto_tare_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_TARE);
    out[1] = r->op;
    for (int i = 0; i < 4; i++) qt_le_put32(out + 2 + 4 * i, (uint32_t)r->q[i]);
    return finish(out);
}

int qt_proto_dec_tare(const uint8_t *in, size_t len, qt_proto_tare_t *r)
{
    int e = check(in, len, QT_PROTO_ID_TARE, 18);
    if (e) return e;
    qt_proto_tare_t t;
    memset(&t, 0, sizeof t);
    t.op = in[1];
    for (int i = 0; i < 4; i++) t.q[i] = (int32_t)qt_le_get32(in + 2 + 4 * i);
    if (t.op > QT_PROTO_TARE_HEADING) return QT_E_FIELD;
    if (t.op == QT_PROTO_TARE_HEADING) { /* a unit quaternion: |q|^2 = 2^60 within 2^-10 */
        int64_t n2 = 0;
        for (int i = 0; i < 4; i++) n2 += ((int64_t)t.q[i] * t.q[i]) >> 4;
        int64_t one = (int64_t)1 << 56, tol = one >> 10;
        if (n2 < one - tol || n2 > one + tol) return QT_E_FIELD;
    }
    *r = t;
    return QT_OK;
}

/* ---- 0x23 model ---- */

int qt_proto_enc_model(const qt_proto_model_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_MODEL);
    out[1] = r->op;
    if (r->op == QT_PROTO_MODEL_BEGIN) {
        qt_le_put32(out + 2, r->total);
        qt_le_put32(out + 6, r->crc32);
    } else if (r->op == QT_PROTO_MODEL_CHUNK) {
        if (r->len < 1 || r->len > QT_PROTO_CHUNK_MAX) return QT_E_FIELD;
        qt_le_put32(out + 2, r->offset);
        out[6] = r->len;
        memcpy(out + 7, r->data, r->len);
    } else if (r->op != QT_PROTO_MODEL_COMMIT && r->op != QT_PROTO_MODEL_ABORT) {
        return QT_E_FIELD;
    }
    return finish(out);
}

int qt_proto_dec_model(const uint8_t *in, size_t len, qt_proto_model_t *r)
{
    int e = check(in, len, QT_PROTO_ID_MODEL, 62);
    if (e) return e;
    qt_proto_model_t t;
    memset(&t, 0, sizeof t);
    t.op = in[1];
    int used;
    switch (t.op) {
    case QT_PROTO_MODEL_BEGIN:
        t.total = qt_le_get32(in + 2), t.crc32 = qt_le_get32(in + 6), used = 10;
        if (t.total == 0) return QT_E_FIELD;
        break;
    case QT_PROTO_MODEL_CHUNK:
        t.offset = qt_le_get32(in + 2), t.len = in[6], used = 7 + t.len;
        if (t.len < 1 || t.len > QT_PROTO_CHUNK_MAX) return QT_E_FIELD;
        memcpy(t.data, in + 7, t.len);
        break;
    case QT_PROTO_MODEL_COMMIT:
    case QT_PROTO_MODEL_ABORT: used = 2; break;
    default: return QT_E_FIELD;
    }
    for (int i = used; i < 62; i++)
        if (in[i]) return QT_E_FIELD;
    *r = t;
    return QT_OK;
}

int qt_proto_enc_model_state(const qt_proto_model_state_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_MODEL);
    out[1] = r->state;
    qt_le_put32(out + 2, r->received);
    qt_le_put32(out + 6, r->expected);
    qt_le_put32(out + 10, r->active_crc);
    qt_le_put32(out + 14, r->active_len);
    out[18] = (uint8_t)r->last_error;
    return finish(out);
}

int qt_proto_dec_model_state(const uint8_t *in, size_t len, qt_proto_model_state_t *r)
{
    int e = check(in, len, QT_PROTO_ID_MODEL, 19);
    if (e) return e;
    qt_proto_model_state_t t = {in[1], qt_le_get32(in + 2), qt_le_get32(in + 6), qt_le_get32(in + 10), qt_le_get32(in + 14), (int8_t)in[18]};
    if (t.state > QT_PROTO_UP_RECEIVING || t.received > t.expected) return QT_E_FIELD;
    *r = t;
    return QT_OK;
}

/* ---- 0x24 record, 0x25 status, 0x26 boot ---- */

int qt_proto_enc_record(const qt_proto_record_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_RECORD);
    out[1] = r->op ? r->op : r->state;
    qt_le_put32(out + 2, r->stored);
    qt_le_put32(out + 6, r->capacity);
    return finish(out);
}

int qt_proto_dec_record(const uint8_t *in, size_t len, qt_proto_record_t *r)
{
    int e = check(in, len, QT_PROTO_ID_RECORD, 10);
    if (e) return e;
    qt_proto_record_t t = {in[1], in[1], qt_le_get32(in + 2), qt_le_get32(in + 6)};
    if (t.op > QT_PROTO_REC_CLEAR || t.stored > t.capacity) return QT_E_FIELD;
    *r = t;
    return QT_OK;
}

/* ---- 0x28 log ---- */

int qt_proto_enc_log_req(const qt_proto_log_req_t *r, uint8_t *out)
{
    if (r->op < QT_PROTO_LOG_INFO || r->op > QT_PROTO_LOG_ERASE || r->what > 1) return QT_E_FIELD;
    begin(out, QT_PROTO_ID_LOG);
    out[1] = r->op;
    if (r->op == QT_PROTO_LOG_READ) qt_le_put32(out + 2, r->index), out[6] = r->what;
    if (r->op == QT_PROTO_LOG_ERASE) qt_le_put32(out + 2, r->newest_seq), qt_le_put32(out + 6, r->used);
    return finish(out);
}

int qt_proto_dec_log_req(const uint8_t *in, size_t len, qt_proto_log_req_t *r)
{
    int e = check(in, len, QT_PROTO_ID_LOG, 10);
    if (e) return e;
    qt_proto_log_req_t t = {in[1], 0, 0, 0, 0};
    if (t.op == QT_PROTO_LOG_INFO) {
        for (int i = 2; i < 10; i++)
            if (in[i]) return QT_E_FIELD;
    } else if (t.op == QT_PROTO_LOG_READ) {
        t.index = qt_le_get32(in + 2), t.what = in[6];
        if (t.what > 1 || in[7] || in[8] || in[9]) return QT_E_FIELD;
    } else if (t.op == QT_PROTO_LOG_ERASE) {
        t.newest_seq = qt_le_get32(in + 2), t.used = qt_le_get32(in + 6);
    } else {
        return QT_E_FIELD;
    }
    *r = t;
    return QT_OK;
}

int qt_proto_enc_log(const qt_proto_log_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_LOG);
    out[1] = r->view;
    switch (r->view) {
    case QT_PROTO_LOGV_INFO:
        qt_le_put32(out + 2, r->nblocks), qt_le_put32(out + 6, r->used), qt_le_put32(out + 10, r->samples);
        qt_le_put32(out + 14, r->oldest), qt_le_put32(out + 18, r->next), qt_le_put32(out + 22, r->newest_seq);
        qt_le_put16(out + 26, r->first_session), qt_le_put16(out + 28, r->last_session);
        qt_le_put32(out + 30, r->refused), qt_le_put32(out + 34, r->errors);
        out[38] = r->flags, out[39] = (uint8_t)r->last_error;
        break;
    case QT_PROTO_LOGV_BLOCK:
    case QT_PROTO_LOGV_HEADERS: {
        int n = r->view == QT_PROTO_LOGV_BLOCK ? (r->part == QT_PROTO_LOG_PARTS - 1 ? LOG_LAST : QT_PROTO_LOG_PART)
                                               : 21 * r->n;
        if (r->view == QT_PROTO_LOGV_BLOCK ? r->part >= QT_PROTO_LOG_PARTS : r->n < 1 || r->n > 2) return QT_E_FIELD;
        qt_le_put32(out + 2, r->index);
        out[6] = r->view == QT_PROTO_LOGV_BLOCK ? r->part : r->n;
        memcpy(out + 7, r->data, (size_t)n);
        break;
    }
    default: return QT_E_FIELD;
    }
    return finish(out);
}

int qt_proto_dec_log(const uint8_t *in, size_t len, qt_proto_log_t *r)
{
    int e = check(in, len, QT_PROTO_ID_LOG, 59);
    if (e) return e;
    qt_proto_log_t t;
    memset(&t, 0, sizeof t);
    t.view = in[1];
    int zero_from = 59;
    if (t.view == QT_PROTO_LOGV_INFO) {
        t.nblocks = qt_le_get32(in + 2), t.used = qt_le_get32(in + 6), t.samples = qt_le_get32(in + 10);
        t.oldest = qt_le_get32(in + 14), t.next = qt_le_get32(in + 18), t.newest_seq = qt_le_get32(in + 22);
        t.first_session = qt_le_get16(in + 26), t.last_session = qt_le_get16(in + 28);
        t.refused = qt_le_get32(in + 30), t.errors = qt_le_get32(in + 34);
        t.flags = in[38], t.last_error = (int8_t)in[39];
        zero_from = 40;
        if (t.flags > 7 || t.used > t.nblocks || (t.nblocks && (t.oldest >= t.nblocks || t.next >= t.nblocks)) ||
            t.samples > t.used * QT_LOG_PER_BLOCK)
            return QT_E_FIELD;
    } else if (t.view == QT_PROTO_LOGV_BLOCK) {
        t.index = qt_le_get32(in + 2), t.part = in[6];
        if (t.part >= QT_PROTO_LOG_PARTS) return QT_E_FIELD;
        int n = t.part == QT_PROTO_LOG_PARTS - 1 ? LOG_LAST : QT_PROTO_LOG_PART;
        memcpy(t.data, in + 7, (size_t)n);
        zero_from = 7 + n;
    } else if (t.view == QT_PROTO_LOGV_HEADERS) {
        t.index = qt_le_get32(in + 2), t.n = in[6];
        if (t.n < 1 || t.n > 2) return QT_E_FIELD;
        memcpy(t.data, in + 7, 21u * t.n);
        zero_from = 7 + 21 * t.n;
    } else {
        return QT_E_FIELD;
    }
    for (int i = zero_from; i < 62; i++)
        if (in[i]) return QT_E_FIELD;
    *r = t;
    return QT_OK;
}

int qt_proto_enc_status(const qt_proto_status_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_STATUS);
    for (int k = 0; k < QT_PROTO_NSTATUS; k++) qt_le_put32(out + 1 + 4 * k, r->c[k]);
    return finish(out);
}

int qt_proto_dec_status(const uint8_t *in, size_t len, qt_proto_status_t *r)
{
    int e = check(in, len, QT_PROTO_ID_STATUS, 1 + 4 * QT_PROTO_NSTATUS);
    if (e) return e;
    for (int k = 0; k < QT_PROTO_NSTATUS; k++) r->c[k] = qt_le_get32(in + 1 + 4 * k);
    return QT_OK;
}

int qt_proto_enc_boot(uint8_t *out)
{
    begin(out, QT_PROTO_ID_BOOT);
    qt_le_put32(out + 1, QT_PROTO_BOOT_MAGIC);
    return finish(out);
}

int qt_proto_dec_boot(const uint8_t *in, size_t len)
{
    int e = check(in, len, QT_PROTO_ID_BOOT, 5);
    if (e) return e;
    return qt_le_get32(in + 1) == QT_PROTO_BOOT_MAGIC ? QT_OK : QT_E_FIELD;
}

/* ---- HID sensor input ---- */

int qt_proto_enc_sensor_input(const int16_t q[4], uint8_t state, uint8_t event, uint8_t *out)
{
    /* Q1.14 -> units of 1e-8, order x, y, z, w: v * 1e8 / 2^14 = v * 6103.515625 */
    out[0] = QT_PROTO_SENSOR_INPUT_ID;
    out[1] = state;
    out[2] = event;
    static const int order[4] = {1, 2, 3, 0};
    for (int i = 0; i < 4; i++) {
        int64_t v = ((int64_t)q[order[i]] * 100000000 + (q[order[i]] >= 0 ? 8192 : -8192)) / 16384;
        qt_le_put32(out + 3 + 4 * i, (uint32_t)(int32_t)v);
    }
    return QT_PROTO_SENSOR_INPUT_LEN;
}

/* ---- model upload ---- */

void qt_proto_upload_init(qt_proto_upload_t *u, uint8_t *stage, uint32_t cap)
{
    memset(u, 0, sizeof *u);
    u->stage = stage;
    u->cap = cap;
}

static int up_fail(qt_proto_upload_t *u, int e, int abort_upload)
{
    u->last_error = (int8_t)e;
    u->bad++;
    if (abort_upload) u->receiving = 0;
    return e;
}

int qt_proto_upload_step(qt_proto_upload_t *u, const qt_proto_model_t *m)
{
    switch (m->op) {
    case QT_PROTO_MODEL_BEGIN:
        if (m->total > u->cap) return up_fail(u, QT_E_UP_SIZE, 1);
        u->expected = m->total, u->crc32 = m->crc32, u->received = 0, u->receiving = 1;
        u->last_error = 0;
        return 0;
    case QT_PROTO_MODEL_CHUNK:
        if (!u->receiving) return up_fail(u, QT_E_UP_STATE, 0);
        if (m->offset != u->received) return up_fail(u, QT_E_UP_ORDER, 0); /* resend from received */
        if (m->len > u->expected - u->received) return up_fail(u, QT_E_UP_SIZE, 1);
        memcpy(u->stage + u->received, m->data, m->len);
        u->received += m->len;
        return 0;
    case QT_PROTO_MODEL_COMMIT:
        if (!u->receiving) return up_fail(u, QT_E_UP_STATE, 0);
        if (u->received != u->expected) return up_fail(u, QT_E_UP_INCOMPLETE, 1);
        u->receiving = 0;
        if (qt_crc32(0, u->stage, u->expected) != u->crc32) return up_fail(u, QT_E_UP_CRC, 1);
        return 1;
    case QT_PROTO_MODEL_ABORT:
        u->receiving = 0;
        return 0;
    }
    return up_fail(u, QT_E_FIELD, 0);
}

/* ---- COBS ---- */

/* ---- 0x27 calibration ---- */

const uint8_t qt_proto_cal_gyro_off[6] = {1, 2, 3, 5, 6, 7};

int qt_proto_calib_check(const qt_proto_calib_t *c)
{
    if (c->version != QT_PROTO_CALIB_VERSION) return QT_E_CAL_VERSION;
    if (c->parts & ~(QT_PROTO_CAL_GYRO | QT_PROTO_CAL_ACC | QT_PROTO_CAL_MAG | QT_PROTO_CAL_AXES)) return QT_E_CAL_RANGE;
    for (int i = 0; i < 3; i++) {
        if (c->gyro_bias[i] < -3500 || c->gyro_bias[i] > 3500 || c->acc_offset[i] < -2000 || c->acc_offset[i] > 2000 ||
            c->acc_scale[i] < -20000 || c->acc_scale[i] > 20000 || c->mag_hard[i] < -30000 || c->mag_hard[i] > 30000 ||
            c->gyro_diag[i] < -20000 || c->gyro_diag[i] > 20000)
            return QT_E_CAL_RANGE;
    }
    if (c->parts & QT_PROTO_CAL_MAG) {
        const int16_t *m = c->mag_soft;
        for (int i = 0; i < 9; i++)
            if (m[i] < -31948 || m[i] > 31948) return QT_E_CAL_RANGE; /* +-3.9 */
        int64_t det = 0; /* Q6.39 */
        for (int j = 0; j < 3; j++)
            det += (int64_t)m[j] * ((int64_t)m[3 + (j + 1) % 3] * m[6 + (j + 2) % 3] -
                                    (int64_t)m[3 + (j + 2) % 3] * m[6 + (j + 1) % 3]);
        if (det < (1ll << 37) || det > (1ll << 41)) return QT_E_CAL_RANGE; /* 0.25 .. 4 */
    }
    return QT_OK;
}

static void put3(uint8_t *p, const int16_t *v, int n)
{
    for (int i = 0; i < n; i++) qt_le_put16(p + 2 * i, (uint16_t)v[i]);
}

static void get3(const uint8_t *p, int16_t *v, int n)
{
    for (int i = 0; i < n; i++) v[i] = (int16_t)qt_le_get16(p + 2 * i);
}

int qt_proto_enc_calib(const qt_proto_calib_t *r, uint8_t *out)
{
    begin(out, QT_PROTO_ID_CALIB);
    out[1] = r->version, out[2] = r->parts;
    put3(out + 3, r->gyro_bias, 3), put3(out + 9, r->acc_offset, 3), put3(out + 15, r->acc_scale, 3);
    put3(out + 21, r->mag_hard, 3), put3(out + 27, r->mag_soft, 9);
    out[45] = (uint8_t)r->last_error;
    out[46] = r->sensor;
    put3(out + 47, r->gyro_diag, 3);
    for (int i = 0; i < 6; i++) out[53 + i] = (uint8_t)r->gyro_off[i];
    for (int i = 0; i < 3; i++) out[59 + i] = (uint8_t)r->acc_cross[i];
    return finish(out);
}

int qt_proto_dec_calib(const uint8_t *in, size_t len, qt_proto_calib_t *r)
{
    int e = check(in, len, QT_PROTO_ID_CALIB, 62);
    if (e) return e;
    qt_proto_calib_t t;
    memset(&t, 0, sizeof t);
    t.version = in[1], t.parts = in[2];
    get3(in + 3, t.gyro_bias, 3), get3(in + 9, t.acc_offset, 3), get3(in + 15, t.acc_scale, 3);
    get3(in + 21, t.mag_hard, 3), get3(in + 27, t.mag_soft, 9);
    t.last_error = (int8_t)in[45];
    t.sensor = in[46];
    get3(in + 47, t.gyro_diag, 3);
    for (int i = 0; i < 6; i++) t.gyro_off[i] = (int8_t)in[53 + i];
    for (int i = 0; i < 3; i++) t.acc_cross[i] = (int8_t)in[59 + i];
    if (t.sensor > 1) return QT_E_FIELD;
    /* a part not held is zero on the wire */
    if (!(t.parts & QT_PROTO_CAL_AXES))
        for (int i = 47; i < 62; i++)
            if (in[i]) return QT_E_FIELD;
    if ((e = qt_proto_calib_check(&t)) != QT_OK) return e;
    *r = t;
    return QT_OK;
}
