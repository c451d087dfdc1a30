/* hal/linux/hidg.c, the device side of the USB HID gadget, against a fake /dev/hidgN behind
 * the same system calls (lx_sys_t), with the real device program (firmware/app) answering:
 * a GET_REPORT flagged by POLLPRI is answered through GADGET_HID_WRITE_GET_REPORT with the
 * report the protocol defines (its CRC checked by the protocol's own decoder), SET_REPORT
 * data read from the device file reaches the app (a CONFIG changes what INFO then says),
 * a refused SET and an unknown GET are counted, and a report the host has not taken makes
 * the next write report busy. */
#include <errno.h>
#include <poll.h>

#include "app.h"
#include "check.h"
#include "hal_fake.h"
#include "hidg.h"
#include "lx_sys.h"
#include "qtrack/err.h"

/* ---- the fake gadget ---- */
static struct {
    uint8_t set[4][128];
    int set_len[4], nset;
    uint8_t get_id;
    struct lx_hidg_report answer;
    int answers;
    uint8_t written[64];
    int written_len, full;
} G;
#define FD 9
static int g_open(const char *p, int f) { return (void)f, !strcmp(p, "/dev/hidg-fake") ? FD : (errno = ENOENT, -1); }
static int g_close(int fd) { return (void)fd, 0; }
static int g_ioctl(int fd, unsigned long req, void *arg)
{
    if (fd != FD) return errno = EBADF, -1;
    if (req == LX_HIDG_READ_GET_REPORT_ID) return *(uint8_t *)arg = G.get_id, 0;
    if (req == LX_HIDG_WRITE_GET_REPORT) return memcpy(&G.answer, arg, sizeof G.answer), G.answers++, 0;
    return errno = ENOTTY, -1;
}
static ssize_t g_read(int fd, void *b, size_t n)
{
    (void)fd;
    if (!G.nset) return errno = EAGAIN, -1;
    size_t k = (size_t)G.set_len[0] < n ? (size_t)G.set_len[0] : n;
    memcpy(b, G.set[0], k);
    memmove(G.set, G.set + 1, sizeof G.set - sizeof G.set[0]);
    memmove(G.set_len, G.set_len + 1, sizeof G.set_len - sizeof G.set_len[0]);
    G.nset--;
    return (ssize_t)k;
}
static uint8_t seen[64]; /* byte 1 of every report written, in order */
static int nseen;
static ssize_t g_write(int fd, const void *b, size_t n)
{
    (void)fd;
    if (G.full) return errno = EAGAIN, -1;
    memcpy(G.written, b, n < 64 ? n : 64), G.written_len = (int)n, G.full = 1;
    if (nseen < 64) seen[nseen++] = ((const uint8_t *)b)[1];
    return (ssize_t)n;
}
static const lx_sys_t fake = {g_open, g_close, g_ioctl, g_read, g_write};

/* the board under the app: hal_fake.c, its link the gadget */
static lx_hidg_t H;
static int send_gadget(const uint8_t *r, uint16_t len) { return lx_hidg_send(&H, r, len); }

static app_t app;
static int get(void *c, uint8_t id, uint8_t *buf) { return app_get_feature(c, id, buf); }
static int set(void *c, const uint8_t *d, uint16_t n) { return app_set_feature(c, d, n); }

