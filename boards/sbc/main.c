/* qtrack-sbc: the device program (firmware/app) as a Linux program on a single-board computer
 * in USB device mode (Raspberry Pi Zero 2 W / 4 / 5, any board with a UDC): the IMU on
 * /dev/i2c-N (hal/linux/i2cdev.c, the same chip drivers as the MCUs), data-ready, LED and
 * button through libgpiod (hal/linux/gpio.h), reports to /dev/hidgN of the USB gadget that
 * tools/sbc-gadget.sh makes (hal/linux/hidg.c), the model in a file (hal/linux/store.c).
 * The loop waits on the data-ready edge, or on a timerfd at the rate when the line is not
 * wired, under SCHED_FIFO when allowed; systemd's watchdog is fed if it asks.
 * docs/boards/sbc.md. */
#define _GNU_SOURCE
#include <errno.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "app.h"
#include "conf.h"
#include "gpio.h"
#include "hidg.h"
#include "i2cdev.h"
#include "imu.h"
#include "qtrack/hal.h"
#include "qtrack/proto.h"
#include "qtrack/err.h"
#include "store.h"

static struct {
    sbc_conf_t c;
    app_t app;
    lx_i2c_t i2c;
    imu_bus_t bus;    /* the IMU driver keeps a pointer to it: it lives as long as the driver */
    imu_dev_t imu;
    int imu_ok;
    /* the reference segment's IMU (ref_imu): its own handle on the bus, at its own address */
    lx_i2c_t i2c2;
    imu_bus_t bus2;
    imu_dev_t imu2;
    int imu2_ok;
    uint8_t imu_addr, imu2_addr;
    unsigned long ref_errors; /* reads of the reference IMU that failed */
    lx_gpio_t *gpio;
    lx_hidg_t hid, sensor;
    int have_sensor;
    int tick;         /* samples due (data-ready edge or timer): 1, or 2 with the reference IMU */
    uint32_t rate;
    char serial[32];
    lx_log_t log;     /* the sample log's file */
    int have_log;
} S;

static volatile sig_atomic_t stop;
static void on_signal(int s) { (void)s, stop = 1; }

/* ---- hal.h ---- */
uint32_t hal_time_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    uint64_t us = (uint64_t)t.tv_sec * 1000000u + (uint64_t)t.tv_nsec / 1000u;
    return (uint32_t)(us * (uint64_t)S.c.clock_scale); /* clock_scale 1 but on emulated rigs */
}

/* one instant: the reference IMU's sample first (when there is one), then the moving one's,
 * both stamped with the instant's time */
static uint32_t tick_us;
int hal_imu_read(hal_imu_sample_t *s)
{
    if (!S.imu_ok || !S.tick) return 0;
    int ref = S.imu2_ok && S.tick == 2;
    if (S.tick == (S.imu2_ok ? 2 : 1)) tick_us = hal_time_us();
    S.tick--;
    memset(s, 0, sizeof *s);
    if (ref && imu_read(&S.imu2, s) != QT_OK) {
        /* the reference does not answer (unplugged, a bus error): the instant's moving sample
         * still comes, and the device program flags the reference lost */
        S.ref_errors++, ref = 0, S.tick--;
        memset(s, 0, sizeof *s);
    }
    if (!ref && imu_read(&S.imu, s) != QT_OK) return QT_EIO;
    s->t_us = tick_us, s->sensor = ref ? HAL_IMU_REF : HAL_IMU_MOVING;
    return 1;
}

static int timer_fd = -1;
static void timer_set(uint32_t hz)
{
    if (timer_fd < 0) return;
    long ns = 1000000000L / ((long)hz * S.c.clock_scale);
    struct itimerspec it = {{ns / 1000000000L, ns % 1000000000L}, {ns / 1000000000L, ns % 1000000000L}};
    timerfd_settime(timer_fd, 0, &it, NULL);
}

int hal_imu_set_rate(uint32_t hz)
{
    if (!S.imu_ok || hz < 1 || hz > 1000u) return 0;
    S.bus = lx_i2c_bus(&S.i2c);
    if (imu_init(&S.imu, S.imu.chip, &S.bus, hz) != QT_OK) return 0;
    if (S.imu2_ok) { /* the same rate on both: the pair is read at one instant */
        S.bus2 = lx_i2c_bus(&S.i2c2);
        if (imu_init(&S.imu2, S.imu2.chip, &S.bus2, hz) != QT_OK) return 0;
    }
    S.rate = S.imu.rate_hz;
    timer_set(S.rate);
    return (int)S.rate;
}
int hal_imu_count(void) { return S.imu2_ok ? 2 : 1; }
const char *hal_imu_name(void) { return S.imu_ok ? imu_chip_name(S.imu.chip) : "none"; }
void hal_led(int on)
{
    if (S.gpio) lx_gpio_led(S.gpio, on);
}
int hal_button(void) { return S.gpio ? lx_gpio_button(S.gpio) : 0; }

