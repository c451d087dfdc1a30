/* Output files that appear only when complete: written to a temporary name beside the
 * target and renamed on success, so that a failed run never leaves a half file that
 * looks whole. "-" or NULL is stdout (streamed). Prefix host_. */
#ifndef QTRACK_HOST_OUT_H
#define QTRACK_HOST_OUT_H

#include <stdio.h>

typedef struct {
    FILE *f;
    char *path; /* target, NULL for stdout */
    char *tmp;
} host_out_t;

/* 0 or -errno, message on stderr. */
int host_out_open(host_out_t *o, const char *path);
/* Flushes, closes and renames; 0 or -errno (message on stderr, temporary removed). */
int host_out_commit(host_out_t *o);
/* Drops the temporary file. */
void host_out_abort(host_out_t *o);

#endif
