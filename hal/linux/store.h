/* The limit model in a file (hal.h hal_store_*, for Linux boards): written to a temporary
 * file, flushed to the disk, then renamed over the old one (and the directory flushed), so a
 * power cut leaves the old model or the new one, never half of one. Prefix lx_. */
#ifndef QTRACK_LX_STORE_H
#define QTRACK_LX_STORE_H

#include <stdint.h>

int lx_store_write(const char *path, const uint8_t *data, uint32_t len); /* 0 or -1 (errno) */
uint32_t lx_store_read(const char *path, uint8_t *data, uint32_t cap);  /* length, 0 none or too long */

#endif
