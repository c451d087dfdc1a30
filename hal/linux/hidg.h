/* The device side of USB HID on a Linux gadget (/dev/hidgN of the f_hid function, made by
 * tools/sbc-gadget.sh through configfs): input reports written to the device file, SET_REPORT
 * data read from it (the function has no OUT endpoint, so the host's SET_REPORTs arrive here),
 * GET_REPORT answered through the f_hid ioctls of Linux 6.12 (GADGET_HID_READ_GET_REPORT_ID,
 * GADGET_HID_WRITE_GET_REPORT: poll() flags a pending request with POLLPRI). Prefix lx_. */
#ifndef QTRACK_LX_HIDG_H
#define QTRACK_LX_HIDG_H

#include <stddef.h>
#include <stdint.h>
#include <sys/ioctl.h>

#define LX_HIDG_REPORT_MAX 64

/* Input reports the gadget could not take yet (the host polls late: an emulated or busy host)
 * wait here, in order, and go out when poll() says POLLOUT: 32 reports, 32 ms at 1 kHz. */
#define LX_HIDG_QUEUE 32
typedef struct {
    int fd;
    uint32_t gets, sets, unknown_gets, bad_sets, busy; /* counters; busy: reports dropped, the queue full */
    uint32_t queued;                                  /* reports that waited in the queue */
    uint8_t q[LX_HIDG_QUEUE][LX_HIDG_REPORT_MAX];
    uint16_t qlen[LX_HIDG_QUEUE];
    unsigned qhead, qn;
} lx_hidg_t;

typedef struct {
    void *ctx;
    int (*get_feature)(void *ctx, uint8_t id, uint8_t *buf64);        /* length, or -1: no such report */
    int (*set_feature)(void *ctx, const uint8_t *data, uint16_t len); /* 0, or -1 refused */
} lx_hidg_app_t;

/* 0, or -1 with msg (the gadget is not set up: run sbc-gadget.sh; permissions). */
int lx_hidg_open(lx_hidg_t *h, const char *path, char *msg, size_t msglen);
/* An input report (report ID first): written, or queued behind the ones waiting: 0; QT_EBUSY
 * when the queue is full too (dropped, counted in busy). */
int lx_hidg_send(lx_hidg_t *h, const uint8_t *rep, uint16_t len);
/* The poll() events to ask for on h->fd: POLLIN | POLLPRI, and POLLOUT while reports wait. */
short lx_hidg_events(const lx_hidg_t *h);
/* What poll() reported on h->fd: POLLIN, SET_REPORT data for app->set_feature; POLLPRI, a
 * GET_REPORT to answer with app->get_feature (an unknown ID gets an empty answer); POLLOUT,
 * the waiting input reports written. */
void lx_hidg_service(lx_hidg_t *h, short revents, const lx_hidg_app_t *app);
void lx_hidg_close(lx_hidg_t *h);

/* from include/uapi/linux/usb/g_hid.h (Linux 6.12), which Debian 12's headers predate */
struct lx_hidg_report {
    uint8_t report_id;
    uint8_t userspace_req; /* !0: answers the pending request only */
    uint16_t length;
    uint8_t data[LX_HIDG_REPORT_MAX];
    uint8_t padding[4];
};
#define LX_HIDG_READ_GET_REPORT_ID _IOR('g', 0x41, uint8_t)
#define LX_HIDG_WRITE_GET_REPORT _IOW('g', 0x42, struct lx_hidg_report)

#endif
