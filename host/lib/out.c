#define _DEFAULT_SOURCE /* realpath */
#define _POSIX_C_SOURCE 200809L
#include "out.h"

#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* The directory part of path ("." when none), into d. */
static void dir_of(const char *path, char *d, size_t n)
{
    const char *slash = strrchr(path, '/');
    if (!slash) snprintf(d, n, ".");
    else if (slash == path) snprintf(d, n, "/");
    else snprintf(d, n, "%.*s", (int)(slash - path), path);
}

int host_out_check(const char *path, const char *const *inputs, int n_inputs, const char *who)
{
    if (!path || !strcmp(path, "-")) return 0;
    if (!*path) {
        fprintf(stderr, "%s: -o '': an empty file name\n", who);
        return 2;
    }
    struct stat st;
    size_t len = strlen(path);
    if (path[len - 1] == '/' || (stat(path, &st) == 0 && S_ISDIR(st.st_mode))) {
        fprintf(stderr, "%s: -o %s: a directory, not a file name (e.g. %s%sout.csv)\n", who, path, path,
                path[len - 1] == '/' ? "" : "/");
        return 2;
    }
    int exists = stat(path, &st) == 0;
    if (!exists) {
        char d[PATH_MAX];
        dir_of(path, d, sizeof d);
        struct stat ds;
        if (stat(d, &ds) != 0 || !S_ISDIR(ds.st_mode)) {
            fprintf(stderr, "%s: -o %s: no such directory '%s'\n", who, path, d);
            return 2;
        }
        if (access(d, W_OK) != 0) {
            fprintf(stderr, "%s: -o %s: cannot write in '%s': %s\n", who, path, d, strerror(errno));
            return 2;
        }
        return 0;
    }
    for (int i = 0; i < n_inputs; i++) {
        struct stat is;
        if (inputs[i] && strcmp(inputs[i], "-") && stat(inputs[i], &is) == 0 && is.st_dev == st.st_dev &&
            is.st_ino == st.st_ino && S_ISREG(st.st_mode)) {
            fprintf(stderr, "%s: -o %s is also an input (%s): refusing to replace it\n", who, path, inputs[i]);
            return 2;
        }
    }
    return 0;
}

int host_out_open(host_out_t *o, const char *path)
{
    memset(o, 0, sizeof *o);
    if (!path || strcmp(path, "-") == 0) {
        o->f = stdout;
        return 0;
    }
    if (!*path) {
        fprintf(stderr, "qtrack: an empty output file name\n");
        return -EINVAL;
    }
    /* a link is written through (its target replaced, the link kept); a FIFO, a device, a
     * socket are written directly: only a regular file is replaced by rename */
    struct stat st;
    char real[PATH_MAX];
    const char *target = path;
    if (lstat(path, &st) == 0 && S_ISLNK(st.st_mode)) {
        if (!realpath(path, real)) {
            int e = errno;
            fprintf(stderr, "qtrack: %s: a link to nowhere: %s\n", path, strerror(e));
            return -e;
        }
        target = real;
    }
    int exists = stat(target, &st) == 0;
    if (exists && S_ISDIR(st.st_mode)) {
        fprintf(stderr, "qtrack: %s: is a directory\n", path);
        return -EISDIR;
    }
    o->path = strdup(target);
    if (!o->path) {
        fprintf(stderr, "qtrack: out of memory\n");
        return -ENOMEM;
    }
    if (exists && !S_ISREG(st.st_mode)) {
        o->direct = 1;
        o->f = fopen(target, "w");
    } else {
        size_t n = strlen(target) + 32;
        o->tmp = malloc(n);
        if (!o->tmp) {
            fprintf(stderr, "qtrack: out of memory\n");
            host_out_abort(o);
            return -ENOMEM;
        }
        snprintf(o->tmp, n, "%s.tmp%ld", target, (long)getpid());
        o->f = fopen(o->tmp, "w");
    }
    if (!o->f) {
        int e = errno;
        fprintf(stderr, "qtrack: %s: cannot create: %s\n", path, strerror(e));
        host_out_abort(o);
        return -e;
    }
    return 0;
}

int host_out_commit(host_out_t *o)
{
    int rc = 0;
    if (!o->path) {
        if (fflush(stdout) != 0 || ferror(stdout)) {
            rc = -(errno ? errno : EIO);
            fprintf(stderr, "qtrack: writing standard output: %s\n", strerror(-rc));
        }
        return rc;
    }
    errno = 0;
    if (ferror(o->f) || fflush(o->f) != 0) rc = -(errno ? errno : EIO);
    if (rc == 0 && !o->direct && fsync(fileno(o->f)) != 0) rc = -errno;
    if (fclose(o->f) != 0 && rc == 0) rc = -(errno ? errno : EIO);
    o->f = NULL;
    if (rc == 0 && !o->direct && rename(o->tmp, o->path) != 0) rc = -errno;
    if (rc) fprintf(stderr, "qtrack: %s: cannot write: %s\n", o->path, strerror(-rc));
    host_out_abort(o);
    return rc;
}

void host_out_abort(host_out_t *o)
{
    if (o->f && o->path) fclose(o->f);
    if (o->tmp) unlink(o->tmp);
    free(o->path);
    free(o->tmp);
    memset(o, 0, sizeof *o);
}
