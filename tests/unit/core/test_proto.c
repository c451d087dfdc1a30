/* firmware/core/proto.c: every report round-trips encode -> decode; every single-bit
 * corruption, wrong length or ID is rejected; reserved bytes and out-of-range fields are
 * rejected even under a valid CRC; the model upload keeps to its rules. CRC-16 against its published check value. */
#include <stdint.h>

#include "check.h"
#include "qtrack/crc.h"
#include "qtrack/proto.h"
#include "qtrack/quat.h"
#include "qtrack/rng.h"
#include "qtrack/err.h"

static uint64_t rng = 42;
static uint32_t rnd(void) { return (uint32_t)qt_rng_next(&rng); }

/* recompute the CRC after editing a report */
static void reseal(uint8_t *b)
{
    uint16_t c = qt_proto_crc16(b, 62);
    b[62] = (uint8_t)c, b[63] = (uint8_t)(c >> 8);
}

typedef int (*dec_fn)(const uint8_t *, size_t, void *);

/* every single-bit flip of a valid report is refused; reserved: a byte that must be zero (the one
 * before the CRC in every report but CALIB, which uses it: its own test sets a byte of a part not
 * held), -1 none */
static void flips_r(const uint8_t *good, dec_fn dec, void *scratch, const char *name, int reserved)
{
    uint8_t b[QT_PROTO_REPORT_LEN];
    int accepted = 0;
    for (int i = 0; i < QT_PROTO_REPORT_LEN * 8; i++) {
        memcpy(b, good, sizeof b);
        b[i / 8] ^= (uint8_t)(1u << (i % 8));
        accepted += dec(b, sizeof b, scratch) == QT_OK;
    }
    CHECK(accepted == 0, "%s: %d single-bit corruptions accepted", name, accepted);
    CHECK(dec(good, QT_PROTO_REPORT_LEN - 1, scratch) == QT_E_LEN, "%s: short", name);
    CHECK(dec(good, QT_PROTO_REPORT_LEN + 1, scratch) == QT_E_LEN, "%s: long", name);
    CHECK(dec(NULL, QT_PROTO_REPORT_LEN, scratch) == QT_E_LEN, "%s: NULL", name);
    memcpy(b, good, sizeof b);
    b[0] ^= 0x40;
    reseal(b);
    CHECK(dec(b, sizeof b, scratch) == QT_E_ID, "%s: other ID", name);
    if (reserved < 0) return;
    /* a reserved byte set under a valid CRC */
    memcpy(b, good, sizeof b);
    b[reserved] ^= 0x01;
    reseal(b);
    CHECK(dec(b, sizeof b, scratch) == QT_E_FIELD, "%s: reserved byte", name);
}
static void flips(const uint8_t *good, dec_fn dec, void *scratch, const char *name) { flips_r(good, dec, scratch, name, 61); }

#define DEC(fn, T) static int fn##_v(const uint8_t *b, size_t n, void *r) { return fn(b, n, (T *)r); }
DEC(qt_proto_dec_samples, qt_proto_samples_t)
DEC(qt_proto_dec_raw, qt_proto_raw_t)
DEC(qt_proto_dec_segments, qt_proto_segments_t)
DEC(qt_proto_dec_info, qt_proto_info_t)
DEC(qt_proto_dec_config, qt_proto_config_t)
DEC(qt_proto_dec_tare, qt_proto_tare_t)
DEC(qt_proto_dec_model, qt_proto_model_t)
DEC(qt_proto_dec_model_state, qt_proto_model_state_t)
DEC(qt_proto_dec_record, qt_proto_record_t)
DEC(qt_proto_dec_status, qt_proto_status_t)
DEC(qt_proto_dec_calib, qt_proto_calib_t)
DEC(qt_proto_dec_log_req, qt_proto_log_req_t)
DEC(qt_proto_dec_log, qt_proto_log_t)
static int boot_v(const uint8_t *b, size_t n, void *r) { (void)r; return qt_proto_dec_boot(b, n); }

