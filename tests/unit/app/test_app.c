/* firmware/app/app.c: what the USB boards take from it besides the reports — the tare
 * button's debounce (a press of 30 ms or more, on release) and the HID sensor interface's
 * reports: the input report in the units of the HID Sensor usage tables (quaternion x, y, z,
 * w in 1e-8, unit exponent -8), the feature report and its interval limits; settings and
 * calibration kept in the store across a restart, and a store whose settings are damaged
 * (the model kept, the board's defaults standing); two sensors: the relative pose, checked
 * against a relative model, through a trunk turn and an arm raise, and a sensor lost. The end-to-end
 * behaviour of the app is tested through the boards (host_sim_board, host_qemu_*). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "check.h"
#include "hal_fake.h"
#include "qtrack/crc.h"
#include "qtrack/err.h"

static int32_t le32(const uint8_t *p) { return (int32_t)((uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24); }

/* every samples report the device sent, to compare the log with the stream */
static qt_proto_samples_t sent[1024]; /* at 100 Hz a report carries one sample */
static int nsent;
static uint32_t stream_t;
static int capture(const uint8_t *rep, uint16_t len)
{
    if (len == QT_PROTO_REPORT_LEN && rep[0] == QT_PROTO_ID_SAMPLES && nsent < 1024 &&
        qt_proto_dec_samples(rep, len, &sent[nsent]) == 0)
        nsent++;
    return 0;
}
static const qt_proto_sample_t *streamed(uint16_t seq)
{
    for (int i = 0; i < nsent; i++)
        for (int k = 0; k < sent[i].count; k++)
            if ((uint16_t)(sent[i].seq + k) == seq) return stream_t = sent[i].t0_us + sent[i].s[k].dt_us, &sent[i].s[k];
    return NULL;
}


/* ---- two sensors ---- */

static void put32(uint8_t *p, uint32_t v) { p[0] = (uint8_t)v, p[1] = (uint8_t)(v >> 8), p[2] = (uint8_t)(v >> 16), p[3] = (uint8_t)(v >> 24); }
static int32_t fix30(double v) { return (int32_t)lrint(v * 1073741824.0); }

/* a version-2 cone model (docs/model-format.md) about body z, swing <= 30 deg, twist +-20
 * deg, identity reference, describing the pose it checks */
static size_t cone_model(uint8_t *b, uint8_t pose)
{
    memset(b, 0, 16 + 20 + 32 + QT_QVOL_META_LEN);
    memcpy(b, "QVOL", 4);
    b[4] = 2, b[5] = QT_QVOL_CONE;
    uint8_t *p = b + 16;
    put32(p, (uint32_t)fix30(1)), p[16] = 2;
    double h = 15 * QT_RAD_PER_DEG, t = 10 * QT_RAD_PER_DEG;
    int32_t v[8] = {fix30(sin(h)), fix30(sin(h)), fix30(cos(-t)), fix30(sin(-t)), fix30(cos(t)), fix30(sin(t)), 30 << 16, 30 << 16};
    for (int k = 0; k < 8; k++) put32(p + 20 + 4 * k, (uint32_t)v[k]);
    qt_qvol_meta_t d = {pose, QT_QVOL_SEG_UPPER_ARM, pose ? QT_QVOL_REL_THORAX : QT_QVOL_REL_WORLD, 1000, 100, "rw,rx,ry,rz", "test"};
    qt_qvol_meta_put(&d, p + 52);
    uint32_t plen = 20 + 32 + QT_QVOL_META_LEN;
    put32(b + 8, plen);
    put32(b + 12, qt_crc32(qt_crc32(0, b, 12), b + 16, plen));
    return 16 + plen;
}

/* a model through MODEL reports, as the host uploads it: the COMMIT's answer */
static int upload(app_t *a, const uint8_t *blob, uint32_t n)
{
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_model_t m = {QT_PROTO_MODEL_BEGIN, n, qt_crc32(0, blob, n), 0, 0, {0}};
    qt_proto_enc_model(&m, rep);
    if (app_set_feature(a, rep, sizeof rep)) return -100;
    for (uint32_t off = 0; off < n; off += QT_PROTO_CHUNK_MAX) {
        m.op = QT_PROTO_MODEL_CHUNK, m.offset = off, m.len = (uint8_t)(n - off < QT_PROTO_CHUNK_MAX ? n - off : QT_PROTO_CHUNK_MAX);
        memcpy(m.data, blob + off, m.len);
        qt_proto_enc_model(&m, rep);
        if (app_set_feature(a, rep, sizeof rep)) return -101;
    }
    m.op = QT_PROTO_MODEL_COMMIT;
    qt_proto_enc_model(&m, rep);
    return app_set_feature(a, rep, sizeof rep);
}

