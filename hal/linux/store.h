/* The limit model in a file (hal.h hal_store_*, for Linux boards): written to a temporary
 * file, flushed to the disk, then renamed over the old one (and the directory flushed), so a
 * power cut leaves the old model or the new one, never half of one. Prefix lx_. */
#ifndef QTRACK_LX_STORE_H
#define QTRACK_LX_STORE_H

#include <stddef.h>
#include <stdint.h>

#include "qtrack/log.h"

int lx_store_write(const char *path, const uint8_t *data, uint32_t len); /* 0 or -1 (errno) */
uint32_t lx_store_read(const char *path, uint8_t *data, uint32_t cap);  /* length, 0 none or too long */

/* The sample log (qtrack/log.h) in a file of mib MiB, as a flash of 4 KiB sectors: a block
 * written is flushed to the disk (fdatasync) before the next, so a power cut loses at most the
 * block being written. A new file is made sparse (its zeros read as no block). */
typedef struct {
    int fd;
    qt_log_flash_t fl;
} lx_log_t;
int lx_log_open(lx_log_t *lg, const char *path, uint32_t mib, char *msg, size_t msglen); /* 0 or QT_EIO */

#endif
