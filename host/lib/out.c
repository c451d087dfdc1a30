#define _POSIX_C_SOURCE 200809L
#include "out.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int host_out_open(host_out_t *o, const char *path)
{
    memset(o, 0, sizeof *o);
    if (!path || strcmp(path, "-") == 0) {
        o->f = stdout;
        return 0;
    }
    size_t n = strlen(path) + 32;
    o->path = strdup(path);
    o->tmp = malloc(n);
    if (!o->path || !o->tmp) {
        fprintf(stderr, "qtrack: out of memory\n");
        host_out_abort(o);
        return -ENOMEM;
    }
    snprintf(o->tmp, n, "%s.tmp%ld", path, (long)getpid());
    o->f = fopen(o->tmp, "w");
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
            rc = -errno;
            fprintf(stderr, "qtrack: writing standard output: %s\n", strerror(errno));
        }
        return rc;
    }
    if (ferror(o->f) || fflush(o->f) != 0 || fsync(fileno(o->f)) != 0) rc = -(errno ? errno : EIO);
    if (fclose(o->f) != 0 && rc == 0) rc = -errno;
    o->f = NULL;
    if (rc == 0 && rename(o->tmp, o->path) != 0) rc = -errno;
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