/* systemd's watchdog (WatchdogSec= in the unit): "WATCHDOG=1" to $NOTIFY_SOCKET */
static void notify(const char *what)
{
    const char *p = getenv("NOTIFY_SOCKET");
    if (!p || (p[0] != '/' && p[0] != '@') || strlen(p) >= sizeof((struct sockaddr_un *)0)->sun_path) return;
    struct sockaddr_un a = {AF_UNIX, {0}};
    memcpy(a.sun_path, p, strlen(p));
    if (a.sun_path[0] == '@') a.sun_path[0] = '\0';
    int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return;
    (void)sendto(fd, what, strlen(what), 0, (struct sockaddr *)&a, (socklen_t)(offsetof(struct sockaddr_un, sun_path) + strlen(p)));
    close(fd);
}

static uint32_t last_kick;
void hal_watchdog_kick(void)
{
    uint32_t now = hal_time_us();
    if (now - last_kick > 200000u) notify("WATCHDOG=1"), last_kick = now;
}
void hal_enter_bootloader(void)
{
    fprintf(stderr, "qtrack-sbc: BOOT requested; a Linux board updates through its package, ignored\n");
}
const char *hal_board_name(void) { return "sbc-linux"; }
const char *hal_serial(void) { return S.serial; }
int hal_link_send_input(const uint8_t *r, uint16_t len) { return lx_hidg_send(&S.hid, r, len); }
int hal_store_write(const uint8_t *d, uint32_t len) { return lx_store_write(S.c.model, d, len); }
uint32_t hal_store_read(uint8_t *d, uint32_t cap) { return lx_store_read(S.c.model, d, cap); }
const qt_log_flash_t *hal_log_flash(void) { return S.have_log ? &S.log.fl : NULL; }

/* ---- the gadget's feature reports ---- */
static int vendor_get(void *ctx, uint8_t id, uint8_t *buf) { return app_get_feature(ctx, id, buf); }
static int vendor_set(void *ctx, const uint8_t *d, uint16_t n) { return app_set_feature(ctx, d, n); }
/* f_hid hands over only the report ID asked for: the input and the feature have their own */
static int sensor_get(void *ctx, uint8_t id, uint8_t *buf)
{
    if (id == QT_PROTO_SENSOR_FEATURE_ID) return app_sensor_get_feature(ctx, buf);
    if (id == QT_PROTO_SENSOR_INPUT_ID) return app_sensor_input(ctx, buf, 1);
    return -1;
}
static int sensor_set(void *ctx, const uint8_t *d, uint16_t n) { return app_sensor_set_feature(ctx, d, n); }

static int probe_imu(char *msg, size_t msglen)
{
    const imu_candidate_t *cand = imu_candidates;
    for (unsigned i = 0; i < imu_ncandidates; i++) {
        if (S.c.imu != SBC_IMU_AUTO && (int)cand[i].chip != S.c.imu) continue;
        uint8_t addr = S.c.imu_addr >= 0 ? (uint8_t)S.c.imu_addr : cand[i].addr;
        lx_i2c_close(&S.i2c);
        if (lx_i2c_open(&S.i2c, S.c.i2c, addr, msg, msglen)) return QT_EIO;
        S.bus = lx_i2c_bus(&S.i2c);
        if (imu_init(&S.imu, cand[i].chip, &S.bus, (uint32_t)S.c.rate_hz) == QT_OK) return S.imu_addr = addr, 0;
    }
    snprintf(msg, msglen, "%s: no IMU answers (%s at %s): check the wiring and `i2cdetect -y 1`", S.c.i2c,
             S.c.imu == SBC_IMU_AUTO ? "any supported chip" : imu_chip_name((imu_chip_t)S.c.imu),
             S.c.imu_addr >= 0 ? "the configured address" : "0x68/0x69/0x6A/0x6B");
    return QT_ENOENT;
}

/* the reference IMU (ref_imu): the chip named (or any), at the address named or at the moving
 * IMU's other one (AD0 / SA0 the other way) */
