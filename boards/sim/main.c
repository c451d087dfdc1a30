/* The simulated board: the firmware (firmware/app) as a host process. Its IMU is the
 * simulator (a scenario with a noise profile); its link to the host is standard input and
 * output carrying COBS frames (docs/protocol.md, "Byte streams"):
 *   0x01 + 64-byte input report             device -> host
 *   0x02 + 64-byte feature report (SET)     host -> device; answered 0x05 [id][0 ok | 1 refused]
 *   0x03 + report ID (GET)                  host -> device; answered 0x04 + 64 bytes, or 0x05 [id][1]
 * The board runs simulated time as fast as it can (or in real time with --realtime) and
 * reads the host's frames before every sample.
 *
 * With --listen PATH it is a device that stays up: its link is a pseudo-terminal, PATH a
 * link to the terminal's slave side (open it as serial:PATH; `qtrack sim-device` starts and
 * stops such boards), it runs in real time (--speed X), and after its scenario the body
 * lies still in the last pose until SIGTERM. Tools come and go; the board keeps its state
 * (model, tare, settings) between them. Reports sent while no tool is attached are dropped,
 * as a USB device's are while no host polls. */
#define _GNU_SOURCE /* ppoll; posix_openpt, grantpt, unlockpt, ptsname */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "app.h"
#include "qtrack/hal.h"
#include "sim_scenario.h"
#include "sim_sensor.h"
#include "opt.h"
#include "poses.h"
#include "ramlog.h"

static struct {
    sim_scenario_t *sc;
    sim_sensor_t sen;
    /* --two-imu: the reference segment's IMU (the scenario's thorax or base, or --ref-replay) */
    int two;
    sim_scenario_t *ref_sc;
    sim_sensor_t ref_sen;
    double ref_lost_at, mov_lost_at; /* a sensor sends nothing from then on (s), < 0 never */
    const sim_noise_profile_t *prof;
    sim_mag_env_t env;
    uint64_t seed;
    double t, rate, dur;
    int have_sample;
    uint32_t led_on;
    int led;
    double nan_at, gap_at, sat_at; /* fault injection times (s), < 0 none */
    int boot, end;
    FILE *imu_in, *imu_out; /* replayed / recorded samples (app_imu_rec_*) */
    FILE *send_times;       /* --send-times: when each sample's report went out (latency benchmarks) */
    FILE *trace;            /* output quaternions, app_quat_t per sample: 4 float32, or 4 int32 Q1.30 in the fixed build */
    int rfd, wfd;           /* the link: stdin/stdout, or the pty master (--listen) */
    int listen;             /* a device that stays up */
    unsigned long unsent;   /* bytes dropped while no tool read them (--listen) */
    int cut;                /* the last frame written was cut short: the next begins with a delimiter */
} B;

/* ---- hal.h ---- */
/* one simulated IMU's reading of the scenario at B.t */
static void sim_read(const sim_scenario_t *sc, sim_sensor_t *sen, hal_imu_sample_t *s)
{
    /* a device that stays up lies still in its last pose once the scenario is over */
    int still = B.listen && B.t > B.dur;
    double ts = still ? B.dur : B.t;
    qt_quatd_t q = sim_scenario_q(sc, ts);
    sim_reading_t r;
    uint32_t gsat = sen->g_sat, asat = sen->a_sat;
    /* the gyro reports the mean rate over its output interval, as a decimating chip's filter does
     * (its samples are taken at kHz and averaged down to the output rate): the instant rate would
     * alias a motion faster than the output rate (a recording's rate, constant between its
     * frames, steps at each frame) */
    double h = 1 / B.rate;
    qt_vec3d_t w = still ? qt_vec3d_make(0, 0, 0)
                 : ts >= h ? qt_vec3d_scale(sim_scenario_inc(sc, ts - h, ts), B.rate)
                           : sim_scenario_rate(sc, ts);
    sim_sensor_sample(sen, B.t, w, qt_vec3d_make(0, 0, 0), q,
                      still ? qt_vec3d_make(0, 0, 0) : sim_scenario_acc(sc, ts), &r);
    memset(s, 0, sizeof *s);
    s->t_us = (uint32_t)llround(B.t * 1e6);
    for (int i = 0; i < 3; i++) s->g[i] = (float)r.g[i], s->a[i] = (float)r.a[i], s->m[i] = (float)r.m[i];
    s->flags = HAL_IMU_MAG;
    /* an axis clipped at the chip's full scale, as its driver sees it (hal/imu/imu.c) */
    if (sen->g_sat != gsat) s->flags |= HAL_IMU_GSAT;
    if (sen->a_sat != asat) s->flags |= HAL_IMU_ASAT;
}

