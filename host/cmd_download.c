/* qtrack download: the device's sample log back over the link (docs/log.md, proto.h LOG). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd.h"
#include "link.h"
#include "opt.h"
#include "out.h"
#include "qtrack/crc.h"
#include "qtrack/err.h"
#include "qtrack/le.h"
#include "qtrack/log.h"
#include "stream.h"

static const char help[] =
    "usage: qtrack download [-d DEVICE] [--list] [--session N] [-o LOG.csv] [--erase]\n"
    "\n"
    "Reads back the sample log the device recorded on its own (qtrack record, the button held\n"
    "2 s, or recording at power-up: qtrack config --log-powerup on), every block's CRC-32\n"
    "checked: a bad block is named and skipped, the rest kept. The log holds sessions (one per\n"
    "start of recording); the CSV has the columns of qtrack stream,\n"
    "t,seq,qw,qx,qy,qz,inside,margin_deg,flags, and the session's number last. t is the\n"
    "device's time (s) as the stream shows it.\n"
    "  --list         the sessions in the log: start, length, samples, model CRC, rate, mode,\n"
    "                 calibration, bad blocks (reads only the blocks' headers)\n"
    "  --session N    only session N (default: every session)\n"
    "  -o LOG.csv     where the samples go (written whole at the end). An interrupted download\n"
    "                 (Ctrl-C, a lost link) keeps what it read in LOG.csv.part, and the same\n"
    "                 command continues from there\n"
    "  --erase        after a complete copy of the whole log with every block verified, erase\n"
    "                 it on the device (refused with --session, while the device records, with\n"
    "                 bad blocks, or when the log changed since it was read)\n"
    "\n" HOST_DEVICE_HELP;

static volatile sig_atomic_t stop_flag;
static void on_sig(int s) { (void)s, stop_flag = 1; }

typedef struct {
    uint32_t idx;
    int8_t state; /* 0 valid, 1 erased, else its qt_err_t */
    qt_log_block_t h;
} hdr_t;

typedef struct {
    uint16_t num;
    uint32_t first, last;   /* positions in the header walk */
    uint32_t blocks, samples, bad;
    uint32_t t0_us, t_last_us;
    int marker;
    qt_log_session_t m;
} sess_t;

typedef struct {
    host_link_t *l;
    qt_proto_log_t info;
    uint32_t count;    /* blocks from the oldest to the newest, ring order */
    hdr_t *h;
    sess_t *s;
    uint32_t ns;
    uint32_t bad, order; /* blocks that failed their check, out of order (erased ones are skipped) */
    double t_start;
} dl_t;

static int log_set(dl_t *d, const qt_proto_log_req_t *q)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_enc_log_req(q, rep);
    return host_link_set(d->l, rep);
}

static int log_get(dl_t *d, qt_proto_log_t *r)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    if (host_link_get(d->l, QT_PROTO_ID_LOG, rep)) return QT_EIO;
    return qt_proto_dec_log(rep, sizeof rep, r) ? QT_E_FIELD : 0;
}

/* the summary; its last error names a refusal */
static int get_info(dl_t *d, qt_proto_log_t *r)
{
    qt_proto_log_req_t q = {QT_PROTO_LOG_INFO, 0, 0, 0, 0};
    if (log_set(d, &q) || log_get(d, r) || r->view != QT_PROTO_LOGV_INFO) return QT_EIO;
    return 0;
}

static void progress(const char *what, uint32_t done, uint32_t total, double t0, int force)
{
    static double last;
    double now = host_mono_s();
    int tty = isatty(2);
    if (!force && now - last < (tty ? 0.25 : 10.0)) return;
    last = now;
    fprintf(stderr, "%s%s: block %u of %u (%.0f%%), %.1f s%s", tty ? "\r" : "", what, done, total,
            total ? 100.0 * done / total : 100.0, now - t0, tty && !force ? "   " : "\n");
}

