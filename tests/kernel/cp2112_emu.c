/* A Silicon Labs CP2112 (USB-HID to SMBus/I2C bridge with 8 GPIO) in user space over /dev/uhid,
 * so that the kernel's own hid-cp2112 driver gives a real /dev/i2c-N and a real gpiochip inside
 * the test guest (tests/kernel). Written from the CP2112 interface specification (AN495: report
 * IDs, transfer status codes) as hid-cp2112 uses it: feature reports for the version, SMBus
 * configuration, GPIO configuration/get/set and the PROM fields; output reports for the
 * transfer requests; input reports 0x13 (read data) and 0x16 (transfer status).
 *
 * Behind the bridge: an IMU register model (tests/unit/hal/imu_fake.c, an MPU-6050 at 0x68)
 * fed from a simulator CSV (t,gx,gy,gz,ax,ay,az,...: `qtrack sim`): every burst read of the
 * data registers takes the next row, so the device integrates exactly the simulated motion;
 * with --csv2 a second one at 0x69 (a reference segment's IMU), which "unplug2" on the --ctl
 * FIFO takes off the bus (its address NACKs from then on).
 * GPIO: pin 0 data ready (a square wave at --drdy-hz, or held low), pin 1 the LED (every
 * change counted), pin 2 the button (active low; "press"/"release" written to --ctl FIFO).
 *
 * usage: cp2112_emu --csv FILE [--csv2 FILE] [--ctl FIFO] [--drdy-hz N] [--loop]
 * Prints "QTK emu ..." lines: when created, on each LED change, and its counts at SIGTERM. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/uhid.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include "imu_fake.h"

enum { GPIO_DRDY = 0, GPIO_LED = 1, GPIO_BUTTON = 2, IMU_ADDR = 0x68 };

/* report IDs (AN495) */
enum {
    R_GPIO_CONFIG = 0x02, R_GPIO_GET = 0x03, R_GPIO_SET = 0x04, R_VERSION = 0x05, R_SMBUS_CONFIG = 0x06,
    R_READ = 0x10, R_WRITE_READ = 0x11, R_READ_FORCE = 0x12, R_READ_RESPONSE = 0x13, R_WRITE = 0x14,
    R_STATUS_REQUEST = 0x15, R_STATUS_RESPONSE = 0x16, R_CANCEL = 0x17, R_LOCK = 0x20, R_USB_CONFIG = 0x21,
    R_MANUFACTURER = 0x22, R_PRODUCT = 0x23, R_SERIAL = 0x24,
};

/* report ID, direction (0 feature, 1 output, 2 input), payload bytes after the ID */
static const struct { uint8_t id, kind, len; } reports[] = {
    {0x01, 0, 1},  {R_GPIO_CONFIG, 0, 4}, {R_GPIO_GET, 0, 1},  {R_GPIO_SET, 0, 2},     {R_VERSION, 0, 2},
    {R_SMBUS_CONFIG, 0, 13}, {R_READ, 1, 3}, {R_WRITE_READ, 1, 20}, {R_READ_FORCE, 1, 2}, {R_READ_RESPONSE, 2, 63},
    {R_WRITE, 1, 63}, {R_STATUS_REQUEST, 1, 1}, {R_STATUS_RESPONSE, 2, 6}, {R_CANCEL, 1, 1}, {R_LOCK, 0, 1},
    {R_USB_CONFIG, 0, 9}, {R_MANUFACTURER, 0, 63}, {R_PRODUCT, 0, 63}, {R_SERIAL, 0, 63},
};

/* an IMU on the bus: its register model and the rows it plays */
typedef struct {
    uint8_t addr;
    int gone; /* unplugged */
    imu_fake_t imu;
    imu_bus_t bus;
    double (*rows)[6];
    long nrows, next;
} chip_t;