/* B.have_sample: the samples of this instant still to read (with --two-imu the reference's
 * first, then the moving one's) */
int hal_imu_read(hal_imu_sample_t *s)
{
    int ref;
    for (;;) {
        if (!B.have_sample) return 0;
        ref = B.two && B.have_sample == 2;
        B.have_sample--;
        double lost_at = ref ? B.ref_lost_at : B.mov_lost_at;
        if (B.imu_in || !(lost_at >= 0 && B.t >= lost_at)) break; /* else that sensor is gone (a cable pulled) */
    }
    if (B.imu_in) {
        uint8_t rec[APP_IMU_REC_LEN];
        if (fread(rec, 1, sizeof rec, B.imu_in) != sizeof rec) return B.end = 1, 0; /* the end of the recording */
        app_imu_rec_dec(rec, s);
        B.t = s->t_us * 1e-6;
        return 1;
    }
    if (ref) {
        sim_read(B.ref_sc, &B.ref_sen, s);
        s->sensor = HAL_IMU_REF;
    } else {
        sim_read(B.sc, &B.sen, s);
        if (B.nan_at >= 0 && B.t >= B.nan_at && B.t < B.nan_at + 0.05) s->g[0] = NAN, s->a[1] = NAN;
        if (B.sat_at >= 0 && B.t >= B.sat_at && B.t < B.sat_at + 0.05) s->flags |= HAL_IMU_GSAT;
    }
    if (B.imu_out) {
        uint8_t rec[APP_IMU_REC_LEN];
        app_imu_rec_enc(s, rec);
        if (fwrite(rec, 1, sizeof rec, B.imu_out) != sizeof rec) exit(1);
    }
    return 1;
}

int hal_imu_set_rate(uint32_t hz)
{
    if (hz < 1 || hz > QT_PROTO_MAX_RATE_HZ) return 0;
    B.rate = hz;
    sim_sensor_init(&B.sen, B.prof, &B.env, hz, B.seed);
    sim_sensor_init(&B.ref_sen, B.prof, &B.env, hz, B.seed + 7919); /* another chip: its own errors */
    return (int)hz;
}

int hal_imu_count(void) { return B.two ? 2 : 1; }

const char *hal_imu_name(void) { return B.prof ? B.prof->name : "sim"; }
uint32_t hal_time_us(void) { return (uint32_t)llround(B.t * 1e6); }
void hal_led(int on)
{
    if (on && !B.led) B.led_on++;
    B.led = on;
}
int hal_button(void) { return 0; }
void hal_watchdog_kick(void) {}
void hal_enter_bootloader(void) { B.boot = 1; }
const char *hal_board_name(void) { return "sim"; }
const char *hal_serial(void) { return "SIM0001"; }