static void test_samples(void)
{
    uint8_t b[64];
    for (int it = 0; it < 2000; it++) {
        qt_proto_samples_t r, d;
        memset(&r, 0, sizeof r);
        r.count = (uint8_t)(1 + rnd() % 4), r.seq = (uint16_t)rnd(), r.t0_us = rnd(), r.status = (uint16_t)(rnd() & 7);
        for (int k = 0; k < r.count; k++) {
            qt_quatd_t q = qt_quatd_normalize(qt_quatd_make((int)(rnd() % 2001) - 1000, (int)(rnd() % 2001) - 1000,
                                                            (int)(rnd() % 2001) - 1000, (int)(rnd() % 2001) - 1000));
            double v[4] = {q.w, q.x, q.y, q.z};
            for (int i = 0; i < 4; i++) r.s[k].q[i] = (int16_t)lround(v[i] * 16384 * 0.99999);
            r.s[k].dt_us = (uint16_t)(k * 1000 + (k ? rnd() % 500 : 0));
            r.s[k].margin = (int16_t)rnd();
            r.s[k].flags = (uint8_t)(rnd() & 0x7F);
        }
        CHECK(qt_proto_enc_samples(&r, b) == 64, "encode");
        CHECK(qt_proto_dec_samples(b, 64, &d) == QT_OK, "decode %d", it);
        CHECK(!memcmp(&r, &d, sizeof r), "samples round trip %d", it);
        if (it == 0) {
            qt_proto_samples_t s;
            flips(b, qt_proto_dec_samples_v, &s, "samples");
        }
    }
    qt_proto_samples_t r = {0};
    r.count = 5;
    CHECK(qt_proto_enc_samples(&r, b) == QT_E_FIELD, "5 samples refused");
    /* a non-unit quaternion under a valid CRC is refused */
    r.count = 1;
    r.s[0].q[0] = 8000;
    qt_proto_enc_samples(&r, b);
    CHECK(qt_proto_dec_samples(b, 64, &r) == QT_E_FIELD, "non-unit quaternion");
}