/* the headers of every block from the oldest: sessions, bad and out-of-order blocks */
static int walk_headers(dl_t *d)
{
    d->h = calloc(d->count + 1, sizeof *d->h);
    if (!d->h) return QT_ENOMEM;
    qt_proto_log_req_t q = {QT_PROTO_LOG_READ, 1, d->info.oldest, 0, 0};
    if (log_set(d, &q)) return QT_EIO;
    for (uint32_t k = 0; k < d->count && !stop_flag; k += 2) {
        qt_proto_log_t r;
        uint32_t want = (d->info.oldest + k) % d->info.nblocks;
        if (log_get(d, &r) || r.view != QT_PROTO_LOGV_HEADERS || r.index != want) return QT_EIO;
        for (uint32_t j = 0; j < 2 && k + j < d->count; j++) {
            hdr_t *h = &d->h[k + j];
            h->idx = (want + j) % d->info.nblocks, h->state = (int8_t)r.data[21 * j];
            if (!h->state && qt_log_header(r.data + 21 * j + 1, &h->h)) h->state = QT_E_FIELD;
        }
        progress("reading the headers", k, d->count, d->t_start, 0);
    }
    if (stop_flag) return QT_EINVAL;
    /* sessions: consecutive valid blocks of one session number, sequence increasing */
    d->s = calloc(d->count + 1, sizeof *d->s);
    if (!d->s) return QT_ENOMEM;
    int have = 0;
    uint32_t last_seq = 0;
    sess_t *cur = NULL;
    for (uint32_t k = 0; k < d->count; k++) {
        hdr_t *h = &d->h[k];
        if (h->state == 1) continue; /* an erased page: nothing there */
        if (h->state) {
            d->bad++;
            if (cur) cur->bad++;
            fprintf(stderr, "qtrack download: block %u (flash %u bytes in): %s: skipped\n", h->idx,
                    h->idx * QT_LOG_BLOCK, h->state == QT_E_CRC ? "CRC-32 mismatch" : qt_err_str(h->state));
            continue;
        }
        if (have && (int32_t)(h->h.seq - last_seq) <= 0) {
            d->order++, h->state = QT_E_FIELD;
            fprintf(stderr, "qtrack download: block %u out of order (sequence %u after %u): skipped\n", h->idx, h->h.seq,
                    last_seq);
            continue;
        }
        have = 1, last_seq = h->h.seq;
        if (!cur || cur->num != h->h.session) {
            cur = &d->s[d->ns++];
            cur->num = h->h.session, cur->first = k, cur->t0_us = h->h.t0_us;
        }
        cur->last = k, cur->blocks++, cur->samples += h->h.count;
        if (h->h.kind == QT_LOG_KIND_SAMPLES) cur->t_last_us = h->h.t0_us;
    }
    return 0;
}

/* one whole block from where the last READ left the device */
static int read_block(dl_t *d, uint32_t idx, uint8_t b[QT_LOG_BLOCK])
{
    for (int p = 0; p < QT_PROTO_LOG_PARTS; p++) {
        qt_proto_log_t r;
        if (log_get(d, &r) || r.view != QT_PROTO_LOGV_BLOCK || r.index != idx || r.part != p) return QT_EIO;
        uint32_t off = (uint32_t)p * QT_PROTO_LOG_PART;
        memcpy(b + off, r.data, p == QT_PROTO_LOG_PARTS - 1 ? QT_LOG_BLOCK - off : QT_PROTO_LOG_PART);
    }
    return 0;
}

static const char part_magic[8] = {'Q', 'T', 'D', 'L', 'P', 'R', 'T', '1'};

/* what an interrupted download kept: the blocks of [from, to] read so far, verified against the
 * device's copy of the last one; the number of blocks kept (0: none or a stale file) */
static uint32_t resume(dl_t *d, const char *part, uint32_t from, uint32_t to, uint8_t *blocks)
{
    FILE *f = fopen(part, "rb");
    if (!f) return 0;
    uint8_t hd[20], rec[4 + QT_LOG_BLOCK];
    uint32_t n = 0;
    if (fread(hd, 1, sizeof hd, f) == sizeof hd && !memcmp(hd, part_magic, 8) && qt_le_get32(hd + 8) == d->info.nblocks &&
        qt_le_get32(hd + 12) == from && qt_le_get32(hd + 16) == to)
        while (n <= to - from && fread(rec, 1, sizeof rec, f) == sizeof rec && qt_le_get32(rec) == from + n)
            memcpy(blocks + (size_t)n * QT_LOG_BLOCK, rec + 4, QT_LOG_BLOCK), n++;
    fclose(f);
    if (!n) return 0;
    uint8_t now[QT_LOG_BLOCK];
    uint32_t k = from + n - 1;
    qt_proto_log_req_t q = {QT_PROTO_LOG_READ, 0, d->h[k].idx, 0, 0};
    if (log_set(d, &q) || read_block(d, d->h[k].idx, now) || memcmp(now, blocks + (size_t)(n - 1) * QT_LOG_BLOCK, sizeof now)) {
        fprintf(stderr, "qtrack download: %s is from a log the device no longer holds: starting again\n", part);
        return 0;
    }
    fprintf(stderr, "qtrack download: continuing an interrupted download: %u of %u blocks already read (%s)\n", n,
            to - from + 1, part);
    return n;
}