static void frame_out(uint8_t kind, const uint8_t *p, uint32_t n)
{
    uint8_t buf[QT_FRAME_MAX + 1], *enc = buf + 1;
    uint32_t e = qt_frame_enc(kind, p, n, enc);
    if (B.listen) {
        /* no tool, or one that does not read: the frame is dropped, never waited for long; a
         * frame begun is finished within 50 ms (a slow tool, a loaded machine), so that what a
         * tool reads is whole frames and lost ones, as from a USB device, not cut ones. A frame
         * cut all the same (the 50 ms passed) leaves no delimiter behind it: the next one starts
         * with one, else the tool would read the cut bytes and the next frame as one bad frame
         * (an ACK lost so, and the tool waiting for it, under ASan on a loaded machine) */
        if (B.cut) enc = buf, enc[0] = 0, e++;
        ssize_t w = write(B.wfd, enc, e);
        /* an answer (FEAT, ACK) is what a tool waits for: room for it is waited for up to 0.5 s
         * (a tool that was busy reads its backlog first); a report is dropped at once */
        for (int tries = 0; w <= 0 && kind != QT_FRAME_INPUT && tries < 500; tries++) {
            struct pollfd pw = {B.wfd, POLLOUT, 0};
            if (poll(&pw, 1, 1) > 0) w = write(B.wfd, enc, e);
        }
        if (w <= 0) {
            B.unsent += e;
            return;
        }
        for (int tries = 0; w < (ssize_t)e && tries < 50; tries++) {
            struct pollfd pw = {B.wfd, POLLOUT, 0};
            if (poll(&pw, 1, 1) > 0) {
                ssize_t more = write(B.wfd, enc + w, e - (uint32_t)w);
                if (more > 0) w += more;
            }
        }
        if (w < (ssize_t)e) B.unsent += e - (uint32_t)w;
        B.cut = w < (ssize_t)e;
        return;
    }
    if (!B.end && fwrite(enc, 1, e, stdout) != e) B.end = 1; /* the host went away: end the run, files complete */
}

int hal_link_send_input(const uint8_t *r, uint16_t len)
{
    frame_out(QT_FRAME_INPUT, r, len);
    qt_proto_samples_t sr;
    if (B.send_times && r[0] == QT_PROTO_ID_SAMPLES && qt_proto_dec_samples(r, len, &sr) == 0) {
        struct timespec now;
        clock_gettime(CLOCK_REALTIME, &now);
        for (int k = 0; k < sr.count; k++) /* seq, the sample's device time, the report's wall time */
            fprintf(B.send_times, "%u,%.6f,%.6f\n", (unsigned)(uint16_t)(sr.seq + k), (sr.t0_us + sr.s[k].dt_us) * 1e-6,
                    (double)now.tv_sec + 1e-9 * (double)now.tv_nsec);
    }
    return 0;
}

/* ---- host frames ---- */
static volatile sig_atomic_t term_flag;
static void on_term(int sig) { (void)sig, term_flag = 1; }

static int in_eof;

/* Reads what stdin has (without blocking unless block), handles complete frames; returns
 * 1 when a CONFIG set was applied. */
static int host_frames(app_t *a, int block)
{
    static app_rx_t rx;
    int configured = 0;
    for (;;) {
        struct pollfd p = {B.rfd, POLLIN, 0};
        int r = in_eof ? 0 : poll(&p, 1, block ? (B.listen ? 50 : -1) : 0);
        if (r > 0) {
            uint8_t chunk[4096];
            ssize_t n = read(B.rfd, chunk, sizeof chunk);
            if (B.listen && n <= 0) { /* no tool on the terminal (EIO) or nothing yet: wait for one */
                if (!block) break;
                struct timespec d = {0, 20000000};
                nanosleep(&d, NULL);
                continue;
            }
            if (n <= 0) {
                in_eof = 1;
                if (rx.len) a->st.c[QT_PROTO_ST_BADREPORT]++, rx.len = 0; /* a last frame cut short */
            } else
                configured |= app_link_rx(a, &rx, chunk, (uint32_t)n, frame_out);
        }
        if (!B.listen) fflush(stdout); /* answers go out now, also while waiting paused */
        if (!block || configured || in_eof || term_flag || B.boot) break;
    }
    return configured;
}