static struct {
    int fd;
    chip_t chip[2];
    int nchips;
    int loop;
    /* the transfer in flight: status and the bytes waiting for READ_FORCE */
    uint8_t st0, st1, pending[512];
    uint16_t npending, off, xfer_len;
    uint8_t gpio_dir, gpio_pp, gpio_out, smbus[13];
    int button_down, drdy;
    long led_changes, gpio_sets, transfers, samples, nacks, gets, sets;
} E;

static volatile sig_atomic_t stop;
static void on_signal(int s) { (void)s, stop = 1; }

static size_t descriptor(uint8_t *d)
{
    size_t n = 0;
    const uint8_t head[] = {0x06, 0x00, 0xFF, 0x09, 0x01, 0xA1, 0x01, 0x15, 0x00, 0x26, 0xFF, 0x00, 0x75, 0x08};
    memcpy(d, head, sizeof head), n = sizeof head;
    for (size_t i = 0; i < sizeof reports / sizeof reports[0]; i++) {
        const uint8_t main_item = reports[i].kind == 0 ? 0xB1 : reports[i].kind == 1 ? 0x91 : 0x81;
        const uint8_t r[] = {0x85, reports[i].id, 0x09, (uint8_t)(0x10 + i), 0x95, reports[i].len, main_item, 0x02};
        memcpy(d + n, r, sizeof r), n += sizeof r;
    }
    d[n++] = 0xC0;
    return n;
}

static int send_event(const struct uhid_event *ev)
{
    ssize_t w = write(E.fd, ev, sizeof *ev);
    if (w != (ssize_t)sizeof *ev) return fprintf(stderr, "cp2112_emu: write /dev/uhid: %s\n", strerror(errno)), -1;
    return 0;
}

static void input(const uint8_t *d, uint16_t n)
{
    struct uhid_event ev;
    memset(&ev, 0, sizeof ev);
    ev.type = UHID_INPUT2;
    ev.u.input2.size = n;
    memcpy(ev.u.input2.data, d, n);
    (void)send_event(&ev);
}

static uint8_t gpio_levels(void)
{
    uint8_t v = E.gpio_out & E.gpio_dir;                       /* outputs read back what is driven */
    uint8_t in = (uint8_t)(0xFF & ~(1u << GPIO_BUTTON) & ~(1u << GPIO_DRDY)); /* inputs pulled up */
    if (!E.button_down) in |= 1u << GPIO_BUTTON;
    if (E.drdy) in |= 1u << GPIO_DRDY;
    return (uint8_t)(v | (in & ~E.gpio_dir));
}

/* the next simulated reading into the register model */
static void feed_next(chip_t *c)
{
    if (c->next >= c->nrows) {
        if (!E.loop || !c->nrows) return;
        c->next = 0;
    }
    const double *r = c->rows[c->next++];
    imu_fake_feed(&c->imu, r, r + 3);
    E.samples++;
}

/* an I2C transaction: write W (register then data), then read R bytes from the register */
static void transfer(uint8_t addr7, const uint8_t *w, unsigned nw, unsigned nr)
{
    E.transfers++, E.npending = E.off = 0;
    chip_t *c = NULL;
    for (int k = 0; k < E.nchips; k++)
        if (E.chip[k].addr == addr7 && !E.chip[k].gone) c = &E.chip[k];
    if (!c) { /* nobody answers: address NACK */
        E.nacks++, E.st0 = 3, E.st1 = 0, E.xfer_len = 0;
        return;
    }
    uint8_t reg = nw ? w[0] : 0;
    for (unsigned i = 1; i < nw; i++) (void)c->bus.write(c->bus.ctx, (uint8_t)(reg + i - 1), w[i]);
    if (nr) {
        if (reg == 0x3B && nr >= 12) feed_next(c); /* ACCEL_XOUT_H burst: the next sample */
        if (nr > sizeof E.pending || c->bus.read(c->bus.ctx, reg, E.pending, nr) != 0) {
            E.st0 = 3, E.st1 = 3, E.xfer_len = 0; /* read incomplete */
            return;
        }
        E.npending = (uint16_t)nr;
    }
    E.st0 = 2, E.st1 = 5, E.xfer_len = (uint16_t)(nr ? nr : nw); /* complete, success */
}

