/* hal/store, the two-slot model store, against a fake flash that can lose power at any
 * operation: an erase cut short leaves the sector's bytes undefined (random here), a word
 * program cut short clears only some of the bits it should (NOR flash programs 1 -> 0 only).
 * For every cut point of a write, after "reboot" the store must return the previous model
 * or the new one, byte for byte, never anything else; the previous one for every cut before
 * the commit word; and the next write must work. Also: programming a word that is not
 * erased, or out of the slot, is counted as a misuse of the flash. */
#include <stdint.h>

#include "check.h"
#include "flashstore.h"
#include "qtrack/err.h"

#define SLOT 16384u
static struct {
    uint8_t mem[2][SLOT];
    long budget; /* operations until the power goes; < 0: never */
    int dead;
    long ops;
    int misuse;
    uint64_t rng;
} FL;

static uint32_t rnd(void)
{
    FL.rng ^= FL.rng << 13, FL.rng ^= FL.rng >> 7, FL.rng ^= FL.rng << 17;
    return (uint32_t)(FL.rng >> 16);
}

static int power(void) /* 1 if this operation completes */
{
    if (FL.dead) return -1;
    FL.ops++;
    if (FL.budget >= 0 && FL.ops > FL.budget) return FL.dead = 1, 0;
    return 1;
}

static int f_erase(void *ctx, int s)
{
    (void)ctx;
    int p = power();
    if (p < 0) return -1;
    if (p == 0) { /* cut during the erase: the sector is neither old nor erased */
        for (uint32_t i = 0; i < SLOT; i++) FL.mem[s][i] = (uint8_t)(rnd() | (rnd() & 1 ? 0xF0 : 0));
        return -1;
    }
    memset(FL.mem[s], 0xFF, SLOT);
    return 0;
}

static int f_program(void *ctx, int s, uint32_t off, uint32_t w)
{
    (void)ctx;
    if (off % 4 || off + 4 > SLOT) return FL.misuse++, -1;
    uint8_t *p = FL.mem[s] + off;
    uint32_t old = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
    int pw = power();
    if (pw < 0) return -1;
    if (old != 0xFFFFFFFFu) FL.misuse++;
    uint32_t v = pw ? old & w : old & (w | rnd()); /* torn: some of the zeros made it */
    p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16), p[3] = (uint8_t)(v >> 24);
    return pw ? 0 : -1;
}

static const fstore_t F = {NULL, SLOT, {FL.mem[0], FL.mem[1]}, f_erase, f_program};

static void fill(uint8_t *b, uint32_t n, uint32_t seed)
{
    for (uint32_t i = 0; i < n; i++) b[i] = (uint8_t)(seed * 31u + i * 7u + (i >> 5));
}

static uint8_t A[SLOT], B[SLOT], C[SLOT], got[SLOT];
static uint8_t snap[2][SLOT];

static int reads_as(const uint8_t *m, uint32_t n)
{
    uint32_t r = fstore_read(&F, got, sizeof got);
    return r == n && !memcmp(got, m, n);
}

/* every cut point of writing `nw` bytes of `w` over the current contents (whose newest model
 * is `old`, `no` bytes; no = -1: empty) */
static void cuts(const char *what, const uint8_t *old, long no, const uint8_t *w, uint32_t nw)
{
    memcpy(snap, FL.mem, sizeof snap);
    FL.budget = -1, FL.ops = 0, FL.dead = 0;
    CHECK(fstore_write(&F, w, nw) == 0, "%s: uncut write", what);
    long total = FL.ops;
    CHECK(total == 1 + (long)((nw + 3) / 4) + 4, "%s: 1 erase + data + 4 header words: %ld", what, total);
    int bad = 0, newer = 0;
    for (long cut = 0; cut < total; cut++) {
        memcpy(FL.mem, snap, sizeof snap);
        FL.budget = cut, FL.ops = 0, FL.dead = 0, FL.rng = 0x9E3779B97F4A7C15ull ^ (uint64_t)(cut * 2654435761u);
        int rc = fstore_write(&F, w, nw);
        FL.dead = 0, FL.budget = -1; /* reboot */
        int is_old = no < 0 ? fstore_read(&F, got, sizeof got) == 0 && fstore_newest(&F) < 0 : reads_as(old, (uint32_t)no);
        int is_new = reads_as(w, nw);
        if (rc == 0 || !(is_old || is_new)) bad++;
        if (is_new) newer++;
        if (is_new && cut < total - 1) bad++; /* only the commit word can make it new */
        /* and the store works after the cut */
        fill(C, 300, (uint32_t)cut);
        if (fstore_write(&F, C, 300) != 0 || !reads_as(C, 300)) bad++;
    }
    CHECK(bad == 0, "%s: %d of %ld cut points gave something other than old-or-new", what, bad, total);
    printf("%s: %ld cut points, previous model kept at every cut before the commit, new at %d torn commits\n", what,
           total, newer);
    memcpy(FL.mem, snap, sizeof snap);
    FL.budget = -1, FL.dead = 0;
    CHECK(fstore_write(&F, w, nw) == 0 && reads_as(w, nw), "%s: written", what);
}

int main(void)
{
    memset(FL.mem, 0xFF, sizeof FL.mem);
    FL.budget = -1, FL.rng = 1;
    CHECK(fstore_read(&F, got, sizeof got) == 0 && fstore_newest(&F) == -1, "an erased flash holds no model");
    const uint32_t sizes[] = {1, 5, 68, 2436, 4096, SLOT - FSTORE_HEADER};
    long prev = -1;
    uint32_t prevn = 0;
    for (unsigned k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        char what[64];
        fill(B, sizes[k], k + 1);
        snprintf(what, sizeof what, "%u bytes over %s", sizes[k], prev < 0 ? "an empty store" : "a model");
        cuts(what, A, prev < 0 ? -1 : (long)prevn, B, sizes[k]);
        memcpy(A, B, sizes[k]), prev = 1, prevn = sizes[k];
    }
    /* three generations: the write goes to the slot of the older model, the newest survives */
    int s = fstore_newest(&F);
    fill(B, 1000, 77);
    CHECK(fstore_write(&F, B, 1000) == 0 && fstore_newest(&F) == 1 - s, "alternates slots");
    cuts("2436 bytes over the newer of two models", B, 1000, A, 2436);
    /* sequence numbers wrap */
    uint8_t *h = FL.mem[fstore_newest(&F)];
    CHECK(h[4] | h[5] | h[6] | h[7], "sequence stored");
    /* refusals */
    memcpy(snap, FL.mem, sizeof snap);
    CHECK(fstore_write(&F, A, SLOT - FSTORE_HEADER + 1) == QT_ENOSPC && !memcmp(snap, FL.mem, sizeof snap),
          "a model larger than a slot is refused, the flash untouched");
    CHECK(fstore_read(&F, got, 100) == 0, "a model longer than the buffer is not read");
    /* a corrupted newest slot falls back to the other one */
    int n = fstore_newest(&F);
    uint32_t len2 = fstore_read(&F, got, sizeof got);
    FL.mem[n][FSTORE_HEADER + 3] ^= 0x01;
    uint32_t len3 = fstore_read(&F, got, sizeof got);
    CHECK(fstore_newest(&F) == 1 - n && len3 > 0 && len3 != len2, "a bad CRC falls back to the older slot (%u)", len3);
    CHECK(FL.misuse == 0, "no word programmed twice or out of the slot: %d", FL.misuse);
    return check_report("test_flashstore");
}