static double mono(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* waits w seconds until the next sample, answering the host meanwhile, as a board's USB or
 * UART interrupt does: a download or an upload is not paced by the sample rate */
static void wait_serving(app_t *a, double w)
{
    double end = mono() + w;
    for (;;) {
        double left = end - mono();
        if (left <= 0) return;
        struct timespec d = {(time_t)left, (long)(fmod(left, 1.0) * 1e9)};
        struct pollfd p = {B.rfd, POLLIN, 0};
        if (in_eof || term_flag) {
            nanosleep(&d, NULL);
            return;
        }
        int r = ppoll(&p, 1, &d, NULL);
        if (r <= 0) return; /* the time is up */
        if (p.revents & POLLHUP) { /* no tool on the line */
            left = end - mono();
            d = (struct timespec){(time_t)(left > 0 ? left : 0), (long)(left > 0 ? fmod(left, 1.0) * 1e9 : 0)};
            nanosleep(&d, NULL);
            return;
        }
        host_frames(a, 0);
    }
}

static const char usage[] =
    "usage: qtrack-sim-board SCENARIO | replay FILE.csv [--rate HZ] [--duration S] [--seed N] [--noise PROFILE]\n"
    "                        [--start-paused] [--realtime | --speed X] [--nan-at S] [--gap-at S] [--sat-at S]\n"
    "                        [--imu-out FILE | --imu-in FILE] [--trace FILE] [--rest-start S]\n"
    "                        [--hard-iron x,y,z] [--soft-iron m11,...,m33] [--mode gyro|6d|9d]\n"
    "                        [--log-image FILE] [--store-image FILE] [--power-cut-at N] [--send-times FILE]\n"
    "                        [--two-imu [--ref-replay FILE.csv] [--ref-lost-at S] [--mov-lost-at S] [--no-joint]]\n"
    "The firmware on the simulator; the link is stdin/stdout, COBS frames (docs/protocol.md).\n"
    "--start-paused waits for a CONFIG feature report (or the end of input) before sampling;\n"
    "--realtime paces the samples at their rate, --speed X at X times it;\n"
    "--hard-iron, --soft-iron put iron near its magnetometer (uT, as qtrack sim);\n"
    "--log-image FILE keeps the board's flash (its 2 MiB sample log) in FILE across runs: read\n"
    "   at power-up (a missing file is an erased flash), written back at power-off;\n"
    "--store-image FILE keeps the board's settings store (limit model, configuration, each sensor's\n"
    "   calibration) in FILE across runs, as a board keeps them in flash;\n"
    "--power-cut-at N cuts the power during the N-th flash program or erase: that operation\n"
    "   stops halfway and the board dies at once (the flash image as the cut left it);\n"
    "The scenario's own options as qtrack sim takes them (qtrack sim SCENARIO --help), e.g.\n"
    "   shoulder --trunk-turn 180 --bend 30 --walk 1.8;\n"
    "--rest-start S lies still in the first pose for S seconds first (a board powered up on a table);\n"
    "--two-imu gives the board a second IMU on the reference segment (the scenario's thorax or\n"
    "   base; with replay, the orientations of --ref-replay FILE.csv, the same take's thorax),\n"
    "   its own chip errors, and the device reports the relative pose (CONFIG ref on);\n"
    "--ref-lost-at S, --mov-lost-at S: the reference or the moving IMU sends nothing from S on;\n"
    "   the board's settings name the joint centre from each sensor (the scenario's geometry:\n"
    "   the relative heading kept by the joint, qtrack/joint.h); --no-joint leaves them zero;\n"
    "--nan-at, --gap-at, --sat-at inject 50 ms of NaN readings, lost samples or saturation;\n"
    "--imu-out records the IMU samples (44-byte records, firmware/app/app.h), --imu-in replays\n"
    "such a recording instead of the scenario (the QEMU boards read the same files);\n"
    "--send-times FILE writes seq,t,wall for every streamed sample: its device time and the\n"
    "   wall-clock time (CLOCK_REALTIME, s) its report went out (the latency benchmarks);\n"
    "--trace writes each output quaternion (w x y z) as 4 float32, or as 4 int32 Q1.30 from\n"
    "qtrack-sim-board-fixed.\n"
    "--listen PATH makes it a device that stays up: its link a pseudo-terminal, PATH a link to\n"
    "it (serial:PATH), real time unless --speed X, still in the last pose after the scenario,\n"
    "until SIGTERM (qtrack sim-device start/stop).\n";

/* --two-imu: the reference IMU on the sternum, m in the thorax frame (docs/simulator.md) */
#define REF_LEVER qt_vec3d_make(0, 0.35, 0.1)

/* the scenario's own options (host_opt_parse's extra hook), as qtrack sim takes them */
typedef struct {
    const sim_scenario_info_t *info;
    double (*vals)[3];
} board_extra_t;

static int board_extra(void *ctx, const char *o, const char *arg)
{
    const board_extra_t *x = ctx;
    int r = sim_scenario_param(x->info, o, arg, x->vals);
    if (r == -2) fprintf(stderr, "qtrack-sim-board: %s: '%s' is not the numbers it wants\n", o, arg);
    return r == 0 ? 1 : r;
}

/* --log-image: the RAM flash of the sample log from a file and back */
static int load_log(const char *path)
{
    uint32_t n;
    uint8_t *m = hal_ramlog_mem(&n);
    FILE *f = fopen(path, "rb");
    if (!f) {
        if (errno == ENOENT) return 0; /* a new board: erased flash */
        fprintf(stderr, "qtrack-sim-board: --log-image %s: %s\n", path, strerror(errno));
        return 1;
    }
    size_t got = fread(m, 1, n, f);
    int more = fgetc(f) != EOF;
    fclose(f);
    if (got != n || more) {
        fprintf(stderr, "qtrack-sim-board: --log-image %s: %zu bytes%s, not the board's %u\n", path, got,
                more ? " or more" : "", n);
        memset(m, 0xFF, n);
        return 1;
    }
    return 0;
}

/* n bytes of m into path, whole or not at all (a temporary file renamed); opt names it in errors */
static int save_image(const char *opt, const char *path, const uint8_t *m, uint32_t n)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "wb");
    if (!f || fwrite(m, 1, n, f) != n || fclose(f) || rename(tmp, path)) {
        fprintf(stderr, "qtrack-sim-board: %s %s: %s\n", opt, path, strerror(errno));
        (void)unlink(tmp);
        return 1;
    }
    return 0;
}