static void on_output(const uint8_t *d, unsigned n)
{
    if (n < 1) return;
    switch (d[0]) {
    case R_WRITE_READ: /* addr<<1, be16 read length, target address length, target address */
        if (n >= 5 && d[4] >= 1 && d[4] <= 16 && n >= 5u + d[4]) transfer(d[1] >> 1, d + 5, d[4], (unsigned)(d[2] << 8 | d[3]));
        break;
    case R_READ:
        if (n >= 4) transfer(d[1] >> 1, NULL, 0, (unsigned)(d[2] << 8 | d[3]));
        break;
    case R_WRITE: /* addr<<1, length, data */
        if (n >= 3 && d[2] <= 61 && n >= 3u + d[2]) transfer(d[1] >> 1, d + 3, d[2], 0);
        break;
    case R_STATUS_REQUEST: {
        uint8_t r[7] = {R_STATUS_RESPONSE, E.st0, E.st1, 0, 0, (uint8_t)(E.xfer_len >> 8), (uint8_t)E.xfer_len};
        input(r, sizeof r);
        break;
    }
    case R_READ_FORCE: {
        unsigned want = n >= 3 ? (unsigned)(d[1] << 8 | d[2]) : 0, left = (unsigned)(E.npending - E.off);
        unsigned k = want < left ? want : left;
        if (k > 61) k = 61;
        uint8_t r[64] = {R_READ_RESPONSE, (uint8_t)(left ? 2 : 0), (uint8_t)k};
        memcpy(r + 3, E.pending + E.off, k);
        E.off = (uint16_t)(E.off + k);
        input(r, sizeof r);
        break;
    }
    case R_CANCEL:
        E.st0 = 0, E.npending = E.off = 0;
        break;
    default:
        break;
    }
}

/* GET_REPORT of a feature: the report with its ID first; length or -1 */
static int feature_get(uint8_t id, uint8_t *r)
{
    memset(r, 0, 64);
    r[0] = id;
    switch (id) {
    case R_VERSION: r[1] = 0x0C, r[2] = 2; return 3;                 /* part 0x0C, version 2 (repeated start) */
    case R_SMBUS_CONFIG: memcpy(r + 1, E.smbus, 13); return 14;
    case R_GPIO_CONFIG: r[1] = E.gpio_dir, r[2] = E.gpio_pp, r[3] = 0, r[4] = 0; return 5;
    case R_GPIO_GET: r[1] = gpio_levels(); return 2;
    case R_LOCK: r[1] = 0xFF; return 2;                               /* nothing programmed */
    case R_USB_CONFIG: r[1] = 0xC4, r[2] = 0x10, r[3] = 0x90, r[4] = 0xEA, r[5] = 50; return 10;
    case R_MANUFACTURER: case R_PRODUCT: case R_SERIAL: {
        const char *s = id == R_MANUFACTURER ? "qtrack test" : id == R_PRODUCT ? "CP2112 emulator" : "EMU0001";
        size_t k = strlen(s);
        r[1] = (uint8_t)(2 + 2 * k), r[2] = 3;
        for (size_t i = 0; i < k; i++) r[3 + 2 * i] = (uint8_t)s[i];
        return 64;
    }
    default: return -1;
    }
}

