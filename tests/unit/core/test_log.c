/* firmware/core/log.c against a NOR flash that loses power at any operation (the model store's
 * method, tests/unit/hal/test_flashstore.c): a program cut short clears only some bits of its
 * page, an erase cut short leaves random bytes. For sessions of 100,000 samples cut at random
 * operations, every block written before the cut reads back intact (the samples, their stream
 * sequence, times and Q1.14 poses exactly), the log opens again
 * and logs on after it. Also: the packing's bytes per sample, the full log in stop and wrap
 * mode, corrupted and malformed blocks refused. The expected samples come from the generator
 * here, never from the log's own reading of what it wrote. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "../check.h"
#include "qtrack/err.h"
#include "qtrack/crc.h"
#include "qtrack/le.h"
#include "qtrack/log.h"

#define SECTOR 4096u
#define NSECT 512u /* 2 MiB */
static uint8_t flash[NSECT * SECTOR];

static struct {
    long ops, cut_at; /* the cut_at-th program/erase loses power (0: never) */
    int dead;
    uint64_t rng;
} F;

static uint32_t rnd(uint32_t n)
{
    F.rng ^= F.rng << 13, F.rng ^= F.rng >> 7, F.rng ^= F.rng << 17;
    return (uint32_t)(F.rng % n);
}

static int fl_read(void *ctx, uint32_t a, uint8_t *b, uint32_t n)
{
    (void)ctx;
    if (F.dead || a + n > sizeof flash) return -1;
    memcpy(b, flash + a, n);
    return 0;
}

static int cut(void) { return F.cut_at && ++F.ops == F.cut_at ? (F.dead = 1) : 0; }

static int fl_program(void *ctx, uint32_t a, const uint8_t *d, uint32_t n)
{
    (void)ctx;
    if (F.dead || a % QT_LOG_BLOCK || n != QT_LOG_BLOCK || a + n > sizeof flash) return -1;
    for (uint32_t i = 0; i < n; i++)
        if ((flash[a + i] & d[i]) != d[i]) return -1; /* programming cannot set bits: not erased */
    if (cut()) {
        for (uint32_t i = 0; i < n; i++)
            if (rnd(2)) flash[a + i] &= d[i]; /* some bits cleared, some not */
        return -1;
    }
    for (uint32_t i = 0; i < n; i++) flash[a + i] &= d[i];
    return 0;
}

static int fl_erase(void *ctx, uint32_t s)
{
    (void)ctx;
    if (F.dead || s >= NSECT) return -1;
    if (cut()) {
        for (uint32_t i = 0; i < SECTOR; i++) flash[s * SECTOR + i] = rnd(3) ? 0xFF : (uint8_t)rnd(256);
        return -1;
    }
    memset(flash + s * SECTOR, 0xFF, SECTOR);
    return 0;
}

/* the k-th sample of a run: a pose turning steadily (through both signs of w) */
static qt_log_sample_t gen(uint32_t k)
{
    qt_log_sample_t s;
    double a = 0.003 * k, h = a / 2, ax[3] = {0.48, 0.6, 0.64};
    double q[4] = {cos(h), ax[0] * sin(h), ax[1] * sin(h), ax[2] * sin(h)};
    for (int i = 0; i < 4; i++) s.q[i] = (int16_t)lround(q[i] * 16384.0);
    s.t_us = 1000000u + 10000u * k + (k % 7) * 13u; /* 100 Hz with a little jitter */
    s.seq = (uint16_t)k;
    s.margin = (int16_t)(k % 2000 - 1000);
    s.flags = (uint8_t)(0x03 & k);
    return s;
}

/* the index of the valid block with the lowest sequence among nb, found by reading them all
 * (the reader's starting point, which the writer keeps as l.oldest) */
static uint32_t oldest_of(uint32_t nb, uint32_t dflt)
{
    uint32_t best = dflt, bs = 0;
    int have = 0;
    for (uint32_t i = 0; i < nb; i++) {
        qt_log_block_t h;
        if (qt_log_block_check(flash + i * QT_LOG_BLOCK, &h)) continue;
        if (!have || h.seq < bs) best = i, bs = h.seq, have = 1;
    }
    return best;
}

static const qt_log_flash_t FL = {NULL, SECTOR, NSECT, fl_read, fl_program, fl_erase};