static int save_log(const char *path)
{
    uint32_t n;
    const uint8_t *m = hal_ramlog_mem(&n);
    return save_image("--log-image", path, m, n);
}

/* --store-image: the settings store (limit model, configuration, calibrations: what a board keeps
 * in flash) from a file at power-up and back at power-off */
static int load_store_image(const char *path)
{
    static uint8_t m[HAL_STORE_MAX];
    FILE *f = fopen(path, "rb");
    if (!f) {
        if (errno == ENOENT) return 0; /* a new board: nothing stored */
        fprintf(stderr, "qtrack-sim-board: --store-image %s: %s\n", path, strerror(errno));
        return 1;
    }
    size_t got = fread(m, 1, sizeof m, f);
    int more = fgetc(f) != EOF;
    fclose(f);
    if (more) {
        fprintf(stderr, "qtrack-sim-board: --store-image %s: more than the board's %u bytes\n", path, HAL_STORE_MAX);
        return 1;
    }
    return hal_store_write(m, (uint32_t)got) != 0;
}

static int save_store_image(const char *path)
{
    static uint8_t m[HAL_STORE_MAX];
    uint32_t n = hal_store_read(m, sizeof m);
    return save_image("--store-image", path, m, n);
}

int main(int argc, char **argv)
{
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        fputs(usage, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    /* "replay FILE.csv": recorded orientations (t,qw,qx,qy,qz) drive the simulated IMU */
    static host_poses_t rp;
    const char *replay = NULL;
    if (!strcmp(argv[1], "replay")) {
        if (argc < 3) {
            fprintf(stderr, "qtrack-sim-board: replay wants a CSV file (t,qw,qx,qy,qz)\n");
            return 2;
        }
        replay = argv[2];
        if (host_poses_read(&rp, replay, NULL, 1, "qtrack-sim-board")) return 2;
        if (rp.n < 2) {
            fprintf(stderr, "qtrack-sim-board: %s: fewer than two poses\n", replay);
            return 2;
        }
        argv++, argc--;
    }
    const sim_scenario_info_t *info = replay ? &sim_replay_info : sim_scenario_find(argv[1]);
    if (!info) {
        fprintf(stderr, "qtrack-sim-board: unknown scenario '%s'\n", argv[1]);
        return 2;
    }
    double rate = 100, dur = -1; /* -1: the scenario's own length (below) */
    int paused = 0;
    double speed = 0; /* 0: as fast as possible; else times real time */
    double cut_at = 0;
    double rest = 0;  /* s still before the scenario (a device powered up on a table) */
    double hard[3] = {0}, soft[9];
    const char *mode = "9d";
    int nhard = 0, nsoft = 0;
    B.seed = 1, B.nan_at = B.gap_at = B.sat_at = B.ref_lost_at = B.mov_lost_at = -1;
    const char *ref_replay = NULL;
    int no_joint = 0;
    B.prof = sim_noise_find("icm42688");
    const char *send_times = NULL;
    const char *trace = NULL, *imu_in = NULL, *imu_out = NULL, *noise = NULL, *listen_path = NULL, *log_image = NULL,
               *store_image = NULL;
    int realtime = 0;
    const host_opt_t opts[] = {HOST_FLAG("--start-paused", NULL, &paused), HOST_FLAG("--realtime", NULL, &realtime),
                               HOST_NUM_GT("--speed", &speed, 0, 1e6), HOST_NUM("--rate", &rate, 1, QT_PROTO_MAX_RATE_HZ),
                               HOST_NUM_GT("--duration", &dur, 0, 1e7), HOST_U64("--seed", &B.seed),
                               HOST_NUM("--nan-at", &B.nan_at, 0, 1e7), HOST_NUM("--gap-at", &B.gap_at, 0, 1e7),
                               HOST_NUM("--sat-at", &B.sat_at, 0, 1e7), HOST_STR("--trace", NULL, &trace),
                               HOST_STR("--imu-in", NULL, &imu_in), HOST_STR("--imu-out", NULL, &imu_out),
                               HOST_STR("--noise", NULL, &noise), HOST_STR("--listen", NULL, &listen_path),
                               HOST_NUM("--rest-start", &rest, 0, 1e6), HOST_LIST("--hard-iron", hard, 3, 3, &nhard),
                               HOST_LIST("--soft-iron", soft, 9, 9, &nsoft), HOST_STR("--mode", NULL, &mode),
                               HOST_STR("--log-image", NULL, &log_image),
                               HOST_STR("--store-image", NULL, &store_image), HOST_NUM("--power-cut-at", &cut_at, 0, 1e9),
                               HOST_STR("--send-times", NULL, &send_times), HOST_FLAG("--two-imu", NULL, &B.two),
                               HOST_STR("--ref-replay", NULL, &ref_replay), HOST_NUM("--ref-lost-at", &B.ref_lost_at, 0, 1e7),
                               HOST_NUM("--mov-lost-at", &B.mov_lost_at, 0, 1e7), HOST_FLAG("--no-joint", NULL, &no_joint),
                               HOST_OPT_END};
    static double v[SIM_MAX_PARAMS][3];
    for (int i = 0; i < info->nparams; i++) memcpy(v[i], info->params[i].def, sizeof v[i]);
    board_extra_t bx = {info, v};
    host_cmd_t cmd = {.prog = "qtrack-sim-board", .help = usage, .opts = opts, .extra = board_extra, .extra_ctx = &bx};
    int prc = host_opt_parse(&cmd, argc - 1, argv + 1);
    if (prc) return prc == HOST_OPT_HELP ? 0 : prc;
    if (realtime) speed = 1;
    B.rfd = 0, B.wfd = 1;
    if (listen_path) {
        if (speed <= 0) speed = 1; /* a device in real time, unless asked otherwise */
        int m = posix_openpt(O_RDWR | O_NOCTTY);
        const char *slave = m >= 0 && grantpt(m) == 0 && unlockpt(m) == 0 ? ptsname(m) : NULL;
        if (!slave) {
            fprintf(stderr, "qtrack-sim-board: cannot make a pseudo-terminal: %s\n", strerror(errno));
            return 1;
        }
        (void)unlink(listen_path); /* a stale link of a board that died */
        if (symlink(slave, listen_path) != 0) {
            fprintf(stderr, "qtrack-sim-board: --listen %s: %s\n", listen_path, strerror(errno));
            return 2;
        }
        fcntl(m, F_SETFL, fcntl(m, F_GETFL) | O_NONBLOCK);
        B.rfd = B.wfd = m, B.listen = 1;
        fprintf(stderr, "qtrack-sim-board: listening on %s (%s)\n", listen_path, slave);
    }
    if (send_times && !(B.send_times = fopen(send_times, "w"))) {
        fprintf(stderr, "qtrack-sim-board: %s: %s\n", send_times, strerror(errno));
        return 2;
    }
    if (B.send_times) fprintf(B.send_times, "seq,t,wall\n");
    if (trace && !(B.trace = fopen(trace, "wb"))) {
        fprintf(stderr, "qtrack-sim-board: %s: %s\n", trace, strerror(errno));
        return 2;
    }
    if ((imu_in && !(B.imu_in = fopen(imu_in, "rb"))) || (imu_out && !(B.imu_out = fopen(imu_out, "wb")))) {
        fprintf(stderr, "qtrack-sim-board: %s: %s\n", imu_in && !B.imu_in ? imu_in : imu_out, strerror(errno));
        return 2;
    }
    if (noise && !(B.prof = sim_noise_find(noise))) {
        fprintf(stderr, "qtrack-sim-board: unknown noise profile '%s'\n", noise);
        return 2;
    }
    int dur_asked = dur > 0;
    if (!dur_asked) dur = replay ? rp.t[rp.n - 1] - rp.t[0] : info->duration;
    if (!(rate >= 1 && rate <= QT_PROTO_MAX_RATE_HZ) || !(dur > 0)) {
        fprintf(stderr, "qtrack-sim-board: rate 1..%d Hz and a positive duration\n", QT_PROTO_MAX_RATE_HZ);
        return 2;
    }
    B.sc = malloc(sizeof *B.sc);
    static app_t app;
    char msg[160];
    double rp_t0 = replay ? rp.t[0] : 0;
    if (replay)
        for (size_t i = 1; i < rp.n; i++) rp.t[i] -= rp.t[0]; /* the session starts at 0 */
    if (replay) rp.t[0] = 0;
    if (!B.sc || (replay ? sim_scenario_build_replay(B.sc, rp.t, rp.q, (int)rp.n, msg, sizeof msg)
                         : sim_scenario_build(B.sc, info, (const double(*)[3])v, B.seed, dur, msg, sizeof msg))) {
        fprintf(stderr, "qtrack-sim-board: %s\n", B.sc ? msg : "out of memory");
        return 2;
    }
    if (!dur_asked && !replay && B.sc->end_time > 0) dur = B.sc->end_time; /* a bounded scenario runs to its end */
    static host_poses_t rr;
    if (ref_replay && (!B.two || !replay)) {
        fprintf(stderr, "qtrack-sim-board: --ref-replay goes with replay and --two-imu\n");
        return 2;
    }
    if (B.two) {
        B.ref_sc = malloc(sizeof *B.ref_sc);
        if (!B.ref_sc) return 2;
        if (ref_replay) {
            if (host_poses_read(&rr, ref_replay, NULL, 1, "qtrack-sim-board")) return 2;
            for (size_t i = 0; i < rr.n; i++) rr.t[i] -= rp_t0; /* the take's clock, as the moving segment's */
            if (rr.n < 2 || sim_scenario_build_replay(B.ref_sc, rr.t, rr.q, (int)rr.n, msg, sizeof msg)) {
                fprintf(stderr, "qtrack-sim-board: %s: %s\n", ref_replay, rr.n < 2 ? "fewer than two poses" : msg);
                return 2;
            }
        } else if (sim_scenario_reference(B.sc, REF_LEVER, B.ref_sc)) {
            fprintf(stderr, "qtrack-sim-board: --two-imu: scenario '%s' has no reference segment (shoulder and joystick have;"
                            " with replay give --ref-replay)\n", info->name);
            return 2;
        }
    }
    sim_mag_env_default(&B.env);
    for (int i = 0; i < 3; i++) B.env.hard[i] = hard[i];
    if (nsoft)
        for (int k = 0; k < 9; k++) B.env.soft[k / 3][k % 3] = soft[k];
    B.sc->rest = rest, dur += rest;
    if (B.ref_sc) B.ref_sc->rest = rest;
    B.rate = rate, B.dur = dur;
    sim_sensor_init(&B.sen, B.prof, &B.env, rate, B.seed);
    int md = host_parse_mode(mode);
    if (md < 0) {
        fprintf(stderr, "qtrack-sim-board: --mode %s: gyro, 6d or 9d\n", mode);
        return 2;
    }
    if (log_image && load_log(log_image)) return 2;
    if (store_image && load_store_image(store_image)) return 2;
    hal_ramlog_cut_at((uint32_t)cut_at);
    qt_proto_config_t c0 = {(uint16_t)rate, (uint8_t)md, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0,
                            (uint8_t)B.two, QT_PROTO_MOUNT_IDENTITY, {0}};
    if (B.two && !replay && !no_joint) { /* the board knows where its sensors sit: the joint centre from each, mm */
        qt_vec3d_t jr = qt_vec3d_sub(B.sc->pivot, REF_LEVER), jm = qt_vec3d_scale(B.sc->lever, -1);
        const double v6[6] = {jr.x, jr.y, jr.z, jm.x, jm.y, jm.z};
        for (int i = 0; i < 6; i++) c0.joint_mm[i] = (int16_t)lrint(v6[i] * 1000);
    }
    app_init(&app, &c0);
    /* a host that closes the link (SIGPIPE) or stops the board (SIGTERM) ends the run
     * between samples, with the recording and the trace complete */
    signal(SIGPIPE, SIG_IGN);
    signal(SIGTERM, on_term);
    if (B.listen) signal(SIGINT, on_term), signal(SIGHUP, on_term);
    if (paused)
        while (!host_frames(&app, 1) && !in_eof && !term_flag && !B.boot) {
        }
    struct timespec t0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    long k = 0;
    for (B.t = 0; (B.imu_in || B.listen || B.t <= dur + 1e-9) && !B.boot && !B.end && !term_flag;
         B.t = (double)(++k) / B.rate) {
        host_frames(&app, 0);
        if (B.gap_at >= 0 && B.t >= B.gap_at && B.t < B.gap_at + 0.05) continue; /* samples lost */
        B.have_sample = B.two ? 2 : 1;
        uint32_t outs = app.st.c[QT_PROTO_ST_SAMPLES];
        if (app_poll(&app) >= 1 && app.st.c[QT_PROTO_ST_SAMPLES] != outs && B.trace && fwrite(&app.last, sizeof app.last, 1, B.trace) != 1) exit(1);
        if (hal_ramlog_dead()) { /* the power cut: nothing more is sent or written, the flash as it is */
            fprintf(stderr, "qtrack-sim-board: power cut during a flash operation at %.3f s\n", B.t);
            if (listen_path) unlink(listen_path);
            return (log_image && save_log(log_image)) || (store_image && save_store_image(store_image)) ? 1 : 3;
        }
        if (speed > 0) {
            struct timespec now;
            clock_gettime(CLOCK_MONOTONIC, &now);
            double el = ((double)(now.tv_sec - t0.tv_sec) + 1e-9 * (double)(now.tv_nsec - t0.tv_nsec)) * speed;
            if (B.t > el) {
                double w = (B.t - el) / speed;
                if (!B.listen) fflush(stdout);
                wait_serving(&app, w);
            }
        }
    }
    app_flush(&app);
    host_frames(&app, 0);
    fflush(stdout);
    if (listen_path) unlink(listen_path);
    fprintf(stderr, "qtrack-sim-board: %lu samples, %lu violations, LED on %u times, %lu rejected reports%s\n",
            (unsigned long)app.st.c[QT_PROTO_ST_SAMPLES], (unsigned long)app.st.c[QT_PROTO_ST_VIOLATIONS], B.led_on,
            (unsigned long)app.st.c[QT_PROTO_ST_BADREPORT], B.boot ? " (bootloader requested)" : "");
    if (B.listen) fprintf(stderr, "qtrack-sim-board: %lu bytes dropped while no tool read them\n", B.unsent);
    if (log_image && save_log(log_image)) return 1;
    if (store_image && save_store_image(store_image)) return 1;
    free(B.sc);
    free(B.ref_sc);
    host_poses_free(&rp);
    host_poses_free(&rr);
    if (B.imu_in) fclose(B.imu_in);
    if ((B.trace && fclose(B.trace)) || (B.imu_out && fclose(B.imu_out)) || (B.send_times && fclose(B.send_times))) {
        fprintf(stderr, "qtrack-sim-board: cannot write the IMU recording or the trace\n");
        return 1;
    }
    return 0;
}
