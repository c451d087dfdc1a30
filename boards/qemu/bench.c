/* On-target cost of the per-sample work, counted by SysTick under QEMU's -icount shift=0
 * (virtual time follows the instruction count, so the figures repeat exactly). SysTick
 * ticks at the core clock, many instructions per tick: a two-instruction loop of known
 * length calibrates instructions per tick, then each stage runs over the same recorded
 * samples: the Tait integrator (exp scheme) on the gyro increments, the drift-correcting
 * filter (9D), the limit check against a model, and the device program's whole
 * app_sample with that model active. Float or fixed point as the device program is built
 * (APP_FIXED). Semihosting arguments: PROG IMU.bin MODEL.qvol [POSES.bin]; prints one line
 * per stage. POSES.bin (w, x, y, z as little-endian Q1.30 int32, e.g. a held-out person's
 * shoulder poses): the limit check on each of them, read NS at a time outside the timing,
 * with the mean and the largest single check.
 * The model reaches the program as its stored model (hal_store_read below), straight into
 * the program's own buffer: no third copy on the micro:bit's 16 KiB.
 * Last, the sample log: qt_log_append on a RAM flash of two 512-byte sectors (wrapping; the micro:bit's 16 KiB), mean and
 * the dearest append (the one that packs, CRCs and programs its block; programming here is a
 * RAM copy: a chip's own program time comes on top, docs/log.md), and app_sample while
 * recording into it. */
#include <stdint.h>
#include <string.h>

#include "app.h"
#include "qtrack/hal.h"
#include "qtrack/madgwick.h"
#include "qtrack/tait.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#ifndef NS
#define NS 24 /* samples per stage (the micro:bit has 16 KiB of RAM, most of it the program's) */
#endif
#define WARM 25 /* passes over the samples before a filter is timed: 8 s, past its start-up */

/* hal.h for the app without a link or a sensor */
int hal_imu_read(hal_imu_sample_t *s) { return (void)s, 0; }
int hal_imu_set_rate(uint32_t hz) { return (int)hz; }
int hal_imu_count(void) { return 2; } /* the two-sensor figures too */
const char *hal_imu_name(void) { return "bench"; }
uint32_t hal_time_us(void) { return 0; }
void hal_led(int on) { (void)on; }
int hal_button(void) { return 0; }
void hal_watchdog_kick(void) {}
void hal_enter_bootloader(void) {}
int hal_link_send_input(const uint8_t *r, uint16_t len) { return (void)r, (void)len, 0; }
const char *hal_board_name(void) { return "bench"; }
const char *hal_serial(void) { return "BENCH"; }

static hal_imu_sample_t smp[NS];
static app_t app;
volatile int32_t bench_sink;
static int model_fd = -1;

/* hal.h store: the model file */
int hal_store_write(const uint8_t *d, uint32_t len) { return (void)d, (void)len, -1; }
/* the sample log's flash: 1 KiB of RAM with NOR rules (a program clears bits) */
static uint8_t logmem[1024];
static int lg_read(void *c, uint32_t a, uint8_t *b, uint32_t n) { return (void)c, memcpy(b, logmem + a, n), 0; }
static int lg_prog(void *c, uint32_t a, const uint8_t *d, uint32_t n)
{
    (void)c;
    for (uint32_t i = 0; i < n; i++) logmem[a + i] &= d[i];
    return 0;
}
static int lg_erase(void *c, uint32_t sct) { return (void)c, memset(logmem + 512u * sct, 0xFF, 512u), 0; }
static const qt_log_flash_t log_fl = {NULL, 512u, 2u, lg_read, lg_prog, lg_erase};
const qt_log_flash_t *hal_log_flash(void) { return &log_fl; }
uint32_t hal_store_read(uint8_t *d, uint32_t cap)
{
    int32_t n = model_fd >= 0 ? semi_read(model_fd, d, cap) : 0;
    return n > 0 ? (uint32_t)n : 0;
}

static uint32_t ticks_now(void) { return SYST_CVR; }
static uint32_t ticks_since(uint32_t t0) { return (t0 - SYST_CVR) & 0xFFFFFFu; } /* counts down */