/* every valid block of the flash, in sequence order, checked against the generator: the
 * samples (seq = index into the run) of blocks of the session with number `session`.
 * Returns the number of samples, -1 on a mismatch; *maxseq the newest block sequence. */
static long verify(uint16_t session, uint32_t first, uint32_t *maxseq, int *sessions)
{
    static uint8_t seen[NSECT * SECTOR / QT_LOG_BLOCK];
    memset(seen, 0, sizeof seen);
    long n = 0;
    *maxseq = 0, *sessions = 0;
    for (uint32_t i = 0; i < NSECT * SECTOR / QT_LOG_BLOCK; i++) {
        const uint8_t *b = flash + i * QT_LOG_BLOCK;
        qt_log_block_t h;
        if (qt_log_block_check(b, &h)) continue;
        if (h.seq > *maxseq) *maxseq = h.seq;
        if (h.kind == QT_LOG_KIND_SESSION) {
            (*sessions)++;
            qt_log_session_t ss;
            if (qt_log_block_session(b, &ss) || ss.rate_hz != 100 || ss.model_crc != 0xC0FFEEu) return -1;
            continue;
        }
        if (h.session != session) continue;
        qt_log_sample_t out[QT_LOG_PER_BLOCK];
        int c = qt_log_block_samples(b, out);
        for (int k = 0; k < c; k++) {
            uint32_t idx = (out[k].t_us - 1000000u) / 10000u; /* the generator's index, from its time */
            qt_log_sample_t want = gen(idx);
            if (idx < first || out[k].seq != want.seq || out[k].t_us != want.t_us) return -1;
            int okq = 1;
            for (int j = 0; j < 4; j++) okq &= out[k].q[j] == want.q[j];
            if (!okq || out[k].margin != want.margin || out[k].flags != want.flags) return -1;
            n++;
        }
    }
    return n;
}

