/* hal/usb/usbd.c driven by replayed SETUP packets against a fake port: descriptor
 * lengths and chains (walked here from bLength fields, independently of the builder),
 * wLength truncation, the zero-length-packet rule, stalls for unsupported requests and
 * states, SET_ADDRESS after the status stage (or at SETUP for ports that need it), HID
 * class requests and feature reports through GET/SET_REPORT (USB 2.0 ch. 9, HID 1.11 7.2). */
#include <stdint.h>

#include "check.h"
#include "qtrack/proto.h"
#include "usbd.h"
#include "qtrack/err.h"

/* ---- fake port ---- */
typedef struct {
    uint8_t data[1024];
    uint16_t len;
    uint16_t pkt[64];
    int npkt;
    int stalled, out_armed, pending_in;
    int addr_calls;
    uint8_t addr;
    int addr_when; /* 0 never, 1 during SETUP, 2 after the status stage */
    int in_setup;
    int opened, ep_stall_calls;
} fake_t;
static fake_t F;

static void f_ep0_in(void *c, const uint8_t *d, uint16_t n)
{
    (void)c;
    if (n) memcpy(F.data + F.len, d, n);
    F.len = (uint16_t)(F.len + n);
    F.pkt[F.npkt++] = n;
    F.pending_in = 1;
}
static void f_stall(void *c) { (void)c, F.stalled = 1; }
static void f_arm(void *c) { (void)c, F.out_armed = 1; }
static void f_addr(void *c, uint8_t a)
{
    (void)c;
    F.addr_calls++, F.addr = a, F.addr_when = F.in_setup ? 1 : 2;
}
static void f_open(void *c, uint8_t ep, uint16_t mps, uint8_t iv) { (void)c, (void)ep, (void)mps, (void)iv, F.opened++; }
static int f_ep_in(void *c, uint8_t ep, const uint8_t *d, uint16_t n) { (void)c, (void)ep, (void)d, (void)n; return 0; }
static void f_ep_stall(void *c, uint8_t ep, int on) { (void)c, (void)ep, (void)on, F.ep_stall_calls++; }

static usbd_port_t port = {NULL, f_ep0_in, f_stall, f_arm, f_addr, f_open, f_ep_in, f_ep_stall, 0};

/* ---- test application ---- */
static int app_get(void *a, uint8_t iface, uint8_t type, uint8_t id, uint8_t *buf, uint16_t cap)
{
    (void)a;
    if (cap < 64) return -1;
    if (iface == 0 && type == USBD_REPORT_FEATURE && id == QT_PROTO_ID_INFO) {
        qt_proto_info_t info;
        memset(&info, 0, sizeof info);
        info.proto = QT_PROTO_VERSION, info.rate_hz = 1000, info.max_rate_hz = QT_PROTO_MAX_RATE_HZ;
        strcpy(info.board, "test"), strcpy(info.imu, "fake"), strcpy(info.serial, "SN1");
        return qt_proto_enc_info(&info, buf);
    }
    if (iface == 1 && type == USBD_REPORT_FEATURE && id == QT_PROTO_SENSOR_FEATURE_ID) {
        const uint8_t f[QT_PROTO_SENSOR_FEATURE_LEN] = {QT_PROTO_SENSOR_FEATURE_ID, 2, 2, 2, 10, 0, 0, 0, 4, 0, 0, 0, 0, 0};
        memcpy(buf, f, sizeof f);
        return sizeof f;
    }
    if (iface == 1 && type == USBD_REPORT_INPUT && id == QT_PROTO_SENSOR_INPUT_ID) {
        const int16_t q[4] = {16384, 0, 0, 0};
        return qt_proto_enc_sensor_input(q, QT_PROTO_SENSOR_STATE_READY, QT_PROTO_SENSOR_EV_POLL_RESPONSE, buf);
    }
    return -1;
}
static qt_proto_config_t last_cfg;
static int app_set(void *a, uint8_t iface, uint8_t type, uint8_t id, const uint8_t *d, uint16_t n)
{
    (void)a;
    if (iface == 0 && type == USBD_REPORT_FEATURE && id == QT_PROTO_ID_CONFIG)
        return qt_proto_dec_config(d, n, &last_cfg) == QT_OK ? 0 : -1;
    return -1;
}
static usbd_hid_app_t app = {NULL, app_get, app_set, NULL};
static usbd_t D;

/* ---- host side of control transfers ---- */
static void clear(void)
{
    F.len = 0, F.npkt = 0, F.stalled = 0, F.out_armed = 0, F.pending_in = 0;
}

static void setup(uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, uint16_t wl)
{
    const uint8_t s[8] = {rt, req, (uint8_t)wv, (uint8_t)(wv >> 8), (uint8_t)wi, (uint8_t)(wi >> 8), (uint8_t)wl, (uint8_t)(wl >> 8)};
    clear();
    F.in_setup = 1;
    usbd_setup(&D, s);
    F.in_setup = 0;
}