static int feature_set(const uint8_t *d, unsigned n)
{
    if (n < 1) return -1;
    switch (d[0]) {
    case R_SMBUS_CONFIG:
        if (n < 14) return -1;
        memcpy(E.smbus, d + 1, 13);
        return 0;
    case R_GPIO_CONFIG:
        if (n < 5) return -1;
        E.gpio_dir = d[1], E.gpio_pp = d[2];
        return 0;
    case R_GPIO_SET: {
        if (n < 3) return -1;
        uint8_t before = E.gpio_out;
        if (d[2] & (1u << GPIO_LED)) E.gpio_sets++;
        E.gpio_out = (uint8_t)((E.gpio_out & ~d[2]) | (d[1] & d[2]));
        if ((before ^ E.gpio_out) & (1u << GPIO_LED)) {
            E.led_changes++;
            printf("QTK emu led %d changes %ld\n", (E.gpio_out >> GPIO_LED) & 1, E.led_changes), fflush(stdout);
        }
        return 0;
    }
    default: return 0; /* PROM writes, reset: accepted and ignored */
    }
}

static void on_event(const struct uhid_event *ev)
{
    struct uhid_event r;
    memset(&r, 0, sizeof r);
    switch (ev->type) {
    case UHID_OUTPUT:
        on_output(ev->u.output.data, ev->u.output.size);
        break;
    case UHID_GET_REPORT: {
        E.gets++;
        r.type = UHID_GET_REPORT_REPLY;
        r.u.get_report_reply.id = ev->u.get_report.id;
        int len = ev->u.get_report.rtype == UHID_FEATURE_REPORT ? feature_get(ev->u.get_report.rnum, r.u.get_report_reply.data) : -1;
        r.u.get_report_reply.err = len < 0 ? EIO : 0;
        r.u.get_report_reply.size = (uint16_t)(len < 0 ? 0 : len);
        (void)send_event(&r);
        break;
    }
    case UHID_SET_REPORT: {
        E.sets++;
        r.type = UHID_SET_REPORT_REPLY;
        r.u.set_report_reply.id = ev->u.set_report.id;
        int ok = ev->u.set_report.rtype == UHID_FEATURE_REPORT ? feature_set(ev->u.set_report.data, ev->u.set_report.size) : -1;
        r.u.set_report_reply.err = ok == 0 ? 0 : EIO;
        (void)send_event(&r);
        break;
    }
    default: /* START, STOP, OPEN, CLOSE */
        break;
    }
}

static long load_csv(chip_t *c, const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return fprintf(stderr, "cp2112_emu: %s: %s\n", path, strerror(errno)), -1;
    char line[1024];
    long cap = 0;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#' || line[0] == 't') continue; /* comments, the header */
        double v[7];
        char *p = line;
        int k = 0;
        for (; k < 7; k++) {
            char *e;
            v[k] = strtod(p, &e);
            if (e == p) break;
            p = *e == ',' ? e + 1 : e;
        }
        if (k < 7) continue;
        if (c->nrows == cap) {
            cap = cap ? 2 * cap : 4096;
            void *n = realloc(c->rows, (size_t)cap * sizeof *c->rows);
            if (!n) return fclose(f), -1;
            c->rows = n;
        }
        memcpy(c->rows[c->nrows++], v + 1, sizeof c->rows[0]);
    }
    fclose(f);
    return c->nrows;
}

