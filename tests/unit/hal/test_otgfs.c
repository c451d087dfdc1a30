/* hal/stm32/otgfs.c, the STM32F4 OTG_FS device port, against a fake register block that
 * follows RM0383's sequences (otgfs_fake.c): core and device initialization, the USB reset
 * (FIFO sizes, STUPCNT, masks), enumeration by a host (SETUP through the RX FIFO status
 * entries, IN packets through DIEPTSIZ/DIEPCTL and the TX FIFO, OUT data and status stages),
 * SET_ADDRESS with DCFG.DAD written before its status stage, descriptors longer than one
 * packet, feature reports both ways, interrupt IN reports, stalls and halts, a second reset.
 * The bytes the host receives are checked against the stack's descriptors and a field-level
 * reading of them (USB 2.0 9.6), and the fake counts any departure from the manual. */
#include <stdint.h>

#include "check.h"
#include "otgfs.h"
#include "otgfs_fake.h"
#include "qtrack/proto.h"
#include "usbd.h"
#include "qtrack/err.h"

static otgfs_t O;
static usbd_t D;
static uint8_t last_set[64];
static int set_calls;

static int app_get(void *a, uint8_t iface, uint8_t type, uint8_t id, uint8_t *buf, uint16_t cap)
{
    (void)a;
    if (cap < 64 || iface != 0 || type != USBD_REPORT_FEATURE || id != QT_PROTO_ID_INFO) return -1;
    qt_proto_info_t info;
    memset(&info, 0, sizeof info);
    info.proto = QT_PROTO_VERSION, info.rate_hz = 500, info.max_rate_hz = QT_PROTO_MAX_RATE_HZ;
    strcpy(info.board, "blackpill-f411"), strcpy(info.imu, "fake"), strcpy(info.serial, "SN1");
    return qt_proto_enc_info(&info, buf);
}

static int app_set(void *a, uint8_t iface, uint8_t type, uint8_t id, const uint8_t *d, uint16_t n)
{
    (void)a, (void)id;
    if (iface != 0 || type != USBD_REPORT_FEATURE || n != 64) return -1;
    memcpy(last_set, d, 64), set_calls++;
    return 0;
}

static usbd_hid_app_t app = {NULL, app_get, app_set, NULL};
static uint32_t delayed_ms;
static void delay(uint32_t ms) { delayed_ms += ms; }

static void pump(void)
{
    for (int i = 0; i < 4; i++) otgfs_poll(&O);
}

static void mk(uint8_t *s, uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, uint16_t wl)
{
    const uint8_t t[8] = {rt, req, (uint8_t)wv, (uint8_t)(wv >> 8), (uint8_t)wi, (uint8_t)(wi >> 8), (uint8_t)wl, (uint8_t)(wl >> 8)};
    memcpy(s, t, 8);
}

static int npackets;
/* An IN transaction retried while NAKed (the port is polled between tries), as a host does. */
static int in_retry(uint8_t ep, uint8_t *buf, uint16_t *len)
{
    for (int t = 0; t < 20; t++) {
        int r = fk_in(ep, buf, len);
        if (r != FK_NAK) return r;
        pump();
    }
    return FK_NAK;
}

static int out_retry(uint8_t ep, const uint8_t *d, uint16_t len)
{
    for (int t = 0; t < 20; t++) {
        int r = fk_out(ep, d, len);
        if (r != FK_NAK) return r;
        pump();
    }
    return FK_NAK;
}

/* control read: the data length, -1 stalled, -2 the device did not complete it */
static int ctl_in(uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, uint16_t wl, uint8_t *buf)
{
    uint8_t s[8];
    mk(s, rt, req, wv, wi, wl);
    if (fk_setup(s) != FK_ACK) return -2;
    pump();
    int total = 0;
    npackets = 0;
    for (;;) {
        uint8_t pkt[64];
        uint16_t n;
        int r = in_retry(0, pkt, &n);
        if (r == FK_STALL) return -1;
        if (r != FK_ACK) return -2;
        memcpy(buf + total, pkt, n), total += n, npackets++;
        pump();
        if (n < 64 || total >= wl) break;
    }
    int r = out_retry(0, NULL, 0); /* status stage: a zero-length OUT */
    pump();
    return r == FK_ACK ? total : r == FK_STALL ? -1 : -2;
}