/* every SEGMENTS report too */
static qt_proto_segments_t segs[1024];
static int nsegs;
static int capture2(const uint8_t *rep, uint16_t len)
{
    if (len == QT_PROTO_REPORT_LEN && rep[0] == QT_PROTO_ID_SEGMENTS && nsegs < 1024 &&
        qt_proto_dec_segments(rep, len, &segs[nsegs]) == 0)
        nsegs++;
    return capture(rep, len);
}

static qt_quatd_t pose_of(const qt_proto_sample_t *s)
{
    return qt_quatd_normalize(qt_quatd_make(s->q[0], s->q[1], s->q[2], s->q[3]));
}

/* The two segments' truth, piecewise-constant body rates (exact: q <- q exp(w dt / 2)), and
 * the readings of two ideal 6D sensors fed in time order, the reference's first. */
typedef struct {
    qt_quatd_t qt, qa; /* thorax, arm: body -> world */
    uint32_t t_us;
} truth_t;

static void feed(app_t *a, truth_t *x, qt_vec3d_t w_thorax, qt_vec3d_t w_arm_rel, double secs, int ref_on, int mov_on)
{
    for (int k = 0; k < (int)lrint(secs * 100); k++) {
        /* the arm's body rate: the thorax's seen from the arm plus its own */
        qt_quatd_t rel = qt_quatd_mul(qt_quatd_conj(x->qt), x->qa);
        qt_vec3d_t wa = qt_vec3d_add(qt_quatd_rotate(qt_quatd_conj(rel), w_thorax), w_arm_rel);
        x->qt = qt_quatd_normalize(qt_quatd_mul(x->qt, qt_quatd_from_rotvec(qt_vec3d_scale(w_thorax, 0.01))));
        x->qa = qt_quatd_normalize(qt_quatd_mul(x->qa, qt_quatd_from_rotvec(qt_vec3d_scale(wa, 0.01))));
        x->t_us += 10000;
        const qt_vec3d_t up = {0, 0, 9.81};
        for (int sensor = 1; sensor >= 0; sensor--) {
            if (!(sensor ? ref_on : mov_on)) continue;
            qt_vec3d_t w = sensor ? w_thorax : wa, f = qt_quatd_rotate(qt_quatd_conj(sensor ? x->qt : x->qa), up);
            hal_imu_sample_t s = {x->t_us, {(float)w.x, (float)w.y, (float)w.z}, {(float)f.x, (float)f.y, (float)f.z}, {0}, 0,
                                  (uint8_t)sensor};
            app_sample(a, &s);
        }
    }
}

