/* host/lib/csv.c: the reader's contract, then a mutation fuzzer that feeds damaged CSV to
 * `qtrack integrate` in-process (run under ASan/UBSan in host-asan): every input must end
 * in exit 0 with one output row per input row, or exit 2 with a file:line message and no
 * output file. The input being tried is kept in fuzz_last.csv for a crash to point at. */
#include <fcntl.h>
#include <stdint.h>
#include <unistd.h>

#include "../unit/check.h"
#include "cmd.h"
#include "csv.h"
#include "sim_motion.h"
#include "qtrack/rng.h"

static void write_file(const char *path, const char *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(data, 1, n, f) != n || fclose(f) != 0) {
        perror(path);
        exit(2);
    }
}

static void test_reader(void)
{
    const char *p = "csv_unit.csv";
    const char text[] = "t,gx,name\r\n0.5,-1e-3,abc\r\n1,2,\r\n";
    write_file(p, text, sizeof text - 1);
    host_csv_t c;
    CHECK(host_csv_open(&c, p) == 0, "open: %s", c.err);
    CHECK(c.ncols == 3 && host_csv_col(&c, "gx") == 1 && host_csv_col(&c, "nope") == -1, "columns");
    double v;
    CHECK(host_csv_next(&c) == 1, "row 1");
    CHECK(host_csv_num(&c, 0, &v, 0) == 0 && v == 0.5, "t");
    CHECK(host_csv_num(&c, 1, &v, 0) == 0 && v == -1e-3, "CRLF stripped, gx %.17g", v);
    CHECK(host_csv_num(&c, 2, &v, 0) != 0 && strstr(c.err, "csv_unit.csv:2:11:"), "text field: %s", c.err);
    CHECK(host_csv_next(&c) == 1, "row 2");
    CHECK(host_csv_num(&c, 2, &v, 1) == 0 && isnan(v), "empty allowed -> NaN");
    CHECK(host_csv_num(&c, 2, &v, 0) != 0 && strstr(c.err, "empty field"), "empty refused: %s", c.err);
    CHECK(host_csv_next(&c) == 0, "EOF");
    host_csv_close(&c);
    CHECK(host_csv_open(&c, "does/not/exist.csv") != 0 && strstr(c.err, "cannot open"), "missing file");
    host_csv_close(&c);

    /* a line of exactly HOST_CSV_MAX_LINE bytes is read; one byte more is "too long" */
    static char big[HOST_CSV_MAX_LINE + 64];
    for (int extra = 0; extra < 2; extra++) {
        size_t n = (size_t)snprintf(big, sizeof big, "t,name\n1,");
        size_t fill = HOST_CSV_MAX_LINE - 2 + (size_t)extra; /* "1," + digits */
        memset(big + n, '7', fill), n += fill;
        big[n++] = '\n';
        write_file(p, big, n);
        CHECK(host_csv_open(&c, p) == 0, "long-line file header");
        int r = host_csv_next(&c);
        CHECK(extra ? r < 0 && strstr(c.err, ":2: line too long") : r == 1, "a line of %zu bytes: %d %s", fill + 2, r,
              extra ? c.err : "");
        host_csv_close(&c);
    }
    /* a NUL byte, CR-only line ends, a byte-order mark, a header that says what it holds */
    const char nul[] = "t,qw\n1,\0002\n", cr[] = "t,qw\r1,1\r2,1\r", bom[] = "\xEF\xBB\xBFt,qw\n1,1\n",
               up[] = "T,QW\n1,1\n";
    write_file(p, nul, sizeof nul - 1);
    CHECK(host_csv_open(&c, p) == 0 && host_csv_next(&c) < 0 && strstr(c.err, ":2:3: NUL byte"), "NUL: %s", c.err);
    host_csv_close(&c);
    write_file(p, cr, sizeof cr - 1);
    CHECK(host_csv_open(&c, p) < 0 && strstr(c.err, "CR-only"), "CR-only line ends: %s", c.err);
    host_csv_close(&c);
    write_file(p, bom, sizeof bom - 1);
    CHECK(host_csv_open(&c, p) == 0 && host_csv_col(&c, "t") == 0, "a byte-order mark is not part of 't': %s", c.err);
    host_csv_close(&c);
    write_file(p, up, sizeof up - 1);
    CHECK(host_csv_open(&c, p) == 0 && host_csv_fail(&c, -1, "missing column 't'") < 0 && strstr(c.err, "'T,QW'") &&
              strstr(c.err, "lower case"), "the header quoted with a hint: %s", c.err);
    host_csv_close(&c);
    unlink(p);
}