int main(int argc, char **argv)
{
    const char *csv = NULL, *csv2 = NULL, *ctl = NULL;
    double drdy_hz = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--csv") && i + 1 < argc) csv = argv[++i];
        else if (!strcmp(argv[i], "--csv2") && i + 1 < argc) csv2 = argv[++i];
        else if (!strcmp(argv[i], "--ctl") && i + 1 < argc) ctl = argv[++i];
        else if (!strcmp(argv[i], "--drdy-hz") && i + 1 < argc) drdy_hz = atof(argv[++i]);
        else if (!strcmp(argv[i], "--loop")) E.loop = 1;
        else return fprintf(stderr, "usage: cp2112_emu --csv FILE [--csv2 FILE] [--ctl FIFO] [--drdy-hz N] [--loop]\n"), 2;
    }
    E.nchips = csv2 ? 2 : 1;
    for (int k = 0; k < E.nchips; k++) {
        chip_t *c = &E.chip[k];
        c->addr = (uint8_t)(IMU_ADDR + k);
        if (load_csv(c, k ? csv2 : csv) <= 0) return fprintf(stderr, "cp2112_emu: no samples (--csv FILE from qtrack sim)\n"), 2;
        imu_fake_init(&c->imu, IMU_MPU6050);
        c->bus = imu_fake_bus(&c->imu);
    }
    E.fd = open("/dev/uhid", O_RDWR | O_CLOEXEC);
    if (E.fd < 0) return fprintf(stderr, "cp2112_emu: /dev/uhid: %s (modprobe uhid)\n", strerror(errno)), 1;
    int cfd = -1;
    if (ctl) {
        (void)mkfifo(ctl, 0600);
        cfd = open(ctl, O_RDWR | O_NONBLOCK | O_CLOEXEC); /* RDWR: never sees EOF */
    }
    int tfd = -1;
    if (drdy_hz > 0) {
        tfd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC);
        long half = (long)(5e8 / drdy_hz);
        struct itimerspec it = {{half / 1000000000L, half % 1000000000L}, {half / 1000000000L, half % 1000000000L}};
        timerfd_settime(tfd, 0, &it, NULL);
    }
    signal(SIGTERM, on_signal), signal(SIGINT, on_signal);

    struct uhid_event ev;
    memset(&ev, 0, sizeof ev);
    ev.type = UHID_CREATE2;
    snprintf((char *)ev.u.create2.name, sizeof ev.u.create2.name, "qtrack CP2112 emulator");
    snprintf((char *)ev.u.create2.phys, sizeof ev.u.create2.phys, "cp2112-emu");
    ev.u.create2.rd_size = (uint16_t)descriptor(ev.u.create2.rd_data);
    ev.u.create2.bus = 0x03; /* BUS_USB: hid-cp2112 matches USB 10c4:ea90 */
    ev.u.create2.vendor = 0x10C4, ev.u.create2.product = 0xEA90, ev.u.create2.version = 0x0100;
    if (send_event(&ev)) return 1;
    printf("QTK emu created rows %ld chips %d\n", E.chip[0].nrows, E.nchips), fflush(stdout);

    while (!stop) {
        struct pollfd p[3] = {{E.fd, POLLIN, 0}, {cfd, POLLIN, 0}, {tfd, POLLIN, 0}};
        if (poll(p, 3, 200) < 0 && errno != EINTR) break;
        if (p[0].revents & POLLIN) {
            struct uhid_event in;
            if (read(E.fd, &in, sizeof in) > 0) on_event(&in);
        }
        if (p[1].revents & POLLIN) {
            char buf[64];
            ssize_t k = read(cfd, buf, sizeof buf - 1);
            if (k > 0) {
                buf[k] = 0;
                if (strstr(buf, "unplug2") && E.nchips > 1) {
                    E.chip[1].gone = 1;
                    printf("QTK emu unplugged 0x%02x\n", E.chip[1].addr), fflush(stdout);
                } else {
                    if (strstr(buf, "release")) E.button_down = 0;
                    else if (strstr(buf, "press")) E.button_down = 1;
                    printf("QTK emu button %s\n", E.button_down ? "down" : "up"), fflush(stdout);
                }
            }
        }
        if (p[2].revents & POLLIN) {
            uint64_t t;
            if (read(tfd, &t, sizeof t) == sizeof t) E.drdy = !E.drdy;
        }
    }
    memset(&ev, 0, sizeof ev);
    ev.type = UHID_DESTROY;
    (void)send_event(&ev);
    printf("QTK emu samples %ld transfers %ld nacks %ld led_changes %ld led_writes %ld gets %ld sets %ld\n", E.samples,
           E.transfers, E.nacks, E.led_changes, E.gpio_sets, E.gets, E.sets);
    return 0;
}
