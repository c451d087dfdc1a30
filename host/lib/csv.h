/* Strict streaming CSV reader for the tool (docs/conventions.md: header line, commas,
 * '.' decimal point, one sample a row). Errors carry file:line:column. Prefix host_. */
#ifndef QTRACK_HOST_CSV_H
#define QTRACK_HOST_CSV_H

#include <stddef.h>
#include <stdio.h>

#define HOST_CSV_MAX_COLS 64
#define HOST_CSV_ERR_LEN 400
#define HOST_CSV_MAX_LINE 65536 /* bytes a line, its end excluded */

typedef struct {
    FILE *f;
    int own;                 /* close f at the end */
    const char *path;        /* for messages */
    char *line;              /* current line (getline buffer) */
    size_t cap;
    unsigned long lineno;    /* 1-based line number of the current line */
    int ncols;
    char *names[HOST_CSV_MAX_COLS];
    char *field[HOST_CSV_MAX_COLS]; /* fields of the current row, inside line */
    size_t fcol[HOST_CSV_MAX_COLS]; /* 1-based column (character) of each field */
    char err[HOST_CSV_ERR_LEN];     /* last error, "path:line:col: what" */
    char header[128];               /* the header line as read (for messages about columns) */
} host_csv_t;

/* Opens path ("-" = stdin) and reads the header. 0, or -EINVAL / -EIO with c->err set
 * (then host_csv_close must still be called). */
int host_csv_open(host_csv_t *c, const char *path);
void host_csv_close(host_csv_t *c);
/* Column index of name, or -1. */
int host_csv_col(const host_csv_t *c, const char *name);
/* Reads the next row: 1 row read, 0 end of file, <0 error (c->err). Blank lines are
 * errors too: a row is never skipped silently. */
int host_csv_next(host_csv_t *c);
/* Parses field col of the current row as a finite number. An empty field gives NaN and
 * 0 when allow_empty, else an error. 0 or -EINVAL (c->err). */
int host_csv_num(host_csv_t *c, int col, double *v, int allow_empty);
/* Formats an error about field col of the current row into c->err; returns -EINVAL. With
 * col -1 (a missing column), the message also quotes the header and what looks wrong in it. */
int host_csv_fail(host_csv_t *c, int col, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

#endif
