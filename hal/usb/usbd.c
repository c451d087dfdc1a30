/* Portable USB device stack: descriptors, chapter-9 requests, HID class requests. */
#include "usbd.h"

#include <string.h>

#include "qtrack/proto.h"
#include "qtrack/err.h"

/* bmRequestType fields (USB 2.0 9.3) */
#define RT_IN 0x80
#define RT_TYPE(x) (((x) >> 5) & 3)
#define RT_RECIP(x) ((x)&0x1F)
#define TYPE_STD 0
#define TYPE_CLASS 1
#define RECIP_DEV 0
#define RECIP_IFACE 1
#define RECIP_EP 2

/* standard requests (9.4) */
#define GET_STATUS 0
#define CLEAR_FEATURE 1
#define SET_FEATURE 3
#define SET_ADDRESS 5
#define GET_DESCRIPTOR 6
#define GET_CONFIGURATION 8
#define SET_CONFIGURATION 9
#define GET_INTERFACE 10
#define SET_INTERFACE 11
/* HID class requests (HID 1.11, 7.2) */
#define HID_GET_REPORT 0x01
#define HID_GET_IDLE 0x02
#define HID_GET_PROTOCOL 0x03
#define HID_SET_REPORT 0x09
#define HID_SET_IDLE 0x0A
#define HID_SET_PROTOCOL 0x0B

#define DT_DEVICE 1
#define DT_CONFIG 2
#define DT_STRING 3
#define DT_INTERFACE 4
#define DT_ENDPOINT 5
#define DT_HID 0x21
#define DT_REPORT 0x22

#define FEAT_EP_HALT 0

static const uint8_t device_desc[18] = {
    18, DT_DEVICE, 0x00, 0x02, /* bcdUSB 2.00 */
    0x00, 0x00, 0x00,          /* class per interface */
    USBD_EP0_SIZE,
    QT_PROTO_USB_VID & 0xFF, QT_PROTO_USB_VID >> 8, QT_PROTO_USB_PID & 0xFF, QT_PROTO_USB_PID >> 8,
    USBD_BCD_DEVICE & 0xFF, USBD_BCD_DEVICE >> 8,
    1, 2, 3, /* manufacturer, product, serial strings */
    1,       /* one configuration */
};

/* The configuration descriptor: its 9-byte head, then per interface an interface (9), HID
 * (9) and endpoint (7) descriptor. */
#define CONFIG_HEAD_LEN 9
#define HID_DESC_AT 9 /* the HID descriptor within an interface's block */
#define HID_DESC_LEN 9
#define IFACE_BLOCK_LEN (9 + HID_DESC_LEN + 7)
#define CONFIG_LEN (CONFIG_HEAD_LEN + USBD_NUM_IFACES * IFACE_BLOCK_LEN)

const uint8_t *usbd_device_desc(uint16_t *len)
{
    *len = sizeof device_desc;
    return device_desc;
}

static void iface_block(uint8_t *p, uint8_t num, uint8_t istr, uint16_t rdlen, uint8_t ep, uint16_t mps, uint8_t ival)
{
    const uint8_t b[IFACE_BLOCK_LEN] = {
        9, DT_INTERFACE, num, 0, 1, 0x03, 0x00, 0x00, istr, /* HID, no boot */
        HID_DESC_LEN, DT_HID, 0x11, 0x01, 0x00, 1, DT_REPORT, (uint8_t)rdlen, (uint8_t)(rdlen >> 8),
        7, DT_ENDPOINT, ep, 0x03, (uint8_t)mps, (uint8_t)(mps >> 8), ival}; /* interrupt */
    memcpy(p, b, sizeof b);
}

const uint8_t *usbd_config_desc(uint16_t *len)
{
    static uint8_t d[CONFIG_LEN];
    const uint8_t head[CONFIG_HEAD_LEN] = {CONFIG_HEAD_LEN, DT_CONFIG, CONFIG_LEN & 0xFF, CONFIG_LEN >> 8,
                                           USBD_NUM_IFACES, 1, 0,
                                           0x80, /* bus powered, no remote wakeup */
                                           50};  /* 100 mA */
    memcpy(d, head, CONFIG_HEAD_LEN);
    iface_block(d + CONFIG_HEAD_LEN, 0, 4, qt_proto_hid_vendor_desc_len, USBD_EP_VENDOR, USBD_EP_VENDOR_MPS,
                USBD_EP_VENDOR_IVAL);
    iface_block(d + CONFIG_HEAD_LEN + IFACE_BLOCK_LEN, 1, 5, qt_proto_hid_sensor_desc_len, USBD_EP_SENSOR, USBD_EP_SENSOR_MPS,
                USBD_EP_SENSOR_IVAL);
    *len = CONFIG_LEN;
    return d;
}

