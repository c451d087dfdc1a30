/* The replaying device of the QEMU boards: the firmware (firmware/app) on bare metal with no
 * sensor. The IMU samples are a recording (44-byte records, app.h) read through
 * semihosting, as are the host's frames (the COBS byte stream of docs/protocol.md, "Byte
 * streams"), handled before the first sample. Everything the device sends leaves on the
 * board's UART (board.h) as COBS frames, the same bytes the simulated board writes to its
 * standard output. With a third file name it also writes each output quaternion (app_quat_t:
 * 4 float32, or 4 Q1.30 int32 on the fixed path) to compare beyond the Q1.14 of the reports.
 * With the word "uart" in place of HOST.bin the host's frames arrive on the UART instead, all
 * through the run (the tool's serial: link): the device waits for the host's first frame
 * before its first sample, so nothing is sent before someone listens.
 * With the word "stay" (uart only) the device goes on answering the host after the recording
 * ends, as an idle board does (a download of its sample log after the session).
 * Semihosting arguments: PROG IMU.bin HOST.bin|uart [TRACE.bin] [hang=N] [stay] (docs/boards.md). */
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "qtrack/hal.h"
#include "board.h"
#include "semihost.h"

#ifndef QT_WATCHDOG_MS
#define QT_WATCHDOG_MS 500 /* a sample's work is < 1 ms; semihosting I/O takes no guest time */
#endif

static struct {
    int imu_fd, trace_fd;
    uint8_t recs[8 * APP_IMU_REC_LEN]; /* read ahead */
    uint32_t have, pos;
    uint32_t t_us, rate;
    int end, boot, live;
    uint32_t led_on;
    int led;
} B;

static void frame_out(uint8_t kind, const uint8_t *p, uint32_t n)
{
    uint8_t enc[QT_FRAME_MAX];
    uint32_t e = qt_frame_enc(kind, p, n, enc);
    for (uint32_t i = 0; i < e; i++) {
        /* a host that reads slowly holds the UART full: that is flow control, not a hang */
        if (B.live) board_watchdog_kick();
        board_uart_put(enc[i]);
    }
}

/* ---- hal.h ---- */
/* At least need bytes of the recording ahead in B.recs; 0 at its end. */
static int fill(uint32_t need)
{
    if (B.pos + need <= B.have) return 1;
    memmove(B.recs, B.recs + B.pos, B.have - B.pos);
    B.have -= B.pos, B.pos = 0;
    while (B.have < need) {
        int32_t n = semi_read(B.imu_fd, B.recs + B.have, (uint32_t)sizeof B.recs - B.have);
        if (n <= 0) return 0;
        B.have += (uint32_t)n;
    }
    return 1;
}

int hal_imu_read(hal_imu_sample_t *s)
{
    if (B.end) return 0;
    if (!fill(APP_IMU_REC_LEN)) return B.end = 1, 0;
    app_imu_rec_dec(B.recs + B.pos, s);
    B.pos += APP_IMU_REC_LEN;
    B.t_us = s->t_us;
    return 1;
}

int hal_imu_set_rate(uint32_t hz)
{
    if (hz < 1 || hz > QT_PROTO_MAX_RATE_HZ) return 0;
    B.rate = hz; /* the recording was made at its own rate; the app's period follows this */
    return (int)hz;
}

/* a recording may hold both sensors' samples (app_imu_rec_*: the sensor in the flags) */
int hal_imu_count(void) { return 2; }
const char *hal_imu_name(void) { return "replay"; }
uint32_t hal_time_us(void) { return B.t_us; }
void hal_led(int on)
{
    if (on && !B.led) B.led_on++;
    B.led = on;
}
int hal_button(void) { return 0; }
void hal_watchdog_kick(void) { board_watchdog_kick(); }
void hal_enter_bootloader(void) { B.boot = 1; }
const char *hal_board_name(void) { return board_name; }
const char *hal_serial(void) { return "QEMU0001"; }

int hal_link_send_input(const uint8_t *r, uint16_t len)
{
    frame_out(QT_FRAME_INPUT, r, len);
    return 0;
}

/* ---- the host's frames, all before the first sample ---- */
static void host_frames(app_t *a, int fd)
{
    static app_rx_t rx;
    uint8_t chunk[128];
    int32_t n;
    while ((n = semi_read(fd, chunk, sizeof chunk)) > 0) (void)app_link_rx(a, &rx, chunk, (uint32_t)n, frame_out);
    if (rx.len) a->st.c[QT_PROTO_ST_BADREPORT]++; /* a last frame without its delimiter */
}

/* Live: what the UART has received; returns the number of complete frames so far (lone
 * delimiters, which only resynchronize, not counted). */
static uint32_t uart_frames(app_t *a)
{
    static app_rx_t rx;
    static uint32_t frames;
    static int in_frame;
    uint8_t chunk[32];
    uint32_t n = 0;
    for (int c; n < sizeof chunk && (c = board_uart_get()) >= 0;) {
        chunk[n++] = (uint8_t)c;
        if (c == 0 && in_frame) frames++;
        in_frame = c != 0;
    }
    if (n) (void)app_link_rx(a, &rx, chunk, n, frame_out);
    return frames;
}

