/* firmware/core/frame.c: COBS frames round-trip random bytes (zeros among them) within the
 * documented length bound and with no zero inside; malformed frames and too-small buffers
 * are refused; a framed report decodes to its kind and payload. */
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "qtrack/frame.h"
#include "qtrack/rng.h"

static uint64_t rng = 42;
static uint32_t rnd(void) { return (uint32_t)qt_rng_next(&rng); }

static void test_cobs(void)
{
    uint8_t in[600], enc[700], dec[600];
    for (int it = 0; it < 3000; it++) {
        size_t n = rnd() % 600;
        for (size_t i = 0; i < n; i++) in[i] = rnd() % 3 == 0 ? 0 : (uint8_t)rnd();
        size_t e = qt_frame_cobs_enc(in, n, enc);
        CHECK(e <= n + n / 254 + 2 && enc[e - 1] == 0, "COBS length/terminator");
        int zeros = 0;
        for (size_t i = 0; i + 1 < e; i++) zeros += enc[i] == 0;
        CHECK(zeros == 0, "no zero inside a frame");
        long d = qt_frame_cobs_dec(enc, e - 1, dec, sizeof dec);
        CHECK(d == (long)n && !memcmp(in, dec, n), "COBS round trip n=%zu", n);
    }
    const uint8_t bad1[] = {0x05, 1, 2}, bad2[] = {0x03, 1, 0, 1};
    CHECK(qt_frame_cobs_dec(bad1, sizeof bad1, dec, sizeof dec) < 0, "truncated frame");
    CHECK(qt_frame_cobs_dec(bad2, sizeof bad2, dec, sizeof dec) < 0, "zero inside a frame");
    uint8_t small[2];
    const uint8_t ok[] = {0x04, 1, 2, 3};
    CHECK(qt_frame_cobs_dec(ok, sizeof ok, small, sizeof small) < 0, "output buffer respected");
}

static void test_frame_enc(void)
{
    uint8_t rep[QT_PROTO_REPORT_LEN], enc[QT_FRAME_MAX], dec[QT_FRAME_MAX];
    for (int i = 0; i < QT_PROTO_REPORT_LEN; i++) rep[i] = (uint8_t)(i % 7 ? i : 0);
    uint32_t e = qt_frame_enc(QT_FRAME_SET, rep, sizeof rep, enc);
    CHECK(e <= QT_FRAME_MAX && enc[e - 1] == 0, "frame fits QT_FRAME_MAX with its delimiter");
    long d = qt_frame_cobs_dec(enc, e - 1, dec, sizeof dec);
    CHECK(d == 1 + QT_PROTO_REPORT_LEN && dec[0] == QT_FRAME_SET && !memcmp(dec + 1, rep, sizeof rep), "kind + payload");
    /* a payload longer than a report is cut to one report */
    uint8_t big[2 * QT_PROTO_REPORT_LEN] = {0};
    e = qt_frame_enc(QT_FRAME_INPUT, big, sizeof big, enc);
    CHECK(qt_frame_cobs_dec(enc, e - 1, dec, sizeof dec) == 1 + QT_PROTO_REPORT_LEN, "payload cut to one report");
}

int main(void)
{
    test_cobs();
    test_frame_enc();
    return check_report("test_frame");
}
