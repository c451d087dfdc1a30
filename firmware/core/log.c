/* The device's sample log (qtrack/log.h). */
#include "qtrack/log.h"

#include <string.h>

#include "qtrack/crc.h"
#include "qtrack/err.h"
#include "qtrack/le.h"

enum { H_COUNT = 16, H_RECORDS = 20, H_CRC = 252, REC = 13 };

static uint32_t per_sector(const qt_log_t *l) { return l->fl->sector_size / QT_LOG_BLOCK; }

int qt_log_header(const uint8_t b[QT_LOG_HEADER], qt_log_block_t *h)
{
    if (qt_le_get16(b) != QT_LOG_MAGIC || b[2] != 1 || (b[3] != QT_LOG_KIND_SAMPLES && b[3] != QT_LOG_KIND_SESSION) ||
        b[17] || b[18] || b[19])
        return QT_E_FIELD;
    if (b[3] == QT_LOG_KIND_SAMPLES ? b[H_COUNT] < 1 || b[H_COUNT] > QT_LOG_PER_BLOCK : b[H_COUNT] != 0) return QT_E_FIELD;
    h->kind = b[3], h->count = b[H_COUNT];
    h->seq = qt_le_get32(b + 4), h->session = qt_le_get16(b + 8), h->first_seq = qt_le_get16(b + 10);
    h->t0_us = qt_le_get32(b + 12);
    return 0;
}

int qt_log_block_check(const uint8_t b[QT_LOG_BLOCK], qt_log_block_t *h)
{
    if (qt_le_get32(b + H_CRC) != qt_crc32(0, b, H_CRC)) return QT_E_CRC;
    return qt_log_header(b, h);
}

int qt_log_block_samples(const uint8_t b[QT_LOG_BLOCK], qt_log_sample_t out[QT_LOG_PER_BLOCK])
{
    if (b[3] != QT_LOG_KIND_SAMPLES) return 0;
    int n = b[H_COUNT] <= QT_LOG_PER_BLOCK ? b[H_COUNT] : 0;
    uint32_t t = qt_le_get32(b + 12);
    uint16_t seq = qt_le_get16(b + 10);
    for (int k = 0; k < n; k++) {
        const uint8_t *r = b + H_RECORDS + REC * k;
        t += qt_le_get16(r);
        qt_log_sample_t *s = &out[k];
        s->t_us = t, s->seq = (uint16_t)(seq + k);
        for (int i = 0; i < 4; i++) s->q[i] = (int16_t)qt_le_get16(r + 2 + 2 * i);
        s->margin = (int16_t)qt_le_get16(r + 10);
        s->flags = r[12];
    }
    return n;
}

int qt_log_block_session(const uint8_t b[QT_LOG_BLOCK], qt_log_session_t *s)
{
    if (b[3] != QT_LOG_KIND_SESSION) return QT_E_FIELD;
    s->model_crc = qt_le_get32(b + H_RECORDS), s->rate_hz = qt_le_get16(b + H_RECORDS + 4);
    s->mode = b[H_RECORDS + 6], s->calib_parts = b[H_RECORDS + 7];
    return 0;
}

static int read_block(qt_log_t *l, uint32_t i, uint8_t *b)
{
    return l->fl->read(l->fl->ctx, i * QT_LOG_BLOCK, b, QT_LOG_BLOCK) == 0 ? 0 : QT_EIO;
}

static int blank(const uint8_t *b)
{
    for (uint32_t i = 0; i < QT_LOG_BLOCK; i++)
        if (b[i] != 0xFF) return 0;
    return 1;
}

int qt_log_open(qt_log_t *l, const qt_log_flash_t *fl, int wrap)
{
    memset(l, 0, sizeof *l);
    l->fl = fl, l->wrap = wrap;
    if (!fl->sector_size || fl->sector_size % QT_LOG_BLOCK || fl->nsectors < 2 ||
        fl->nsectors > 0xFFFFFFFFu / fl->sector_size)
        return QT_EINVAL;
    l->nblocks = fl->nsectors * per_sector(l);
    uint8_t b[QT_LOG_BLOCK];
    int have = 0;
    uint32_t newest = 0;
    qt_log_block_t nh = {0}, oh = {0};
    for (uint32_t i = 0; i < l->nblocks; i++) {
        qt_log_block_t h;
        if (read_block(l, i, b)) return QT_EIO;
        if (qt_log_block_check(b, &h)) continue;
        l->used++, l->samples += h.count;
        if (!have || (int32_t)(h.seq - nh.seq) > 0) newest = i, nh = h;
        if (!have || (int32_t)(h.seq - oh.seq) < 0) l->oldest = i, oh = h;
        have = 1;
    }
    if (!have) return l->seq = 1, 0;
    l->seq = nh.seq + 1, l->session = nh.session;
    l->next = (newest + 1) % l->nblocks;
    /* a page a cut left half programmed is not written over: the next erased page, or the
     * next sector (erased before its first block) */
    while (l->next % per_sector(l)) {
        if (read_block(l, l->next, b)) return QT_EIO;
        if (blank(b)) break;
        l->next = (l->next + 1) % l->nblocks;
    }
    return 0;
}

