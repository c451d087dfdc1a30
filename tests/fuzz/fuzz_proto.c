/* Fuzz target for the report decoders (firmware/core/proto.c) and the model loader
 * (firmware/core/qvol.c). Built as a libFuzzer target with the `fuzz` preset (clang,
 * -fsanitize=fuzzer,address: `make fuzz`); built without libFuzzer it is a replay driver
 * that `make test` runs on a generated corpus (valid reports and models, then mutated).
 * Properties: no decoder reads outside its input (ASan), and a report is accepted only if
 * encoding the decoded value gives back the same bytes, i.e. nothing corrupted passes. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/frame.h"
#include "qtrack/proto.h"
#include "qtrack/qvol.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void fail(const char *what)
{
    fprintf(stderr, "fuzz_proto: %s\n", what);
    abort();
}

#define ROUND(dec, enc, T)                                                        \
    do {                                                                          \
        T r;                                                                      \
        if (dec(data, size, &r) == QT_OK) {                                 \
            uint8_t again[QT_PROTO_REPORT_LEN];                                   \
            if (enc(&r, again) != QT_PROTO_REPORT_LEN || memcmp(again, data, size)) \
                fail(#dec " accepted a report that does not re-encode to itself"); \
            accepted++;                                                           \
        }                                                                         \
    } while (0)

static long accepted;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ROUND(qt_proto_dec_samples, qt_proto_enc_samples, qt_proto_samples_t);
    ROUND(qt_proto_dec_raw, qt_proto_enc_raw, qt_proto_raw_t);
    ROUND(qt_proto_dec_segments, qt_proto_enc_segments, qt_proto_segments_t);
    ROUND(qt_proto_dec_info, qt_proto_enc_info, qt_proto_info_t);
    ROUND(qt_proto_dec_config, qt_proto_enc_config, qt_proto_config_t);
    ROUND(qt_proto_dec_tare, qt_proto_enc_tare, qt_proto_tare_t);
    ROUND(qt_proto_dec_model, qt_proto_enc_model, qt_proto_model_t);
    ROUND(qt_proto_dec_model_state, qt_proto_enc_model_state, qt_proto_model_state_t);
    ROUND(qt_proto_dec_status, qt_proto_enc_status, qt_proto_status_t);
    ROUND(qt_proto_dec_calib, qt_proto_enc_calib, qt_proto_calib_t);
    ROUND(qt_proto_dec_log_req, qt_proto_enc_log_req, qt_proto_log_req_t);
    ROUND(qt_proto_dec_log, qt_proto_enc_log, qt_proto_log_t);
    if (qt_proto_dec_boot(data, size) == QT_OK) accepted++;
    uint8_t frame[QT_PROTO_REPORT_LEN * 2];
    (void)qt_frame_cobs_dec(data, size, frame, sizeof frame);
    qt_qvol_t m;
    if (qt_qvol_load(&m, data, size) == QT_OK) {
        float mg;
        int32_t mx;
        qt_quat_t q = {0.5f, 0.5f, -0.5f, 0.5f};
        qt_qfix_t qx = {1 << 29, 1 << 29, -(1 << 29), 1 << 29};
        (void)qt_qvol_check(&m, q, &mg);
        (void)qt_qvol_checkx(&m, qx, &mx);
        accepted++;
    }
    return 0;
}

#ifndef QTRACK_LIBFUZZER
/* replay driver: seeds from the encoders, then byte flips, truncations and splices */
static uint64_t st = 0x1234;
static uint32_t rnd(void)
{
    st ^= st << 13, st ^= st >> 7, st ^= st << 17;
    return (uint32_t)st;
}

