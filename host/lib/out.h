/* Output files that appear only when complete: a regular file is written to a temporary
 * name beside it and renamed on success, so that a failed run never leaves a half file that
 * looks whole. A symbolic link is written through (its target replaced, the link kept); a
 * FIFO, a device or a socket is written directly, never replaced. "-" or NULL is stdout
 * (streamed). Prefix host_. */
#ifndef QTRACK_HOST_OUT_H
#define QTRACK_HOST_OUT_H

#include <stdio.h>

typedef struct {
    FILE *f;
    char *path; /* target, NULL for stdout */
    char *tmp;
    int direct; /* a special file: written in place */
} host_out_t;

/* Checks an output path before any work: not empty, not a directory, in a directory that
 * exists and is writable, not one of the inputs (same file). 0, or 2 after a message that
 * starts with who. */
int host_out_check(const char *path, const char *const *inputs, int n_inputs, const char *who);

/* 0 or -errno, message on stderr. */
int host_out_open(host_out_t *o, const char *path);
/* Flushes, closes and renames; 0 or -errno (message on stderr, temporary removed). */
int host_out_commit(host_out_t *o);
/* Drops the temporary file. */
void host_out_abort(host_out_t *o);

#endif
