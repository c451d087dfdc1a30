#define _POSIX_C_SOURCE 200809L
#include "csv.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

static int fail_at(host_csv_t *c, size_t col, const char *fmt, va_list ap)
{
    int n;
    if (col) n = snprintf(c->err, sizeof c->err, "%s:%lu:%zu: ", c->path, c->lineno, col);
    else n = snprintf(c->err, sizeof c->err, "%s:%lu: ", c->path, c->lineno);
    if (n < 0) n = 0;
    if ((size_t)n < sizeof c->err) vsnprintf(c->err + n, sizeof c->err - (size_t)n, fmt, ap);
    return -EINVAL;
}

static int fail_line(host_csv_t *c, size_t col, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static int fail_line(host_csv_t *c, size_t col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = fail_at(c, col, fmt, ap);
    va_end(ap);
    return rc;
}

static const char *header_hint(const char *h);

int host_csv_fail(host_csv_t *c, int col, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int rc = fail_at(c, col >= 0 && col < c->ncols ? c->fcol[col] : 0, fmt, ap);
    va_end(ap);
    if (col < 0 && c->header[0]) { /* about the columns: say what the header holds */
        size_t n = strlen(c->err);
        const char *hint = header_hint(c->header);
        snprintf(c->err + n, sizeof c->err - n, "; the header reads '%.60s%s'%s%s", c->header,
                 strlen(c->header) > 60 ? "..." : "", hint ? ": " : "", hint ? hint : "");
    }
    return rc;
}

/* Reads one line into c->line without its end-of-line; 1, 0 at EOF, <0 on error. A line is
 * at most HOST_CSV_MAX_LINE bytes (a row of samples is far shorter: a longer one is not such a
 * file, and reading it whole could exhaust memory); a NUL byte or a carriage return inside a
 * line (CR-only line endings) stops at once; a failed allocation is an error, never EOF. */
static int read_line(host_csv_t *c)
{
    size_t n = 0;
    int ch, any = 0;
    errno = 0;
    while ((ch = getc(c->f)) != EOF) {
        any = 1;
        if (ch == '\n') break;
        if (n > HOST_CSV_MAX_LINE) { /* (one more for a '\r' before the '\n') */
            c->lineno++;
            return fail_line(c, 0, "line too long (more than %d bytes): not a CSV of samples", HOST_CSV_MAX_LINE);
        }
        if (n + 2 > c->cap) {
            size_t nc = c->cap ? 2 * c->cap : 256;
            if (nc > HOST_CSV_MAX_LINE + 2) nc = HOST_CSV_MAX_LINE + 2;
            char *nl = realloc(c->line, nc);
            if (!nl) {
                c->lineno++;
                return fail_line(c, 0, "out of memory reading the line"), -ENOMEM;
            }
            c->line = nl, c->cap = nc;
        }
        if (ch == '\0') {
            c->lineno++;
            return fail_line(c, (size_t)n + 1, "NUL byte in line: not a text file");
        }
        if (n && c->line[n - 1] == '\r') {
            c->lineno++;
            return fail_line(c, (size_t)n, "carriage return inside a line: CR-only line endings? (convert them to LF)");
        }
        c->line[n++] = (char)ch;
    }
    if (ferror(c->f)) return fail_line(c, 0, "read error: %s", strerror(errno ? errno : EIO)), -EIO;
    if (!any) return 0;
    if (!c->line) { /* an empty last line ("\n" alone) */
        c->line = malloc(c->cap = 256);
        if (!c->line) return fail_line(c, 0, "out of memory"), -ENOMEM;
    }
    c->lineno++;
    while (n > 0 && c->line[n - 1] == '\r') n--;
    c->line[n] = '\0';
    if (n > HOST_CSV_MAX_LINE) return fail_line(c, 0, "line too long (more than %d bytes): not a CSV of samples", HOST_CSV_MAX_LINE);
    return 1;
}

/* What a header that names no wanted column looks like, as a hint. */
static const char *header_hint(const char *h)
{
    if (strchr(h, '"') || strchr(h, '\'')) return "column names are quoted: write them bare";
    if (strchr(h, ';')) return "separated by semicolons: use commas";
    if (strchr(h, '\t')) return "separated by tabs: use commas";
    if (strstr(h, ", ") || h[0] == ' ') return "spaces around the names: none are allowed";
    for (const char *p = h; *p; p++)
        if (*p >= 'A' && *p <= 'Z') return "names are lower case (t,qw,qx,...)";
    return NULL;
}

/* Splits c->line at commas into c->field; returns the number of fields or <0. */
static int split(host_csv_t *c, int want)
{
    int n = 0;
    char *p = c->line;
    for (;;) {
        if (n == HOST_CSV_MAX_COLS) return fail_line(c, (size_t)(p - c->line) + 1, "more than %d fields", HOST_CSV_MAX_COLS);
        c->field[n] = p;
        c->fcol[n] = (size_t)(p - c->line) + 1;
        n++;
        char *comma = strchr(p, ',');
        if (!comma) break;
        *comma = '\0';
        p = comma + 1;
    }
    if (want >= 0 && n != want)
        return fail_line(c, 0, "expected %d fields as in the header, found %d", want, n);
    return n;
}

int host_csv_open(host_csv_t *c, const char *path)
{
    memset(c, 0, sizeof *c);
    c->path = path;
    if (strcmp(path, "-") == 0) {
        c->f = stdin;
        c->path = "<stdin>";
    } else {
        c->f = fopen(path, "rb");
        if (!c->f) {
            snprintf(c->err, sizeof c->err, "%s: cannot open: %s", path, strerror(errno));
            return -EIO;
        }
        c->own = 1;
    }
    int rc = read_line(c);
    if (rc < 0) return rc;
    if (rc == 0) {
        c->lineno = 1;
        return fail_line(c, 0, "empty file: expected a header line of column names");
    }
    /* a UTF-8 byte-order mark (as spreadsheets write) is not part of the first name */
    if ((unsigned char)c->line[0] == 0xEF && (unsigned char)c->line[1] == 0xBB && (unsigned char)c->line[2] == 0xBF)
        memmove(c->line, c->line + 3, strlen(c->line + 3) + 1);
    snprintf(c->header, sizeof c->header, "%s", c->line);
    int n = split(c, -1);
    if (n < 0) return n;
    for (int i = 0; i < n; i++) {
        if (c->field[i][0] == '\0') return fail_line(c, c->fcol[i], "empty column name in header");
        for (int j = 0; j < i; j++)
            if (strcmp(c->field[i], c->field[j]) == 0)
                return fail_line(c, c->fcol[i], "duplicate column '%s'", c->field[i]);
        c->names[i] = strdup(c->field[i]);
        if (!c->names[i]) return fail_line(c, 0, "out of memory");
        c->ncols = i + 1;
    }
    return 0;
}

void host_csv_close(host_csv_t *c)
{
    for (int i = 0; i < c->ncols; i++) free(c->names[i]);
    free(c->line);
    if (c->own && c->f) fclose(c->f);
    c->f = NULL;
    c->line = NULL;
    c->ncols = 0;
}

int host_csv_col(const host_csv_t *c, const char *name)
{
    for (int i = 0; i < c->ncols; i++)
        if (strcmp(c->names[i], name) == 0) return i;
    return -1;
}

int host_csv_next(host_csv_t *c)
{
    int rc = read_line(c);
    if (rc <= 0) return rc;
    if (c->line[0] == '\0') return fail_line(c, 1, "blank line");
    rc = split(c, c->ncols);
    return rc < 0 ? rc : 1;
}

int host_csv_num(host_csv_t *c, int col, double *v, int allow_empty)
{
    const char *s = c->field[col];
    if (s[0] == '\0') {
        *v = NAN;
        if (allow_empty) return 0;
        return host_csv_fail(c, col, "empty field in column '%s'", c->names[col]);
    }
    /* strtod accepts leading blanks, hex floats, "inf" and "nan": take only plain
     * decimal numbers, and reject anything not finite. */
    for (const char *p = s; *p; p++) {
        if (!strchr("0123456789+-.eE", *p))
            return host_csv_fail(c, col, "not a number in column '%s': '%.40s'", c->names[col], s);
    }
    char *end;
    errno = 0;
    double d = strtod(s, &end);
    if (end == s || *end != '\0')
        return host_csv_fail(c, col, "not a number in column '%s': '%.40s'", c->names[col], s);
    if (!isfinite(d) || (errno == ERANGE && fabs(d) > 1)) /* underflow to subnormal is fine */
        return host_csv_fail(c, col, "number out of range in column '%s': '%.40s'", c->names[col], s);
    *v = d;
    return 0;
}
