/* qtrack view: the server behind the live page (view.h, docs/view.md). */
#define _GNU_SOURCE /* pthread, strdup, clock_gettime */
#include "view.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <libwebsockets.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "csv.h"
#include "learn.h"
#include "link.h"
#include "poses.h"
#include "qtrack/crc.h"
#include "qtrack/err.h"
#include "relative.h"
#include "stream.h"

/* ---- messages from the page ---- */

long host_view_b64dec(const char *s, size_t n, uint8_t *out, size_t cap)
{
    if (n % 4) return -1;
    size_t o = 0;
    for (size_t i = 0; i < n; i += 4) {
        uint32_t v = 0;
        int pad = 0;
        for (int k = 0; k < 4; k++) {
            char c = s[i + k];
            int d;
            if (c >= 'A' && c <= 'Z') d = c - 'A';
            else if (c >= 'a' && c <= 'z') d = c - 'a' + 26;
            else if (c >= '0' && c <= '9') d = c - '0' + 52;
            else if (c == '+') d = 62;
            else if (c == '/') d = 63;
            else if (c == '=' && i + 4 == n && k >= 2) d = 0, pad++;
            else return -1;
            if (pad && c != '=') return -1; /* data after padding */
            v = v << 6 | (uint32_t)d;
        }
        uint8_t b[3] = {(uint8_t)(v >> 16), (uint8_t)(v >> 8), (uint8_t)v};
        for (int k = 0; k < 3 - pad; k++) {
            if (o >= cap) return -1;
            out[o++] = b[k];
        }
    }
    return (long)o;
}