static void test_features(void)
{
    uint8_t b[64];
    union {
        qt_proto_raw_t raw;
        qt_proto_segments_t seg;
        qt_proto_info_t info;
        qt_proto_config_t cfg;
        qt_proto_tare_t tare;
        qt_proto_model_t model;
        qt_proto_model_state_t ms;
        qt_proto_record_t rec;
        qt_proto_status_t st;
        qt_proto_calib_t cal;
        qt_proto_log_t log;
        qt_proto_log_req_t lreq;
    } u;

    qt_proto_raw_t raw = {2, 77, 123456, {{0, {1, -2, 3}, {4, 5, -6}, {7, 8, 9}}, {500, {-1, 2, -3}, {-4, -5, 6}, {-7, -8, -9}}}};
    qt_proto_enc_raw(&raw, b);
    uint8_t b2[64];
    /* fields compared through the encoder (the structs have padding) */
    CHECK(qt_proto_dec_raw(b, 64, &u.raw) == 0 && qt_proto_enc_raw(&u.raw, b2) == 64 && !memcmp(b, b2, 64) &&
              u.raw.s[1].g[2] == -3 && u.raw.s[1].dt_us == 500,
          "raw round trip");
    flips(b, qt_proto_dec_raw_v, &u, "raw");

    /* segments: both segments' orientations (Q1.14), each sensor's flags; the layout by hand */
    qt_proto_segments_t segr = {2, 900, 7000000u, {{0, {16384, 0, 0, 0}, {11585, 0, 0, 11585}, QT_PROTO_F_GAP, 0},
                                                 {10000, {0, 16384, 0, 0}, {-11585, 11585, 0, 0}, 0, QT_PROTO_F_SEGLOST}}};
    CHECK(qt_proto_enc_segments(&segr, b) == 64 && b[0] == QT_PROTO_ID_SEGMENTS && b[1] == 2 && b[2] == 0x84 && b[3] == 3 &&
              b[8 + 20 + 0] == 0x10 && b[8 + 20 + 1] == 0x27 && b[8 + 18] == QT_PROTO_F_GAP && b[8 + 20 + 19] == QT_PROTO_F_SEGLOST &&
              b[8 + 10] == (11585 & 0xFF) && b[8 + 17] == (11585 >> 8),
          "segments: the layout of proto.h");
    CHECK(qt_proto_dec_segments(b, 64, &u.seg) == 0 && qt_proto_enc_segments(&u.seg, b2) == 64 && !memcmp(b, b2, 64) &&
              u.seg.s[1].q_mov[0] == -11585 && u.seg.s[1].flags_mov == QT_PROTO_F_SEGLOST,
          "segments round trip");
    flips(b, qt_proto_dec_segments_v, &u, "segments");
    qt_proto_segments_t sb = segr;
    sb.s[0].q_ref[0] = 8000; /* not a unit quaternion */
    qt_proto_enc_segments(&sb, b);
    CHECK(qt_proto_dec_segments(b, 64, &u.seg) == QT_E_FIELD, "segments: a non-unit orientation refused");
    sb = segr, sb.s[1].flags_ref = QT_PROTO_F_INSIDE;
    qt_proto_enc_segments(&sb, b);
    CHECK(qt_proto_dec_segments(b, 64, &u.seg) == QT_E_FIELD, "segments: the model's flags are not a sensor's");
    sb = segr, sb.s[1].dt_us = 0;
    qt_proto_enc_segments(&sb, b);
    CHECK(qt_proto_dec_segments(b, 64, &u.seg) == QT_E_FIELD, "segments: times that do not increase refused");
    sb = segr, sb.count = 3;
    CHECK(qt_proto_enc_segments(&sb, b) == QT_E_FIELD, "segments: three do not fit");
    sb = segr, sb.count = 1;
    qt_proto_enc_segments(&sb, b);
    CHECK(qt_proto_dec_segments(b, 64, &u.seg) == 0 && u.seg.count == 1, "segments: one sample");
    b[8 + 20 + 3] = 1, reseal(b);
    CHECK(qt_proto_dec_segments(b, 64, &u.seg) == QT_E_FIELD, "segments: bytes past the count must be zero");

    qt_proto_info_t info;
    memset(&info, 0, sizeof info);
    info.proto = QT_PROTO_VERSION, info.fw[0] = 0, info.fw[1] = 1, info.fw[2] = 0, info.mode = 2, info.stream = 3;
    info.rate_hz = 1000, info.max_rate_hz = QT_PROTO_MAX_RATE_HZ, info.flags = 1;
    strcpy(info.board, "qemu-mps2-an386"), strcpy(info.imu, "icm42688"), strcpy(info.serial, "0123456789ABCDEF");
    qt_proto_enc_info(&info, b);
    CHECK(qt_proto_dec_info(b, 64, &u.info) == 0 && !memcmp(&u.info, &info, sizeof info), "info round trip");
    flips(b, qt_proto_dec_info_v, &u, "info");
    b[12] = 0x07; /* control character in the board name */
    reseal(b);
    CHECK(qt_proto_dec_info(b, 64, &u.info) == QT_E_FIELD, "non-printable name");

    qt_proto_config_t cfg = {1000, QT_PROTO_MODE_9D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&cfg, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == 0 && !memcmp(&u.cfg, &cfg, sizeof cfg), "config round trip");
    flips(b, qt_proto_dec_config_v, &u, "config");
    /* two sensors: the reference's mount, a rotation; all zero only with ref off */
    qt_proto_config_t cref = {100, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT | QT_PROTO_STREAM_SEGMENTS, QT_PROTO_MOUNT_IDENTITY, 0,
                             1, {0, 1, 0, -1, 0, 0, 0, 0, 1}, {180, 100, -100, -150, 0, 0}};
    qt_proto_enc_config(&cref, b);
    CHECK(b[15] == 1 && b[16 + 1] == 1 && b[16 + 3] == 0xFF && b[25] == 180 && b[29] == 0x9C && b[30] == 0xFF &&
              qt_proto_dec_config(b, 64, &u.cfg) == 0 &&
              !memcmp(&u.cfg, &cref, sizeof cref),
          "config with a reference sensor and the joint centre (mm, 25..36) round trip");
    flips(b, qt_proto_dec_config_v, &u, "config ref");
    cref.ref_mount[1] = 0;
    qt_proto_enc_config(&cref, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "a reference mount with a zero row refused");
    memset(cref.ref_mount, 0, 9);
    qt_proto_enc_config(&cref, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "ref on wants a reference mount");
    cref.ref = 0;
    qt_proto_enc_config(&cref, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == 0, "ref off: the reference mount may be all zero (older hosts)");
    cref.ref = 2;
    qt_proto_enc_config(&cref, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "ref 2 refused");
    cref.ref = 0, cref.stream = 0x08;
    qt_proto_enc_config(&cref, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "an unknown stream bit refused");
    qt_proto_config_t bad = {0, 0, 0, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&bad, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "rate 0 refused");
    bad.rate_hz = QT_PROTO_MAX_RATE_HZ + 1;
    qt_proto_enc_config(&bad, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "rate above the maximum refused");
    bad.rate_hz = 100, bad.mode = 3;
    qt_proto_enc_config(&bad, b);
    CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "mode 3 refused");

    /* mount matrices: of the 48 signed permutations the 24 rotations pass (det = the
     * permutation's parity times the signs' product), the 24 reflections do not */
    static const int perms[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
    int rotations = 0;
    for (int pi = 0; pi < 6; pi++)
        for (int sg = 0; sg < 8; sg++) {
            int8_t m[9] = {0};
            int sign = pi < 3 ? 1 : -1;
            for (int i = 0; i < 3; i++) {
                int v = sg >> i & 1 ? -1 : 1;
                m[3 * i + perms[pi][i]] = (int8_t)v, sign *= v;
            }
            qt_proto_config_t mc = {100, 1, 1, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
            memcpy(mc.mount, m, 9);
            qt_proto_enc_config(&mc, b);
            int ok = qt_proto_dec_config(b, 64, &u.cfg) == 0;
            CHECK(ok == (sign == 1) && qt_proto_mount_ok(m) == (sign == 1), "mount perm %d signs %d: det %d", pi, sg, sign);
            rotations += ok;
        }
    CHECK(rotations == 24, "24 axis rotations accepted (%d)", rotations);
    {
        qt_proto_config_t mc = {100, 1, 1, {1, 0, 0, 0, 1, 0, 0, 0, 0}, 0, 0, {0}, {0}};
        qt_proto_enc_config(&mc, b);
        CHECK(qt_proto_dec_config(b, 64, &u.cfg) == QT_E_FIELD, "a mount with a zero row refused");
        int8_t two[9] = {2, 0, 0, 0, 1, 0, 0, 0, 1}, both[9] = {1, 1, 0, 0, 1, 0, 0, 0, 1};
        CHECK(!qt_proto_mount_ok(two) && !qt_proto_mount_ok(both), "entries other than +-1, two in a row refused");
    }

    /* calibration: round trip, its version and every range */
    qt_proto_calib_t cal = {QT_PROTO_CALIB_VERSION, QT_PROTO_CAL_GYRO | QT_PROTO_CAL_ACC | QT_PROTO_CAL_MAG | QT_PROTO_CAL_AXES,
                            {1200, -3500, 3500}, {-2000, 15, 2000}, {-20000, 7, 20000}, {-30000, 100, 30000},
                            {8192, 100, -50, 0, 9000, 0, 10, 0, 7000}, 0, 0, {-20000, 5, 20000},
                            {127, -128, 1, -1, 0, 50}, {-127, 3, 127}};
    qt_proto_enc_calib(&cal, b);
    CHECK(qt_proto_dec_calib(b, 64, &u.cal) == 0 && u.cal.version == cal.version && u.cal.parts == cal.parts &&
              !memcmp(u.cal.gyro_bias, cal.gyro_bias, 6) && !memcmp(u.cal.acc_offset, cal.acc_offset, 6) &&
              !memcmp(u.cal.acc_scale, cal.acc_scale, 6) && !memcmp(u.cal.mag_hard, cal.mag_hard, 6) &&
              !memcmp(u.cal.mag_soft, cal.mag_soft, 18) && u.cal.last_error == 0 &&
              !memcmp(u.cal.gyro_diag, cal.gyro_diag, 6) && !memcmp(u.cal.gyro_off, cal.gyro_off, 6) &&
              !memcmp(u.cal.acc_cross, cal.acc_cross, 3),
          "calib round trip (the axes part's ends of range included)");
    flips_r(b, qt_proto_dec_calib_v, &u, "calib", -1);
    {
        qt_proto_calib_t c = cal;
        c.version = 2;
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == QT_E_CAL_VERSION, "calib version 2 refused");
        int16_t *fields[5] = {c.gyro_bias, c.acc_offset, c.acc_scale, c.mag_hard, c.gyro_diag};
        const int16_t lim[5] = {3500, 2000, 20000, 30000, 20000};
        for (int f = 0; f < 5; f++)
            for (int sg = -1; sg <= 1; sg += 2) {
                c = cal;
                int16_t *v = f == 0 ? c.gyro_bias : f == 1 ? c.acc_offset : f == 2 ? c.acc_scale : f == 3 ? c.mag_hard : c.gyro_diag;
                v[1] = (int16_t)(sg * (lim[f] + 1));
                qt_proto_enc_calib(&c, b);
                CHECK(qt_proto_dec_calib(b, 64, &u.cal) == QT_E_CAL_RANGE, "calib field %d at %d refused", f, v[1]);
            }
        (void)fields;
        c = cal;
        c.parts = 16 | QT_PROTO_CAL_AXES;
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == QT_E_CAL_RANGE, "an unknown part refused");
        c = cal;
        c.parts &= (uint8_t)~QT_PROTO_CAL_AXES;
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == QT_E_FIELD, "axes bytes without the axes part refused");
        memset(c.gyro_diag, 0, sizeof c.gyro_diag), memset(c.gyro_off, 0, sizeof c.gyro_off), memset(c.acc_cross, 0, 3);
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == 0, "without the axes part, its bytes zero: taken");
        /* soft iron: det 0.25..4 (Q2.13: diag 4096 = 0.5 gives 0.125; 16383 = 2 gives 8) */
        c = cal;
        for (int i = 0; i < 9; i++) c.mag_soft[i] = (int16_t)(i % 4 == 0 ? 4096 : 0);
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == QT_E_CAL_RANGE, "soft iron det 0.125 refused");
        for (int i = 0; i < 9; i += 4) c.mag_soft[i] = 16384;
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == QT_E_CAL_RANGE, "soft iron det 8 refused");
        c.mag_soft[0] = c.mag_soft[4] = c.mag_soft[8] = 8192, c.mag_soft[1] = -32000;
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == QT_E_CAL_RANGE, "a soft-iron entry beyond 3.9 refused");
        c.parts = QT_PROTO_CAL_GYRO; /* the soft iron of a part not held is not judged */
        memset(c.mag_soft, 0, sizeof c.mag_soft);
        memset(c.gyro_diag, 0, sizeof c.gyro_diag), memset(c.gyro_off, 0, sizeof c.gyro_off), memset(c.acc_cross, 0, 3);
        qt_proto_enc_calib(&c, b);
        CHECK(qt_proto_dec_calib(b, 64, &u.cal) == 0, "gyro only, no soft iron: accepted");
    }

    qt_proto_tare_t tare = {QT_PROTO_TARE_NOW, {1 << 30, -5, 6, 7}};
    qt_proto_enc_tare(&tare, b);
    CHECK(qt_proto_dec_tare(b, 64, &u.tare) == 0 && u.tare.op == tare.op && !memcmp(u.tare.q, tare.q, sizeof tare.q),
          "tare round trip");
    flips(b, qt_proto_dec_tare_v, &u, "tare");

    qt_proto_model_t m;
    memset(&m, 0, sizeof m);
    m.op = QT_PROTO_MODEL_CHUNK, m.offset = 96, m.len = 48;
    for (int i = 0; i < 48; i++) m.data[i] = (uint8_t)(i * 7 + 1);
    qt_proto_enc_model(&m, b);
    CHECK(qt_proto_dec_model(b, 64, &u.model) == 0 && !memcmp(&u.model, &m, sizeof m), "model chunk round trip");
    flips(b, qt_proto_dec_model_v, &u, "model chunk");
    memset(&m, 0, sizeof m);
    m.op = QT_PROTO_MODEL_BEGIN, m.total = 2436, m.crc32 = 0xDEADBEEF;
    qt_proto_enc_model(&m, b);
    CHECK(qt_proto_dec_model(b, 64, &u.model) == 0 && !memcmp(&u.model, &m, sizeof m), "model begin round trip");
    flips(b, qt_proto_dec_model_v, &u, "model begin");
    m.op = 9;
    CHECK(qt_proto_enc_model(&m, b) == QT_E_FIELD, "unknown op not encoded");

    qt_proto_model_state_t ms = {1, 100, 2436, 0x12345678, 2436, QT_E_UP_CRC};
    qt_proto_enc_model_state(&ms, b);
    CHECK(qt_proto_dec_model_state(b, 64, &u.ms) == 0 && u.ms.state == 1 && u.ms.received == 100 &&
              u.ms.expected == 2436 && u.ms.active_crc == 0x12345678 && u.ms.active_len == 2436 && u.ms.last_error == QT_E_UP_CRC,
          "model state round trip");
    flips(b, qt_proto_dec_model_state_v, &u, "model state");

    qt_proto_record_t rec = {1, 1, 500, 4096};
    qt_proto_enc_record(&rec, b);
    CHECK(qt_proto_dec_record(b, 64, &u.rec) == 0 && u.rec.stored == 500 && u.rec.capacity == 4096, "record round trip");
    flips(b, qt_proto_dec_record_v, &u, "record");

    /* LOG: the requests and the three views; a block's 256 bytes travel in 5 parts */
    qt_proto_log_req_t lq = {QT_PROTO_LOG_READ, 1, 123456, 0, 0}, lqd;
    qt_proto_enc_log_req(&lq, b);
    CHECK(qt_proto_dec_log_req(b, 64, &lqd) == 0 && lqd.op == 2 && lqd.what == 1 && lqd.index == 123456, "log READ round trip");
    flips(b, qt_proto_dec_log_req_v, &u, "log request");
    lq = (qt_proto_log_req_t){QT_PROTO_LOG_ERASE, 0, 0, 0xDEADBEEFu, 4242};
    qt_proto_enc_log_req(&lq, b);
    CHECK(qt_proto_dec_log_req(b, 64, &lqd) == 0 && lqd.newest_seq == 0xDEADBEEFu && lqd.used == 4242, "log ERASE round trip");
    b[1] = 4, reseal(b);
    CHECK(qt_proto_dec_log_req(b, 64, &lqd) == QT_E_FIELD, "an unknown log op refused");
    qt_proto_log_t lg, lgd;
    memset(&lg, 0, sizeof lg);
    lg.view = QT_PROTO_LOGV_INFO, lg.nblocks = 65536, lg.used = 1000, lg.samples = 16000, lg.oldest = 65000, lg.next = 464;
    lg.newest_seq = 77777, lg.first_session = 3, lg.last_session = 9, lg.refused = 5, lg.errors = 1, lg.flags = 7;
    lg.last_error = QT_E_LOG_STALE;
    qt_proto_enc_log(&lg, b);
    CHECK(qt_proto_dec_log(b, 64, &lgd) == 0 && lgd.nblocks == 65536 && lgd.used == 1000 && lgd.samples == 16000 &&
              lgd.oldest == 65000 && lgd.next == 464 && lgd.newest_seq == 77777 && lgd.first_session == 3 &&
              lgd.last_session == 9 && lgd.refused == 5 && lgd.errors == 1 && lgd.flags == 7 && lgd.last_error == QT_E_LOG_STALE,
          "log INFO round trip");
    flips(b, qt_proto_dec_log_v, &u, "log info");
    lg.samples = 1000 * 17 + 1, qt_proto_enc_log(&lg, b);
    CHECK(qt_proto_dec_log(b, 64, &lgd) == QT_E_FIELD, "more samples than the blocks can hold refused");
    memset(&lg, 0, sizeof lg);
    lg.view = QT_PROTO_LOGV_BLOCK, lg.index = 9, lg.part = 4;
    for (int i = 0; i < 48; i++) lg.data[i] = (uint8_t)(i + 1);
    qt_proto_enc_log(&lg, b);
    CHECK(qt_proto_dec_log(b, 64, &lgd) == 0 && lgd.part == 4 && lgd.data[47] == 48 && b[7 + 48] == 0, "log block's last part: 48 bytes");
    b[7 + 48] = 1, reseal(b);
    CHECK(qt_proto_dec_log(b, 64, &lgd) == QT_E_FIELD, "a byte past the block's end refused");
    lg.part = 5;
    CHECK(qt_proto_enc_log(&lg, b) == QT_E_FIELD, "part 5 is not encoded");
    qt_proto_status_t st;
    for (int k = 0; k < QT_PROTO_NSTATUS; k++) st.c[k] = rnd();
    qt_proto_enc_status(&st, b);
    CHECK(qt_proto_dec_status(b, 64, &u.st) == 0 && !memcmp(&u.st, &st, sizeof st), "status round trip");
    flips(b, qt_proto_dec_status_v, &u, "status");

    qt_proto_enc_boot(b);
    CHECK(qt_proto_dec_boot(b, 64) == 0, "boot");
    flips(b, boot_v, &u, "boot");
}