int main(void)
{
    lx_sys = &fake;
    hal_fake.send = send_gadget;
    char msg[200];
    CHECK(lx_hidg_open(&H, "/dev/hidg0", msg, sizeof msg) == QT_EIO && strstr(msg, "sbc-gadget.sh"),
          "no gadget: says how to make it: %s", msg);
    CHECK(lx_hidg_open(&H, "/dev/hidg-fake", msg, sizeof msg) == 0, "open");
    app_init(&app, NULL);
    const lx_hidg_app_t A = {&app, get, set};

    /* GET_REPORT(INFO) */
    G.get_id = QT_PROTO_ID_INFO;
    lx_hidg_service(&H, POLLPRI, &A);
    qt_proto_info_t in;
    CHECK(G.answers == 1 && G.answer.report_id == QT_PROTO_ID_INFO && G.answer.userspace_req == 1 &&
              G.answer.length == QT_PROTO_REPORT_LEN && qt_proto_dec_info(G.answer.data, G.answer.length, &in) == 0,
          "INFO answered, its CRC good: %d answers, id 0x%02x, %u bytes", G.answers, G.answer.report_id, G.answer.length);
    CHECK(!strcmp(in.board, "sbc-linux") && !strcmp(in.serial, "SN42") && !strcmp(in.imu, "fake"), "INFO names the board");

    /* SET_REPORT(CONFIG 500 Hz), then INFO says so */
    qt_proto_config_t c = {500, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&c, G.set[0]);
    G.set_len[0] = QT_PROTO_REPORT_LEN, G.nset = 1;
    lx_hidg_service(&H, POLLIN, &A);
    CHECK(H.sets == 1 && H.bad_sets == 0 && hal_fake.rate == 500, "CONFIG applied: rate %u", hal_fake.rate);
    lx_hidg_service(&H, POLLPRI, &A);
    CHECK(qt_proto_dec_info(G.answer.data, G.answer.length, &in) == 0 && in.rate_hz == 500, "INFO rate %u", in.rate_hz);

    /* a SET whose CRC is spoiled: refused by the app, counted; the config stays */
    qt_proto_config_t c2 = {50, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&c2, G.set[0]);
    G.set[0][10] ^= 0x40;
    G.set_len[0] = QT_PROTO_REPORT_LEN, G.nset = 1;
    lx_hidg_service(&H, POLLIN, &A);
    CHECK(H.bad_sets == 1 && hal_fake.rate == 500, "a spoiled SET is refused and counted (rate %u)", hal_fake.rate);
    /* a short one */
    G.set_len[0] = 3, G.nset = 1;
    lx_hidg_service(&H, POLLIN, &A);
    CHECK(H.bad_sets == 2, "a short SET is refused");

    /* an unknown GET: an empty answer, counted */
    G.get_id = 0x7E;
    lx_hidg_service(&H, POLLPRI, &A);
    CHECK(G.answer.length == 0 && G.answer.report_id == 0x7E && H.unknown_gets == 1, "unknown ID: empty answer");

    /* both at once */
    G.get_id = QT_PROTO_ID_STATUS;
    qt_proto_enc_config(&c, G.set[0]);
    G.set_len[0] = QT_PROTO_REPORT_LEN, G.nset = 1;
    int answers = G.answers;
    lx_hidg_service(&H, POLLIN | POLLPRI, &A);
    CHECK(G.answers == answers + 1 && G.answer.report_id == QT_PROTO_ID_STATUS && H.sets == 4, "SET and GET in one poll: %u sets", H.sets);

    /* input reports: one in flight, 32 waiting in order, the next one dropped and counted */
    uint8_t r[64] = {QT_PROTO_ID_SAMPLES, 0, 2, 3};
    nseen = 0;
    CHECK(hal_link_send_input(r, 64) == 0 && G.written_len == 64 && !memcmp(G.written, r, 64), "report written");
    CHECK(lx_hidg_events(&H) == (POLLIN | POLLPRI), "nothing waits: no POLLOUT asked");
    int queued_ok = 1;
    for (int k = 1; k <= LX_HIDG_QUEUE; k++) r[1] = (uint8_t)k, queued_ok &= hal_link_send_input(r, 64) == 0;
    CHECK(queued_ok && H.queued == LX_HIDG_QUEUE && H.busy == 0 && (lx_hidg_events(&H) & POLLOUT),
          "the host has not taken it: 32 reports wait (%u), POLLOUT asked", H.queued);
    r[1] = 99;
    CHECK(hal_link_send_input(r, 64) == QT_EBUSY && H.busy == 1, "the 34th: the queue full, dropped and counted");
    for (int k = 0; k < 40 && H.qn; k++) G.full = 0, lx_hidg_service(&H, POLLOUT, &A); /* the host polls one a time */
    int order = nseen == 1 + LX_HIDG_QUEUE;
    for (int k = 0; k < nseen && order; k++) order = seen[k] == k;
    CHECK(order && H.qn == 0 && !(lx_hidg_events(&H) & POLLOUT), "the waiting reports went out in order (%d)", nseen);
    G.full = 0, r[1] = 100;
    CHECK(hal_link_send_input(r, 64) == 0 && G.written[1] == 100, "taken: the next goes at once");
    lx_hidg_close(&H);
    return check_report("test_hidg");
}