static const char *const strings[] = {NULL, "qtrack", "qtrack orientation tracker", NULL, "qtrack vendor reports",
                                      "qtrack orientation sensor"};

/* string descriptor idx into buf (UTF-16LE of ASCII); length or -1 */
static int string_desc(const usbd_t *d, uint8_t idx, uint16_t langid, uint8_t *buf)
{
    if (idx == 0) {
        const uint8_t l[4] = {4, DT_STRING, 0x09, 0x04}; /* English (United States) */
        memcpy(buf, l, 4);
        return 4;
    }
    if (idx >= sizeof strings / sizeof strings[0] || langid != 0x0409) return QT_ENOENT;
    const char *s = idx == 3 ? d->serial : strings[idx];
    int n = 0;
    for (; s[n] && n < 126; n++) buf[2 + 2 * n] = (uint8_t)s[n], buf[3 + 2 * n] = 0;
    buf[0] = (uint8_t)(2 + 2 * n), buf[1] = DT_STRING;
    return 2 + 2 * n;
}

void usbd_init(usbd_t *d, const usbd_port_t *port, const usbd_hid_app_t *app, const char *serial)
{
    memset(d, 0, sizeof *d);
    d->port = port;
    d->app = app;
    size_t n = 0;
    for (; serial && serial[n] && n < sizeof d->serial - 1; n++) d->serial[n] = serial[n];
    d->serial[n] = '\0';
}

void usbd_reset(usbd_t *d)
{
    d->state = USBD_DEFAULT;
    d->config = d->address = d->pending_address = 0;
    d->stage = USBD_STAGE_IDLE;
    d->halted_vendor = d->halted_sensor = 0;
    memset(d->idle, 0, sizeof d->idle);
    d->port->set_address(d->port->ctx, 0);
}

static void stall(usbd_t *d)
{
    d->stage = USBD_STAGE_IDLE;
    d->stalls++;
    d->port->ep0_stall(d->port->ctx);
}

/* Sends the next IN packet of the data stage, then the ZLP if one is due. */
static void send_next(usbd_t *d)
{
    uint16_t left = (uint16_t)(d->len - d->sent);
    if (left == 0 && !d->zlp) {
        d->stage = USBD_STAGE_STATUS_OUT; /* wait for the host's OUT status */
        d->port->ep0_out_arm(d->port->ctx);
        return;
    }
    uint16_t n = left > USBD_EP0_SIZE ? USBD_EP0_SIZE : left;
    if (left == 0) d->zlp = 0; /* this is the terminating zero-length packet */
    d->port->ep0_in(d->port->ctx, d->buf + d->sent, n);
    d->sent = (uint16_t)(d->sent + n);
}

/* Data stage IN of resp_len bytes already in d->buf, truncated to wLength. A transfer
 * shorter than wLength that ends on a full packet is closed by a zero-length packet. */
static void reply(usbd_t *d, uint16_t resp_len, uint16_t wlength)
{
    d->len = resp_len < wlength ? resp_len : wlength;
    d->sent = 0;
    d->zlp = d->len < wlength && d->len % USBD_EP0_SIZE == 0 && d->len > 0;
    d->stage = USBD_STAGE_DATA_IN;
    if (d->len == 0) d->zlp = 1; /* nothing to send: the data stage is a single ZLP */
    send_next(d);
}

static void status_in(usbd_t *d)
{
    d->stage = USBD_STAGE_STATUS_IN;
    d->port->ep0_in(d->port->ctx, NULL, 0);
}

static int iface_ok(const usbd_t *d, uint16_t w) { return d->state == USBD_CONFIGURED && w < USBD_NUM_IFACES; }

static uint8_t *halt_flag(usbd_t *d, uint16_t ep)
{
    if (ep == USBD_EP_VENDOR) return &d->halted_vendor;
    if (ep == USBD_EP_SENSOR) return &d->halted_sensor;
    return NULL;
}