int main(int argc, char **argv)
{
    long iters = argc > 1 ? atol(argv[1]) : 200000;
    uint8_t seeds[16][QT_PROTO_REPORT_LEN];
    qt_proto_samples_t s = {2, 7, 1000, 0, {{0, {16384, 0, 0, 0}, 64, 3}, {1000, {0, 16384, 0, 0}, -64, 2}}};
    qt_proto_enc_samples(&s, seeds[0]);
    qt_proto_raw_t raw = {1, 1, 5, {{0, {1, 2, 3}, {4, 5, 6}, {7, 8, 9}}}};
    qt_proto_enc_raw(&raw, seeds[1]);
    qt_proto_info_t info;
    memset(&info, 0, sizeof info);
    strcpy(info.board, "b"), info.rate_hz = 100;
    qt_proto_enc_info(&info, seeds[2]);
    qt_proto_config_t c = {100, 1, 1, QT_PROTO_MOUNT_IDENTITY, 0, 0, {0}, {0}};
    qt_proto_enc_config(&c, seeds[3]);
    qt_proto_tare_t t = {1, {1 << 30, 0, 0, 0}};
    qt_proto_enc_tare(&t, seeds[4]);
    qt_proto_model_t mo;
    memset(&mo, 0, sizeof mo);
    mo.op = QT_PROTO_MODEL_CHUNK, mo.len = 5;
    qt_proto_enc_model(&mo, seeds[5]);
    qt_proto_model_state_t ms = {0, 0, 0, 1, 2, 0};
    qt_proto_enc_model_state(&ms, seeds[6]);
    qt_proto_status_t stt = {{1, 2, 3}};
    qt_proto_enc_status(&stt, seeds[7]);
    qt_proto_enc_boot(seeds[8]);
    qt_proto_record_t rec = {0, 1, 2, 3};
    qt_proto_enc_record(&rec, seeds[9]);
    qt_proto_calib_t cal = {QT_PROTO_CALIB_VERSION, 15, {10, -20, 30}, {100, 0, -50}, {200, -300, 0}, {1000, 0, 0},
                            {8192, 0, 0, 0, 8192, 0, 0, 0, 8192}, 0, 0, {120, -300, 5}, {10, -4, 0, 7, -12, 3}, {2, -1, 9}};
    qt_proto_enc_calib(&cal, seeds[10]);
    qt_proto_log_req_t lq = {QT_PROTO_LOG_READ, 1, 77, 0, 0};
    qt_proto_enc_log_req(&lq, seeds[11]);
    qt_proto_log_t lg;
    memset(&lg, 0, sizeof lg);
    lg.view = QT_PROTO_LOGV_INFO, lg.nblocks = 4096, lg.used = 40, lg.samples = 600, lg.oldest = 3, lg.next = 43;
    qt_proto_enc_log(&lg, seeds[12]);
    lg.view = QT_PROTO_LOGV_BLOCK, lg.part = 4, lg.data[0] = 0x51;
    qt_proto_enc_log(&lg, seeds[13]);
    lg.view = QT_PROTO_LOGV_HEADERS, lg.n = 2;
    qt_proto_enc_log(&lg, seeds[14]);
    static uint8_t buf[4096];
    long base = 0;
    qt_proto_segments_t sg = {1, 3, 70, {{0, {16384, 0, 0, 0}, {0, 0, 16384, 0}, 0, QT_PROTO_F_SEGLOST}}};
    qt_proto_enc_segments(&sg, seeds[15]);
    for (int k = 0; k < 16; k++) LLVMFuzzerTestOneInput(seeds[k], QT_PROTO_REPORT_LEN);
    base = accepted;
    if (base < 14) fail("valid seeds were not accepted");
    for (long it = 0; it < iters; it++) {
        size_t n = QT_PROTO_REPORT_LEN;
        memcpy(buf, seeds[rnd() % 16], n);
        int edits = 1 + (int)(rnd() % 3);
        for (int e = 0; e < edits && n > 0; e++) {
            switch (rnd() % 4) {
            case 0: buf[rnd() % n] ^= (uint8_t)(1 + rnd() % 255); break;
            case 1: n = rnd() % (QT_PROTO_REPORT_LEN + 8); break;
            case 2: memcpy(buf + rnd() % 32, seeds[rnd() % 16] + rnd() % 32, rnd() % 32); break;
            default: buf[rnd() % n] = 0; break;
            }
        }
        LLVMFuzzerTestOneInput(buf, n);
    }
    printf("fuzz_proto: %ld inputs replayed, %ld accepted (all re-encode to themselves)\n", iters, accepted - base);
    return 0;
}
#endif