/* the valid blocks of the sector that starts at block s, their samples, and whether every
 * byte is erased */
static int valid_in(qt_log_t *l, uint32_t s, uint32_t *n, uint32_t *samples, int *erased)
{
    uint8_t b[QT_LOG_BLOCK];
    *n = *samples = 0, *erased = 1;
    for (uint32_t i = 0; i < per_sector(l); i++) {
        qt_log_block_t h;
        if (read_block(l, s + i, b)) return QT_EIO;
        if (!qt_log_block_check(b, &h)) (*n)++, *samples += h.count;
        if (*erased) *erased = blank(b);
    }
    return 0;
}

static int write_block(qt_log_t *l, uint8_t kind, uint8_t count)
{
    uint8_t *b = l->buf;
    qt_le_put16(b, QT_LOG_MAGIC);
    b[2] = 1, b[3] = kind;
    qt_le_put32(b + 4, l->seq);
    qt_le_put16(b + 8, l->session);
    b[H_COUNT] = count, b[17] = b[18] = b[19] = 0;
    qt_le_put32(b + H_CRC, qt_crc32(0, b, H_CRC));
    if (l->next % per_sector(l) == 0) { /* a new sector: erase it, unless it holds what stop mode keeps */
        uint32_t v, vs;
        int erased;
        if (valid_in(l, l->next, &v, &vs, &erased)) return l->errors++, QT_EIO;
        if (v && !l->wrap) return QT_ENOSPC;
        /* an erased sector is not erased again: an erase costs 45 ms (W25Q) to 2 s (a 128 KiB
         * sector of the STM32F4), during which no sample is taken */
        if (!erased && l->fl->erase(l->fl->ctx, l->next / per_sector(l))) return l->errors++, QT_EIO;
        l->used -= v, l->samples -= vs;
        if (v && l->oldest / per_sector(l) == l->next / per_sector(l)) /* the oldest sector went */
            l->oldest = (l->next + per_sector(l)) % l->nblocks;
    }
    if (!l->used) l->oldest = l->next;
    if (l->fl->program(l->fl->ctx, l->next * QT_LOG_BLOCK, b, QT_LOG_BLOCK)) return l->errors++, QT_EIO;
    l->next = (l->next + 1) % l->nblocks, l->seq++, l->used++, l->samples += count;
    return 0;
}

uint32_t qt_log_newest_seq(const qt_log_t *l) { return l->used ? l->seq - 1 : 0; }

int qt_log_erase(qt_log_t *l)
{
    l->n = 0;
    if (l->used) { /* the sectors from the oldest block's through the one written last */
        uint32_t ps = per_sector(l), ns = l->fl->nsectors;
        uint32_t first = l->oldest / ps, last = (l->next + l->nblocks - 1) % l->nblocks / ps;
        for (uint32_t k = first;; k = (k + 1) % ns) {
            if (l->fl->erase(l->fl->ctx, k)) return l->errors++, QT_EIO;
            if (k == last) break;
        }
    }
    l->used = l->samples = 0;
    l->next -= l->next % per_sector(l); /* an erased sector: written from its first block */
    l->oldest = l->next;
    return 0;
}

int qt_log_flush(qt_log_t *l)
{
    if (!l->n) return 0;
    uint8_t n = l->n;
    l->n = 0;
    int r = write_block(l, QT_LOG_KIND_SAMPLES, n);
    if (r == QT_ENOSPC) l->refused += n;
    return r;
}

int qt_log_session(qt_log_t *l, const qt_log_session_t *s, uint32_t t_us)
{
    int r = qt_log_flush(l);
    if (r) return r;
    l->session++;
    memset(l->buf, 0, sizeof l->buf);
    qt_le_put16(l->buf + 10, 0);
    qt_le_put32(l->buf + 12, t_us);
    qt_le_put32(l->buf + H_RECORDS, s->model_crc);
    qt_le_put16(l->buf + H_RECORDS + 4, s->rate_hz);
    l->buf[H_RECORDS + 6] = s->mode, l->buf[H_RECORDS + 7] = s->calib_parts;
    return write_block(l, QT_LOG_KIND_SESSION, 0);
}

int qt_log_append(qt_log_t *l, const qt_log_sample_t *s)
{
    if (l->n && (uint32_t)(s->t_us - l->last_t) > 0xFFFFu) { /* a gap the 16-bit delta cannot hold */
        int r = qt_log_flush(l);
        if (r && r != QT_ENOSPC) return r;
    }
    if (!l->n) {
        memset(l->buf, 0, sizeof l->buf);
        qt_le_put16(l->buf + 10, s->seq);
        qt_le_put32(l->buf + 12, s->t_us);
        l->last_t = s->t_us;
    }
    uint8_t *r = l->buf + H_RECORDS + REC * l->n;
    qt_le_put16(r, (uint16_t)(s->t_us - l->last_t));
    for (int i = 0; i < 4; i++) qt_le_put16(r + 2 + 2 * i, (uint16_t)s->q[i]);
    qt_le_put16(r + 10, (uint16_t)s->margin);
    r[12] = s->flags;
    l->last_t = s->t_us;
    if (++l->n < QT_LOG_PER_BLOCK) return 0;
    return qt_log_flush(l);
}