static int probe_ref(char *msg, size_t msglen)
{
    const imu_candidate_t *cand = imu_candidates;
    uint8_t other = (uint8_t)(S.imu_addr ^ 1);
    for (unsigned i = 0; i < imu_ncandidates; i++) {
        if (S.c.ref_imu != SBC_IMU_AUTO && (int)cand[i].chip != S.c.ref_imu) continue;
        uint8_t addr = S.c.ref_imu_addr >= 0 ? (uint8_t)S.c.ref_imu_addr : other;
        if (addr == S.imu_addr || (S.c.ref_imu_addr < 0 && cand[i].addr != other)) continue;
        lx_i2c_close(&S.i2c2);
        if (lx_i2c_open(&S.i2c2, S.c.i2c, addr, msg, msglen)) return QT_EIO;
        S.bus2 = lx_i2c_bus(&S.i2c2);
        if (imu_init(&S.imu2, cand[i].chip, &S.bus2, (uint32_t)S.c.rate_hz) == QT_OK) return S.imu2_addr = addr, 0;
    }
    snprintf(msg, msglen, "%s: no reference IMU answers at 0x%02x (ref_imu %s): check its AD0/SA0 wiring and "
             "`i2cdetect -y 1`", S.c.i2c, S.c.ref_imu_addr >= 0 ? S.c.ref_imu_addr : other,
             S.c.ref_imu == SBC_IMU_AUTO ? "auto" : imu_chip_name((imu_chip_t)S.c.ref_imu));
    return QT_ENOENT;
}

static const char usage[] =
    "usage: qtrack-sbc [-c FILE] [--print-descriptor vendor|sensor] [--help]\n"
    "The qtrack firmware on a Linux board in USB device mode (docs/boards/sbc.md).\n"
    "-c FILE    configuration (default /etc/qtrack.conf; see tools/qtrack.conf)\n"
    "--print-descriptor vendor|sensor   writes the HID report descriptor (binary) for the\n"
    "           gadget's report_desc (tools/sbc-gadget.sh uses it)\n";

