/* Command-line options of the tool, parsed one way for every command: a table of options
 * per command, strict numbers (the whole argument must be a finite number in range, so that
 * `--duration abc` is an error, never "no limit"), "--name value" or "--name=value", a help
 * page of the command's own for -h/--help. Prefix host_opt_ / host_parse_. */
#ifndef QTRACK_HOST_OPT_H
#define QTRACK_HOST_OPT_H

#include <stdint.h>

typedef enum {
    HOST_OPT_FLAG,   /* no value; *(int *)dst = 1 */
    HOST_OPT_STR,    /* *(const char **)dst = the argument */
    HOST_OPT_NUM,    /* *(double *)dst, finite, lo <= v <= hi (lo < v when excl_lo) */
    HOST_OPT_INT,    /* *(int *)dst, an integer in [lo, hi] */
    HOST_OPT_U64,    /* *(uint64_t *)dst, a non-negative decimal integer */
    HOST_OPT_LIST,   /* *(double (*)[n])dst: n comma-separated finite numbers (nmin..n) */
} host_opt_type_t;

typedef struct {
    const char *name;   /* "--rate" */
    const char *alias;  /* "-o", or NULL */
    host_opt_type_t type;
    void *dst;
    double lo, hi;      /* NUM, INT: the allowed range (inclusive; lo == hi == 0: any) */
    int excl_lo;        /* NUM: lo itself is not allowed */
    int n, nmin;        /* LIST: at most n numbers, at least nmin (0: exactly n) */
    int *given;         /* set to 1 when the option appears (or, for LIST, to the count) */
} host_opt_t;

typedef struct {
    const char *cmd;            /* "integrate": messages say "qtrack integrate: ..." */
    const char *prog;           /* NULL: "qtrack"; else the program, and cmd NULL (a board) */
    const char *help;           /* the help page (-h, --help; on stderr after a usage error) */
    const host_opt_t *opts;     /* ended by an entry with name NULL */
    const char **pos;           /* positional arguments go here ("-" counts as one) */
    int pos_min, pos_max;
    int *npos;
    /* options not in the table (e.g. a scenario's own): 1 took the value, 0 took no value,
     * -1 unknown, -2 bad (message printed); NULL: every other option is unknown */
    int (*extra)(void *ctx, const char *opt, const char *arg);
    void *extra_ctx;
} host_cmd_t;

/* Table entries. */
#define HOST_FLAG(nm, al, p) {.name = (nm), .alias = (al), .type = HOST_OPT_FLAG, .dst = (p)}
#define HOST_STR(nm, al, p) {.name = (nm), .alias = (al), .type = HOST_OPT_STR, .dst = (p)}
#define HOST_NUM(nm, p, l, h) {.name = (nm), .type = HOST_OPT_NUM, .dst = (p), .lo = (l), .hi = (h)}
#define HOST_NUM_GT(nm, p, l, h) {.name = (nm), .type = HOST_OPT_NUM, .dst = (p), .lo = (l), .hi = (h), .excl_lo = 1}
#define HOST_INT(nm, p, l, h) {.name = (nm), .type = HOST_OPT_INT, .dst = (p), .lo = (l), .hi = (h)}
#define HOST_U64(nm, p) {.name = (nm), .type = HOST_OPT_U64, .dst = (p)}
#define HOST_LIST(nm, p, count, cmin, g) {.name = (nm), .type = HOST_OPT_LIST, .dst = (p), .n = (count), .nmin = (cmin), .given = (g)}
#define HOST_OPT_END {.name = NULL}

#define HOST_OPT_HELP 1 /* host_opt_parse printed the help page: exit 0 */

/* Parses argv[1..argc) (argv[0] is the command's name). 0 parsed; HOST_OPT_HELP; or 2
 * after a message on stderr that names the option, the argument and what was expected. */
int host_opt_parse(const host_cmd_t *c, int argc, char **argv);

/* n comma-separated finite numbers, nothing else (n = 1: a whole string as one finite
 * number): 0, or QT_EINVAL (empty, trailing characters, inf, nan, beyond double's range). */
int host_parse_list(const char *s, double *v, int n);

/* A fusion mode's name: "gyro", "6d", "9d" -> 0, 1, 2 (the numbering of QT_PROTO_MODE_* and
 * qt_fusion_mode_t alike), -1 for anything else. */
int host_parse_mode(const char *s);

#endif