static int bad(char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int bad(char *err, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
    return QT_EINVAL;
}

int host_view_parse(const char *txt, size_t n, int nsrc, host_view_msg_t *m, uint8_t *blob, size_t cap, char *err,
                    size_t errlen)
{
    static const struct {
        const char *name;
        host_view_op_t op;
        const char *fields; /* the fields it takes besides t: d (source), on (bool), s (number), model */
    } ops[] = {{"tare", HOST_VIEW_TARE, "d"},         {"untare", HOST_VIEW_UNTARE, "d"},
               {"rec", HOST_VIEW_REC, "on"},          {"upload", HOST_VIEW_UPLOAD, "d model"},
               {"pause", HOST_VIEW_PAUSE, "on"},      {"seek", HOST_VIEW_SEEK, "s"}};
    memset(m, 0, sizeof *m);
    if (n > HOST_VIEW_MSG_MAX) return bad(err, errlen, "a message of %zu bytes (at most %d)", n, HOST_VIEW_MSG_MAX);
    const char *end = NULL;
    cJSON *j = cJSON_ParseWithLengthOpts(txt, n, &end, 0);
    int rc = QT_EINVAL;
    while (j && end && end < txt + n && (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n')) end++;
    if (!j || !cJSON_IsObject(j) || end != txt + n) { /* one object and nothing after it */
        bad(err, errlen, "not a JSON object");
        goto out;
    }
    const cJSON *t = cJSON_GetObjectItemCaseSensitive(j, "t");
    if (!cJSON_IsString(t)) {
        bad(err, errlen, "no \"t\" naming what to do");
        goto out;
    }
    size_t k = 0;
    while (k < sizeof ops / sizeof ops[0] && strcmp(ops[k].name, t->valuestring)) k++;
    if (k == sizeof ops / sizeof ops[0]) {
        bad(err, errlen, "unknown message \"%.40s\"", t->valuestring);
        goto out;
    }
    m->op = ops[k].op;
    for (const cJSON *f = j->child; f; f = f->next) {
        if (!f->string) goto junk;
        if (!strcmp(f->string, "t")) continue;
        /* the field must be one the op takes, as a whole word of its list */
        const char *w = strstr(ops[k].fields, f->string);
        size_t fl = strlen(f->string);
        if (!w || (w != ops[k].fields && w[-1] != ' ') || (w[fl] && w[fl] != ' ')) {
            bad(err, errlen, "\"%s\" takes no field \"%.32s\"", ops[k].name, f->string);
            goto out;
        }
        if (!strcmp(f->string, "d")) {
            if (!cJSON_IsNumber(f) || f->valuedouble != floor(f->valuedouble) || f->valuedouble < 0 ||
                f->valuedouble >= nsrc) {
                bad(err, errlen, "\"d\" must be a source number 0..%d", nsrc - 1);
                goto out;
            }
            m->dev = (int)f->valuedouble;
        } else if (!strcmp(f->string, "on")) {
            if (!cJSON_IsBool(f)) {
                bad(err, errlen, "\"on\" must be true or false");
                goto out;
            }
            m->on = cJSON_IsTrue(f);
        } else if (!strcmp(f->string, "s")) {
            if (!cJSON_IsNumber(f) || !isfinite(f->valuedouble) || f->valuedouble < 0 || f->valuedouble > 1e7) {
                bad(err, errlen, "\"s\" must be seconds from the start (0..1e7)");
                goto out;
            }
            m->s = f->valuedouble;
        } else if (!strcmp(f->string, "model")) {
            long got = cJSON_IsString(f) ? host_view_b64dec(f->valuestring, strlen(f->valuestring), blob, cap) : -1;
            if (got <= 0) {
                bad(err, errlen, "\"model\" must be a model file in base64, at most %zu bytes", cap);
                goto out;
            }
            m->len = (size_t)got;
        }
    }
    /* the fields an op needs */
    if ((m->op == HOST_VIEW_REC || m->op == HOST_VIEW_PAUSE) && !cJSON_GetObjectItemCaseSensitive(j, "on")) {
        bad(err, errlen, "\"%s\" needs \"on\"", ops[k].name);
        goto out;
    }
    if (m->op == HOST_VIEW_SEEK && !cJSON_GetObjectItemCaseSensitive(j, "s")) {
        bad(err, errlen, "\"seek\" needs \"s\"");
        goto out;
    }
    if (m->op == HOST_VIEW_UPLOAD && !m->len) {
        bad(err, errlen, "\"upload\" needs \"model\"");
        goto out;
    }
    rc = 0;
    goto out;
junk:
    bad(err, errlen, "not a JSON object");
out:
    cJSON_Delete(j);
    return rc;
}

/* ---- the model's boundary ---- */

long host_view_mesh(const qt_qvol_t *m, int n, uint8_t *faces, size_t cap)
{
    if (n < 2 || n > 255) return 0;
    uint8_t *in = calloc((size_t)n * n * n, 1);
    if (!in) return 0;
#define AT(i, j, k) in[((size_t)(i) * n + (j)) * n + (k)]
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            for (int k = 0; k < n; k++) {
                double v[3] = {-1 + (i + 0.5) * 2.0 / n, -1 + (j + 0.5) * 2.0 / n, -1 + (k + 0.5) * 2.0 / n};
                double r2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                if (r2 >= 1) continue;
                qt_quatd_t q = {sqrt(1 - r2), v[0], v[1], v[2]};
                float mg;
                AT(i, j, k) = (uint8_t)(qt_qvol_check(m, host_pose_f(q), &mg) == 1);
            }
    long nf = 0;
    static const int d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            for (int k = 0; k < n; k++) {
                if (!AT(i, j, k)) continue;
                for (int f = 0; f < 6; f++) {
                    int a = i + d[f][0], b = j + d[f][1], c = k + d[f][2];
                    int other = a >= 0 && a < n && b >= 0 && b < n && c >= 0 && c < n && AT(a, b, c);
                    if (other) continue;
                    if ((size_t)nf < cap) {
                        uint8_t *p = faces + 4 * nf;
                        p[0] = (uint8_t)i, p[1] = (uint8_t)j, p[2] = (uint8_t)k, p[3] = (uint8_t)f;
                    }
                    nf++;
                }
            }
#undef AT
    free(in);
    return nf;
}

/* ---- a growing string ---- */

typedef struct {
    char *p;
    size_t len, cap;
    int oom;
} sb_t;

static void sb_printf(sb_t *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_printf(sb_t *b, const char *fmt, ...)
{
    for (;;) {
        size_t room = b->cap - b->len;
        va_list ap;
        va_start(ap, fmt);
        int w = b->p ? vsnprintf(b->p + b->len, room, fmt, ap) : -1;
        va_end(ap);
        if (b->p && w >= 0 && (size_t)w < room) {
            b->len += (size_t)w;
            return;
        }
        size_t nc = b->cap ? b->cap * 2 : 4096;
        while (w >= 0 && nc < b->len + (size_t)w + 1) nc *= 2;
        char *np = realloc(b->p, nc);
        if (!np) {
            b->oom = 1;
            return;
        }
        b->p = np, b->cap = nc;
    }
}

/* a JSON string's contents (quotes, backslashes, control characters escaped) */
static void sb_str(sb_t *b, const char *s)
{
    sb_printf(b, "\"");
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') sb_printf(b, "\\%c", c);
        else if (c < 0x20) sb_printf(b, "\\u%04x", c);
        else sb_printf(b, "%c", c);
    }
    sb_printf(b, "\"");
}

/* ---- sources ---- */

typedef struct {
    double t;       /* s, device time (a replay: the log's t) */
    double wall;    /* s, CLOCK_REALTIME when the tool had it */
    float q[4];
    float margin;   /* deg */
    uint16_t seq;
    int8_t inside;  /* -1 no model */
    uint8_t flags;
} vsample_t;

#define RING 8192 /* samples kept for the pages: 8 s at 1 kHz (a page behind by more skips ahead) */
#define NOTES 32 /* notes waiting for a page (more are dropped: counted in its bad_msgs) */

typedef struct view view_t;

typedef struct {
    int id;
    char name[160];
    view_t *v;
    pthread_t th;
    int started;
    /* under v->mu */
    vsample_t ring[RING];
    uint64_t head;                /* samples ever pushed */
    unsigned long n, lost, bad, viol, host_checked;
    double rate, dev_t, rate_t0;  /* rate: samples per second of device time over the last second */
    unsigned long rate_n0;
    char mode[8], cal[64];
    char mount[16];               /* the body's axes as the chip's, "+x+y+z" (CONFIG's mount matrix) */
    int last_inside;              /* for the violations: -1 unknown */
    int ended;
    char err[200];
    /* requests for the source's thread (under v->mu) */
    int want_tare, want_untare, want_upload;
    int rec_want, rec_on;         /* recording asked / running */
    char rec_path[512];
    unsigned long rec_rows;
    /* a device */
    host_link_t *link;
    host_stream_t st;
    FILE *rec;
    /* a replay */
    size_t rn;
    double *rt, *rm;
    qt_quatd_t *rq;
    int *rin;
    unsigned *rseq, *rfl;
    int paused;
    double seek; /* >= 0: asked */
    double pos;  /* s from the start */
} src_t;

typedef struct pss {
    struct pss *next;
    struct lws *wsi;
    unsigned long id;
    uint64_t sent[HOST_VIEW_MAX_SRC];
    unsigned long skipped;
    int need_hello, model_gen;
    double last_status;
    char note[NOTES][400];
    int nnote;
    unsigned long bad_msgs;
    char *rx;        /* a message being received in fragments */
    size_t rxlen;
    int rx_over;     /* it grew past HOST_VIEW_MSG_MAX: dropped */
    uint8_t blob[QT_QVOL_MAX_LEN];
} pss_t;

struct view {
    const host_view_opts_t *o;
    struct lws_context *ctx;
    pthread_mutex_t mu;
    src_t *src[HOST_VIEW_MAX_SRC];
    int nsrc, replay;
    double duration; /* a replay's, s */
    /* the model (under mu) */
    uint8_t blob[QT_QVOL_MAX_LEN], up_blob[QT_QVOL_MAX_LEN];
    size_t blen, up_len;
    qt_qvol_t model;
    int have_model, model_gen;
    char model_desc[200];
    uint8_t *faces;
    long nfaces;
    /* --relative: the two devices' samples paired (under rel_mu), rows into src[2] */
    int relative;
    pthread_mutex_t rel_mu;
    host_rel_t rel;
    /* pages */
    pss_t *pages;
    unsigned long next_id, pages_total, bad_msgs;
    char broadcast[NOTES][400];
    int nbroadcast, bgen;
    volatile sig_atomic_t stop;
};

static volatile sig_atomic_t g_stop;
static void on_signal(int s) { (void)s, g_stop = 1; }

static double wall_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void sleep_ms(int ms)
{
    struct timespec d = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&d, NULL);
}

/* a note for every page (under mu) */
static void note_all(view_t *v, const char *level, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void note_all(view_t *v, const char *level, const char *fmt, ...)
{
    char msg[300];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    fprintf(stderr, "qtrack view: %s\n", msg);
    for (pss_t *p = v->pages; p; p = p->next)
        if (p->nnote < NOTES) {
            sb_t b = {0};
            sb_printf(&b, "{\"t\":\"note\",\"level\":\"%s\",\"msg\":", level);
            sb_str(&b, msg);
            sb_printf(&b, "}");
            if (b.p) snprintf(p->note[p->nnote++], sizeof p->note[0], "%s", b.p);
            free(b.p);
        }
}

/* the model for drawing and host checks: blob[0..len) loaded, its boundary made (under mu) */
static int model_set(view_t *v, const uint8_t *blob, size_t len, char *msg, size_t msglen)
{
    qt_qvol_t m;
    int e = qt_qvol_load(&m, blob, len);
    if (e) {
        host_qvol_explain(blob, len, e, msg, msglen);
        return QT_EINVAL;
    }
    long nf = host_view_mesh(&m, HOST_VIEW_MESH_N, NULL, 0);
    uint8_t *faces = malloc((size_t)(nf > 0 ? nf : 1) * 4);
    if (!faces) return snprintf(msg, msglen, "out of memory"), QT_EINVAL;
    host_view_mesh(&m, HOST_VIEW_MESH_N, faces, (size_t)nf);
    memcpy(v->blob, blob, len);
    v->blen = len;
    qt_qvol_load(&v->model, v->blob, len);
    free(v->faces);
    v->faces = faces, v->nfaces = nf;
    v->have_model = 1, v->model_gen++;
    qt_qvol_meta_t d;
    int hm = qt_qvol_meta(&v->model, &d) == 0;
    snprintf(v->model_desc, sizeof v->model_desc, "%s, %u bytes, CRC %08x%s%s%s", host_qvol_kind_name(v->model.kind),
             (unsigned)len, (unsigned)qt_crc32(0, blob, len), hm && d.name[0] ? ", \"" : "", hm ? d.name : "",
             hm && d.name[0] ? "\"" : "");
    return 0;
}

/* one sample into the ring, checked on the host when the device has no model and the view has one */
static void push(src_t *s, const host_sample_t *hs)
{
    view_t *v = s->v;
    pthread_mutex_lock(&v->mu);
    vsample_t *r = &s->ring[s->head % RING];
    r->t = hs->t, r->wall = wall_s(), r->seq = hs->seq, r->flags = hs->flags;
    for (int i = 0; i < 4; i++) r->q[i] = (float)hs->q[i];
    r->inside = hs->model ? (int8_t)hs->inside : -1;
    r->margin = (float)hs->margin;
    if (!hs->model && v->have_model && !(v->relative && s->id < 2)) { /* --relative: the model is the joint's */
        float mg = 0;
        qt_quatd_t q = {hs->q[0], hs->q[1], hs->q[2], hs->q[3]};
        r->inside = (int8_t)(qt_qvol_check(&v->model, host_pose_f(q), &mg) == 1);
        r->margin = mg;
        s->host_checked++;
    }
    if (r->inside >= 0) {
        if (s->last_inside == 1 && r->inside == 0) s->viol++;
        s->last_inside = r->inside;
    }
    s->head++;
    s->n++;
    s->dev_t = hs->t;
    if (hs->t - s->rate_t0 >= 1 || hs->t < s->rate_t0) {
        s->rate = hs->t > s->rate_t0 ? (double)(s->n - s->rate_n0) / (hs->t - s->rate_t0) : 0;
        s->rate_t0 = hs->t, s->rate_n0 = s->n;
    }
    pthread_mutex_unlock(&v->mu);
}

/* recording: the source's thread opens, writes and closes its own file */
static void rec_update(src_t *s)
{
    view_t *v = s->v;
    pthread_mutex_lock(&v->mu);
    int want = s->rec_want;
    pthread_mutex_unlock(&v->mu);
    if (want && !s->rec) {
        char stamp[32];
        time_t now = time(NULL);
        struct tm tm;
        strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", localtime_r(&now, &tm));
        char path[512];
        snprintf(path, sizeof path, "%s/qtrack-view-%s-%d.csv", v->o->rec_dir ? v->o->rec_dir : ".", stamp, s->id);
        s->rec = fopen(path, "w");
        pthread_mutex_lock(&v->mu);
        if (!s->rec) {
            note_all(v, "err", "recording %s: %s", path, strerror(errno));
            s->rec_want = 0;
        } else {
            fprintf(s->rec, "t,seq,qw,qx,qy,qz,inside,margin_deg,flags\n");
            snprintf(s->rec_path, sizeof s->rec_path, "%s", path);
            s->rec_rows = 0, s->rec_on = 1;
            note_all(v, "ok", "source %d (%s): recording to %s", s->id, s->name, path);
        }
        pthread_mutex_unlock(&v->mu);
    } else if (!want && s->rec) {
        int e = fclose(s->rec);
        s->rec = NULL;
        pthread_mutex_lock(&v->mu);
        s->rec_on = 0;
        if (e) note_all(v, "err", "recording %s: %s", s->rec_path, strerror(errno));
        else note_all(v, "ok", "source %d: %lu samples in %s", s->id, s->rec_rows, s->rec_path);
        pthread_mutex_unlock(&v->mu);
    }
}

/* --relative: a device's sample into the pairing, the rows that are ready into the relative
 * source (its check the host's: the devices check world orientations) */
static void relative_feed(view_t *v, int seg, const host_sample_t *hs, int gone)
{
    pthread_mutex_lock(&v->rel_mu);
    if (gone) host_rel_gone(&v->rel, seg);
    else host_rel_push(&v->rel, seg, hs->t, host_mono_s(), (qt_quatd_t){hs->q[0], hs->q[1], hs->q[2], hs->q[3]}, hs->seq,
                       hs->flags);
    host_rel_out_t row;
    src_t *r = v->src[2];
    while (host_rel_next(&v->rel, host_mono_s(), &row)) {
        if (!row.ref_ok || !row.mov_ok) continue; /* no relative pose without both */
        host_sample_t h = {0};
        h.t = row.t, h.seq = row.seq, h.flags = (uint8_t)(row.flags_mov & ~(QT_PROTO_F_INSIDE | QT_PROTO_F_MODEL));
        h.q[0] = row.rel.w, h.q[1] = row.rel.x, h.q[2] = row.rel.y, h.q[3] = row.rel.z;
        if (r->rec) host_stream_row(r->rec, &h, -1), r->rec_rows++;
        push(r, &h);
    }
    pthread_mutex_unlock(&v->rel_mu);
}

static void on_sample(void *ctx, const host_sample_t *hs)
{
    src_t *s = ctx;
    if (s->rec) host_stream_row(s->rec, hs, -1), s->rec_rows++;
    push(s, hs);
    if (s->v->relative && s->id < 2) relative_feed(s->v, s->id, hs, 0);
}

static void dev_requests(src_t *s)
{
    view_t *v = s->v;
    pthread_mutex_lock(&v->mu);
    int tare = s->want_tare, untare = s->want_untare, up = s->want_upload;
    s->want_tare = s->want_untare = s->want_upload = 0;
    static uint8_t blob[QT_QVOL_MAX_LEN];
    size_t len = v->up_len;
    if (up) memcpy(blob, v->up_blob, len);
    pthread_mutex_unlock(&v->mu);
    uint8_t rep[QT_PROTO_REPORT_LEN];
    if (tare || untare) {
        qt_proto_tare_t t = {untare ? QT_PROTO_TARE_CLEAR : QT_PROTO_TARE_NOW, {0, 0, 0, 0}};
        qt_proto_enc_tare(&t, rep);
        int r = host_link_set(s->link, rep);
        pthread_mutex_lock(&v->mu);
        if (r) note_all(v, "err", "source %d: the tare was %s", s->id, r > 0 ? "refused" : "not answered");
        else note_all(v, "ok", "source %d: %s", s->id, untare ? "tare cleared" : "tared: the current pose is the reference");
        pthread_mutex_unlock(&v->mu);
    }
    if (up) {
        char msg[200];
        int r = host_upload(s->link, blob, (uint32_t)len, msg, sizeof msg);
        pthread_mutex_lock(&v->mu);
        if (r) note_all(v, "err", "source %d: upload: %s", s->id, msg);
        else note_all(v, "ok", "source %d: model uploaded, %zu bytes, CRC %08x read back", s->id, len,
                      (unsigned)qt_crc32(0, blob, len));
        pthread_mutex_unlock(&v->mu);
    }
}

static void dev_status(src_t *s)
{
    qt_proto_config_t cf;
    qt_proto_calib_t cal;
    uint8_t rep[QT_PROTO_REPORT_LEN];
    int have_cf = host_link_get(s->link, QT_PROTO_ID_CONFIG, rep) == 0 && qt_proto_dec_config(rep, sizeof rep, &cf) == 0;
    int have_cal = host_link_get(s->link, QT_PROTO_ID_CALIB, rep) == 0 && qt_proto_dec_calib(rep, sizeof rep, &cal) == 0;
    pthread_mutex_lock(&s->v->mu);
    snprintf(s->mode, sizeof s->mode, "%s", have_cf ? host_mode_name(cf.mode) : "?");
    if (have_cf) { /* each row of the mount matrix: one chip axis, signed */
        char *o = s->mount;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                if (cf.mount[3 * i + j]) *o++ = cf.mount[3 * i + j] > 0 ? '+' : '-', *o++ = "xyz"[j];
        *o = 0;
    }
    if (!have_cal) snprintf(s->cal, sizeof s->cal, "not reported");
    else
        snprintf(s->cal, sizeof s->cal, "%s%s%s%s%s", cal.parts ? "" : "none", cal.parts & QT_PROTO_CAL_GYRO ? "gyro " : "",
                 cal.parts & QT_PROTO_CAL_ACC ? "acc " : "", cal.parts & QT_PROTO_CAL_MAG ? "mag " : "",
                 cal.parts & QT_PROTO_CAL_AXES ? "axes" : "");
    pthread_mutex_unlock(&s->v->mu);
}

static void *dev_thread(void *arg)
{
    src_t *s = arg;
    view_t *v = s->v;
    host_stream_init(&s->st, NULL, 0);
    dev_status(s);
    uint8_t old;
    if (host_stream_bits(s->link, "view", QT_PROTO_STREAM_ORIENT, &old)) {
        pthread_mutex_lock(&v->mu);
        s->ended = 1;
        snprintf(s->err, sizeof s->err, "the device does not take its stream settings");
        pthread_mutex_unlock(&v->mu);
        return NULL;
    }
    double last_status = host_mono_s();
    while (!v->stop) {
        uint8_t rep[QT_PROTO_REPORT_LEN];
        int r = host_link_input(s->link, rep, 20);
        if (r == 1) {
            if (host_stream_report(&s->st, rep, on_sample, s) == 0) lws_cancel_service(v->ctx);
            pthread_mutex_lock(&v->mu);
            s->lost = s->st.lost, s->bad = s->st.bad;
            pthread_mutex_unlock(&v->mu);
        } else if (r < 0) {
            pthread_mutex_lock(&v->mu);
            s->ended = 1;
            if (host_link_sim_ended(s->link)) snprintf(s->err, sizeof s->err, "the simulated board ran its scenario to the end");
            else snprintf(s->err, sizeof s->err, "%s", host_link_error(s->link));
            note_all(v, host_link_sim_ended(s->link) ? "ok" : "err", "source %d (%s): %s", s->id, s->name, s->err);
            pthread_mutex_unlock(&v->mu);
            lws_cancel_service(v->ctx);
            break;
        }
        dev_requests(s);
        rec_update(s);
        if (host_mono_s() - last_status > 2) dev_status(s), last_status = host_mono_s();
    }
    if (v->relative) relative_feed(v, s->id, NULL, 1);
    pthread_mutex_lock(&v->mu);
    s->rec_want = 0;
    pthread_mutex_unlock(&v->mu);
    rec_update(s);
    return NULL;
}

/* the relative source: no device of its own; its recording follows the others' */
static void *relative_thread(void *arg)
{
    src_t *s = arg;
    view_t *v = s->v;
    while (!v->stop) {
        pthread_mutex_lock(&v->rel_mu);
        rec_update(s); /* under rel_mu: the rows are written by the devices' threads */
        pthread_mutex_unlock(&v->rel_mu);
        sleep_ms(20);
    }
    pthread_mutex_lock(&v->mu);
    s->rec_want = 0;
    pthread_mutex_unlock(&v->mu);
    pthread_mutex_lock(&v->rel_mu);
    rec_update(s);
    pthread_mutex_unlock(&v->rel_mu);
    return NULL;
}

/* a log in qtrack stream's columns (t, seq, qw..qz, inside, margin_deg, flags; seq, inside,
 * margin_deg and flags optional) */
static int replay_read(src_t *s, const char *path)
{
    host_csv_t c;
    int e = host_csv_open(&c, path);
    if (e) {
        fprintf(stderr, "qtrack view: %s\n", c.err);
        host_csv_close(&c);
        return e == -EIO ? 1 : 2;
    }
    const char *need[5] = {"t", "qw", "qx", "qy", "qz"};
    int col[5], cseq = host_csv_col(&c, "seq"), cin = host_csv_col(&c, "inside"), cm = host_csv_col(&c, "margin_deg"),
        cf = host_csv_col(&c, "flags");
    for (int i = 0; i < 5; i++)
        if ((col[i] = host_csv_col(&c, need[i])) < 0) {
            host_csv_fail(&c, -1, "no column %s (a log of qtrack stream or record has t,seq,qw,qx,qy,qz,...)", need[i]);
            fprintf(stderr, "qtrack view: %s\n", c.err);
            host_csv_close(&c);
            return 2;
        }
    size_t cap = 0;
    int rc = 0;
    for (;;) {
        int r = host_csv_next(&c);
        if (r == 0) break;
        double f[5], sq = 0, in = -1, mg = 0, fl = 0;
        int bad_row = r < 0;
        for (int i = 0; !bad_row && i < 5; i++) bad_row = host_csv_num(&c, col[i], &f[i], 0) != 0;
        if (!bad_row && cseq >= 0) bad_row = host_csv_num(&c, cseq, &sq, 0) != 0;
        if (!bad_row && cin >= 0) bad_row = host_csv_num(&c, cin, &in, 0) != 0;
        if (!bad_row && cm >= 0) bad_row = host_csv_num(&c, cm, &mg, 0) != 0;
        if (!bad_row && cf >= 0) bad_row = host_csv_num(&c, cf, &fl, 0) != 0;
        qt_quatd_t q;
        if (!bad_row && host_quat_fields(f + 1, &q)) bad_row = host_csv_fail(&c, col[1], "not a rotation quaternion") != 0;
        if (!bad_row && s->rn && f[0] < s->rt[s->rn - 1]) bad_row = host_csv_fail(&c, col[0], "t goes back") != 0;
        if (bad_row) {
            fprintf(stderr, "qtrack view: %s\n", c.err);
            rc = 2;
            break;
        }
        if (s->rn == cap) {
            cap = cap ? 2 * cap : 4096;
            double *nt = realloc(s->rt, cap * sizeof *nt), *nm = nt ? realloc(s->rm, cap * sizeof *nm) : NULL;
            if (nt) s->rt = nt;
            if (nm) s->rm = nm;
            qt_quatd_t *nq = nm ? realloc(s->rq, cap * sizeof *nq) : NULL;
            if (nq) s->rq = nq;
            int *ni = nq ? realloc(s->rin, cap * sizeof *ni) : NULL;
            if (ni) s->rin = ni;
            unsigned *ns = ni ? realloc(s->rseq, cap * sizeof *ns) : NULL;
            if (ns) s->rseq = ns;
            unsigned *nfl = ns ? realloc(s->rfl, cap * sizeof *nfl) : NULL;
            if (!nfl) {
                fprintf(stderr, "qtrack view: %s: out of memory\n", path);
                rc = 1;
                break;
            }
            s->rfl = nfl;
        }
        s->rt[s->rn] = f[0], s->rq[s->rn] = q, s->rm[s->rn] = mg, s->rin[s->rn] = in < 0 ? -1 : in > 0;
        s->rseq[s->rn] = cseq >= 0 ? (unsigned)fmod(fabs(sq), 65536) : (unsigned)(s->rn & 0xFFFF);
        s->rfl[s->rn] = (unsigned)fl & 0xFF;
        s->rn++;
    }
    host_csv_close(&c);
    if (!rc && s->rn < 2) {
        fprintf(stderr, "qtrack view: %s: fewer than two samples\n", path);
        rc = 2;
    }
    return rc;
}

static void *replay_thread(void *arg)
{
    src_t *s = arg;
    view_t *v = s->v;
    size_t k = 0;
    double t0 = s->rt[0], base_wall = host_mono_s(), base_pos = 0;
    while (!v->stop) {
        pthread_mutex_lock(&v->mu);
        int paused = s->paused;
        double seek = s->seek;
        s->seek = -1;
        pthread_mutex_unlock(&v->mu);
        if (seek >= 0) { /* the first sample at or after it */
            size_t lo = 0, hi = s->rn;
            while (lo < hi) {
                size_t mid = (lo + hi) / 2;
                if (s->rt[mid] - t0 < seek) lo = mid + 1;
                else hi = mid;
            }
            k = lo < s->rn ? lo : s->rn - 1;
            base_pos = s->rt[k] - t0, base_wall = host_mono_s();
            /* the pose there at once, also while paused */
            host_sample_t hs = {0};
            hs.t = s->rt[k], hs.seq = (uint16_t)s->rseq[k], hs.flags = (uint8_t)s->rfl[k];
            hs.q[0] = s->rq[k].w, hs.q[1] = s->rq[k].x, hs.q[2] = s->rq[k].y, hs.q[3] = s->rq[k].z;
            hs.model = s->rin[k] >= 0, hs.inside = s->rin[k] > 0, hs.margin = s->rm[k];
            on_sample(s, &hs);
            k++;
            lws_cancel_service(v->ctx);
        }
        if (paused || k >= s->rn) {
            base_wall = host_mono_s();
            base_pos = k ? s->rt[k - 1] - t0 : 0;
            pthread_mutex_lock(&v->mu);
            s->pos = base_pos;
            if (k >= s->rn && !s->paused) s->paused = 1; /* at the end: stops there */
            pthread_mutex_unlock(&v->mu);
            rec_update(s);
            sleep_ms(10);
            continue;
        }
        double pos = base_pos + (host_mono_s() - base_wall);
        int any = 0;
        while (k < s->rn && s->rt[k] - t0 <= pos) {
            host_sample_t hs = {0};
            hs.t = s->rt[k], hs.seq = (uint16_t)s->rseq[k], hs.flags = (uint8_t)s->rfl[k];
            hs.q[0] = s->rq[k].w, hs.q[1] = s->rq[k].x, hs.q[2] = s->rq[k].y, hs.q[3] = s->rq[k].z;
            hs.model = s->rin[k] >= 0, hs.inside = s->rin[k] > 0, hs.margin = s->rm[k];
            on_sample(s, &hs);
            k++, any = 1;
        }
        pthread_mutex_lock(&v->mu);
        s->pos = pos;
        pthread_mutex_unlock(&v->mu);
        if (any) lws_cancel_service(v->ctx);
        rec_update(s);
        double next = k < s->rn ? s->rt[k] - t0 - pos : 0.01;
        int ms = (int)(next * 1000);
        sleep_ms(ms < 1 ? 1 : ms > 10 ? 10 : ms);
    }
    pthread_mutex_lock(&v->mu);
    s->rec_want = 0;
    pthread_mutex_unlock(&v->mu);
    rec_update(s);
    return NULL;
}

/* ---- the WebSocket side ---- */

static int send_sb(struct lws *wsi, sb_t *b)
{
    if (b->oom || !b->p) return -1;
    unsigned char *buf = malloc(LWS_PRE + b->len);
    if (!buf) return -1;
    memcpy(buf + LWS_PRE, b->p, b->len);
    int w = lws_write(wsi, buf + LWS_PRE, b->len, LWS_WRITE_TEXT);
    free(buf);
    free(b->p);
    b->p = NULL;
    return w < (int)b->len ? -1 : 0;
}

static int is_controller(view_t *v, const pss_t *p)
{
    for (const pss_t *q = v->pages; q; q = q->next)
        if (q->id < p->id) return 0;
    return 1;
}

static void hello(view_t *v, pss_t *p, sb_t *b)
{
    sb_printf(b, "{\"t\":\"hello\",\"version\":\"%s\",\"replay\":%s,\"duration\":%.6f,\"controller\":%s,\"page\":%lu,\"sources\":[",
              QTRACK_VERSION, v->replay ? "true" : "false", v->duration, is_controller(v, p) ? "true" : "false", p->id);
    for (int i = 0; i < v->nsrc; i++) {
        sb_printf(b, "%s{\"id\":%d,\"name\":", i ? "," : "", i);
        sb_str(b, v->src[i]->name);
        sb_printf(b, ",\"model\":%s,\"relative\":%s}", !v->relative || i == 2 ? "true" : "false",
                  v->relative && i == 2 ? "true" : "false");
    }
    sb_printf(b, "]}");
}

static void model_msg(view_t *v, sb_t *b)
{
    if (!v->have_model) {
        sb_printf(b, "{\"t\":\"model\",\"none\":true}");
        return;
    }
    qt_qvol_meta_t d;
    int hm = qt_qvol_meta(&v->model, &d) == 0;
    sb_printf(b, "{\"t\":\"model\",\"kind\":\"%s\",\"crc\":\"%08x\",\"bytes\":%zu,\"desc\":",
              host_qvol_kind_name(v->model.kind), (unsigned)qt_crc32(0, v->blob, v->blen), v->blen);
    sb_str(b, v->model_desc);
    sb_printf(b, ",\"pose\":");
    sb_str(b, hm ? host_qvol_pose_text(&d) : "not recorded (a version-1 model)");
    sb_printf(b, ",\"share\":%.4f,\"n\":%d,\"faces\":[", hm ? d.share_1e4 / 1e4 : -1.0, HOST_VIEW_MESH_N);
    for (long f = 0; f < v->nfaces; f++) {
        const uint8_t *q = v->faces + 4 * f;
        sb_printf(b, "%s%u,%u,%u,%u", f ? "," : "", q[0], q[1], q[2], q[3]);
    }
    sb_printf(b, "]}");
}

static void status_msg(view_t *v, pss_t *p, sb_t *b)
{
    sb_printf(b, "{\"t\":\"st\",\"controller\":%s,\"pages\":%lu,\"bad_msgs\":%lu,\"skipped\":%lu,\"src\":[",
              is_controller(v, p) ? "true" : "false", v->pages_total, p->bad_msgs, p->skipped);
    for (int i = 0; i < v->nsrc; i++) {
        src_t *s = v->src[i];
        sb_printf(b, "%s{\"rate\":%.2f,\"n\":%lu,\"lost\":%lu,\"bad\":%lu,\"dev_t\":%.4f,\"mode\":", i ? "," : "", s->rate,
                  s->n, s->lost, s->bad, s->dev_t);
        sb_str(b, s->mode);
        sb_printf(b, ",\"cal\":");
        sb_str(b, s->cal);
        sb_printf(b, ",\"mount\":");
        sb_str(b, s->mount);
        sb_printf(b, ",\"viol\":%lu,\"host_checked\":%lu,\"ended\":%s,\"err\":", s->viol, s->host_checked,
                  s->ended ? "true" : "false");
        sb_str(b, s->err);
        sb_printf(b, ",\"rec\":");
        sb_str(b, s->rec_on ? s->rec_path : "");
        sb_printf(b, ",\"rec_rows\":%lu,\"paused\":%s,\"pos\":%.4f}", s->rec_rows, s->paused ? "true" : "false", s->pos);
    }
    sb_printf(b, "]}");
}

/* the samples a page has not had yet, of the first source with any (at most 400 a message) */
static int samples_msg(view_t *v, pss_t *p, sb_t *b)
{
    for (int i = 0; i < v->nsrc; i++) {
        src_t *s = v->src[i];
        if (p->sent[i] >= s->head) continue;
        if (s->head - p->sent[i] > RING - 64) { /* the page fell behind the ring: skip ahead */
            p->skipped += s->head - p->sent[i] - RING / 2;
            p->sent[i] = s->head - RING / 2;
        }
        sb_printf(b, "{\"t\":\"s\",\"d\":%d,\"s\":[", i);
        int k = 0;
        for (; p->sent[i] < s->head && k < 400; p->sent[i]++, k++) {
            const vsample_t *r = &s->ring[p->sent[i] % RING];
            sb_printf(b, "%s[%u,%.6f,%.6f,%.6f,%.6f,%.6f,%d,%.3f,%u,%.6f]", k ? "," : "", r->seq, r->t, r->q[0], r->q[1],
                      r->q[2], r->q[3], r->inside, r->margin, r->flags, r->wall);
        }
        sb_printf(b, "]}");
        return 1;
    }
    return 0;
}

/* a message from page p (txt NULL: one refused for the reason pre) */
static void page_request(view_t *v, pss_t *p, const char *txt, size_t n, const char *pre)
{
    host_view_msg_t m;
    char err[200];
    pthread_mutex_lock(&v->mu);
    int rc = txt ? host_view_parse(txt, n, v->nsrc, &m, p->blob, sizeof p->blob, err, sizeof err) : QT_EINVAL;
    if (!txt) snprintf(err, sizeof err, "%s", pre);
    const char *refuse = NULL;
    char why[300];
    if (rc) refuse = err;
    else if (!is_controller(v, p)) refuse = "this page only watches: another page, opened first, has the controls";
    else if ((m.op == HOST_VIEW_TARE || m.op == HOST_VIEW_UNTARE) && v->replay) refuse = "a replay has no device to tare";
    else if ((m.op == HOST_VIEW_PAUSE || m.op == HOST_VIEW_SEEK) && !v->replay)
        refuse = "a live stream does not pause (the page pauses its own drawing)";
    if (refuse) {
        p->bad_msgs++, v->bad_msgs++;
        if (p->nnote < NOTES) {
            sb_t b = {0};
            sb_printf(&b, "{\"t\":\"note\",\"level\":\"err\",\"msg\":");
            snprintf(why, sizeof why, "refused: %s", refuse);
            sb_str(&b, why);
            sb_printf(&b, "}");
            if (b.p) snprintf(p->note[p->nnote++], sizeof p->note[0], "%s", b.p);
            free(b.p);
        }
        pthread_mutex_unlock(&v->mu);
        lws_callback_on_writable(p->wsi);
        return;
    }
    src_t *s = v->src[m.dev];
    switch (m.op) {
    case HOST_VIEW_TARE: s->want_tare = 1; break;
    case HOST_VIEW_UNTARE: s->want_untare = 1; break;
    case HOST_VIEW_REC:
        for (int i = 0; i < v->nsrc; i++) v->src[i]->rec_want = m.on;
        break;
    case HOST_VIEW_PAUSE:
        for (int i = 0; i < v->nsrc; i++) v->src[i]->paused = m.on;
        break;
    case HOST_VIEW_SEEK:
        for (int i = 0; i < v->nsrc; i++) v->src[i]->seek = m.s;
        break;
    case HOST_VIEW_UPLOAD: {
        char msg[200];
        if (model_set(v, p->blob, m.len, msg, sizeof msg)) {
            note_all(v, "err", "the model sent from the page does not load: %s", msg);
            break;
        }
        note_all(v, "ok", "model: %s", v->model_desc);
        if (!v->replay) {
            memcpy(v->up_blob, p->blob, m.len);
            v->up_len = m.len;
            s->want_upload = 1;
        }
        break;
    }
    }
    pthread_mutex_unlock(&v->mu);
    lws_cancel_service(v->ctx);
}

/* the page's Origin must be the server it came from: another site's page in the same browser
 * may not drive the device */
static int origin_ok(struct lws *wsi)
{
    char origin[256], host[256];
    int no = lws_hdr_copy(wsi, origin, sizeof origin, WSI_TOKEN_ORIGIN);
    int nh = lws_hdr_copy(wsi, host, sizeof host, WSI_TOKEN_HOST);
    if (no <= 0) return 1; /* not a browser (a script, the tests' client): no cross-site risk */
    if (nh <= 0) return 0;
    const char *o = origin;
    if (!strncmp(o, "http://", 7)) o += 7;
    else if (!strncmp(o, "https://", 8)) o += 8;
    else return 0;
    return !strcmp(o, host);
}

static view_t *g_view;

static int cb_view(struct lws *wsi, enum lws_callback_reasons reason, void *user, void *in, size_t len)
{
    view_t *v = g_view;
    pss_t *p = user;
    switch (reason) {
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION:
        if (!origin_ok(wsi)) {
            fprintf(stderr, "qtrack view: a page from another origin was refused\n");
            return 1;
        }
        break;
    case LWS_CALLBACK_ESTABLISHED:
        memset(p, 0, sizeof *p);
        p->wsi = wsi;
        pthread_mutex_lock(&v->mu);
        p->id = ++v->next_id;
        p->need_hello = 1;
        p->model_gen = -1;
        for (int i = 0; i < v->nsrc; i++) /* a page starts with the last second */
            p->sent[i] = v->src[i]->head > 1000 ? v->src[i]->head - 1000 : 0;
        p->next = v->pages, v->pages = p;
        v->pages_total++;
        pthread_mutex_unlock(&v->mu);
        lws_callback_on_writable(wsi);
        break;
    case LWS_CALLBACK_CLOSED:
        pthread_mutex_lock(&v->mu);
        for (pss_t **q = &v->pages; *q; q = &(*q)->next)
            if (*q == p) {
                *q = p->next;
                break;
            }
        free(p->rx);
        p->rx = NULL;
        pthread_mutex_unlock(&v->mu);
        break;
    case LWS_CALLBACK_RECEIVE: {
        int first = lws_is_first_fragment(wsi), final = lws_is_final_fragment(wsi) && !lws_remaining_packet_payload(wsi);
        if (first) p->rxlen = 0, p->rx_over = 0;
        if (lws_frame_is_binary(wsi)) p->rx_over = 2;
        if (!p->rx_over) {
            if (p->rxlen + len > HOST_VIEW_MSG_MAX) p->rx_over = 1;
            else {
                if (!p->rx && !(p->rx = malloc(HOST_VIEW_MSG_MAX))) return -1;
                memcpy(p->rx + p->rxlen, in, len);
                p->rxlen += len;
            }
        }
        if (!final) break;
        if (p->rx_over == 2) page_request(v, p, NULL, 0, "a binary message (the page sends JSON text)");
        else if (p->rx_over) page_request(v, p, NULL, 0, "a message longer than 32 KiB");
        else page_request(v, p, p->rx, p->rxlen, NULL);
        break;
    }
    case LWS_CALLBACK_SERVER_WRITEABLE: {
        sb_t b = {0};
        pthread_mutex_lock(&v->mu);
        int more = 1;
        if (p->need_hello) hello(v, p, &b), p->need_hello = 0;
        else if (p->model_gen != v->model_gen) model_msg(v, &b), p->model_gen = v->model_gen;
        else if (p->nnote) {
            sb_printf(&b, "%s", p->note[0]);
            memmove(p->note[0], p->note[1], sizeof p->note[0] * (size_t)(NOTES - 1));
            p->nnote--;
        } else if (host_mono_s() - p->last_status > 0.25) status_msg(v, p, &b), p->last_status = host_mono_s();
        else if (!samples_msg(v, p, &b)) more = 0;
        pthread_mutex_unlock(&v->mu);
        if (b.p && send_sb(wsi, &b)) return -1;
        free(b.p);
        if (more) lws_callback_on_writable(wsi);
        break;
    }
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
        lws_callback_on_writable_all_protocol(lws_get_context(wsi), lws_get_protocol(wsi));
        break;
    default: break;
    }
    return 0;
}

static const struct lws_protocols protocols[] = {
    {"http", lws_callback_http_dummy, 0, 0, 0, NULL, 0},
    {"qtrack-view", cb_view, sizeof(pss_t), 65536, 0, NULL, 0},
    {NULL, NULL, 0, 0, 0, NULL, 0},
};

/* the status ticker: pages get their status line though no sample comes (a paused replay) */
static void *ticker(void *arg)
{
    view_t *v = arg;
    while (!v->stop) {
        sleep_ms(100);
        if (g_stop) v->stop = 1;
        lws_cancel_service(v->ctx);
    }
    return NULL;
}

static void lws_to_stderr(int level, const char *line)
{
    if (level & (LLL_ERR | LLL_WARN)) fprintf(stderr, "qtrack view: libwebsockets: %s", line);
}

/* the page's folder: --assets, $QTRACK_VIEW_DIR, beside the installed tool, the sources' */
static int find_assets(const char *given, char *out, size_t n)
{
    const char *env = getenv("QTRACK_VIEW_DIR");
    char exe[PATH_MAX], cand[3][PATH_MAX + 64];
    exe[0] = 0;
    int nc = 0;
    if (given) snprintf(cand[nc++], sizeof cand[0], "%.*s", PATH_MAX - 1, given);
    else if (env && *env) snprintf(cand[nc++], sizeof cand[0], "%.*s", PATH_MAX - 1, env);
    else {
        ssize_t e = readlink("/proc/self/exe", exe, sizeof exe - 1);
        if (e > 0) {
            exe[e] = 0;
            char *sl = strrchr(exe, '/');
            if (sl) *sl = 0;
            snprintf(cand[nc++], sizeof cand[0], "%.*s/../share/qtrack/view", PATH_MAX - 1, exe);
        }
        snprintf(cand[nc++], sizeof cand[0], "%s", QTRACK_VIEW_SRC);
    }
    for (int i = 0; i < nc; i++) {
        char f[sizeof cand[0] + 16];
        snprintf(f, sizeof f, "%.*s/index.html", (int)(sizeof cand[0] - 1), cand[i]);
        if (access(f, R_OK) == 0) {
            if (!realpath(cand[i], out)) snprintf(out, n, "%.*s", PATH_MAX - 1, cand[i]);
            return 0;
        }
    }
    fprintf(stderr, "qtrack view: the page's files (index.html) are not in %s%s%s\n", cand[0], nc > 1 ? " nor " : "",
            nc > 1 ? cand[nc - 1] : "");
    return 1;
}

#define THREE_DIR "/usr/share/javascript/three"

int host_view_run(const host_view_opts_t *o)
{
    static view_t V;
    view_t *v = &V;
    memset(v, 0, sizeof *v);
    v->o = o;
    g_view = v;
    pthread_mutex_init(&v->mu, NULL);
    char assets[PATH_MAX];
    if (find_assets(o->assets, assets, sizeof assets)) return 1;
    if (access(THREE_DIR "/three.min.js", R_OK) != 0) {
        fprintf(stderr, "qtrack view: three.js is not installed (%s/three.min.js): apt-get install libjs-three\n", THREE_DIR);
        return 1;
    }
    if (o->rec_dir) {
        struct stat stt;
        if (stat(o->rec_dir, &stt) != 0 || !S_ISDIR(stt.st_mode)) {
            fprintf(stderr, "qtrack view: --record-dir %s: not a folder\n", o->rec_dir);
            return 2;
        }
    }
    if (o->model) {
        static uint8_t blob[QT_QVOL_MAX_LEN];
        size_t len;
        qt_qvol_t m;
        int e = host_qvol_read(o->model, blob, sizeof blob, &len, &m, 0, "qtrack view");
        if (e) return e == QT_EIO ? 1 : 2;
        char msg[200];
        if (model_set(v, blob, len, msg, sizeof msg)) {
            fprintf(stderr, "qtrack view: %s: %s\n", o->model, msg);
            return 2;
        }
    }
    int rc = 0;
    v->replay = o->replay != NULL;
    v->nsrc = o->replay ? 1 : (o->ndev ? o->ndev : 1);
    if (o->relative && (o->replay || o->ndev != 2)) {
        fprintf(stderr, "qtrack view: --relative wants two devices: -d REFERENCE -d MOVING\n");
        return 2;
    }
    v->relative = o->relative;
    pthread_mutex_init(&v->rel_mu, NULL);
    host_rel_init(&v->rel);
    if (v->relative) v->nsrc = 3;
    for (int i = 0; i < v->nsrc; i++) {
        src_t *s = calloc(1, sizeof *s);
        if (!s) {
            fprintf(stderr, "qtrack view: out of memory\n");
            return 1;
        }
        v->src[i] = s;
        s->id = i, s->v = v, s->last_inside = -1, s->seek = -1;
        snprintf(s->mode, sizeof s->mode, "%s", o->replay ? "log" : "?");
        snprintf(s->cal, sizeof s->cal, "%s", o->replay ? "as recorded" : "?");
    }
    if (o->replay) {
        src_t *s = v->src[0];
        snprintf(s->name, sizeof s->name, "%s", o->replay);
        if ((rc = replay_read(s, o->replay))) goto done;
        v->duration = s->rt[s->rn - 1] - s->rt[0];
    } else
        for (int i = 0; i < (v->relative ? 2 : v->nsrc); i++) {
            src_t *s = v->src[i];
            const char *uri = o->ndev ? o->dev[i] : NULL;
            snprintf(s->name, sizeof s->name, "%s", uri ? uri : "the first qtrack device on USB");
            int orc;
            if (!(s->link = host_link_open_for("view", uri, &orc))) {
                rc = orc;
                goto done;
            }
        }

    if (v->relative) {
        src_t *s = v->src[2];
        snprintf(s->name, sizeof s->name, "the pose of source 1 relative to source 0 (q0* q1, checked by the tool)");
        snprintf(s->mode, sizeof s->mode, "rel");
        snprintf(s->cal, sizeof s->cal, "the devices'");
    }
    struct lws_http_mount m_three = {0}, m_root = {0};
    m_three.mountpoint = "/three";
    m_three.mountpoint_len = 6;
    m_three.origin = THREE_DIR;
    m_three.origin_protocol = LWSMPRO_FILE;
    m_root.mount_next = &m_three;
    m_root.mountpoint = "/";
    m_root.mountpoint_len = 1;
    m_root.origin = assets;
    m_root.def = "index.html";
    m_root.origin_protocol = LWSMPRO_FILE;
    /* no caching: a page reloaded after an update gets the new script */
    m_root.cache_max_age = 0, m_three.cache_max_age = 86400, m_three.cache_reusable = 1;

    lws_set_log_level(LLL_ERR | LLL_WARN, lws_to_stderr);
    struct lws_context_creation_info info;
    memset(&info, 0, sizeof info);
    info.port = o->port;
    info.iface = o->listen ? o->listen : "127.0.0.1";
    info.protocols = protocols;
    info.mounts = &m_root;
    /* security headers (a strict Content-Security-Policy among them): the page loads only its
     * own files and talks only to this server */
    info.options = LWS_SERVER_OPTION_HTTP_HEADERS_SECURITY_BEST_PRACTICES_ENFORCE;
    info.gid = -1, info.uid = -1;
    if (!(v->ctx = lws_create_context(&info))) {
        fprintf(stderr, "qtrack view: cannot serve on %s:%d (the port in use? --port N)\n", info.iface, o->port);
        rc = 1;
        goto done;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    signal(SIGPIPE, SIG_IGN);
    char url[300];
    snprintf(url, sizeof url, "http://%s:%d/", strcmp(info.iface, "0.0.0.0") ? info.iface : "localhost", o->port);
    printf("qtrack view: %s (%d source%s%s%s; Ctrl-C ends)\n", url, v->nsrc, v->nsrc > 1 ? "s" : "",
           v->have_model ? "; model " : "", v->have_model ? v->model_desc : "");
    fflush(stdout);
    if (o->open && (getenv("DISPLAY") || getenv("WAYLAND_DISPLAY")) && access("/usr/bin/xdg-open", X_OK) == 0) {
        pid_t pid = fork();
        if (pid == 0) {
            execl("/usr/bin/xdg-open", "xdg-open", url, (char *)NULL);
            _exit(127);
        }
    }
    for (int i = 0; i < v->nsrc; i++) {
        src_t *s = v->src[i];
        void *(*fn)(void *) = v->replay ? replay_thread : v->relative && i == 2 ? relative_thread : dev_thread;
        if (pthread_create(&s->th, NULL, fn, s) == 0) s->started = 1;
    }
    pthread_t tk;
    int tk_ok = pthread_create(&tk, NULL, ticker, v) == 0;
    double t_end = o->duration > 0 ? host_mono_s() + o->duration : 0;
    while (!v->stop && !g_stop) {
        if (lws_service(v->ctx, 0) < 0) break;
        if (t_end && host_mono_s() > t_end) break;
    }
    v->stop = 1;
    for (int i = 0; i < v->nsrc; i++)
        if (v->src[i]->started) pthread_join(v->src[i]->th, NULL);
    if (tk_ok) pthread_join(tk, NULL);
    lws_context_destroy(v->ctx);
    for (int i = 0; i < v->nsrc; i++) {
        src_t *s = v->src[i];
        printf("qtrack view: source %d (%s): %lu samples, %lu lost, %lu bad reports, %lu violations%s%s\n", i, s->name, s->n,
               s->lost, s->bad, s->viol, s->err[0] ? "; " : "", s->err);
    }
    printf("qtrack view: %lu page%s connected, %lu message%s refused\n", v->pages_total, v->pages_total == 1 ? "" : "s",
           v->bad_msgs, v->bad_msgs == 1 ? "" : "s");
done:
    for (int i = 0; i < v->nsrc; i++) {
        src_t *s = v->src[i];
        if (!s) continue;
        if (s->link) host_link_close(s->link);
        free(s->rt), free(s->rm), free(s->rq), free(s->rin), free(s->rseq), free(s->rfl);
        free(s);
    }
    free(v->faces);
    return rc;
}
