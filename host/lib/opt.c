/* One option parser for every command (opt.h). */
#include "opt.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qtrack/err.h"

int host_parse_list(const char *s, double *v, int n)
{
    for (int i = 0; i < n; i++) {
        char *end;
        errno = 0;
        v[i] = strtod(s, &end);
        if (end == s || !isfinite(v[i]) || errno == ERANGE) return QT_EINVAL;
        s = end;
        if (i < n - 1) {
            if (*s != ',') return QT_EINVAL;
            s++;
        }
    }
    return *s == '\0' ? 0 : QT_EINVAL;
}

/* "qtrack CMD" or the program's own name */
static const char *who(const host_cmd_t *c, char *b, size_t n)
{
    snprintf(b, n, "%s%s%s", c->prog ? c->prog : "qtrack", c->cmd ? " " : "", c->cmd ? c->cmd : "");
    return b;
}

/* A usage error: the message, then where the options are listed; returns the exit code 2. */
static int usage(const host_cmd_t *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int usage(const host_cmd_t *c, const char *fmt, ...)
{
    char w[96];
    va_list ap;
    fprintf(stderr, "%s: ", who(c, w, sizeof w));
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\n(%s --help lists the options)\n", w);
    return 2;
}

static int in_range(const host_opt_t *o, double v)
{
    if (o->lo == 0 && o->hi == 0) return 1;
    return (o->excl_lo ? v > o->lo : v >= o->lo) && v <= o->hi;
}

static int bad_range(const host_cmd_t *c, const host_opt_t *o, const char *arg)
{
    return usage(c, "%s %s: out of range (want %s%.10g .. %.10g%s)", o->name, arg, o->excl_lo ? "above " : "", o->lo,
                 o->hi, o->type == HOST_OPT_INT ? ", a whole number" : "");
}

static int take(const host_cmd_t *c, const host_opt_t *o, const char *arg)
{
    double v;
    switch (o->type) {
    case HOST_OPT_FLAG: *(int *)o->dst = 1; break;
    case HOST_OPT_STR: *(const char **)o->dst = arg; break;
    case HOST_OPT_NUM:
        if (host_parse_list(arg, &v, 1)) return usage(c, "%s wants a number, not '%s'", o->name, arg);
        if (!in_range(o, v)) return bad_range(c, o, arg);
        *(double *)o->dst = v;
        break;
    case HOST_OPT_INT:
        if (host_parse_list(arg, &v, 1) || v != floor(v)) return usage(c, "%s wants a whole number, not '%s'", o->name, arg);
        if (!in_range(o, v) || fabs(v) > 2147483647.0) return bad_range(c, o, arg);
        *(int *)o->dst = (int)v;
        break;
    case HOST_OPT_U64: {
        char *end;
        errno = 0;
        unsigned long long u = strtoull(arg, &end, 10);
        if (!*arg || *end || errno || arg[0] == '-' || arg[0] == '+' || arg[0] == ' ')
            return usage(c, "%s wants a non-negative whole number, not '%s'", o->name, arg);
        *(uint64_t *)o->dst = (uint64_t)u;
        break;
    }
    case HOST_OPT_LIST: {
        int nmin = o->nmin ? o->nmin : o->n, got = 0;
        for (int k = o->n; k >= nmin && !got; k--)
            if (host_parse_list(arg, (double *)o->dst, k) == 0) got = k;
        if (!got)
            return usage(c, "%s wants %d%s comma-separated numbers, not '%s'", o->name, o->n,
                         nmin < o->n ? " (or fewer)" : "", arg);
        if (o->given) *o->given = got;
        return 0;
    }
    }
    if (o->given) *o->given = 1;
    return 0;
}

int host_opt_parse(const host_cmd_t *c, int argc, char **argv)
{
    int np = 0, only_pos = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (only_pos || a[0] != '-' || !strcmp(a, "-")) {
            if (np >= c->pos_max) return usage(c, "unexpected argument '%s'", a);
            c->pos[np++] = a;
            continue;
        }
        if (!strcmp(a, "--")) {
            only_pos = 1;
            continue;
        }
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(c->help, stdout);
            return HOST_OPT_HELP;
        }
        /* --name=value */
        char name[64];
        const char *eq = a[1] == '-' ? strchr(a, '=') : NULL, *val = NULL;
        size_t nl = eq ? (size_t)(eq - a) : strlen(a);
        if (nl >= sizeof name) return usage(c, "unknown option '%s'", a);
        memcpy(name, a, nl), name[nl] = '\0';
        if (eq) val = eq + 1;
        const host_opt_t *o = NULL;
        for (const host_opt_t *p = c->opts; p && p->name; p++)
            if (!strcmp(name, p->name) || (p->alias && !strcmp(name, p->alias))) o = p;
        if (!o) {
            if (c->extra) {
                const char *arg = val ? val : i + 1 < argc ? argv[i + 1] : NULL;
                int r = c->extra(c->extra_ctx, name, arg);
                if (r == -2) return 2;
                if (r >= 0) {
                    if (r == 1 && !val) {
                        if (!arg) return usage(c, "%s needs a value", name);
                        i++;
                    }
                    continue;
                }
            }
            return usage(c, "unknown option '%s'", a);
        }
        if (o->type == HOST_OPT_FLAG) {
            if (val) return usage(c, "%s takes no value ('%s')", o->name, a);
        } else if (!val) {
            if (i + 1 >= argc) return usage(c, "%s needs a value", o->name);
            val = argv[++i];
        }
        int r = take(c, o, val);
        if (r) return r;
    }
    if (np < c->pos_min) return usage(c, "%s", c->pos_min - np > 1 ? "missing arguments" : "missing an argument");
    if (c->npos) *c->npos = np;
    return 0;
}

int host_parse_mode(const char *s)
{
    static const char *names[3] = {"gyro", "6d", "9d"};
    for (int k = 0; k < 3; k++)
        if (s && !strcmp(s, names[k])) return k;
    return -1;
}
