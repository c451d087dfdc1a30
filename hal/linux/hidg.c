/* HID gadget device file (hidg.h). */
#include "hidg.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>

#include "lx_sys.h"
#include "qtrack/err.h"

int lx_hidg_open(lx_hidg_t *h, const char *path, char *msg, size_t msglen)
{
    memset(h, 0, sizeof *h);
    h->fd = lx_sys->open(path, O_RDWR | O_NONBLOCK);
    if (h->fd < 0) {
        int e = errno;
        snprintf(msg, msglen, "%s: %s%s", path, strerror(e),
                 e == ENOENT ? " (the USB gadget is not set up: sbc-gadget.sh up, as root; docs/boards/sbc.md)" : "");
        return QT_EIO;
    }
    return 0;
}

/* writes the waiting reports in order until the gadget is full again */
static void flush(lx_hidg_t *h)
{
    while (h->qn) {
        unsigned k = h->qhead;
        if (lx_sys->write(h->fd, h->q[k], h->qlen[k]) != (ssize_t)h->qlen[k]) return;
        h->qhead = (k + 1) % LX_HIDG_QUEUE, h->qn--;
    }
}

int lx_hidg_send(lx_hidg_t *h, const uint8_t *rep, uint16_t len)
{
    if (len > LX_HIDG_REPORT_MAX) return QT_EINVAL;
    flush(h);
    if (!h->qn && lx_sys->write(h->fd, rep, len) == (ssize_t)len) return 0;
    if (h->qn == LX_HIDG_QUEUE) { /* the host has not polled for 32 reports (or is not there) */
        h->busy++;
        return QT_EBUSY;
    }
    unsigned k = (h->qhead + h->qn) % LX_HIDG_QUEUE;
    memcpy(h->q[k], rep, len);
    h->qlen[k] = len, h->qn++, h->queued++;
    return 0;
}

short lx_hidg_events(const lx_hidg_t *h) { return (short)(POLLIN | POLLPRI | (h->qn ? POLLOUT : 0)); }

void lx_hidg_service(lx_hidg_t *h, short revents, const lx_hidg_app_t *app)
{
    if (revents & POLLOUT) flush(h);
    if (revents & POLLIN) {
        uint8_t buf[LX_HIDG_REPORT_MAX + 1];
        ssize_t n = lx_sys->read(h->fd, buf, sizeof buf);
        if (n > 0) {
            h->sets++;
            if (app->set_feature(app->ctx, buf, (uint16_t)n) != 0) h->bad_sets++;
        }
    }
    if (revents & POLLPRI) {
        uint8_t id = 0;
        if (lx_sys->ioctl(h->fd, LX_HIDG_READ_GET_REPORT_ID, &id) < 0) return;
        struct lx_hidg_report r;
        memset(&r, 0, sizeof r);
        r.report_id = id, r.userspace_req = 1;
        int len = app->get_feature(app->ctx, id, r.data);
        h->gets++;
        if (len < 0 || len > LX_HIDG_REPORT_MAX) h->unknown_gets++, len = 0;
        r.length = (uint16_t)len;
        (void)lx_sys->ioctl(h->fd, LX_HIDG_WRITE_GET_REPORT, &r);
    }
}

void lx_hidg_close(lx_hidg_t *h)
{
    if (h->fd >= 0) lx_sys->close(h->fd);
    h->fd = -1;
}