static void test_two_sensors(void)
{
    static app_t a;
    static uint8_t blob[256];
    uint8_t rep[QT_PROTO_REPORT_LEN];
    hal_fake.store_len = 0, hal_fake.nimu = 1;
    app_init(&a, NULL);
    qt_proto_config_t c = {100, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT | QT_PROTO_STREAM_SEGMENTS, QT_PROTO_MOUNT_IDENTITY,
                           0, 1, QT_PROTO_MOUNT_IDENTITY, {0}};
    qt_proto_enc_config(&c, rep);
    CHECK(app_set_feature(&a, rep, sizeof rep) == QT_EINVAL && !a.cfg.ref, "ref refused on a board with one IMU");
    hal_fake.nimu = 2;
    app_init(&a, NULL);
    CHECK(app_get_feature(&a, QT_PROTO_ID_INFO, rep) > 0 && (rep[55] & QT_PROTO_INFO_TWO_IMU), "INFO says two IMUs");
    size_t n = cone_model(blob, QT_QVOL_POSE_RELATIVE);
    CHECK(upload(&a, blob, (uint32_t)n) == QT_E_MODEL_POSE && !a.model_ok, "one sensor: a relative model refused");
    CHECK(app_set_feature(&a, rep, (uint16_t)(qt_proto_enc_config(&c, rep))) == 0 && a.cfg.ref, "CONFIG ref on");
    n = cone_model(blob, QT_QVOL_POSE_SENSOR);
    CHECK(upload(&a, blob, (uint32_t)n) == QT_E_MODEL_POSE && !a.model_ok, "two sensors: a one-sensor model refused");
    n = cone_model(blob, QT_QVOL_POSE_RELATIVE);
    CHECK(upload(&a, blob, (uint32_t)n) == 0 && a.model_ok, "two sensors: the relative model taken");

    nsent = nsegs = 0;
    hal_fake.send = capture2;
    truth_t x = {qt_quatd_identity(), qt_quatd_identity(), 1000000u};
    const qt_vec3d_t still = {0, 0, 0};
    feed(&a, &x, still, still, 1, 1, 1);
    uint32_t viol0 = a.st.c[QT_PROTO_ST_VIOLATIONS];
    /* the trunk turns 180 deg about the vertical, the arm hanging with it */
    feed(&a, &x, qt_vec3d_make(0, 0, QT_PI / 2), still, 2, 1, 1);
    feed(&a, &x, still, still, 0.5, 1, 1);
    app_flush(&a);
    double worst = 0, turned = qt_quatd_angle(x.qt) / QT_RAD_PER_DEG;
    int inside = 0, rel = 0, lost = 0, total = 0;
    for (int i = 0; i < nsent; i++)
        for (int k = 0; k < sent[i].count; k++, total++) {
            double e = qt_quatd_angle(qt_quatd_mul(qt_quatd_conj(qt_quatd_mul(qt_quatd_conj(x.qt), x.qa)), pose_of(&sent[i].s[k])));
            worst = fmax(worst, e / QT_RAD_PER_DEG);
            inside += (sent[i].s[k].flags & (QT_PROTO_F_MODEL | QT_PROTO_F_INSIDE)) == (QT_PROTO_F_MODEL | QT_PROTO_F_INSIDE);
            rel += (sent[i].status & QT_PROTO_S_RELATIVE) != 0;
            lost += (sent[i].s[k].flags & QT_PROTO_F_SEGLOST) != 0;
        }
    CHECK(total == 350 && rel == total && lost == 0, "one output an instant, all relative, none lost: %d, %d, %d", total, rel, lost);
    CHECK(turned > 179.9 && worst < 0.5, "thorax turned %.2f deg: the joint's pose within 0.5 deg of hanging (worst %.3f)", turned, worst);
    CHECK(inside == total && a.st.c[QT_PROTO_ST_VIOLATIONS] == viol0, "inside the model throughout, no violation: %d of %d", inside, total);
    /* the segments' reports: each segment's world orientation, the same seq */
    double wr = 0, wm = 0;
    int nseg = 0;
    for (int i = 0; i < nsegs; i++)
        for (int k = 0; k < segs[i].count; k++, nseg++) {
            qt_quatd_t r = qt_quatd_normalize(qt_quatd_make(segs[i].s[k].q_ref[0], segs[i].s[k].q_ref[1], segs[i].s[k].q_ref[2], segs[i].s[k].q_ref[3]));
            qt_quatd_t m = qt_quatd_normalize(qt_quatd_make(segs[i].s[k].q_mov[0], segs[i].s[k].q_mov[1], segs[i].s[k].q_mov[2], segs[i].s[k].q_mov[3]));
            if (i == nsegs - 1 && k == segs[i].count - 1)
                wr = qt_quatd_angle(qt_quatd_mul(qt_quatd_conj(x.qt), r)) / QT_RAD_PER_DEG,
                wm = qt_quatd_angle(qt_quatd_mul(qt_quatd_conj(x.qa), m)) / QT_RAD_PER_DEG;
        }
    CHECK(nseg == total && segs[0].seq == sent[0].seq, "a SEGMENTS sample for every output, seq matched: %d", nseg);
    CHECK(wr < 0.5 && wm < 0.5, "the segments' last orientations are the truth's (thorax %.3f, arm %.3f deg)", wr, wm);

    /* with the trunk turned, the arm raised 60 deg about its x: outside the 30 deg cone */
    nsent = 0;
    feed(&a, &x, still, qt_vec3d_make(QT_PI / 3, 0, 0), 1, 1, 1);
    feed(&a, &x, still, still, 0.5, 1, 1);
    app_flush(&a);
    const qt_proto_sample_t *last = &sent[nsent - 1].s[sent[nsent - 1].count - 1];
    CHECK(a.st.c[QT_PROTO_ST_VIOLATIONS] == viol0 + 1 && (last->flags & QT_PROTO_F_MODEL) && !(last->flags & QT_PROTO_F_INSIDE) &&
              hal_fake.led,
          "the arm raised past the boundary: one violation, outside, the LED on (margin %.1f deg)", last->margin / 64.0);

    /* the reference sensor gone: the moving one streams on, every sample flagged, no verdict */
    nsent = 0;
    feed(&a, &x, still, still, 1, 0, 1);
    app_flush(&a);
    int flagged = 0, checked = 0, st_lost = 0;
    total = 0;
    for (int i = 0; i < nsent; i++)
        for (int k = 0; k < sent[i].count; k++, total++) {
            flagged += (sent[i].s[k].flags & QT_PROTO_F_SEGLOST) != 0;
            checked += (sent[i].s[k].flags & (QT_PROTO_F_MODEL | QT_PROTO_F_INSIDE)) != 0;
            st_lost += (sent[i].status & QT_PROTO_S_REF_LOST) != 0;
        }
    CHECK(total == 100 && flagged == 100 - APP_SEG_LOST_PERIODS && checked == APP_SEG_LOST_PERIODS && st_lost == flagged,
          "reference lost: 100 samples on, %d flagged SEGLOST (the first %u within the allowance), %d checked, REF_LOST in %d reports",
          flagged, APP_SEG_LOST_PERIODS, checked, st_lost);
    /* it comes back: the joint again */
    nsent = 0;
    feed(&a, &x, still, still, 0.2, 1, 1);
    app_flush(&a);
    last = &sent[nsent - 1].s[sent[nsent - 1].count - 1];
    CHECK(!(last->flags & QT_PROTO_F_SEGLOST) && (last->flags & QT_PROTO_F_MODEL) && !(sent[nsent - 1].status & QT_PROTO_S_REF_LOST),
          "the reference back: checked again, not flagged");
    /* the moving sensor gone: the reference's samples carry the stream, flagged */
    nsent = 0;
    feed(&a, &x, still, still, 1, 1, 0);
    app_flush(&a);
    flagged = checked = st_lost = total = 0;
    for (int i = 0; i < nsent; i++)
        for (int k = 0; k < sent[i].count; k++, total++) {
            flagged += (sent[i].s[k].flags & QT_PROTO_F_SEGLOST) != 0;
            checked += (sent[i].s[k].flags & QT_PROTO_F_MODEL) != 0;
            st_lost += (sent[i].status & QT_PROTO_S_MOV_LOST) != 0;
        }
    CHECK(total == 100 - APP_SEG_LOST_PERIODS && flagged == total && checked == 0 && st_lost == total,
          "moving sensor lost: %d samples from the reference's clock, all flagged, none checked, MOV_LOST in every report", total);
    /* a second calibration, the reference's */
    qt_proto_calib_t cal = {QT_PROTO_CALIB_VERSION, QT_PROTO_CAL_GYRO, {100, -200, 300}, {0}, {0}, {0}, {0}, 0, HAL_IMU_REF, {0}, {0}, {0}};
    qt_proto_enc_calib(&cal, rep);
    CHECK(app_set_feature(&a, rep, sizeof rep) == 0 && a.seg[1].cal.parts == QT_PROTO_CAL_GYRO && a.seg[0].cal.parts == 0,
          "CALIB for the reference sensor: its own");
    static app_t b;
    app_init(&b, NULL);
    CHECK(b.cfg.ref && b.seg[1].cal.gyro_bias[2] == 300 && b.model_ok, "two sensors, their calibrations and the relative model stored");
    hal_fake.send = NULL, hal_fake.nimu = 0, hal_fake.store_len = 0;
}