static void say(const char *label, uint32_t v) { semi_puts(label), semi_put_u32(v); }

int main(void)
{
    static app_t app;
    static char cmd[384];
    const char *words[8] = {0}, *arg[4] = {0};
    uint32_t hang_at = 0; /* "hang=N": stop after N samples without kicking (the watchdog test) */
    int stay = 0;
    int nw = semi_args(cmd, sizeof cmd, words, 8), n = 0;
    for (int i = 0; i < nw; i++) {
        if (!strncmp(words[i], "hang=", 5))
            for (const char *d = words[i] + 5; *d >= '0' && *d <= '9'; d++) hang_at = hang_at * 10u + (uint32_t)(*d - '0');
        else if (!strcmp(words[i], "stay"))
            stay = 1;
        else if (n < 4)
            arg[n++] = words[i];
    }
    if (!arg[1] || !arg[2]) {
        semi_puts("qtrack: want semihosting arguments PROG IMU.bin HOST.bin|uart [TRACE.bin]\n");
        return 2;
    }
    B.live = !strcmp(arg[2], "uart");
    B.imu_fd = semi_open(arg[1], 0);
    int host_fd = B.live ? 0 : semi_open(arg[2], 0);
    B.trace_fd = arg[3] ? semi_open(arg[3], 1) : -1;
    if (B.imu_fd < 0 || host_fd < 0 || (arg[3] && B.trace_fd < 0)) {
        semi_puts("qtrack: cannot open the semihosting files\n");
        return 2;
    }
    board_uart_init();
    board_watchdog_start(QT_WATCHDOG_MS);

    /* the rate is the recording's (its first two timestamps), 100 Hz as the simulated board
     * when it has fewer than two samples */
    uint32_t hz = 100;
    hal_imu_sample_t s0, s1;
    if (fill(3 * APP_IMU_REC_LEN)) { /* two sensors: the first two records are one instant's */
        app_imu_rec_dec(B.recs, &s0), app_imu_rec_dec(B.recs + APP_IMU_REC_LEN, &s1);
        if (s1.t_us == s0.t_us) app_imu_rec_dec(B.recs + 2 * APP_IMU_REC_LEN, &s1);
        uint32_t dt = s1.t_us - s0.t_us;
        if (dt >= 1000000u / QT_PROTO_MAX_RATE_HZ && dt <= 1000000u) hz = (1000000u + dt / 2) / dt;
    }
    const qt_proto_config_t c0 = {(uint16_t)hz, QT_PROTO_MODE_9D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    app_init(&app, &c0);
    if (B.live)
        /* until the host speaks; meanwhile a lone delimiter now and then (an empty frame,
         * which receivers ignore) shows a listener that the link is up */
        for (uint32_t k = 0; !uart_frames(&app); k++) {
            board_watchdog_kick(), board_pause();
            if (k % 50000u == 0) board_uart_put(0);
        }
    else {
        host_frames(&app, host_fd);
        semi_close(host_fd);
    }

    static app_quat_t tr[8];
    uint32_t ntr = 0;
    hal_imu_sample_t smp;
    while (!B.boot && hal_imu_read(&smp) == 1) {
        if (B.live) (void)uart_frames(&app);
        uint32_t outs = app.st.c[QT_PROTO_ST_SAMPLES];
        app_sample(&app, &smp);
        if (hang_at && app.st.c[QT_PROTO_ST_SAMPLES] >= hang_at)
            for (;;) { /* a stuck loop: only the watchdog gets out */
            }
        hal_watchdog_kick();
        if (B.trace_fd >= 0 && app.st.c[QT_PROTO_ST_SAMPLES] != outs) { /* an output: not a reference's sample */
            tr[ntr] = app.last;
            if (++ntr == 8) (void)semi_write(B.trace_fd, tr, sizeof tr), ntr = 0;
        }
    }
    app_flush(&app);
    if (B.live && stay)
        for (;;) { /* idle: the host's requests only */
            (void)uart_frames(&app);
            board_watchdog_kick(), board_pause();
        }
    if (B.trace_fd >= 0) {
        if (ntr) (void)semi_write(B.trace_fd, tr, ntr * (uint32_t)sizeof tr[0]);
        semi_close(B.trace_fd);
    }
    semi_close(B.imu_fd);
    semi_puts("qtrack-"), semi_puts(board_name);
    say(": ", app.st.c[QT_PROTO_ST_SAMPLES]);
    say(" samples, ", app.st.c[QT_PROTO_ST_VIOLATIONS]);
    say(" violations, LED on ", B.led_on);
    say(" times, ", app.st.c[QT_PROTO_ST_BADREPORT]);
    semi_puts(" rejected reports\n");
    return 0;
}