/* instructions per stage call, x100 for two decimals */
static void report(const char *what, uint32_t ticks, uint32_t ipt100, uint32_t n)
{
    uint32_t ipc = (uint32_t)((uint64_t)ticks * ipt100 / n / 100u);
    semi_puts(what), semi_puts(": "), semi_put_u32(ipc), semi_puts(" instructions per call\n");
}

__attribute__((noinline)) static void spin(uint32_t n)
{
    __asm__ volatile(".syntax unified\n1: subs %0, %0, #1\n\tbne 1b" : "+l"(n) : : "cc");
}

/* The limit check on every pose of a file (see the top), NS at a time. */
static void poses_stage(const qt_qvol_t *qv, const char *path, uint32_t ipt100)
{
    int fd = semi_open(path, 0);
    if (fd < 0) {
        semi_puts("qtrack-bench: cannot open the poses\n");
        return;
    }
    static int32_t buf[NS][4];
    uint32_t total = 0, worst = 0, n = 0;
    int32_t got;
    while ((got = semi_read(fd, buf, sizeof buf)) >= 16) {
        uint32_t k_n = (uint32_t)got / 16u;
        for (uint32_t k = 0; k < k_n; k++) {
            qt_qfix_t q = {buf[k][0], buf[k][1], buf[k][2], buf[k][3]};
#if defined(APP_FIXED) && APP_FIXED
            int32_t mg;
            uint32_t t0 = ticks_now();
            bench_sink += qt_qvol_checkx(qv, q, &mg);
#else
            float mg, s = 1.0f / 1073741824.0f;
            qt_quat_t qf = qt_quat_make((float)q.w * s, (float)q.x * s, (float)q.y * s, (float)q.z * s);
            uint32_t t0 = ticks_now();
            bench_sink += qt_qvol_check(qv, qf, &mg);
#endif
            uint32_t dt = ticks_since(t0);
            total += dt, n++;
            if (dt > worst) worst = dt;
        }
    }
    semi_close(fd);
    if (!n) return;
    report("limit check, poses file", total, ipt100, n);
    /* one SysTick tick is many instructions: the largest check to within a tick */
    semi_puts("limit check, poses file, largest: "), semi_put_u32((uint32_t)((uint64_t)(worst + 1) * ipt100 / 100u));
    semi_puts(" instructions or fewer ("), semi_put_u32(n), semi_puts(" poses)\n");
}

/* The filter as the device runs it, one sample = the update and the orientation's read-out,
 * past its start-up (8 s: the motion bias updates run from 6 s on; the recorded samples cycled,
 * at the rate asked), then timed sample by sample over whole correction windows: the mean and
 * the dearest sample (to within a SysTick tick). */
#define FUSION_TIMED (5 * NS) /* 120 samples: whole windows at 100 Hz (4) and 1 kHz (40) */
#define DT_286 3497u           /* BROAD's rate, where docs/fusion.md's x86-64 figures are taken */
/* samples timed at a sample interval: whole correction windows (11 samples at 286 Hz) */
static uint32_t fusion_timed(uint32_t dt_us) { return dt_us == DT_286 ? 121u : FUSION_TIMED; }
#if defined(APP_FIXED) && APP_FIXED
/* a recorded sample in the fixed path's formats (converted outside the timing: no copies of
 * the recording in RAM, which the micro:bit lacks) */