/* control write / no data: 0 done, -1 stalled, -2 not completed */
static int ctl_out(uint8_t rt, uint8_t req, uint16_t wv, uint16_t wi, const uint8_t *data, uint16_t wl)
{
    uint8_t s[8];
    mk(s, rt, req, wv, wi, wl);
    if (fk_setup(s) != FK_ACK) return -2;
    pump();
    for (uint16_t off = 0; off < wl;) {
        uint16_t n = wl - off > 64 ? 64 : (uint16_t)(wl - off);
        int r = out_retry(0, data + off, n);
        if (r == FK_STALL) return -1;
        if (r != FK_ACK) return -2;
        off = (uint16_t)(off + n);
        pump();
    }
    uint8_t z[64];
    uint16_t n = 99;
    int r = in_retry(0, z, &n); /* status stage: a zero-length IN */
    pump();
    if (r == FK_STALL) return -1;
    return r == FK_ACK && n == 0 ? 0 : -2;
}

static uint16_t le16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }

int main(void)
{
    fk_init();
    otgfs_init(&O, &D, delay);
    usbd_init(&D, &O.port, &app, "SN123");
    /* RM0383 22.17.1-3: device mode forced, FS PHY, TRDT, PHY powered, VBUS sensing off, connected */
    uint32_t gusbcfg = fk_reg(0x00C);
    CHECK((gusbcfg >> 30) & 1u, "GUSBCFG.FDMOD (device mode) 0x%x", gusbcfg);
    CHECK(((gusbcfg >> 10) & 0xFu) == 6u, "TRDT 6 for a 96 MHz AHB: %u", (gusbcfg >> 10) & 0xFu);
    CHECK(delayed_ms >= 25, "25 ms after forcing device mode: %u", delayed_ms);
    CHECK((fk_reg(0x038) >> 16) & 1u, "GCCFG.PWRDWN (transceiver on)");
    CHECK((fk_reg(0x038) >> 21) & 1u, "GCCFG.NOVBUSSENS (no VBUS on PA9)");
    CHECK((fk_reg(0x800) & 3u) == 3u, "DCFG.DSPD full speed");
    CHECK(!((fk_reg(0x804) >> 1) & 1u), "DCTL.SDIS cleared: connected");
    uint32_t msk = fk_reg(0x018);
    CHECK((msk & (1u << 12)) && (msk & (1u << 13)) && (msk & (1u << 4)) && (msk & (1u << 18)) && (msk & (1u << 19)),
          "GINTMSK: USBRST ENUMDNE RXFLVL IEPINT OEPINT 0x%x", msk);

    /* USB reset: 22.17.5 */
    fk_bus_reset();
    pump();
    CHECK(!(fk_reg(0x014) & (1u << 12)), "USBRST handled and cleared");
    uint32_t rxf = fk_reg(0x024), tx0 = fk_reg(0x028), tx1 = fk_reg(0x104), tx2 = fk_reg(0x108);
    CHECK(rxf >= 16u + 2u * 3u, "RX FIFO holds a 64-byte packet, 3 SETUPs and status: %u words", rxf);
    CHECK((tx0 & 0xFFFFu) == rxf && (tx0 >> 16) >= 16u, "TX0 after RX, >= 16 words: 0x%x", tx0);
    CHECK((tx1 & 0xFFFFu) == (tx0 & 0xFFFFu) + (tx0 >> 16) && (tx1 >> 16) >= 16u, "TX1 after TX0: 0x%x", tx1);
    CHECK((tx2 & 0xFFFFu) == (tx1 & 0xFFFFu) + (tx1 >> 16) && (tx2 >> 16) >= 8u, "TX2 after TX1: 0x%x", tx2);
    CHECK((tx2 & 0xFFFFu) + (tx2 >> 16) <= 320u, "all FIFOs within the 1.25 KiB of FIFO RAM: %u words",
          (tx2 & 0xFFFFu) + (tx2 >> 16));
    CHECK(((fk_reg(0xB10) >> 29) & 3u) == 3u, "DOEPTSIZ0.STUPCNT = 3 after reset");
    CHECK((fk_reg(0x81C) & 0x10001u) == 0x10001u, "DAINTMSK: EP0 IN and OUT");
    CHECK(((fk_reg(0x814) >> 3) & 1u) && (fk_reg(0x814) & 1u), "DOEPMSK: STUP and XFRC");
    CHECK(O.resets == 1, "one reset seen");
    fk_enum_done();
    pump();
    CHECK(!(fk_reg(0x014) & (1u << 13)), "ENUMDNE handled");

    /* device descriptor at address 0 */
    uint8_t b[512];
    int n = ctl_in(0x80, 6, 0x0100, 0, 64, b);
    uint16_t dl;
    const uint8_t *dd = usbd_device_desc(&dl);
    CHECK(n == 18 && dl == 18 && !memcmp(b, dd, 18), "device descriptor over the port: %d bytes", n);
    CHECK(b[0] == 18 && b[1] == 1 && le16(b + 2) == 0x0200 && b[7] == 64 && le16(b + 8) == 0x1209,
          "bLength 18, DEVICE, USB 2.0, EP0 64, VID 1209: %02x %02x %04x %u %04x", b[0], b[1], le16(b + 2), b[7],
          le16(b + 8));

    /* SET_ADDRESS: DAD written at SETUP, taken at the status stage (the fake checks) */
    CHECK(ctl_out(0x00, 5, 7, 0, NULL, 0) == 0, "SET_ADDRESS 7");
    CHECK(fk_address() == 7, "the device answers at 7: %u", fk_address());
    uint8_t s[8];
    mk(s, 0x80, 6, 0x0100, 0, 18);
    CHECK(fk_setup(s) == FK_NOANSWER, "no answer at address 0 any more");
    fk_set_host_address(7);

    /* configuration descriptor: 9 bytes, then all of it (more than one packet) */
    n = ctl_in(0x80, 6, 0x0200, 0, 9, b);
    uint16_t total = le16(b + 2), cl;
    const uint8_t *cd = usbd_config_desc(&cl);
    CHECK(n == 9 && b[1] == 2 && total == cl, "config header: %d bytes, wTotalLength %u (stack %u)", n, total, cl);
    n = ctl_in(0x80, 6, 0x0200, 0, 255, b);
    CHECK(n == (int)cl && !memcmp(b, cd, cl), "whole configuration over the port: %d of %u bytes", n, cl);
    CHECK(npackets == (int)(cl / 64 + 1), "%u bytes in %d packets (64 + ... + a short one)", cl, npackets);
    int walked = 0, eps = 0;
    for (int off = 0; off < n && b[off] >= 2; off += b[off], walked++)
        if (b[off + 1] == 5) eps++;
    CHECK(eps == 2, "two endpoint descriptors found walking bLength (%d descriptors)", walked);

    /* the serial number string */
    n = ctl_in(0x80, 6, 0x0300 | dd[16], 0x0409, 255, b);
    CHECK(n == 2 + 2 * 5 && b[1] == 3 && b[2] == 'S' && b[4] == 'N' && b[10] == '3' && b[11] == 0,
          "serial string SN123 in UTF-16LE: %d bytes", n);

    /* SET_CONFIGURATION opens EP1 (vendor reports) and EP2 (sensor), interrupt IN */
    CHECK(ctl_out(0x00, 9, 1, 0, NULL, 0) == 0, "SET_CONFIGURATION 1");
    uint16_t mps;
    uint8_t type, txf;
    CHECK(fk_ep_configured(1, &mps, &type, &txf) && mps == 64 && type == 3 && txf == 1,
          "EP1 active, 64 bytes, interrupt, TX FIFO 1: %u %u %u", mps, type, txf);
    CHECK(fk_ep_configured(2, &mps, &type, &txf) && mps == 32 && type == 3 && txf == 2,
          "EP2 active, 32 bytes, interrupt, TX FIFO 2: %u %u %u", mps, type, txf);
    CHECK((fk_reg(0x81C) & 6u) == 6u, "DAINTMSK has EP1 and EP2 IN");

    /* feature reports: SET (an OUT data stage) and GET */
    uint8_t rep[64];
    qt_proto_config_t cfg = {250, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&cfg, rep);
    CHECK(ctl_out(0x21, 0x09, 0x0300 | QT_PROTO_ID_CONFIG, 0, rep, 64) == 0, "SET_REPORT feature CONFIG");
    CHECK(set_calls == 1 && !memcmp(last_set, rep, 64), "the application got the 64 bytes (%d)", set_calls);
    n = ctl_in(0xA1, 0x01, 0x0300 | QT_PROTO_ID_INFO, 0, 64, b);
    qt_proto_info_t info;
    CHECK(n == 64 && qt_proto_dec_info(b, 64, &info) == QT_OK && info.rate_hz == 500 &&
              !strcmp(info.board, "blackpill-f411"),
          "GET_REPORT feature INFO: %d bytes, CRC good, board %s", n, n == 64 ? info.board : "?");
    n = ctl_in(0xA1, 0x01, 0x0300 | 0x7E, 0, 64, b);
    CHECK(n == -1, "GET_REPORT of an unknown ID stalls: %d", n);

    /* interrupt IN: one report at a time per endpoint */
    uint8_t r1[64], r2[64], got[64];
    for (int i = 0; i < 64; i++) r1[i] = (uint8_t)(i * 7 + 1), r2[i] = (uint8_t)(200 - i);
    uint16_t gl;
    CHECK(fk_in(1, got, &gl) == FK_NAK, "EP1 NAKs with nothing queued");
    CHECK(usbd_send_report(&D, 0, r1, 64) == 0, "report queued");
    CHECK(usbd_send_report(&D, 0, r2, 64) == QT_EBUSY, "busy until the host took it");
    CHECK(fk_in(1, got, &gl) == FK_ACK && gl == 64 && !memcmp(got, r1, 64), "the host gets the report (%u)", gl);
    pump();
    CHECK(usbd_send_report(&D, 0, r2, 64) == 0, "free again after XFRC");
    CHECK(fk_in(1, got, &gl) == FK_ACK && gl == 64 && !memcmp(got, r2, 64), "the second report (%u)", gl);
    int sent = 0;
    for (int k = 0; k < 1000; k++) { /* a second of 1 kHz polling: every queued report arrives whole */
        r1[0] = (uint8_t)k;
        if (usbd_send_report(&D, 0, r1, 64) == 0) sent++;
        if (fk_in(1, got, &gl) == FK_ACK) CHECK(gl == 64 && got[0] == (uint8_t)k, "report %d intact", k);
        pump();
    }
    CHECK(sent == 1000, "1000 reports in 1000 polls: %d", sent);
    uint8_t sens[QT_PROTO_SENSOR_INPUT_LEN];
    const int16_t q[4] = {16384, 0, 0, 0};
    qt_proto_enc_sensor_input(q, QT_PROTO_SENSOR_STATE_READY, QT_PROTO_SENSOR_EV_DATA_UPDATED, sens);
    CHECK(usbd_send_report(&D, 1, sens, sizeof sens) == 0, "sensor report queued on EP2");
    CHECK(fk_in(2, got, &gl) == FK_ACK && gl == sizeof sens && !memcmp(got, sens, gl), "sensor report arrives (%u)",
          gl);
    pump();

    /* stalls: an unsupported request stalls; the next SETUP clears it */
    n = ctl_in(0x80, 6, 0x0F00, 0, 5, b);
    CHECK(n == -1, "GET_DESCRIPTOR(BOS) stalls: %d", n);
    n = ctl_in(0x80, 0, 0, 0, 2, b);
    CHECK(n == 2, "GET_STATUS works after the stall: %d", n);
    /* halt EP1 (SET_FEATURE ENDPOINT_HALT), then clear it */
    CHECK(ctl_out(0x02, 3, 0, 0x81, NULL, 0) == 0, "SET_FEATURE(ENDPOINT_HALT) on 0x81");
    CHECK(fk_in(1, got, &gl) == FK_STALL, "EP1 stalls while halted");
    CHECK(usbd_send_report(&D, 0, r1, 64) == QT_EBUSY, "no report while halted");
    CHECK(ctl_out(0x02, 1, 0, 0x81, NULL, 0) == 0, "CLEAR_FEATURE(ENDPOINT_HALT)");
    CHECK(fk_in(1, got, &gl) == FK_NAK, "EP1 NAKs again");
    CHECK((fk_reg(0x920) & (1u << 21)) == 0, "DIEPCTL1.STALL cleared");
    CHECK(usbd_send_report(&D, 0, r1, 64) == 0, "reports flow after the halt");

    /* a second bus reset: address 0, endpoints closed, enumeration again */
    fk_bus_reset();
    pump();
    fk_enum_done();
    pump();
    CHECK(fk_address() == 0 && ((fk_reg(0x800) >> 4) & 0x7Fu) == 0, "address 0 after the reset");
    CHECK(!fk_ep_configured(1, &mps, &type, &txf), "EP1 closed by the reset");
    n = ctl_in(0x80, 6, 0x0100, 0, 64, b);
    CHECK(n == 18, "enumerates again: %d", n);
    CHECK(O.resets == 2 && O.rx_bad == 0, "resets %u, bad RX entries %u", O.resets, O.rx_bad);

    CHECK(fk_violations() == 0, "%d departures from the reference manual, last: %s", fk_violations(),
          fk_last_violation());
    /* the fake's own checks are live: a FIFO write to a disabled endpoint is caught */
    otgfs_wr(0x1000u + 0x1000u * 2u, 0); /* EP2 is closed after the reset */
    CHECK(fk_violations() == 1, "the fake flags a TX FIFO write before EPENA");
    return check_report("test_otgfs");
}
