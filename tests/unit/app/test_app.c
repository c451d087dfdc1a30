/* firmware/app/app.c: what the USB boards take from it besides the reports — the tare
 * button's debounce (a press of 30 ms or more, on release) and the HID sensor interface's
 * reports: the input report in the units of the HID Sensor usage tables (quaternion x, y, z,
 * w in 1e-8, unit exponent -8), the feature report and its interval limits; settings and
 * calibration kept in the store across a restart, and a store whose settings are damaged
 * (the model kept, the board's defaults standing). The end-to-end
 * behaviour of the app is tested through the boards (host_sim_board, host_qemu_*). */
#include <stdlib.h>

#include "app.h"
#include "check.h"
#include "hal_fake.h"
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
    qt_proto_config_t cf = {200, QT_PROTO_MODE_6D, QT_PROTO_STREAM_ORIENT | QT_PROTO_STREAM_RAW, {0, -1, 0, 1, 0, 0, 0, 0, 1}, 0};
    qt_proto_enc_config(&cf, rep);
    CHECK(app_set_feature(&a, rep, sizeof rep) == 0, "CONFIG set");
    qt_proto_calib_t cal = {QT_PROTO_CALIB_VERSION, QT_PROTO_CAL_GYRO | QT_PROTO_CAL_ACC, {100, -200, 300}, {50, 0, -50},
                            {1000, -1000, 0}, {0}, {0}, 0};
    qt_proto_enc_calib(&cal, rep);
    CHECK(app_set_feature(&a, rep, sizeof rep) == 0, "CALIB set");
    static app_t b;
    const qt_proto_config_t defaults = {100, QT_PROTO_MODE_9D, QT_PROTO_STREAM_ORIENT, QT_PROTO_MOUNT_IDENTITY, 0};
    app_init(&b, &defaults);
    CHECK(b.cfg.rate_hz == 200 && b.cfg.mode == QT_PROTO_MODE_6D && b.cfg.mount[1] == -1 && b.cfg.mount[3] == 1,
          "the stored settings win over the board's defaults: %u Hz mode %u", b.cfg.rate_hz, b.cfg.mode);
    CHECK(b.cfg.stream == QT_PROTO_STREAM_ORIENT, "what to stream is not a setting: %u", b.cfg.stream);
    CHECK(b.cal.parts == cal.parts && b.cal.gyro_bias[2] == 300 && b.cal.acc_scale[1] == -1000, "the calibration back");
#if defined(APP_FIXED) && APP_FIXED
    CHECK(b.fusion.bias[2] == 503316, "the filter starts at the stored bias (0.03 rad/s, Q7.24): %d", (int)b.fusion.bias[2]);
#else
    CHECK(b.fusion.bias.z > 0.0299f && b.fusion.bias.z < 0.0301f, "the filter starts at the stored bias: %g", b.fusion.bias.z);
#endif
    /* a bad calibration changes nothing, and says why */
    qt_proto_calib_t badc = cal;
    badc.acc_scale[0] = 25000;
    qt_proto_enc_calib(&badc, rep);
    CHECK(app_set_feature(&b, rep, sizeof rep) == QT_E_CAL_RANGE && b.cal.acc_scale[0] == 1000, "out of range refused");
    CHECK(app_get_feature(&b, QT_PROTO_ID_CALIB, rep) == QT_PROTO_REPORT_LEN && (int8_t)rep[45] == QT_E_CAL_RANGE,
          "GET CALIB names the refusal");
    /* damaged settings in the store: not taken, the board's defaults stand */
    hal_fake.store[hal_fake.store_len - 70] ^= 0x10;
    static app_t c;
    app_init(&c, &defaults);
    CHECK(c.cfg.rate_hz == 100 && c.cfg.mode == QT_PROTO_MODE_9D && c.cal.parts == 0,
          "damaged settings not taken: %u Hz, parts %u", c.cfg.rate_hz, c.cal.parts);

    /* recording: the samples of the stream, the same numbers, into the board's log flash */
    static app_t r;
    app_init(&r, NULL);
    CHECK(r.log_ok && r.log.used == 0, "the log opens on the board's flash");
    hal_fake.send = capture;
    qt_proto_record_t rc = {QT_PROTO_REC_START, 0, 0, 0};
    qt_proto_enc_record(&rc, rep);
    CHECK(app_set_feature(&r, rep, sizeof rep) == 0 && r.recording, "RECORD start");
    for (int k = 0; k < 500; k++) {
        hal_imu_sample_t s = {1000000u + 10000u * (uint32_t)k, {0.3f, -0.2f, 0.5f}, {0.5f, 0.2f, 9.7f}, {0}, 0};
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
    return check_report("test_app");
}