/* control read: returns the data length, or -1 for a stall */
static int ctl_in(uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, uint16_t wl)
{
    setup(rt, req, wv, wi, wl);
    for (int guard = 0; guard < 64 && !F.stalled; guard++) {
        if (F.pending_in) {
            F.pending_in = 0;
            usbd_ep0_in_done(&D); /* the host took the packet */
        } else if (F.out_armed) {
            F.out_armed = 0;
            usbd_ep0_out(&D, NULL, 0); /* status stage */
            return F.len;
        } else {
            break;
        }
    }
    return F.stalled ? -1 : -2;
}

/* control write or no-data request: 0 done (status ZLP seen), -1 stall */
static int ctl_out(uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, const uint8_t *data, uint16_t wl)
{
    setup(rt, req, wv, wi, wl);
    uint16_t off = 0;
    while (!F.stalled && off < wl && F.out_armed) {
        uint16_t n = wl - off > 64 ? 64 : (uint16_t)(wl - off);
        F.out_armed = 0;
        usbd_ep0_out(&D, data + off, n);
        off = (uint16_t)(off + n);
    }
    if (F.stalled) return -1;
    if (!F.pending_in || F.len != 0) return -2; /* the status stage is one IN ZLP */
    F.pending_in = 0;
    usbd_ep0_in_done(&D);
    return 0;
}

static uint16_t le16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }

static void test_enumeration(void)
{
    usbd_init(&D, &port, &app, "0123456789AB");
    usbd_reset(&D);
    /* device descriptor: 18 bytes, EP0 size, IDs; truncated to wLength */
    CHECK(ctl_in(0x80, 6, 0x0100, 0, 64) == 18 && F.data[0] == 18 && F.data[1] == 1, "device descriptor");
    CHECK(F.data[7] == 64 && le16(F.data + 8) == QT_PROTO_USB_VID && le16(F.data + 10) == QT_PROTO_USB_PID, "EP0 size and IDs");
    CHECK(le16(F.data + 2) == 0x0200 && F.data[17] == 1, "bcdUSB 2.00, one configuration");
    CHECK(F.npkt == 1, "one packet");
    CHECK(ctl_in(0x80, 6, 0x0100, 0, 8) == 8, "truncated to wLength 8");
    /* SET_ADDRESS: applied only after the status stage */
    F.addr_calls = 0;
    setup(0x00, 5, 23, 0, 0);
    CHECK(F.addr_calls == 0, "address not applied before the status stage");
    CHECK(F.pending_in && F.len == 0, "status stage is an IN ZLP");
    F.pending_in = 0;
    usbd_ep0_in_done(&D);
    CHECK(F.addr_calls == 1 && F.addr == 23 && F.addr_when == 2, "address applied after the status stage");
    CHECK(D.state == USBD_ADDRESS, "address state");
    CHECK(ctl_out(0x00, 5, 200, 0, NULL, 0) == -1, "address > 127 stalls");
    /* configuration descriptor: header first, then all of it; walk the chain */
    CHECK(ctl_in(0x80, 6, 0x0200, 0, 9) == 9, "config header");
    uint16_t total = le16(F.data + 2);
    int n = ctl_in(0x80, 6, 0x0200, 0, 255);
    CHECK(n == total, "config total %d vs wTotalLength %u", n, total);
    uint8_t cfg[256];
    memcpy(cfg, F.data, (size_t)n);
    int ifaces = 0, eps = 0, want_eps = 0, sum = 0, hid_len[2] = {0, 0}, cur = -1;
    for (int p = 0; p < n;) {
        uint8_t bl = cfg[p], ty = cfg[p + 1];
        CHECK(bl >= 2 && p + bl <= n, "descriptor at %d fits", p);
        if (bl < 2) break;
        if (ty == 2) CHECK(bl == 9, "config bLength");
        if (ty == 4) {
            ifaces++, want_eps += cfg[p + 4], cur = cfg[p + 2];
            CHECK(bl == 9 && cfg[p + 5] == 3, "HID interface");
        }
        if (ty == 5) {
            eps++;
            CHECK(bl == 7 && (cfg[p + 3] & 3) == 3 && le16(cfg + p + 4) <= 64, "interrupt endpoint");
        }
        if (ty == 0x21 && cur >= 0 && cur < 2) {
            CHECK(bl == 9 && le16(cfg + p + 2) == 0x0111 && cfg[p + 6] == 0x22, "HID 1.11 descriptor");
            hid_len[cur] = le16(cfg + p + 7);
        }
        sum += bl;
        p += bl;
    }
    CHECK(sum == total && ifaces == cfg[4] && eps == want_eps, "chain: %d bytes, %d interfaces, %d endpoints", sum, ifaces, eps);
    /* interface requests before SET_CONFIGURATION stall */
    CHECK(ctl_in(0xA1, 0x01, 0x0320, 0, 64) == -1, "GET_REPORT before configuration stalls");
    CHECK(ctl_out(0x00, 9, 2, 0, NULL, 0) == -1, "SET_CONFIGURATION 2 stalls");
    CHECK(ctl_out(0x00, 9, 1, 0, NULL, 0) == 0 && D.state == USBD_CONFIGURED && F.opened == 2, "configured");
    CHECK(ctl_in(0x80, 8, 0, 0, 1) == 1 && F.data[0] == 1, "GET_CONFIGURATION");
    /* report descriptors: lengths as the HID descriptors say */
    for (int i = 0; i < 2; i++) {
        int r = ctl_in(0x81, 6, 0x2200, (uint16_t)i, 255);
        CHECK(r == hid_len[i] && r > 0, "report descriptor %d: %d bytes, HID descriptor says %d", i, r, hid_len[i]);
        const uint8_t *want = i ? qt_proto_hid_sensor_desc : qt_proto_hid_vendor_desc;
        CHECK(r > 0 && !memcmp(F.data, want, (size_t)r), "report descriptor %d bytes", i);
        CHECK(ctl_in(0x81, 6, 0x2100, (uint16_t)i, 9) == 9 && F.data[1] == 0x21, "HID descriptor %d", i);
    }
    /* strings: LANGID, then UTF-16LE with the serial number */
    CHECK(ctl_in(0x80, 6, 0x0300, 0, 255) == 4 && le16(F.data + 2) == 0x0409, "LANGID");
    n = ctl_in(0x80, 6, 0x0303, 0x0409, 255);
    CHECK(n == 2 + 2 * 12 && F.data[0] == n && F.data[2] == '0' && F.data[3] == 0 && F.data[24] == 'B', "serial");
    CHECK(ctl_in(0x80, 6, 0x0303, 0x0407, 255) == -1, "unsupported LANGID stalls");
    CHECK(ctl_in(0x80, 6, 0x0309, 0x0409, 255) == -1, "unknown string stalls");
}