static void std_request(usbd_t *d, uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, uint16_t wl)
{
    uint8_t recip = RT_RECIP(rt);
    switch (req) {
    case GET_DESCRIPTOR: {
        if (!(rt & RT_IN)) break;
        uint8_t type = (uint8_t)(wv >> 8), idx = (uint8_t)wv;
        const uint8_t *p = NULL;
        uint16_t n = 0;
        if (recip == RECIP_DEV && type == DT_DEVICE && idx == 0) p = usbd_device_desc(&n);
        else if (recip == RECIP_DEV && type == DT_CONFIG && idx == 0) p = usbd_config_desc(&n);
        else if (recip == RECIP_DEV && type == DT_STRING) {
            int s = string_desc(d, idx, wi, d->buf);
            if (s < 0) break;
            reply(d, (uint16_t)s, wl);
            return;
        } else if (recip == RECIP_IFACE && wi < USBD_NUM_IFACES && (type == DT_REPORT || type == DT_HID) && idx == 0) {
            if (type == DT_REPORT) {
                p = wi == 0 ? qt_proto_hid_vendor_desc : qt_proto_hid_sensor_desc;
                n = wi == 0 ? qt_proto_hid_vendor_desc_len : qt_proto_hid_sensor_desc_len;
            } else {
                uint16_t cl;
                p = usbd_config_desc(&cl) + CONFIG_HEAD_LEN + IFACE_BLOCK_LEN * wi + HID_DESC_AT, n = HID_DESC_LEN;
            }
        }
        /* DEVICE_QUALIFIER and OTHER_SPEED: a full-speed-only device answers with a stall */
        if (!p || n > sizeof d->buf) break;
        memcpy(d->buf, p, n);
        reply(d, n, wl);
        return;
    }
    case SET_ADDRESS:
        if (recip != RECIP_DEV || (rt & RT_IN) || wv > 127 || wi || wl || d->state == USBD_CONFIGURED) break;
        d->pending_address = (uint8_t)wv;
        /* the address takes effect after the status stage (9.4.6) */
        if (d->port->address_at_setup) d->port->set_address(d->port->ctx, d->pending_address);
        status_in(d);
        return;
    case GET_CONFIGURATION:
        if (recip != RECIP_DEV || !(rt & RT_IN) || wv || wi || wl != 1 || d->state == USBD_DEFAULT) break;
        d->buf[0] = d->config;
        reply(d, 1, wl);
        return;
    case SET_CONFIGURATION:
        if (recip != RECIP_DEV || (rt & RT_IN) || wv > 1 || wi || wl || d->state == USBD_DEFAULT) break;
        d->config = (uint8_t)wv;
        d->state = wv ? USBD_CONFIGURED : USBD_ADDRESS;
        if (wv) {
            d->port->ep_open(d->port->ctx, USBD_EP_VENDOR, USBD_EP_VENDOR_MPS, USBD_EP_VENDOR_IVAL);
            d->port->ep_open(d->port->ctx, USBD_EP_SENSOR, USBD_EP_SENSOR_MPS, USBD_EP_SENSOR_IVAL);
            d->halted_vendor = d->halted_sensor = 0;
        }
        if (d->app && d->app->configured) d->app->configured(d->app->app, d->config);
        status_in(d);
        return;
    case GET_STATUS:
        if (!(rt & RT_IN) || wv || wl != 2 || d->state == USBD_DEFAULT) break;
        d->buf[0] = d->buf[1] = 0;
        if (recip == RECIP_DEV && wi == 0) { /* bus powered, no remote wakeup */
        } else if (recip == RECIP_IFACE && iface_ok(d, wi)) {
        } else if (recip == RECIP_EP && (wi & 0x7F) == 0) {
        } else if (recip == RECIP_EP && d->state == USBD_CONFIGURED && halt_flag(d, wi)) {
            d->buf[0] = *halt_flag(d, wi);
        } else {
            break;
        }
        reply(d, 2, wl);
        return;
    case CLEAR_FEATURE:
    case SET_FEATURE:
        /* only ENDPOINT_HALT on an interrupt endpoint: no remote wakeup, no test mode at FS */
        if ((rt & RT_IN) || wl || recip != RECIP_EP || wv != FEAT_EP_HALT || d->state != USBD_CONFIGURED) break;
        if (!halt_flag(d, wi)) break;
        *halt_flag(d, wi) = req == SET_FEATURE;
        d->port->ep_stall(d->port->ctx, (uint8_t)wi, req == SET_FEATURE);
        status_in(d);
        return;
    case GET_INTERFACE:
        if (recip != RECIP_IFACE || !(rt & RT_IN) || wv || wl != 1 || !iface_ok(d, wi)) break;
        d->buf[0] = 0;
        reply(d, 1, wl);
        return;
    case SET_INTERFACE:
        if (recip != RECIP_IFACE || (rt & RT_IN) || wv != 0 || wl || !iface_ok(d, wi)) break;
        status_in(d);
        return;
    }
    stall(d);
}