static void sample_q(uint32_t k, int32_t g[3], int32_t a[3], int32_t m[3])
{
    for (int i = 0; i < 3; i++)
        g[i] = (int32_t)(smp[k % NS].g[i] * 16777216.0f), a[i] = (int32_t)(smp[k % NS].a[i] * 65536.0f),
        m[i] = (int32_t)(smp[k % NS].m[i] * 65536.0f);
}
static void fusion_cost(qt_fusionx_t *f, qt_fusion_mode_t mode, uint32_t dt_us, uint32_t ipt100)
{
    int32_t g[3], a[3], m[3];
    sample_q(0, g, a, m);
    qt_fusionx_init(f, mode, NULL);
    qt_fusionx_align(f, a, m);
    uint32_t warm = 8000000u / dt_us, total = 0, worst = 0, timed = fusion_timed(dt_us);
    for (uint32_t k = 0; k < warm + timed; k++) {
        sample_q(k, g, a, m);
        uint32_t t1 = ticks_now();
        (void)qt_fusionx_update(f, g, a, m, dt_us);
        bench_sink += qt_fusionx_quat(f).w;
        uint32_t d = ticks_since(t1);
        if (k >= warm) total += d, worst = d > worst ? d : worst;
    }
#else
/* the float filters' samples timed, the same loop for ours (mg NULL) and Madgwick's (f NULL): inlined
 * with the other constant, so the timed span holds the one filter's update and read-out only */
static inline __attribute__((always_inline)) void float_cost(qt_fusion_t *f, qt_madgwick_t *mg, float dt, uint32_t warm,
                                                            uint32_t timed, uint32_t *total, uint32_t *worst)
{
    *total = *worst = 0;
    for (uint32_t k = 0; k < warm + timed; k++) {
        const hal_imu_sample_t *s = &smp[k % NS];
        qt_vec3_t g = qt_vec3_make(s->g[0], s->g[1], s->g[2]), a = qt_vec3_make(s->a[0], s->a[1], s->a[2]);
        qt_vec3_t m = qt_vec3_make(s->m[0], s->m[1], s->m[2]);
        uint32_t t1 = ticks_now();
        if (mg) (void)qt_madgwick_update(mg, g, a, &m, dt), bench_sink += (int32_t)(qt_madgwick_quat(mg).w * 1000.0f);
        else (void)qt_fusion_update(f, g, a, &m, dt), bench_sink += (int32_t)(qt_fusion_quat(f).w * 1000.0f);
        uint32_t d = ticks_since(t1);
        if (k >= warm) *total += d, *worst = d > *worst ? d : *worst;
    }
}
static void fusion_cost(qt_fusion_t *f, qt_fusion_mode_t mode, uint32_t dt_us, uint32_t ipt100)
{
    qt_vec3_t a0 = qt_vec3_make(smp[0].a[0], smp[0].a[1], smp[0].a[2]), m0 = qt_vec3_make(smp[0].m[0], smp[0].m[1], smp[0].m[2]);
    qt_fusion_init(f, mode, NULL);
    qt_fusion_align(f, a0, &m0);
    uint32_t total, worst, timed = fusion_timed(dt_us);
    float_cost(f, NULL, (float)dt_us * 1e-6f, 8000000u / dt_us, timed, &total, &worst);
#endif
    char what[64];
    const char *md = mode == QT_FUSION_9D ? "9D" : "6D", *hz = dt_us == 1000u ? "1 kHz" : dt_us == DT_286 ? "286 Hz" : "100 Hz";
    strcpy(what, "fusion "), strcat(what, md), strcat(what, " at "), strcat(what, hz), strcat(what, ", a sample");
    report(what, total, ipt100, timed);
    strcat(what, ", the dearest");
    report(what, worst + 1, ipt100, 1);
}

#if !(defined(APP_FIXED) && APP_FIXED)
/* Madgwick's filter (madgwick.h), the baseline, at the same boundary: the update and the read-out
 * (its state), over the same samples past the same start-up; its cost does not depend on the rate */
static void madgwick_cost(int mag, uint32_t ipt100)
{
    static qt_madgwick_t f;
    qt_vec3_t a0 = qt_vec3_make(smp[0].a[0], smp[0].a[1], smp[0].a[2]), m0 = qt_vec3_make(smp[0].m[0], smp[0].m[1], smp[0].m[2]);
    qt_madgwick_init(&f, QT_MADGWICK_BETA, mag);
    qt_madgwick_align(&f, a0, &m0);
    uint32_t total, worst;
    float_cost(NULL, &f, 0.01f, 800, FUSION_TIMED, &total, &worst);
    report(mag ? "Madgwick 9D, a sample" : "Madgwick 6D, a sample", total, ipt100, FUSION_TIMED);
    report(mag ? "Madgwick 9D, a sample, the dearest" : "Madgwick 6D, a sample, the dearest", worst + 1, ipt100, 1);
}
#endif

/* two sensors' samples of each instant through the app, rounds [w0, w1], the last one timed:
 * its total and dearest instant (ticks), and the instants the joint steered on */
static void two_sensors(int w0, int w1, uint32_t span, uint32_t *tot, uint32_t *worst, uint32_t *steered)
{
    *tot = *worst = *steered = 0;
    for (int w = w0; w <= w1; w++)
        for (int k = 0; k < NS; k++) {
            hal_imu_sample_t r = smp[k], s = smp[(k + NS / 2) % NS];
            r.t_us += (uint32_t)w * span, s.t_us = r.t_us;
            r.sensor = HAL_IMU_REF, s.sensor = HAL_IMU_MOVING;
            uint32_t used = app.joint.used, t1 = ticks_now();
            app_sample(&app, &r);
            app_sample(&app, &s);
            uint32_t d = ticks_since(t1);
            if (w == w1) *worst = d > *worst ? d : *worst, *steered += app.joint.used != used, *tot += d;
        }
}

int main(void)
{
    static char cmd[256]; /* bench IMU.bin MODEL.qvol [POSES.bin]: temporary files (the micro:bit's RAM is full) */
    const char *arg[4] = {0};
    (void)semi_args(cmd, sizeof cmd, arg, 4);
    int fi = arg[1] ? semi_open(arg[1], 0) : -1, fm = arg[2] ? semi_open(arg[2], 0) : -1;
    if (fi < 0 || fm < 0) {
        semi_puts("qtrack-bench: want semihosting arguments PROG IMU.bin MODEL.qvol\n");
        return 2;
    }
    uint8_t rec[APP_IMU_REC_LEN];
    int n = 0;
    while (n < NS && semi_read(fi, rec, sizeof rec) == (int32_t)sizeof rec) app_imu_rec_dec(rec, &smp[n++]);
    semi_close(fi);
    model_fd = fm;
    app_init(&app, NULL); /* loads the model through hal_store_read */
    semi_close(fm);
    if (n < NS || !app.model_ok) {
        semi_puts("qtrack-bench: short recording or a bad model (or larger than HAL_MODEL_MAX)\n");
        return 2;
    }
    const qt_qvol_t *qv = &app.qvol;

    SYST_RVR = 0xFFFFFFu, SYST_CVR = 0, SYST_CSR = 5u; /* core clock, no interrupt */
    uint32_t t0 = ticks_now();
    spin(1000000u);
    uint32_t ipt100 = (uint32_t)(2u * 1000000u * 100u / ticks_since(t0)); /* 2 instructions per pass */
    semi_puts("instructions per SysTick tick (x100): "), semi_put_u32(ipt100), semi_puts("\n");

    float dt = 0.01f;
#if defined(APP_FIXED) && APP_FIXED
    semi_puts("path: fixed point\n");
    qt_taitx_t ts;
    (void)qt_taitx_init(&ts, QT_TAIT_EXP, qt_qfix_identity());
    static qt_vfix_t inc[NS];
    for (int k = 0; k < NS; k++)
        inc[k] = (qt_vfix_t){(int32_t)(smp[k].g[0] * dt * 1073741824.0f), (int32_t)(smp[k].g[1] * dt * 1073741824.0f),
                             (int32_t)(smp[k].g[2] * dt * 1073741824.0f)};
    t0 = ticks_now();
    for (int k = 0; k < NS; k++) qt_taitx_update_inc(&ts, inc[k]);
    report("integrator (exp)", ticks_since(t0), ipt100, NS);
    bench_sink = ts.q.w;

    static qt_fusionx_t f;
    fusion_cost(&f, QT_FUSION_6D, 10000u, ipt100);
    fusion_cost(&f, QT_FUSION_6D, 1000u, ipt100);
    fusion_cost(&f, QT_FUSION_9D, 1000u, ipt100);
    fusion_cost(&f, QT_FUSION_6D, DT_286, ipt100);
    fusion_cost(&f, QT_FUSION_9D, DT_286, ipt100);
    fusion_cost(&f, QT_FUSION_9D, 10000u, ipt100); /* last: the 9D 100 Hz state for the check below */
    static qt_qfix_t qs[NS];
    for (int k = 0; k < NS; k++) {
        int32_t g[3], a[3], m[3];
        sample_q((uint32_t)k, g, a, m);
        (void)qt_fusionx_update(&f, g, a, m, 10000u), qs[k] = qt_fusionx_quat(&f);
    }
    t0 = ticks_now();
    for (int k = 0; k < NS; k++) {
        int32_t mg;
        bench_sink += qt_qvol_checkx(qv, qs[k], &mg);
    }
    report("limit check", ticks_since(t0), ipt100, NS);
#else
    semi_puts("path: float\n");
    qt_tait_t ts;
    qt_tait_init(&ts, QT_TAIT_EXP, qt_quat_identity());
    t0 = ticks_now();
    for (int k = 0; k < NS; k++)
        qt_tait_update_inc(&ts, qt_vec3_make(smp[k].g[0] * dt, smp[k].g[1] * dt, smp[k].g[2] * dt));
    report("integrator (exp)", ticks_since(t0), ipt100, NS);
    bench_sink = (int32_t)(ts.q.w * 1000.0f);
    static qt_fusion_t f;
    fusion_cost(&f, QT_FUSION_6D, 10000u, ipt100);
    fusion_cost(&f, QT_FUSION_6D, 1000u, ipt100);
    fusion_cost(&f, QT_FUSION_9D, 1000u, ipt100);
    fusion_cost(&f, QT_FUSION_6D, DT_286, ipt100);
    fusion_cost(&f, QT_FUSION_9D, DT_286, ipt100);
    fusion_cost(&f, QT_FUSION_9D, 10000u, ipt100); /* last: the 9D 100 Hz state for the check below */
    madgwick_cost(0, ipt100);
    madgwick_cost(1, ipt100);
    static qt_quat_t qs[NS];
    for (int k = 0; k < NS; k++) {
        qt_vec3_t g = qt_vec3_make(smp[k].g[0], smp[k].g[1], smp[k].g[2]);
        qt_vec3_t a = qt_vec3_make(smp[k].a[0], smp[k].a[1], smp[k].a[2]), m = qt_vec3_make(smp[k].m[0], smp[k].m[1], smp[k].m[2]);
        (void)qt_fusion_update(&f, g, a, &m, 0.01f), qs[k] = qt_fusion_quat(&f);
    }
    t0 = ticks_now();
    for (int k = 0; k < NS; k++) {
        float mg;
        bench_sink += qt_qvol_check(qv, qs[k], &mg);
    }
    report("limit check", ticks_since(t0), ipt100, NS);
#endif
    if (arg[3]) poses_stage(qv, arg[3], ipt100);

    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_config_t c = {100, QT_PROTO_MODE_9D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&c, rep);
    (void)app_set_feature(&app, rep, sizeof rep);
    /* past the filter's start-up as above: the samples cycled with their times moved on */
    uint32_t span = smp[NS - 1].t_us - smp[0].t_us + (smp[1].t_us - smp[0].t_us);
    for (int w = 0; w <= WARM; w++) {
        if (w == WARM) t0 = ticks_now();
        for (int k = 0; k < NS; k++) {
            hal_imu_sample_t s = smp[k];
            s.t_us += (uint32_t)w * span;
            app_sample(&app, &s);
        }
    }
    report("whole sample (app_sample)", ticks_since(t0), ipt100, NS);

    /* the sample log: appends (a block written every 17th), then the device recording */
    qt_log_t *lg = &app.log; /* the program's own log (opened by app_init), in wrap mode */
    lg->wrap = 1;
    uint32_t lworst = 0, ltotal = 0, nlog = 8u * QT_LOG_PER_BLOCK; /* 8 blocks: the ring turned twice */
    for (uint32_t k = 0; k < nlog; k++) {
        qt_log_sample_t ls = {10000u * k, (uint16_t)k, {16384, 0, 0, 0}, 640, 3};
        ls.q[1] = (int16_t)(k * 37u), ls.q[0] = (int16_t)(16000 - (int16_t)(k & 255u));
        uint32_t t1 = ticks_now();
        (void)qt_log_append(lg, &ls);
        uint32_t d = ticks_since(t1);
        ltotal += d, lworst = d > lworst ? d : lworst;
    }
    report("sample log append (mean, blocks included)", ltotal, ipt100, nlog);
    report("sample log append, dearest (a block out)", lworst + 1, ipt100, 1);
    qt_proto_record_t rc = {QT_PROTO_REC_START, 0, 0, 0};
    qt_proto_enc_record(&rc, rep);
    (void)app_set_feature(&app, rep, sizeof rep);
    for (int w = WARM + 1; w <= WARM + 4; w++) {
        if (w == WARM + 1) t0 = ticks_now();
        for (int k = 0; k < NS; k++) {
            hal_imu_sample_t s = smp[k];
            s.t_us += (uint32_t)w * span;
            app_sample(&app, &s);
        }
    }
    report("whole sample, recording into the log", ticks_since(t0), ipt100, 4u * NS);
    rc.op = QT_PROTO_REC_STOP;
    qt_proto_enc_record(&rc, rep);
    (void)app_set_feature(&app, rep, sizeof rep);

    /* two sensors: the reference's sample of each instant, then the moving one's (another part of
     * the recording), the relative pose, the joint constraint (the lever arms of the simulated
     * shoulder) and the check of the relative pose (the bench's model taken as one) */
    c.ref = 1;
    const int8_t ident[9] = QT_PROTO_MOUNT_IDENTITY;
    const int16_t jmm[6] = {180, 100, -100, -150, 0, 0};
    memcpy(c.ref_mount, ident, sizeof ident), memcpy(c.joint_mm, jmm, sizeof jmm);
    qt_proto_enc_config(&c, rep);
    if (app_set_feature(&app, rep, sizeof rep) != 0) semi_puts("qtrack-bench: two sensors refused\n");
    app.model_pose = QT_QVOL_POSE_RELATIVE, app.model_ok = app.model_loaded;
    for (uint8_t sn = 0; sn < 2; sn++) { /* both gyro biases known (a stored calibration): the joint runs */
        qt_proto_calib_t cb = {QT_PROTO_CALIB_VERSION, QT_PROTO_CAL_GYRO, {0}, {0}, {0}, {0}, {0}, 0, sn, {0}, {0}, {0}};
        qt_proto_enc_calib(&cb, rep);
        (void)app_set_feature(&app, rep, sizeof rep);
    }
    uint32_t jt, jn, jworst;
    two_sensors(WARM + 5, 2 * WARM + 6, span, &jt, &jworst, &jn);
    report("whole sample, two sensors (both IMUs' samples of an instant)", jt, ipt100, NS);
    report("whole sample, two sensors, the dearest", jworst + 1, ipt100, 1);
    semi_puts("two sensors: the joint constraint steered on "), semi_put_u32(jn), semi_puts(" of "), semi_put_u32(NS);
    semi_puts(" instants\n");
    /* the same with both chips calibrated to their axes (qtrack calibrate --acc --rounds 2): the gyro's
     * and the accelerometer's matrices applied to every reading (an MPU-6050's fit) */
    for (uint8_t sn = 0; sn < 2; sn++) {
        qt_proto_calib_t cb = {QT_PROTO_CALIB_VERSION, QT_PROTO_CAL_GYRO | QT_PROTO_CAL_ACC | QT_PROTO_CAL_AXES, {0},
                               {-19, -1, 40}, {798, 1402, 44}, {0}, {0}, 0, sn, {1247, 660, -1305},
                               {18, -40, -29, 10, 37, 3}, {8, 8, -3}};
        qt_proto_enc_calib(&cb, rep);
        if (app_set_feature(&app, rep, sizeof rep) != 0) semi_puts("qtrack-bench: the axes calibration refused\n");
    }
    two_sensors(2 * WARM + 7, 3 * WARM + 8, span, &jt, &jworst, &jn);
    report("whole sample, two sensors, chips calibrated to their axes", jt, ipt100, NS);
    report("whole sample, two sensors, chips calibrated to their axes, the dearest", jworst + 1, ipt100, 1);
    /* the joint constraint's update alone (float; soft-float on the M0) */
    qt_joint_t *jj = &app.joint; /* the program's own (RAM is short on the micro:bit) */
    qt_joint_settings_t js;
    qt_joint_defaults(&js, qt_vec3_make(0.18f, 0.10f, -0.10f), qt_vec3_make(-0.15f, 0, 0));
    qt_joint_init(jj, &js);
    qt_quat_t qid = qt_quat_identity();
    t0 = ticks_now();
    for (int k = 0; k < NS; k++) {
        const hal_imu_sample_t *r = &smp[k], *s = &smp[(k + NS / 2) % NS];
        bench_sink += qt_joint_update(jj, qid, qid, qt_vec3_make(r->g[0], r->g[1], r->g[2]), qt_vec3_make(s->g[0], s->g[1], s->g[2]),
                                      qt_vec3_make(r->a[0], r->a[1], r->a[2]), qt_vec3_make(s->a[0], s->a[1], s->a[2]), 0.01f);
    }
    report("joint constraint update (float)", ticks_since(t0), ipt100, NS);
    return 0;
}