static void print_sessions(const dl_t *d, FILE *f)
{
    fprintf(f, "%-8s %-10s %-10s %-9s %-8s %-9s %-5s %-4s %-11s %s\n", "session", "start_s", "length_s", "samples", "model",
            "", "rate", "mode", "calibration", "bad");
    for (uint32_t i = 0; i < d->ns; i++) {
        const sess_t *s = &d->s[i];
        char model[16] = "-", rate[12] = "?", cal[16] = "?";
        const char *mode = "?";
        if (s->marker) {
            if (s->m.model_crc) snprintf(model, sizeof model, "%08x", s->m.model_crc);
            snprintf(rate, sizeof rate, "%u", s->m.rate_hz);
            mode = host_mode_name(s->m.mode);
            snprintf(cal, sizeof cal, "%s%s%s%s", s->m.calib_parts ? "" : "none", s->m.calib_parts & 1 ? "g" : "",
                     s->m.calib_parts & 2 ? "a" : "", s->m.calib_parts & 4 ? "m" : "");
        }
        fprintf(f, "%-8u %-10.3f %-10.3f %-9u %-18s %-5s %-4s %-11s %u%s\n", s->num, s->t0_us * 1e-6,
                (double)(uint32_t)(s->t_last_us - s->t0_us) * 1e-6, s->samples, model, rate, mode, cal, s->bad,
                s->marker ? "" : "  (its start marker is lost: settings unknown)");
    }
}

/* the session markers' contents (their blocks are read whole for it: one per session) */
static int read_markers(dl_t *d)
{
    for (uint32_t i = 0; i < d->ns; i++) {
        const hdr_t *h = &d->h[d->s[i].first];
        if (h->h.kind != QT_LOG_KIND_SESSION) continue;
        uint8_t b[QT_LOG_BLOCK];
        qt_log_block_t bh;
        qt_proto_log_req_t q = {QT_PROTO_LOG_READ, 0, h->idx, 0, 0};
        if (log_set(d, &q) || read_block(d, h->idx, b)) return QT_EIO;
        d->s[i].marker = qt_log_block_check(b, &bh) == 0 && qt_log_block_session(b, &d->s[i].m) == 0;
    }
    return 0;
}

