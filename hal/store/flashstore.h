/* The limit model in flash, two slots, so that a power cut while a model is written keeps
 * the previous one (hal.h hal_store_*, for boards with on-chip flash). Prefix fstore_.
 *
 * Each slot is one erase unit (a sector). Layout, little-endian 32-bit words:
 *   0 magic 0x31535651 ("QVS1"), written last: a slot without it is empty or unfinished
 *   4 sequence number (the newer of two valid slots has the larger, modulo 2^32)
 *   8 length in bytes, 12 CRC-32 of the data (qt_crc32), 16.. the data, padded to a word.
 * A write erases the slot that does not hold the newest valid model, programs data, then
 * sequence, length and CRC, then the magic. Reading takes the valid slot (magic, length
 * within the slot, CRC) with the newer sequence number. No dynamic memory. */
#ifndef QTRACK_FLASHSTORE_H
#define QTRACK_FLASHSTORE_H

#include <stdint.h>

#define FSTORE_MAGIC 0x31535651u
#define FSTORE_HEADER 16u

typedef struct {
    void *ctx;
    uint32_t slot_size;        /* bytes in a slot (its sector) */
    const uint8_t *slot[2];    /* where each slot reads (memory-mapped flash) */
    int (*erase)(void *ctx, int slot);                              /* 0, or < 0 */
    int (*program)(void *ctx, int slot, uint32_t off, uint32_t word); /* one word at off (multiple of 4) */
} fstore_t;

/* 0 stored; < 0 the flash failed or the data does not fit (the previous model stays). */
int fstore_write(const fstore_t *f, const uint8_t *data, uint32_t len);
/* The newest valid model into out: its length (0 none, or it is longer than cap). */
uint32_t fstore_read(const fstore_t *f, uint8_t *out, uint32_t cap);
/* Which slot holds the newest valid model, -1 none. */
int fstore_newest(const fstore_t *f);

#endif