static int tared(const app_t *a) { return a->tared; } /* also the TARED bit of every report's status */

int main(void)
{
    static app_t a;
    app_init(&a, NULL);
    /* button: bounce is ignored, a held press tares on release */
    app_button(&a, 1, 1000), app_button(&a, 0, 1000 + 29999);
    CHECK(!tared(&a), "a 30 ms less 1 us press is bounce");
    app_button(&a, 1, 100000), app_button(&a, 1, 120000);
    CHECK(!tared(&a), "nothing while held");
    app_button(&a, 0, 130000);
    CHECK(tared(&a), "released after 30 ms: tared");
    app_button(&a, 0, 200000);
    CHECK(tared(&a), "no second tare without a press");

    /* sensor input report: a known rotation, 90 deg about z: (cos 45, 0, 0, sin 45) */
#if defined(APP_FIXED) && APP_FIXED
    a.last = (qt_qfix_t){759250125, 0, 0, 759250125};
#else
    a.last = (qt_quat_t){0.70710678f, 0, 0, 0.70710678f};
#endif
    uint8_t in[QT_PROTO_SENSOR_INPUT_LEN];
    CHECK(app_sensor_input(&a, in, 0) == QT_PROTO_SENSOR_INPUT_LEN, "an input report is due");
    /* Q1.14 of 0.70710678 is 11585 (11585.24 rounded); 11585 / 16384 * 1e8 = 70709228.5 */
    /* selector values are 1 + the index (Logical Minimum 1): ready 0x801 -> 2, data updated 0x213 -> 4 */
    CHECK(in[0] == 2 && in[1] == 2 && in[2] == 4, "report ID 2 (not the feature's), state ready, event data updated");
    CHECK(le32(in + 3) == 0 && le32(in + 7) == 0, "x = y = 0: %d %d", le32(in + 3), le32(in + 7));
    CHECK(abs(le32(in + 11) - 70709229) <= 1 && abs(le32(in + 15) - 70709229) <= 1, "z = w = 0.70709229e8: %d %d",
          le32(in + 11), le32(in + 15));
    CHECK(app_sensor_input(&a, in, 1) == QT_PROTO_SENSOR_INPUT_LEN && in[0] == 2 && in[2] == 5, "a GET_REPORT: poll response");
    /* feature report (ID 1): reporting all (0x841 -> 2), D0 (0x851 -> 2), ready (2), the 10 ms
     * default, minimum 4 ms, sensitivity 0 */
    uint8_t f[QT_PROTO_REPORT_LEN];
    int n = app_sensor_get_feature(&a, f);
    CHECK(n == QT_PROTO_SENSOR_FEATURE_LEN && f[0] == 1 && f[1] == 2 && f[2] == 2 && f[3] == 2 && le32(f + 4) == 10 &&
              le32(f + 8) == 4 && !f[12] && !f[13],
          "feature: %d bytes, %d ms", n, le32(f + 4));
    /* what Linux's hid-sensor-hub writes to power on: reporting all events, D0 */
    uint8_t set[14] = {1, 2, 2, 2, 20, 0, 0, 0, 4, 0, 0, 0, 0, 0};
    CHECK(app_sensor_set_feature(&a, set, 14) == 0 && a.sensor_interval_ms == 20, "interval 20 ms");
    set[4] = 1;
    CHECK(app_sensor_set_feature(&a, set, 14) == 0 && a.sensor_interval_ms == 4, "1 ms raised to the 4 ms the endpoint polls");
    set[4] = 0, set[6] = 1;
    CHECK(app_sensor_set_feature(&a, set, 14) == 0 && a.sensor_interval_ms == 1000, "65536 ms capped at 1 s");
    CHECK(app_sensor_set_feature(&a, set, 13) == QT_EINVAL && a.sensor_interval_ms == 1000, "a short report refused");
    set[0] = 2;
    CHECK(app_sensor_set_feature(&a, set, 14) == QT_EINVAL, "the input's report ID refused");
    set[0] = 1, set[2] = 7;
    CHECK(app_sensor_set_feature(&a, set, 14) == QT_EINVAL, "a power state past the six selectors refused");
    set[2] = 0;
    CHECK(app_sensor_set_feature(&a, set, 14) == QT_EINVAL, "0 is below the Logical Minimum");
    app_sensor_get_feature(&a, f);
    CHECK(le32(f + 4) == 1000 && f[2] == 2, "the feature reads back 1000 ms, D0");
    /* reporting off (no events = 1), or power D4 (6): no input reports the board sends on its
     * own (Linux writes these when the IIO buffer is disabled); a GET still answers */
    set[2] = 2, set[1] = 1;
    CHECK(app_sensor_set_feature(&a, set, 14) == 0 && app_sensor_input(&a, in, 0) == 0 &&
              app_sensor_input(&a, in, 1) == QT_PROTO_SENSOR_INPUT_LEN,
          "reporting state no events");
    set[1] = 2, set[2] = 6;
    CHECK(app_sensor_set_feature(&a, set, 14) == 0 && app_sensor_input(&a, in, 0) == 0, "power state D4 off");
    /* change sensitivity 0.01: the same pose again is not sent; a move of 0.014 in a component is */
    set[2] = 2, set[12] = 100;
    CHECK(app_sensor_set_feature(&a, set, 14) == 0 && app_sensor_input(&a, in, 0) == 0,
          "sensitivity 0.01: the pose last sent, unchanged, is not sent again");
#if defined(APP_FIXED) && APP_FIXED
    a.last = (qt_qfix_t){744317832, 0, 0, 773845733};
#else
    a.last = (qt_quat_t){0.6932f, 0, 0, 0.7207f};
#endif
    CHECK(app_sensor_input(&a, in, 0) == QT_PROTO_SENSOR_INPUT_LEN, "a change of 0.014 in w and z is sent");
    CHECK(app_sensor_input(&a, in, 0) == 0, "and not again while it holds");
    set[12] = 0x11, set[13] = 0x27;
    CHECK(app_sensor_set_feature(&a, set, 14) == QT_EINVAL, "sensitivity past 10000 refused");

    /* settings and calibration survive a restart (the same store, a new program) */
    uint8_t rep[QT_PROTO_REPORT_LEN];
    qt_proto_config_t cf = {200, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT | QT_PROTO_STREAM_RAW, {0, -1, 0, 1, 0, 0, 0, 0, 1}, 0, 0, {0}, {0}};
    qt_proto_enc_config(&cf, rep);
    CHECK(app_set_feature(&a, rep, sizeof rep) == 0, "CONFIG set");
    qt_proto_calib_t cal = {QT_PROTO_CALIB_VERSION, QT_PROTO_CAL_GYRO | QT_PROTO_CAL_ACC, {100, -200, 300}, {50, 0, -50},
                            {1000, -1000, 0}, {0}, {0}, 0, 0, {0}, {0}, {0}};
    qt_proto_enc_calib(&cal, rep);
    CHECK(app_set_feature(&a, rep, sizeof rep) == 0, "CALIB set");
    static app_t b;
    const qt_proto_config_t defaults = {100, QT_PROTO_MODE_9D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    app_init(&b, &defaults);
    CHECK(b.cfg.rate_hz == 200 && b.cfg.mode == QT_PROTO_MODE_6D && b.cfg.mount[1] == -1 && b.cfg.mount[3] == 1,
          "the stored settings win over the board's defaults: %u Hz mode %u", b.cfg.rate_hz, b.cfg.mode);
    CHECK(b.cfg.stream == QT_PROTO_STREAM_ORIENT, "what to stream is not a setting: %u", b.cfg.stream);
    CHECK(b.seg[0].cal.parts == cal.parts && b.seg[0].cal.gyro_bias[2] == 300 && b.seg[0].cal.acc_scale[1] == -1000, "the calibration back");
#if defined(APP_FIXED) && APP_FIXED
    CHECK(b.seg[0].fusion.bias[2] == 503316, "the filter starts at the stored bias (0.03 rad/s, Q7.24): %d", (int)b.seg[0].fusion.bias[2]);
#else
    CHECK(b.seg[0].fusion.bias.z > 0.0299f && b.seg[0].fusion.bias.z < 0.0301f, "the filter starts at the stored bias: %g", b.seg[0].fusion.bias.z);
#endif
    /* a bad calibration changes nothing, and says why */
    qt_proto_calib_t badc = cal;
    badc.acc_scale[0] = 25000;
    qt_proto_enc_calib(&badc, rep);
    CHECK(app_set_feature(&b, rep, sizeof rep) == QT_E_CAL_RANGE && b.seg[0].cal.acc_scale[0] == 1000, "out of range refused");
    CHECK(app_get_feature(&b, QT_PROTO_ID_CALIB, rep) == QT_PROTO_REPORT_LEN && (int8_t)rep[45] == QT_E_CAL_RANGE,
          "GET CALIB names the refusal");
    /* damaged settings in the store: not taken, the board's defaults stand */
    hal_fake.store[hal_fake.store_len - 70] ^= 0x10;
    static app_t c;
    app_init(&c, &defaults);
    CHECK(c.cfg.rate_hz == 100 && c.cfg.mode == QT_PROTO_MODE_9D && c.seg[0].cal.parts == 0,
          "damaged settings not taken: %u Hz, parts %u", c.cfg.rate_hz, c.seg[0].cal.parts);

    /* recording: the samples of the stream, the same numbers, into the board's log flash */
    static app_t r;
    app_init(&r, NULL);
    CHECK(r.log_ok && r.log.used == 0, "the log opens on the board's flash");
    hal_fake.send = capture;
    qt_proto_record_t rc = {QT_PROTO_REC_START, 0, 0, 0};
    qt_proto_enc_record(&rc, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == 0 && r.recording, "RECORD start");
    for (int k = 0; k < 500; k++) {
        hal_imu_sample_t s = {1000000u + 10000u * (uint32_t)k, {0.3f, -0.2f, 0.5f}, {0.5f, 0.2f, 9.7f}, {0}, 0, 0};
        app_sample(&r, &s);
    }
    rc.op = QT_PROTO_REC_STOP;
    qt_proto_enc_record(&rc, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == 0 && !r.recording, "RECORD stop");
    app_flush(&r);
    CHECK(app_get_feature(&r, QT_PROTO_ID_RECORD, rep) == QT_PROTO_REPORT_LEN && qt_proto_dec_record(rep, 64, &rc) == 0 &&
              rc.stored == 500 && rc.capacity == 16 * 16 * QT_LOG_PER_BLOCK,
          "RECORD state: %u samples stored of %u", rc.stored, rc.capacity);
    int logged = 0, same = 0, sessions = 0;
    const qt_log_flash_t *fl = hal_log_flash();
    for (uint32_t i = 0; i < fl->nsectors * fl->sector_size / QT_LOG_BLOCK; i++) {
        uint8_t blk[QT_LOG_BLOCK];
        qt_log_block_t h;
        if (fl->read(fl->ctx, i * QT_LOG_BLOCK, blk, sizeof blk) || qt_log_block_check(blk, &h)) continue;
        if (h.kind == QT_LOG_KIND_SESSION) {
            qt_log_session_t ss;
            sessions += qt_log_block_session(blk, &ss) == 0 && ss.rate_hz == r.cfg.rate_hz && ss.mode == r.cfg.mode;
            continue;
        }
        qt_log_sample_t out[QT_LOG_PER_BLOCK];
        int cnt = qt_log_block_samples(blk, out);
        for (int k = 0; k < cnt; k++, logged++) {
            const qt_proto_sample_t *st = streamed(out[k].seq);
            same += st && st->q[0] == out[k].q[0] && st->q[1] == out[k].q[1] && st->q[2] == out[k].q[2] &&
                    st->q[3] == out[k].q[3] && st->margin == out[k].margin && st->flags == out[k].flags &&
                    stream_t == out[k].t_us;
        }
    }
    CHECK(sessions == 1 && logged == 500 && same == 500, "the log = the stream: %d sessions, %d logged, %d the same", sessions,
          logged, same);

    /* reading the log back over LOG (0x28): the summary, the blocks in parts, the headers */
    qt_proto_log_req_t lq = {QT_PROTO_LOG_INFO, 0, 0, 0, 0};
    qt_proto_log_t li, lp;
    qt_proto_enc_log_req(&lq, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == 0 && app_get_feature(&r, QT_PROTO_ID_LOG, rep) == 64 &&
              qt_proto_dec_log(rep, 64, &li) == 0 && li.view == QT_PROTO_LOGV_INFO,
          "LOG INFO answered");
    uint32_t nblk = fl->nsectors * fl->sector_size / QT_LOG_BLOCK;
    CHECK(li.flags == QT_PROTO_LOGF_PRESENT && li.nblocks == nblk && li.used == 31 && li.samples == 500 && li.oldest == 0 &&
              li.next == 31 && li.newest_seq == 31 && li.first_session == 1 && li.last_session == 1 && !li.last_error,
          "LOG INFO: %u blocks, %u used, %u samples, oldest %u next %u newest seq %u sessions %u..%u", li.nblocks, li.used,
          li.samples, li.oldest, li.next, li.newest_seq, li.first_session, li.last_session);
    lq.op = QT_PROTO_LOG_READ, lq.index = nblk - 1, lq.what = 0; /* from the last block: the ring wraps to 0 */
    qt_proto_enc_log_req(&lq, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == 0, "LOG READ from the last block");
    int parts_ok = 1;
    for (uint32_t bi = 0; bi < 3; bi++) {
        uint8_t want[QT_LOG_BLOCK], got[QT_LOG_BLOCK];
        uint32_t idx = (nblk - 1 + bi) % nblk;
        fl->read(fl->ctx, idx * QT_LOG_BLOCK, want, sizeof want);
        for (int part = 0; part < QT_PROTO_LOG_PARTS; part++) {
            parts_ok &= app_get_feature(&r, QT_PROTO_ID_LOG, rep) == 64 && qt_proto_dec_log(rep, 64, &lp) == 0 &&
                        lp.view == QT_PROTO_LOGV_BLOCK && lp.index == idx && lp.part == part;
            int pn = part == QT_PROTO_LOG_PARTS - 1 ? QT_LOG_BLOCK - 4 * QT_PROTO_LOG_PART : QT_PROTO_LOG_PART;
            memcpy(got + QT_PROTO_LOG_PART * part, lp.data, (size_t)pn);
        }
        parts_ok &= !memcmp(want, got, sizeof want);
    }
    CHECK(parts_ok, "LOG blocks in 5 parts = the flash's bytes, index and part in order, the ring wrapping");
    lq.index = 30, lq.what = 1;
    qt_proto_enc_log_req(&lq, rep);
    int hdr_ok = app_set_feature(&r, rep, sizeof rep) == 0 && app_get_feature(&r, QT_PROTO_ID_LOG, rep) == 64 &&
                 qt_proto_dec_log(rep, 64, &lp) == 0 && lp.view == QT_PROTO_LOGV_HEADERS && lp.index == 30 && lp.n == 2;
    uint8_t b30[QT_LOG_BLOCK];
    fl->read(fl->ctx, 30 * QT_LOG_BLOCK, b30, sizeof b30);
    CHECK(hdr_ok && lp.data[0] == 0 && !memcmp(lp.data + 1, b30, QT_PROTO_LOG_HDR) && lp.data[21] == 1,
          "LOG headers: block 30 valid with its header, block 31 erased");
    lq.index = nblk;
    qt_proto_enc_log_req(&lq, rep);
    int e = app_set_feature(&r, rep, sizeof rep);
    app_get_feature(&r, QT_PROTO_ID_LOG, rep), qt_proto_dec_log(rep, 64, &lp);
    CHECK(e == QT_E_LOG_RANGE && lp.view == QT_PROTO_LOGV_HEADERS && lp.index == 32,
          "a block index past the end refused (%d), the reading as it was", e);
    lq.op = QT_PROTO_LOG_INFO;
    qt_proto_enc_log_req(&lq, rep);
    app_set_feature(&r, rep, sizeof rep), app_get_feature(&r, QT_PROTO_ID_LOG, rep), qt_proto_dec_log(rep, 64, &lp);
    CHECK(lp.last_error == QT_E_LOG_RANGE, "the summary names the refusal (%d)", lp.last_error);

    /* erase: refused while recording and when the log moved on since the host's summary */
    lq.op = QT_PROTO_LOG_ERASE, lq.newest_seq = li.newest_seq, lq.used = li.used;
    rc.op = QT_PROTO_REC_START;
    qt_proto_enc_record(&rc, rep), app_set_feature(&r, rep, sizeof rep);
    qt_proto_enc_log_req(&lq, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == QT_E_LOG_BUSY && r.log.used == 32, "ERASE while recording refused");
    rc.op = QT_PROTO_REC_STOP;
    qt_proto_enc_record(&rc, rep), app_set_feature(&r, rep, sizeof rep);
    qt_proto_enc_log_req(&lq, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == QT_E_LOG_STALE && r.log.used == 32,
          "ERASE after a new session the host has not read refused: %u blocks kept", r.log.used);
    lq.newest_seq = qt_log_newest_seq(&r.log), lq.used = r.log.used;
    qt_proto_enc_log_req(&lq, rep);
    int blank_all = 1;
    CHECK(app_set_feature(&r, rep, sizeof rep) == 0 && r.log.used == 0 && r.log.samples == 0, "ERASE of what was read");
    for (uint32_t i = 0; i < fl->nsectors * fl->sector_size && blank_all; i++) {
        uint8_t byte;
        fl->read(fl->ctx, i, &byte, 1);
        blank_all = byte == 0xFF;
    }
    CHECK(blank_all, "the flash erased");

    /* the button: a long press starts recording (a session marker), the next one stops it */
    app_button(&r, 1, 5000000u);
    app_button(&r, 1, 6999000u);
    CHECK(!r.recording, "not yet at 1.999 s");
    app_button(&r, 1, 7000000u);
    app_button(&r, 0, 7500000u);
    qt_proto_tare_t tq;
    app_get_feature(&r, QT_PROTO_ID_TARE, rep), qt_proto_dec_tare(rep, 64, &tq);
    CHECK(r.recording && r.log.used == 1 && !r.tared, "held 2 s: recording (a marker written), no tare at its release");
    app_button(&r, 1, 8000000u), app_button(&r, 0, 8100000u);
    CHECK(r.recording && r.tared, "a short press still tares while recording");
    app_button(&r, 1, 9000000u), app_button(&r, 1, 11000000u), app_button(&r, 0, 11000100u);
    CHECK(!r.recording, "held 2 s again: stopped");

    /* settings: recording at power-up, and wrap when full */
    qt_proto_config_t pc = r.cfg;
    pc.log = QT_PROTO_LOG_POWERUP | QT_PROTO_LOG_WRAP;
    qt_proto_enc_config(&pc, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == 0 && r.log.wrap, "CONFIG log: wrap");
    static app_t pu;
    app_init(&pu, NULL);
    CHECK(pu.recording && pu.log.wrap && pu.log.session == 4 && pu.log.used == 2,
          "stored power-up setting: recording from app_init (session 4: after the 1st, the erase test's and the button's), session %u", pu.log.session);
    pc.log = 0x04;
    qt_proto_enc_config(&pc, rep);
    CHECK(app_set_feature(&pu, rep, sizeof rep) != 0, "an unknown log setting bit refused");
    hal_fake.send = NULL;
    test_two_sensors();
    return check_report("test_app");
}