int cmd_download(int argc, char **argv)
{
    const char *dev = NULL, *out = NULL;
    int list = 0, erase = 0, session = -1;
    const host_opt_t opts[] = {HOST_STR("--device", "-d", &dev), HOST_STR("--output", "-o", &out),
                               HOST_FLAG("--list", NULL, &list), HOST_FLAG("--erase", NULL, &erase),
                               HOST_INT("--session", &session, 0, 65535), HOST_OPT_END};
    host_cmd_t c = {.cmd = "download", .help = help, .opts = opts};
    int prc = host_opt_parse(&c, argc, argv);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (!list && !out) {
        fprintf(stderr, "qtrack download: where to? (-o LOG.csv, or --list for the sessions)\n");
        return 2;
    }
    if (erase && session >= 0) {
        fprintf(stderr, "qtrack download: --erase erases the whole log, so it needs the whole log copied: drop --session\n");
        return 2;
    }
    if (out && host_out_check(out, NULL, 0, "qtrack download")) return 2;
    signal(SIGINT, on_sig), signal(SIGTERM, on_sig), signal(SIGHUP, on_sig);
    int orc;
    dl_t d;
    memset(&d, 0, sizeof d);
    d.l = host_link_open_for("download", dev, &orc);
    if (!d.l) return orc;
    int rc = 1;
    uint8_t *blocks = NULL, old_bits = QT_PROTO_STREAM_ORIENT;
    int bits_set = 0;
    FILE *pf = NULL;
    char part[4096 + 8];
    snprintf(part, sizeof part, "%s.part", out ? out : "");
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_info_t in;
    if (host_link_get(d.l, QT_PROTO_ID_INFO, rep) || qt_proto_dec_info(rep, sizeof rep, &in)) {
        fprintf(stderr, "qtrack download: %s does not answer (%s): is it a qtrack device?\n", dev ? dev : "the USB device",
                host_link_error(d.l));
        goto done;
    }
    if (get_info(&d, &d.info)) {
        fprintf(stderr, "qtrack download: %s (%s) does not answer the LOG report (%s): firmware older than the log?\n",
                in.board, dev ? dev : "USB", host_link_error(d.l));
        goto done;
    }
    if (!(d.info.flags & QT_PROTO_LOGF_PRESENT)) {
        fprintf(stderr, "qtrack download: %s has no sample log\n", in.board);
        goto done;
    }
    d.count = !d.info.used ? 0 : (d.info.next + d.info.nblocks - d.info.oldest) % d.info.nblocks;
    if (d.info.used && !d.count) d.count = d.info.nblocks; /* full ring */
    fprintf(stderr, "qtrack download: %s: %u samples in %u blocks of %u (sessions %u..%u)%s\n", in.board, d.info.samples,
            d.info.used, d.info.nblocks, d.info.first_session, d.info.last_session,
            d.info.flags & QT_PROTO_LOGF_RECORDING ? ", recording" : "");
    if (!d.count) {
        fprintf(stderr, "qtrack download: the log is empty: nothing %s\n", list ? "to list" : "written");
        rc = 0;
        goto done;
    }
    /* the stream off while the log travels (as it was afterwards): nothing to queue meanwhile */
    if (host_stream_bits(d.l, "download", 0, &old_bits)) goto done;
    bits_set = 1;
    d.t_start = host_mono_s();
    int e = walk_headers(&d);
    if (e || read_markers(&d)) {
        if (stop_flag) fprintf(stderr, "\nqtrack download: interrupted while reading the headers\n");
        else fprintf(stderr, "\nqtrack download: reading the log's headers failed: %s\n",
                     e == QT_ENOMEM ? "out of memory" : host_link_error(d.l));
        goto done;
    }
    progress("reading the headers", d.count, d.count, d.t_start, 1);
    if (list) {
        print_sessions(&d, stdout);
        rc = 0;
        goto done;
    }
    uint32_t from = 0, to = d.count - 1, want_samples = d.info.samples;
    if (session >= 0) {
        uint32_t i = 0;
        while (i < d.ns && d.s[i].num != session) i++;
        if (i == d.ns) {
            fprintf(stderr, "qtrack download: session %d is not in the log (", session);
            if (d.ns) fprintf(stderr, "it holds sessions %u..%u: qtrack download --list)\n", d.s[0].num, d.s[d.ns - 1].num);
            else fprintf(stderr, "it holds no session)\n");
            rc = 2;
            goto done;
        }
        from = d.s[i].first, to = d.s[i].last, want_samples = d.s[i].samples;
    }
    blocks = malloc((size_t)(to - from + 1) * QT_LOG_BLOCK);
    if (!blocks) {
        fprintf(stderr, "qtrack download: out of memory for %u blocks\n", to - from + 1);
        goto done;
    }
    uint32_t got = resume(&d, part, from, to, blocks);
    if (!(pf = fopen(part, got ? "ab" : "wb"))) {
        fprintf(stderr, "qtrack download: %s: %s\n", part, strerror(errno));
        goto done;
    }
    if (!got) {
        uint8_t hd[20];
        memcpy(hd, part_magic, 8), qt_le_put32(hd + 8, d.info.nblocks), qt_le_put32(hd + 12, from), qt_le_put32(hd + 16, to);
        if (fwrite(hd, 1, sizeof hd, pf) != sizeof hd) goto write_fail;
    }
    double t_blocks = host_mono_s();
    uint32_t read_now = 0;
    /* the blocks whose header was bad are read too: a header can fail where the block
     * would not, and the CRC of the whole block decides */
    if (from + got <= to) {
        qt_proto_log_req_t q = {QT_PROTO_LOG_READ, 0, d.h[from + got].idx, 0, 0};
        if (log_set(&d, &q)) {
            fprintf(stderr, "qtrack download: the device refused to read its log: %s\n", host_link_error(d.l));
            goto done;
        }
    }
    for (uint32_t k = from + got; k <= to && !stop_flag; k++) {
        uint8_t *b = blocks + (size_t)(k - from) * QT_LOG_BLOCK;
        if (read_block(&d, d.h[k].idx, b)) {
            fprintf(stderr, "\nqtrack download: reading block %u failed (%s): %u of %u blocks kept in %s; the same command "
                            "continues\n", d.h[k].idx, host_link_error(d.l), k - from, to - from + 1, part);
            goto done;
        }
        uint8_t rec[4];
        qt_le_put32(rec, k);
        if (fwrite(rec, 1, 4, pf) != 4 || fwrite(b, 1, QT_LOG_BLOCK, pf) != QT_LOG_BLOCK || fflush(pf)) goto write_fail;
        read_now++;
        progress("downloading", k - from + 1, to - from + 1, t_blocks, 0);
    }
    if (stop_flag) {
        fprintf(stderr, "\nqtrack download: interrupted: %u of %u blocks kept in %s; the same command continues\n",
                got + read_now, to - from + 1, part);
        goto done;
    }
    double dt = host_mono_s() - t_blocks;
    progress("downloading", to - from + 1, to - from + 1, t_blocks, 1);
    if (fclose(pf)) {
        pf = NULL;
        goto write_fail;
    }
    pf = NULL;

    /* the CSV: every sample of the blocks that pass their CRC, times unwrapped per session */
    host_out_t o = {0};
    if (host_out_open(&o, out)) goto done;
    fputs("t,seq,qw,qx,qy,qz,inside,margin_deg,flags,session\n", o.f);
    uint32_t bad = 0, samples = 0, wraps = 0, last_t = 0;
    int cur = -1;
    for (uint32_t k = from; k <= to; k++) {
        const uint8_t *b = blocks + (size_t)(k - from) * QT_LOG_BLOCK;
        qt_log_block_t h;
        int ce = qt_log_block_check(b, &h);
        if (ce) {
            int blank = 1;
            for (uint32_t i = 0; i < QT_LOG_BLOCK && blank; i++) blank = b[i] == 0xFF;
            if (!blank) bad++;
            if (!blank && !d.h[k].state)
                fprintf(stderr, "qtrack download: block %u: %s: skipped\n", d.h[k].idx,
                        ce == QT_E_CRC ? "CRC-32 mismatch" : qt_err_str(ce));
            continue;
        }
        if (d.h[k].state) { /* out of order (named above), or a header that differed */
            bad++;
            continue;
        }
        if (h.session != cur) cur = h.session, wraps = 0, last_t = h.t0_us;
        qt_log_sample_t sm[QT_LOG_PER_BLOCK];
        int n = qt_log_block_samples(b, sm);
        for (int i = 0; i < n; i++) {
            if (sm[i].t_us < last_t) wraps++;
            last_t = sm[i].t_us;
            host_sample_t hs;
            host_sample_set(&hs, ((double)wraps * 4294967296.0 + sm[i].t_us) * 1e-6, sm[i].seq, sm[i].q, sm[i].margin,
                            sm[i].flags);
            host_stream_row(o.f, &hs, h.session);
            samples++;
        }
    }
    if (host_out_commit(&o)) goto done;
    (void)unlink(part);
    uint32_t nb = to - from + 1;
    fprintf(stderr, "qtrack download: %u samples of %u session%s in %u blocks to %s; %u bad block%s skipped; %u blocks read "
                    "now in %.2f s (%.0f samples/s, %.1f kB/s)\n",
            samples, session >= 0 ? 1 : d.ns, session >= 0 || d.ns == 1 ? "" : "s", nb, out, bad, bad == 1 ? "" : "s",
            read_now, dt, dt > 0 ? read_now * (double)QT_LOG_PER_BLOCK / dt : 0, dt > 0 ? read_now * 0.256 / dt : 0);
    rc = 0;
    if (samples != want_samples && !bad)
        fprintf(stderr, "qtrack download: the device counted %u samples, the blocks hold %u\n", want_samples, samples), rc = 1;
    if (erase) {
        if (bad || d.bad || d.order || samples != d.info.samples) {
            fprintf(stderr, "qtrack download: not erased: %u blocks failed their check (the device keeps them; "
                            "qtrack download --list names them)\n", bad + d.bad + d.order);
            rc = 1;
            goto done;
        }
        qt_proto_log_req_t q = {QT_PROTO_LOG_ERASE, 0, 0, d.info.newest_seq, d.info.used};
        int r = log_set(&d, &q);
        qt_proto_log_t after;
        int ok = get_info(&d, &after) == 0;
        if (r || !ok || after.used) {
            fprintf(stderr, "qtrack download: the device did not erase its log: %s\n",
                    r < 0 || !ok ? host_link_error(d.l) : qt_err_str(after.last_error));
            rc = 1;
        } else {
            fprintf(stderr, "qtrack download: the log is erased (%u blocks of %u free)\n", after.nblocks, after.nblocks);
        }
    }
    goto done;
write_fail:
    fprintf(stderr, "qtrack download: %s: %s\n", part, strerror(errno));
done:
    if (pf) fclose(pf);
    if (bits_set) (void)host_stream_bits(d.l, "download", old_bits, NULL);
    free(blocks), free(d.h), free(d.s);
    host_link_close(d.l);
    return rc;
}