int main(int argc, char **argv)
{
    const char *conf = "/etc/qtrack.conf";
    int conf_required = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "-h") || !strcmp(argv[i], "--help")) {
            fputs(usage, stdout);
            return 0;
        } else if (!strcmp(argv[i], "-c") && i + 1 < argc) conf = argv[++i], conf_required = 1;
        else if (!strcmp(argv[i], "--print-descriptor") && i + 1 < argc) {
            const char *w = argv[++i];
            int v = !strcmp(w, "vendor");
            if (!v && strcmp(w, "sensor")) return fprintf(stderr, "qtrack-sbc: vendor or sensor\n"), 2;
            size_t n = v ? qt_proto_hid_vendor_desc_len : qt_proto_hid_sensor_desc_len;
            return fwrite(v ? qt_proto_hid_vendor_desc : qt_proto_hid_sensor_desc, 1, n, stdout) == n ? 0 : 1;
        } else {
            fprintf(stderr, "qtrack-sbc: unexpected '%s'\n%s", argv[i], usage);
            return 2;
        }
    }
    char msg[300] = "";
    sbc_conf_defaults(&S.c);
    if (sbc_conf_load(&S.c, conf, conf_required, msg, sizeof msg)) {
        fprintf(stderr, "qtrack-sbc: %s\n", msg);
        return 2;
    }
    signal(SIGINT, on_signal), signal(SIGTERM, on_signal), signal(SIGPIPE, SIG_IGN);
    if (S.c.realtime) {
        struct sched_param sp = {S.c.realtime};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
            fprintf(stderr, "qtrack-sbc: running without SCHED_FIFO (%s; the unit grants CAP_SYS_NICE)\n", strerror(errno));
    }
    FILE *sn = fopen("/proc/device-tree/serial-number", "r");
    if (!sn || !fgets(S.serial, sizeof S.serial, sn)) snprintf(S.serial, sizeof S.serial, "SBC%08lx", gethostid());
    if (sn) fclose(sn);
    S.serial[strcspn(S.serial, "\n")] = '\0';
    S.i2c.fd = -1, S.i2c2.fd = -1;
    S.imu_ok = probe_imu(msg, sizeof msg) == 0;
    if (!S.imu_ok) fprintf(stderr, "qtrack-sbc: %s; running without an IMU (INFO says IMU none)\n", msg);
    if (S.imu_ok && S.c.ref_imu != SBC_IMU_NONE) {
        S.imu2_ok = probe_ref(msg, sizeof msg) == 0;
        if (!S.imu2_ok) fprintf(stderr, "qtrack-sbc: %s; running with one IMU\n", msg);
    }
    msg[0] = '\0';
    S.gpio = lx_gpio_open(S.c.gpiochip, S.c.drdy, S.c.led, S.c.button, msg, sizeof msg);
    if (!S.gpio) {
        fprintf(stderr, "qtrack-sbc: %s\n", msg);
        return 1;
    }
    if (lx_hidg_open(&S.hid, S.c.hidg, msg, sizeof msg)) {
        fprintf(stderr, "qtrack-sbc: %s\n", msg);
        return 1;
    }
    S.have_sensor = S.c.sensor_hidg[0] && lx_hidg_open(&S.sensor, S.c.sensor_hidg, msg, sizeof msg) == 0;
    if (S.c.sensor_hidg[0] && !S.have_sensor) fprintf(stderr, "qtrack-sbc: %s (no HID sensor interface)\n", msg);
    if (S.c.log[0]) {
        S.have_log = lx_log_open(&S.log, S.c.log, (uint32_t)S.c.log_mib, msg, sizeof msg) == 0;
        if (!S.have_log) fprintf(stderr, "qtrack-sbc: %s (recording without a sample log)\n", msg);
    }
    int drdy = lx_gpio_drdy_fd(S.gpio);
    if (drdy < 0) timer_fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    qt_proto_config_t c0 = {(uint16_t)S.c.rate_hz, (uint8_t)S.c.mode, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0,
                            (uint8_t)S.imu2_ok, QT_PROTO_MOUNT_IDENTITY, {0}};
    for (int i = 0; i < 6; i++) c0.joint_mm[i] = (int16_t)S.c.joint_mm[i];
    app_init(&S.app, &c0); /* settings stored by qtrack config win over the file's */
    S.rate = S.imu_ok ? S.imu.rate_hz : (uint32_t)S.c.rate_hz;
    timer_set(S.rate);
    fprintf(stderr, "qtrack-sbc: IMU %s on %s, %u Hz, paced by %s; reports on %s%s%s\n", hal_imu_name(), S.c.i2c, S.rate,
            drdy >= 0 ? "the data-ready line" : "a timer", S.c.hidg, S.have_sensor ? " and " : "",
            S.have_sensor ? S.c.sensor_hidg : "");
    if (S.imu2_ok)
        fprintf(stderr, "qtrack-sbc: two IMUs: the moving one at 0x%02x, the reference %s at 0x%02x%s\n", S.imu_addr,
                imu_chip_name(S.imu2.chip), S.imu2_addr, S.app.cfg.ref ? "; the pose reported is the relative one" :
                                                                          " (a stored setting has ref off)");
    notify("READY=1");
    const lx_hidg_app_t va = {&S.app, vendor_get, vendor_set}, sa = {&S.app, sensor_get, sensor_set};
    uint32_t sensor_last = 0, button_at = 0;
    int pressed = 0;
    while (!stop) {
        struct pollfd p[3] = {{drdy >= 0 ? drdy : timer_fd, POLLIN, 0}, {S.hid.fd, lx_hidg_events(&S.hid), 0},
                              {S.have_sensor ? S.sensor.fd : -1, lx_hidg_events(&S.sensor), 0}};
        int r = poll(p, 3, 100);
        if (r < 0 && errno != EINTR) break;
        if (p[0].revents & POLLIN) {
            if (drdy >= 0) (void)lx_gpio_drdy_ack(S.gpio);
            else {
                uint64_t ticks;
                (void)!read(timer_fd, &ticks, sizeof ticks);
            }
            S.tick = S.imu2_ok ? 2 : 1;
        }
        if (p[1].revents) lx_hidg_service(&S.hid, p[1].revents, &va);
        if (p[2].revents) lx_hidg_service(&S.sensor, p[2].revents, &sa);
        (void)app_poll(&S.app);
        uint32_t now = hal_time_us();
        /* the button is read every 10 ms of real time at most: behind a USB/I2C bridge a read
         * is a transfer, and a press is 30 ms or more */
        uint32_t real = now / (uint32_t)S.c.clock_scale;
        if (real - button_at >= 10000u) button_at = real, pressed = hal_button();
        app_button(&S.app, pressed, now);
        if (S.have_sensor && now - sensor_last >= S.app.sensor_interval_ms * 1000u) {
            uint8_t sr[QT_PROTO_SENSOR_INPUT_LEN];
            if (!app_sensor_input(&S.app, sr, 0) || lx_hidg_send(&S.sensor, sr, sizeof sr) == 0) sensor_last = now;
        }
    }
    app_flush(&S.app);
    if (S.imu2_ok) fprintf(stderr, "qtrack-sbc: %lu reads of the reference IMU failed\n", S.ref_errors);
    fprintf(stderr, "qtrack-sbc: stopped after %lu samples, %lu dropped (%u reports the host did not take)\n",
            (unsigned long)S.app.st.c[QT_PROTO_ST_SAMPLES], (unsigned long)S.app.st.c[QT_PROTO_ST_DROPPED], S.hid.busy);
    lx_hidg_close(&S.hid), lx_hidg_close(&S.sensor), lx_i2c_close(&S.i2c), lx_i2c_close(&S.i2c2), lx_gpio_close(S.gpio);
    return 0;
}