static void hid_request(usbd_t *d, uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, uint16_t wl)
{
    if (RT_RECIP(rt) != RECIP_IFACE || !iface_ok(d, wi)) {
        stall(d);
        return;
    }
    uint8_t type = (uint8_t)(wv >> 8), id = (uint8_t)wv;
    switch (req) {
    case HID_GET_REPORT: {
        if (!(rt & RT_IN) || !d->app || !d->app->get_report || (type != USBD_REPORT_INPUT && type != USBD_REPORT_FEATURE))
            break;
        int n = d->app->get_report(d->app->app, (uint8_t)wi, type, id, d->buf, sizeof d->buf);
        if (n < 0) break;
        reply(d, (uint16_t)n, wl);
        return;
    }
    case HID_SET_REPORT:
        if ((rt & RT_IN) || !d->app || !d->app->set_report || wl == 0 || wl > sizeof d->buf ||
            (type != USBD_REPORT_OUTPUT && type != USBD_REPORT_FEATURE))
            break;
        d->out_len = 0;
        d->len = wl;
        d->stage = USBD_STAGE_DATA_OUT;
        d->port->ep0_out_arm(d->port->ctx);
        return;
    case HID_GET_IDLE:
        if (!(rt & RT_IN) || wl != 1) break;
        d->buf[0] = d->idle[wi];
        reply(d, 1, wl);
        return;
    case HID_SET_IDLE:
        if (rt & RT_IN || wl) break;
        d->idle[wi] = (uint8_t)(wv >> 8); /* duration in 4 ms units; reports are sent on change anyway */
        status_in(d);
        return;
    }
    /* GET/SET_PROTOCOL are for boot devices only (7.2.5): not this one */
    stall(d);
}

void usbd_setup(usbd_t *d, const uint8_t s[8])
{
    memcpy(d->setup, s, 8);
    uint8_t rt = s[0], req = s[1];
    uint16_t wv = (uint16_t)(s[2] | s[3] << 8), wi = (uint16_t)(s[4] | s[5] << 8), wl = (uint16_t)(s[6] | s[7] << 8);
    d->stage = USBD_STAGE_IDLE; /* a SETUP always ends what was going on (8.5.3) */
    if (RT_TYPE(rt) == TYPE_STD) std_request(d, rt, req, wv, wi, wl);
    else if (RT_TYPE(rt) == TYPE_CLASS) hid_request(d, rt, req, wv, wi, wl);
    else stall(d);
}

void usbd_ep0_out(usbd_t *d, const uint8_t *data, uint16_t len)
{
    if (d->stage == USBD_STAGE_STATUS_OUT) { /* status stage of a control read */
        d->stage = USBD_STAGE_IDLE;
        return;
    }
    if (d->stage != USBD_STAGE_DATA_OUT) return; /* unexpected: ignore, the next SETUP resets */
    if (len > d->len - d->out_len) {
        stall(d);
        return;
    }
    memcpy(d->buf + d->out_len, data, len);
    d->out_len = (uint16_t)(d->out_len + len);
    if (d->out_len < d->len && len == USBD_EP0_SIZE) {
        d->port->ep0_out_arm(d->port->ctx);
        return;
    }
    uint16_t wv = (uint16_t)(d->setup[2] | d->setup[3] << 8), wi = (uint16_t)(d->setup[4] | d->setup[5] << 8);
    int rc = d->out_len == d->len
                 ? d->app->set_report(d->app->app, (uint8_t)wi, (uint8_t)(wv >> 8), (uint8_t)wv, d->buf, d->out_len)
                 : -1; /* short packet before wLength: the host gave up */
    if (rc < 0) stall(d);
    else status_in(d);
}

void usbd_ep0_in_done(usbd_t *d)
{
    if (d->stage == USBD_STAGE_DATA_IN) {
        send_next(d);
    } else if (d->stage == USBD_STAGE_STATUS_IN) {
        d->stage = USBD_STAGE_IDLE;
        uint8_t req = d->setup[1];
        if (RT_TYPE(d->setup[0]) == TYPE_STD && req == SET_ADDRESS) {
            d->address = d->pending_address;
            d->state = d->address ? USBD_ADDRESS : USBD_DEFAULT;
            if (!d->port->address_at_setup) d->port->set_address(d->port->ctx, d->address);
        }
    }
}

int usbd_send_report(usbd_t *d, uint8_t iface, const uint8_t *report, uint16_t len)
{
    if (d->state != USBD_CONFIGURED || iface >= USBD_NUM_IFACES) return QT_EBUSY;
    if (iface == 0 ? d->halted_vendor : d->halted_sensor) return QT_EBUSY;
    return d->port->ep_in(d->port->ctx, iface == 0 ? USBD_EP_VENDOR : USBD_EP_SENSOR, report, len);
}