static void test_rules(void)
{
    /* zero-length-packet rule on a 64-byte answer */
    CHECK(ctl_in(0xA1, 0x01, 0x0300 | QT_PROTO_ID_INFO, 0, 255) == 64, "GET_REPORT feature 64 bytes");
    CHECK(F.npkt == 2 && F.pkt[0] == 64 && F.pkt[1] == 0, "short of wLength on a full packet: ZLP follows");
    qt_proto_info_t info;
    CHECK(qt_proto_dec_info(F.data, 64, &info) == 0 && !strcmp(info.board, "test"), "feature report decodes");
    CHECK(ctl_in(0xA1, 0x01, 0x0300 | QT_PROTO_ID_INFO, 0, 64) == 64 && F.npkt == 1, "exactly wLength: no ZLP");
    CHECK(ctl_in(0xA1, 0x01, 0x0300 | QT_PROTO_ID_INFO, 0, 20) == 20 && F.npkt == 1, "truncated report");
    /* SET_REPORT feature, data stage OUT */
    qt_proto_config_t c = {500, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT | QT_PROTO_STREAM_RAW, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    uint8_t rep[64];
    qt_proto_enc_config(&c, rep);
    CHECK(ctl_out(0x21, 0x09, 0x0300 | QT_PROTO_ID_CONFIG, 0, rep, 64) == 0 && last_cfg.rate_hz == 500, "SET_REPORT");
    rep[10] ^= 1; /* corrupted: the application refuses it, the stack stalls */
    CHECK(ctl_out(0x21, 0x09, 0x0300 | QT_PROTO_ID_CONFIG, 0, rep, 64) == -1 && last_cfg.rate_hz == 500, "bad report stalls");
    /* sensor interface */
    CHECK(ctl_in(0xA1, 0x01, 0x0300 | QT_PROTO_SENSOR_FEATURE_ID, 1, 255) == QT_PROTO_SENSOR_FEATURE_LEN, "sensor feature");
    CHECK(F.data[0] == 1 && F.data[2] == 2, "power state readable (hid-sensor-hub reads it at probe)");
    CHECK(ctl_in(0xA1, 0x01, 0x0100 | QT_PROTO_SENSOR_INPUT_ID, 1, 255) == QT_PROTO_SENSOR_INPUT_LEN, "sensor input");
    CHECK(F.data[0] == 2 && le16(F.data + 15) == (100000000 & 0xFFFF), "input report ID 2, w = 1 in units of 1e-8, last");
    CHECK(ctl_in(0xA1, 0x01, 0x0100 | QT_PROTO_SENSOR_FEATURE_ID, 1, 255) == -1, "no input report under the feature's ID");
    /* idle */
    CHECK(ctl_out(0x21, 0x0A, 0x0500, 0, NULL, 0) == 0, "SET_IDLE");
    CHECK(ctl_in(0xA1, 0x02, 0, 0, 1) == 1 && F.data[0] == 5, "GET_IDLE");
    /* status and halt */
    CHECK(ctl_in(0x80, 0, 0, 0, 2) == 2 && F.data[0] == 0 && F.data[1] == 0, "device status: bus powered");
    CHECK(ctl_out(0x02, 3, 0, USBD_EP_VENDOR, NULL, 0) == 0, "SET_FEATURE halt");
    CHECK(ctl_in(0x82, 0, 0, USBD_EP_VENDOR, 2) == 2 && F.data[0] == 1, "endpoint halted");
    uint8_t r[64] = {1};
    CHECK(usbd_send_report(&D, 0, r, 64) == QT_EBUSY, "no reports while halted");
    CHECK(ctl_out(0x02, 1, 0, USBD_EP_VENDOR, NULL, 0) == 0, "CLEAR_FEATURE halt");
    CHECK(ctl_in(0x82, 0, 0, USBD_EP_VENDOR, 2) == 2 && F.data[0] == 0 && usbd_send_report(&D, 0, r, 64) == 0, "cleared");
    CHECK(ctl_in(0x81, 10, 0, 1, 1) == 1 && F.data[0] == 0, "GET_INTERFACE");
    CHECK(ctl_out(0x01, 11, 0, 1, NULL, 0) == 0, "SET_INTERFACE alt 0");
    /* requests that must stall */
    struct { uint8_t rt, req; uint16_t wv, wi, wl; const char *what; } st[] = {
        {0x80, 6, 0x0600, 0, 10, "DEVICE_QUALIFIER (full-speed only)"},
        {0x80, 6, 0x0700, 0, 9, "OTHER_SPEED_CONFIGURATION"},
        {0x80, 6, 0x0201, 0, 9, "configuration index 1"},
        {0x00, 3, 2, 0, 0, "SET_FEATURE TEST_MODE"},
        {0x00, 3, 1, 0, 0, "SET_FEATURE remote wakeup (not advertised)"},
        {0x00, 7, 0x0100, 0, 18, "SET_DESCRIPTOR"},
        {0xC0, 1, 0, 0, 4, "vendor request"},
        {0xA1, 0x03, 0, 0, 1, "GET_PROTOCOL (not a boot device)"},
        {0x21, 0x0B, 0, 0, 0, "SET_PROTOCOL"},
        {0xA1, 0x01, 0x0200 | 1, 0, 64, "GET_REPORT of an output report"},
        {0xA1, 0x01, 0x0377, 0, 64, "GET_REPORT of an unknown report"},
        {0xA1, 0x01, 0x0320, 2, 64, "GET_REPORT on interface 2"},
        {0x81, 6, 0x2200, 2, 255, "report descriptor of interface 2"},
        {0x01, 11, 1, 0, 0, "SET_INTERFACE alt 1"},
        {0x82, 0, 0, 0x83, 2, "GET_STATUS of a missing endpoint"},
    };
    for (size_t k = 0; k < sizeof st / sizeof st[0]; k++) {
        int rc = st[k].rt & 0x80 ? ctl_in(st[k].rt, st[k].req, st[k].wv, st[k].wi, st[k].wl)
                                 : ctl_out(st[k].rt, st[k].req, st[k].wv, st[k].wi, NULL, st[k].wl);
        CHECK(rc == -1, "%s must stall (got %d)", st[k].what, rc);
    }
    /* a new SETUP after a stall works again */
    CHECK(ctl_in(0x80, 6, 0x0100, 0, 18) == 18, "recovers after a stall");
}

static void test_address_at_setup(void)
{
    usbd_port_t p2 = port;
    p2.address_at_setup = 1;
    usbd_init(&D, &p2, &app, "X");
    usbd_reset(&D);
    F.addr_calls = 0;
    setup(0x00, 5, 42, 0, 0);
    CHECK(F.addr_calls == 1 && F.addr == 42 && F.addr_when == 1, "OTG-style port gets the address at SETUP");
    F.pending_in = 0;
    usbd_ep0_in_done(&D);
    CHECK(F.addr_calls == 1 && D.state == USBD_ADDRESS, "and not again after the status stage");
    /* bus reset returns to the default state and address 0 */
    usbd_reset(&D);
    CHECK(D.state == USBD_DEFAULT && F.addr == 0, "reset");
    CHECK(ctl_in(0x80, 8, 0, 0, 1) == -1, "GET_CONFIGURATION in the default state stalls");
}

int main(void)
{
    test_enumeration();
    test_rules();
    test_address_at_setup();
    return check_report("test_usbd");
}