int main(void)
{
    qt_log_t l;
    qt_log_session_t sess = {0xC0FFEEu, 100, 1, 3};

    /* the packing */
    CHECK(QT_LOG_PER_BLOCK * 13 + 20 + 4 <= QT_LOG_BLOCK, "17 samples fit a block");
    printf("test_log: %.2f bytes a sample, %.3f hours a MiB at 100 Hz\n", (double)QT_LOG_BLOCK / QT_LOG_PER_BLOCK,
           1048576.0 / ((double)QT_LOG_BLOCK / QT_LOG_PER_BLOCK) / 100.0 / 3600.0);

    /* a whole session, no cut: every sample back, times and sequence exact, poses to a step */
    memset(flash, 0xFF, sizeof flash);
    memset(&F, 0, sizeof F), F.rng = 0x2545F4914F6CDD1Du;
    CHECK(qt_log_open(&l, &FL, 0) == 0 && l.used == 0 && l.seq == 1, "an empty log opens");
    CHECK(qt_log_session(&l, &sess, gen(0).t_us) == 0, "session marker");
    for (uint32_t k = 0; k < 100000; k++) {
        qt_log_sample_t s = gen(k);
        if (qt_log_append(&l, &s)) {
            CHECK(0, "append %u", k);
            break;
        }
    }
    CHECK(qt_log_flush(&l) == 0, "flush");
    uint32_t maxseq;
    int sessions;
    CHECK(verify(1, 0, &maxseq, &sessions) == 100000 && sessions == 1, "100,000 samples back");
    /* the times and the sequence, exactly, in block order */
    {
        uint32_t k = 0, bad = 0;
        for (uint32_t i = 0; i < l.next; i++) {
            qt_log_block_t h;
            const uint8_t *b = flash + i * QT_LOG_BLOCK;
            if (qt_log_block_check(b, &h) || h.kind != QT_LOG_KIND_SAMPLES) continue;
            qt_log_sample_t out[QT_LOG_PER_BLOCK];
            int c = qt_log_block_samples(b, out);
            for (int j = 0; j < c; j++, k++) bad += out[j].t_us != gen(k).t_us || out[j].seq != gen(k).seq;
        }
        CHECK(k == 100000 && bad == 0, "times and sequence exact: %u samples, %u wrong", k, bad);
    }

    /* power cuts at random operations: blocks written before the cut intact, the log opens
     * again after it and logs on */
    long total_ops = 100000 / QT_LOG_PER_BLOCK + 1 + 300; /* blocks + the sectors' erases, about */
    for (int trial = 0; trial < 40; trial++) {
        memset(flash, 0xFF, sizeof flash);
        memset(&F, 0, sizeof F), F.rng = 0x9E3779B97F4A7C15u + (uint64_t)trial * 7919u;
        F.cut_at = 2 + (long)rnd((uint32_t)total_ops);
        CHECK(qt_log_open(&l, &FL, 0) == 0 && qt_log_session(&l, &sess, 0) == 0, "trial %d: open", trial);
        long written = 0; /* samples in blocks whose program returned 0 */
        for (uint32_t k = 0; k < 100000; k++) {
            qt_log_sample_t s = gen(k);
            uint32_t before = l.seq;
            int r = qt_log_append(&l, &s);
            if (r) break;
            if (l.seq != before) written = (long)k + 1;
        }
        /* power comes back */
        F.dead = 0, F.cut_at = 0;
        long got = verify(1, 0, &maxseq, &sessions);
        CHECK(got == written, "trial %d (cut at operation %ld): %ld samples back of %ld written before the cut", trial,
              F.ops, got, written);
        qt_log_t l2;
        CHECK(qt_log_open(&l2, &FL, 0) == 0, "trial %d: opens after the cut", trial);
        CHECK(l2.seq == maxseq + 1, "trial %d: the sequence goes on from %u", trial, maxseq);
        CHECK(qt_log_session(&l2, &sess, 5000000u) == 0, "trial %d: a new session", trial);
        for (uint32_t k = 200000; k < 201000; k++) {
            qt_log_sample_t s = gen(k);
            if (qt_log_append(&l2, &s)) {
                CHECK(0, "trial %d: logs on after the power-up", trial);
                break;
            }
        }
        CHECK(qt_log_flush(&l2) == 0, "trial %d: flush", trial);
        uint32_t m2;
        int s2;
        CHECK(verify(1, 0, &m2, &s2) == written, "trial %d: the first session still intact", trial);
        CHECK(verify(2, 200000, &m2, &s2) == 1000 && s2 == 2, "trial %d: the second session's 1000 samples", trial);
        CHECK(l2.oldest == oldest_of(l2.nblocks, l2.next), "trial %d: the oldest block %u (the flash's: %u)", trial, l2.oldest,
              oldest_of(l2.nblocks, l2.next));
    }

    /* full: stop mode refuses and counts, never overwrites; wrap mode drops the oldest sector */
    static const qt_log_flash_t SMALL = {NULL, SECTOR, 4, fl_read, fl_program, fl_erase}; /* 64 blocks */
    memset(flash, 0xFF, sizeof flash);
    memset(&F, 0, sizeof F), F.rng = 1;
    CHECK(qt_log_open(&l, &SMALL, 0) == 0, "small log");
    uint32_t k, refused = 0;
    for (k = 0; k < 64 * 17 + 100; k++) {
        qt_log_sample_t s = gen(k);
        int r = qt_log_append(&l, &s);
        if (r == QT_ENOSPC) refused++;
        else CHECK(r == 0, "append %u: %d", k, r);
    }
    CHECK(qt_log_flush(&l) == QT_ENOSPC, "the last partial block refused too");
    CHECK(l.used == 64 && l.refused == 100 && refused >= 1, "stop mode: 64 blocks kept, 100 samples refused and counted (%u)",
          l.refused);
    CHECK(qt_log_block_check(flash, &(qt_log_block_t){0}) == 0 && qt_le_get32(flash + 4) == 1, "the first block kept");
    CHECK(qt_log_open(&l, &SMALL, 1) == 0, "reopened in wrap mode");
    int oldest_ok = 1;
    for (k = 0; k < 17 * 20; k++) {
        qt_log_sample_t s = gen(100000 + k);
        CHECK(qt_log_append(&l, &s) == 0, "wrap append %u", k);
        oldest_ok &= l.oldest == oldest_of(64, l.next);
    }
    CHECK(oldest_ok, "wrap: the oldest block followed sector by sector as the ring turns");
    {
        uint32_t lo = 0xFFFFFFFFu, hi = 0, valid = 0;
        for (uint32_t i = 0; i < 64; i++) {
            qt_log_block_t h;
            if (qt_log_block_check(flash + i * QT_LOG_BLOCK, &h)) continue;
            valid++, lo = h.seq < lo ? h.seq : lo, hi = h.seq > hi ? h.seq : hi;
        }
        CHECK(hi == 84 && valid == hi - lo + 1 && valid >= 48, "wrap: the newest blocks, contiguous: %u..%u (%u)", lo, hi, valid);
    }

    /* erase: every block gone, the sequence goes on, the log writes from an erased sector */
    {
        uint32_t seq0 = l.seq;
        CHECK(qt_log_erase(&l) == 0 && l.used == 0 && l.samples == 0 && l.oldest == l.next && l.next % 16 == 0,
              "erase: empty, next %u at a sector start", l.next);
        int blank = 1;
        for (uint32_t i = 0; i < 64 * QT_LOG_BLOCK; i++) blank &= flash[i] == 0xFF;
        CHECK(blank, "erase: the flash blank");
        for (k = 0; k < 40; k++) {
            qt_log_sample_t s = gen(300000 + k);
            (void)qt_log_append(&l, &s);
        }
        CHECK(qt_log_flush(&l) == 0 && l.used == 3 && l.samples == 40 && qt_log_newest_seq(&l) == seq0 + 2,
              "after the erase: 3 blocks, 40 samples, sequence %u on", qt_log_newest_seq(&l));
        qt_log_t l3;
        CHECK(qt_log_open(&l3, &SMALL, 1) == 0 && l3.used == 3 && l3.samples == 40 && l3.oldest == oldest_of(64, 0),
              "after the erase: reopens with them, oldest %u", l3.oldest);
    }

    /* bad blocks: any flipped bit is a CRC error; well-formed CRC over bad fields is refused */
    uint8_t b[QT_LOG_BLOCK];
    memcpy(b, flash, sizeof b);
    qt_log_block_t h;
    int flips = 0;
    for (uint32_t i = 0; i < QT_LOG_BLOCK * 8; i += 37) {
        b[i / 8] ^= (uint8_t)(1u << (i % 8));
        flips += qt_log_block_check(b, &h) == QT_E_CRC;
        b[i / 8] ^= (uint8_t)(1u << (i % 8));
    }
    CHECK(flips == (QT_LOG_BLOCK * 8 + 36) / 37, "every flipped bit caught: %d", flips);
    b[16] = 22; /* 22 samples claimed */
    qt_le_put32(b + 252, qt_crc32(0, b, 252));
    CHECK(qt_log_block_check(b, &h) == QT_E_FIELD, "count past 21 refused");
    memset(b, 0xFF, sizeof b);
    CHECK(qt_log_block_check(b, &h) != 0, "an erased page is no block");
    /* blocks from outside (a flash, the link) with a good CRC over random fields: accepted only
     * when every field is in range, decoded within the block (ASan build: no read past it) */
    int accepted = 0, wrong = 0;
    for (int it = 0; it < 20000; it++) {
        for (uint32_t i = 0; i < QT_LOG_BLOCK; i++) b[i] = (uint8_t)rnd(256);
        qt_le_put16(b, QT_LOG_MAGIC), b[2] = 1;
        b[3] = (uint8_t)rnd(4), b[16] = (uint8_t)rnd(24);
        if (rnd(2)) b[17] = b[18] = b[19] = 0;
        qt_le_put32(b + 252, qt_crc32(0, b, 252));
        int ok = qt_log_block_check(b, &h) == 0;
        int want = (b[3] == 1 && b[16] >= 1 && b[16] <= 17) || (b[3] == 2 && b[16] == 0);
        want = want && !b[17] && !b[18] && !b[19];
        qt_log_sample_t out[QT_LOG_PER_BLOCK];
        int n = ok ? qt_log_block_samples(b, out) : 0;
        accepted += ok, wrong += ok != want || n > (int)QT_LOG_PER_BLOCK || (ok && h.kind == 1 && n != h.count);
    }
    CHECK(wrong == 0 && accepted > 100, "random fields under a good CRC: %d accepted, %d judged wrongly", accepted, wrong);
    static const qt_log_flash_t ODD = {NULL, 1000, 4, fl_read, fl_program, fl_erase};
    CHECK(qt_log_open(&l, &ODD, 0) == QT_EINVAL, "a sector not a multiple of the block refused");
    return check_report("test_log");
}