/* the chunks of model[0, n), 48 bytes each, in order */
static void send_chunks(qt_proto_upload_t *u, qt_proto_model_t *m, const uint8_t *model, uint32_t n)
{
    for (uint32_t off = 0; off < n; off += 48) {
        m->op = QT_PROTO_MODEL_CHUNK, m->offset = off, m->len = (uint8_t)(n - off < 48 ? n - off : 48);
        memcpy(m->data, model + off, m->len);
        qt_proto_upload_step(u, m);
    }
}

static void test_upload(void)
{
    uint8_t stage[300], model[250];
    for (int i = 0; i < 250; i++) model[i] = (uint8_t)(i * 13);
    uint32_t crc = qt_crc32(0, model, sizeof model);
    qt_proto_upload_t u;
    qt_proto_upload_init(&u, stage, sizeof stage);
    qt_proto_model_t m;
    memset(&m, 0, sizeof m);
    m.op = QT_PROTO_MODEL_CHUNK, m.len = 10;
    CHECK(qt_proto_upload_step(&u, &m) == QT_E_UP_STATE, "chunk before begin");
    m.op = QT_PROTO_MODEL_BEGIN, m.total = 400, m.crc32 = crc;
    CHECK(qt_proto_upload_step(&u, &m) == QT_E_UP_SIZE, "larger than the stage");
    m.total = 250;
    CHECK(qt_proto_upload_step(&u, &m) == 0, "begin");
    m.op = QT_PROTO_MODEL_COMMIT;
    CHECK(qt_proto_upload_step(&u, &m) == QT_E_UP_INCOMPLETE, "commit before complete");
    m.op = QT_PROTO_MODEL_BEGIN;
    qt_proto_upload_step(&u, &m);
    for (uint32_t off = 0; off < 250; off += 48) {
        m.op = QT_PROTO_MODEL_CHUNK, m.offset = off, m.len = (uint8_t)(250 - off < 48 ? 250 - off : 48);
        memcpy(m.data, model + off, m.len);
        if (off == 96) {
            qt_proto_model_t skip = m;
            skip.offset = 144;
            CHECK(qt_proto_upload_step(&u, &skip) == QT_E_UP_ORDER, "out of order chunk refused");
            CHECK(u.receiving, "an out-of-order chunk does not abort: the host resends");
        }
        CHECK(qt_proto_upload_step(&u, &m) == 0, "chunk at %u", off);
    }
    m.op = QT_PROTO_MODEL_CHUNK, m.offset = 250, m.len = 1;
    CHECK(qt_proto_upload_step(&u, &m) == QT_E_UP_SIZE, "chunk beyond the total");
    /* that aborted the upload: begin again, this time with a wrong CRC */
    m.op = QT_PROTO_MODEL_BEGIN, m.total = 250, m.crc32 = crc ^ 1;
    qt_proto_upload_step(&u, &m);
    send_chunks(&u, &m, model, 250);
    m.op = QT_PROTO_MODEL_COMMIT;
    CHECK(qt_proto_upload_step(&u, &m) == QT_E_UP_CRC && u.last_error == QT_E_UP_CRC, "wrong CRC");
    m.op = QT_PROTO_MODEL_BEGIN, m.crc32 = crc;
    qt_proto_upload_step(&u, &m);
    send_chunks(&u, &m, model, 250);
    m.op = QT_PROTO_MODEL_COMMIT;
    CHECK(qt_proto_upload_step(&u, &m) == 1 && !memcmp(stage, model, 250), "complete upload commits");
    CHECK(u.bad >= 5, "bad steps counted (%u)", u.bad);
}

static void test_crc16(void)
{
    CHECK(qt_proto_crc16((const uint8_t *)"123456789", 9) == 0x29B1, "CRC-16/CCITT-FALSE check value");
}

int main(void)
{
    test_samples();
    test_features();
    test_upload();
    test_crc16();
    return check_report("test_proto");
}