/* a valid sample file: a few rows of a spin */
static size_t seed_csv(char *buf, size_t cap, uint64_t *rng)
{
    size_t n = (size_t)snprintf(buf, cap, "t,gx,gy,gz,qw,qx,qy,qz\n");
    int rows = 1 + (int)(qt_rng_next(rng) % 12);
    for (int k = 0; k < rows && n < cap - 200; k++)
        n += (size_t)snprintf(buf + n, cap - n, "%.6f,%.5g,%.5g,%.5g,%s\n", 0.01 * k, qt_rng_uniform(rng) - 0.5,
                              3 * qt_rng_uniform(rng), -2.0, k ? ",,," : "1,0,0,0");
    return n;
}

static const char *const tokens[] = {",", "\n", "\r\n", "", "nan", "inf", "-", "1e999", "1e-400", "0x1p3",
                                     "\"", " ", "..", "e", "9999999999999999999", ",,,,,,,,", "\0", "t", "\r",
                                     "\xEF\xBB\xBF"};

static size_t mutate(char *buf, size_t n, size_t cap, uint64_t *rng)
{
    int edits = 1 + (int)(qt_rng_next(rng) % 4);
    for (int e = 0; e < edits; e++) {
        size_t at = n ? (size_t)(qt_rng_next(rng) % n) : 0;
        switch (qt_rng_next(rng) % 6) {
        case 5: /* a run longer than any line may be (a log pasted in, a binary file) */
        {
            size_t len = HOST_CSV_MAX_LINE - 200 + (size_t)(qt_rng_next(rng) % 400);
            if (n + len >= cap || qt_rng_next(rng) % 8) break;
            memmove(buf + at + len, buf + at, n - at);
            memset(buf + at, qt_rng_next(rng) % 2 ? '1' : ',', len);
            n += len;
            break;
        }
        case 0: /* flip a byte */
            if (n) buf[at] = (char)(qt_rng_next(rng) & 0xff);
            break;
        case 1: /* delete a run */
        {
            size_t len = 1 + (size_t)(qt_rng_next(rng) % 8);
            if (at + len > n) len = n - at;
            memmove(buf + at, buf + at + len, n - at - len);
            n -= len;
            break;
        }
        case 2: /* insert a token */
        {
            const char *t = tokens[qt_rng_next(rng) % (sizeof tokens / sizeof tokens[0])];
            size_t len = strlen(t) ? strlen(t) : 1;
            if (n + len >= cap) break;
            memmove(buf + at + len, buf + at, n - at);
            memcpy(buf + at, t, len);
            n += len;
            break;
        }
        case 3: /* truncate */
            n = at;
            break;
        default: /* duplicate a line-sized run */
        {
            size_t len = 1 + (size_t)(qt_rng_next(rng) % 40);
            if (at + len > n || n + len >= cap) break;
            memmove(buf + at + len, buf + at, n - at);
            n += len;
            break;
        }
        }
    }
    return n;
}

static long count_lines(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    long n = 0;
    int ch;
    while ((ch = fgetc(f)) != EOF) n += ch == '\n';
    fclose(f);
    return n;
}

static void fuzz(int iterations)
{
    static char buf[2 * HOST_CSV_MAX_LINE];
    uint64_t rng = 0x5eed;
    int ok = 0, bad = 0;
    int saved = dup(2), devnull = open("/dev/null", O_WRONLY);
    for (int i = 0; i < iterations; i++) {
        size_t n = seed_csv(buf, sizeof buf, &rng);
        n = mutate(buf, n, sizeof buf, &rng);
        write_file("fuzz_last.csv", buf, n);
        unlink("fuzz_out.csv");
        char a0[] = "integrate", a1[] = "fuzz_last.csv", a2[] = "-o", a3[] = "fuzz_out.csv", a4[] = "--fixed";
        char *argv[] = {a0, a1, a2, a3, a4, NULL};
        int argc = (i % 3 == 0) ? 5 : 4;
        dup2(devnull, 2);
        int rc = cmd_integrate(argc, argv);
        dup2(saved, 2);
        if (rc == 0) {
            ok++;
            /* whole input accepted: one output row per input row (header each) */
            host_csv_t c;
            long rows = 0;
            if (host_csv_open(&c, "fuzz_last.csv") == 0)
                while (host_csv_next(&c) == 1) rows++;
            host_csv_close(&c);
            CHECK(count_lines("fuzz_out.csv") == rows + 1, "iteration %d: %ld output lines for %ld rows", i,
                  count_lines("fuzz_out.csv"), rows);
        } else {
            bad++;
            CHECK(rc == 2, "iteration %d: exit %d", i, rc);
            CHECK(access("fuzz_out.csv", F_OK) != 0, "iteration %d: output left after an error", i);
        }
    }
    close(devnull);
    close(saved);
    printf("fuzz: %d inputs, %d accepted, %d rejected with exit 2\n", iterations, ok, bad);
    CHECK(ok > iterations / 50 && bad > iterations / 2, "the mutations exercise both outcomes");
    unlink("fuzz_last.csv");
    unlink("fuzz_out.csv");
}

int main(int argc, char **argv)
{
    test_reader();
    fuzz(argc > 1 ? atoi(argv[1]) : 3000);
    return check_report("test_csv");
}
