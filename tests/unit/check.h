/* Minimal test support: CHECK macros that count failures (with QT_CHECK_VERBOSE set in the
 * environment, passes are printed too: the figures a check measured), and a reader for the
 * reference-vector files of tests/ref (one case a line: "OP in... : out..."). */
#ifndef QTRACK_TEST_CHECK_H
#define QTRACK_TEST_CHECK_H


#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int check_failures, check_count;

#define CHECK(cond, ...)                                                                  \
    do {                                                                                  \
        check_count++;                                                                    \
        if (!(cond)) {                                                                    \
            check_failures++;                                                             \
            if (check_failures <= 30) {                                                   \
                fprintf(stderr, "%s:%d: CHECK(%s) failed: ", __FILE__, __LINE__, #cond);  \
                fprintf(stderr, __VA_ARGS__);                                             \
                fputc('\n', stderr);                                                      \
            }                                                                             \
        } else if (getenv("QT_CHECK_VERBOSE")) {                                          \
            printf("ok   ");                                                              \
            printf(__VA_ARGS__);                                                          \
            putchar('\n');                                                                \
        }                                                                                 \
    } while (0)

#define CHECK_NEAR(a, b, tol, ...) CHECK(fabs((double)(a) - (double)(b)) <= (tol), __VA_ARGS__)

static inline int check_report(const char *name)
{
    printf("%s: %d checks, %d failed\n", name, check_count, check_failures);
    return check_failures ? 1 : 0;
}

#define REF_MAX 32
typedef struct {
    char op[64];
    int nin, nout;
    double in[REF_MAX], out[REF_MAX];
    unsigned long line;
} ref_case_t;

/* Reads the next case; 1, 0 at end; exits on a malformed file. */
static inline int ref_next(FILE *f, ref_case_t *c)
{
    static char buf[8192];
    if (!fgets(buf, sizeof buf, f)) return 0;
    c->line++;
    char *save = NULL, *tok = strtok_r(buf, " \n", &save);
    if (!tok || strlen(tok) >= sizeof c->op) goto bad;
    strcpy(c->op, tok);
    c->nin = c->nout = 0;
    int side = 0;
    while ((tok = strtok_r(NULL, " \n", &save))) {
        if (!strcmp(tok, ":")) {
            side = 1;
            continue;
        }
        char *end;
        double v = strtod(tok, &end);
        if (*end) goto bad;
        if (side == 0 && c->nin < REF_MAX) c->in[c->nin++] = v;
        else if (side == 1 && c->nout < REF_MAX) c->out[c->nout++] = v;
        else goto bad;
    }
    if (!side) goto bad;
    return 1;
bad:
    fprintf(stderr, "reference file: malformed line %lu\n", c->line);
    exit(2);
}

static inline FILE *ref_open(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s REFERENCE.txt (made by tests/ref/quat_ref.py)\n", argv[0]);
        exit(2);
    }
    FILE *f = fopen(argv[1], "r");
    if (!f) {
        perror(argv[1]);
        exit(2);
    }
    return f;
}

#endif
