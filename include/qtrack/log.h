/* The device's own sample log (issue 24): an append-only log of hemisphere-consistent poses in
 * flash, written in 256-byte blocks that each carry their own CRC-32 and a sequence number, so
 * that a power cut loses at most the block being written and never an earlier one. The same
 * block format is decoded by the host (qtrack download, to come). Prefix qt_log_. No malloc.
 *
 * Flash: nsectors erase units of sector_size bytes (a multiple of QT_LOG_BLOCK), used as a ring.
 * A block is programmed once, whole, into an erased page; a sector is erased just before its
 * first block is written. A block, little-endian:
 *   0  u16 magic 0x4C51 ("QL")        2  u8 version 1        3  u8 kind (1 samples, 2 session)
 *   4  u32 block sequence (one more than the block before it, across power cycles)
 *   8  u16 session number            10  u16 stream seq of the first sample
 *   12 u32 device time of the first sample (us)   16 u8 count   17..19 reserved 0
 *   20 records (samples: count x 11 bytes; session: the marker below)
 *   252 u32 CRC-32 (qt_crc32) of bytes 0..251
 * Sample record (13 bytes): u16 dt (us after the previous sample; 0 for the first), i16 w, x, y, z
 * (Q1.14, as the stream sends them: the hemisphere the device chose, each sample's to its
 * predecessor's), i16 margin (1/64 degree), u8 flags (proto.h sample flags).
 * Session record: u32 model CRC-32 (0 none), u16 rate (Hz), u8 mode, u8 calibration parts.
 * 17 samples a block: 15.1 bytes a sample, 0.19 hours a MiB at 100 Hz. (Dropping the largest
 * component and rebuilding it would save 2 bytes, but not exactly: the log keeps the stream's
 * own numbers.) */
#ifndef QTRACK_LOG_H
#define QTRACK_LOG_H

#include <stdint.h>

#define QT_LOG_BLOCK 256u
#define QT_LOG_HEADER 20u
#define QT_LOG_PER_BLOCK 17u
#define QT_LOG_MAGIC 0x4C51u
enum { QT_LOG_KIND_SAMPLES = 1, QT_LOG_KIND_SESSION = 2 };

typedef struct {
    void *ctx;
    uint32_t sector_size, nsectors;
    int (*read)(void *ctx, uint32_t addr, uint8_t *buf, uint32_t n);           /* 0 or < 0 */
    int (*program)(void *ctx, uint32_t addr, const uint8_t *data, uint32_t n); /* one block */
    int (*erase)(void *ctx, uint32_t sector);
} qt_log_flash_t;

typedef struct {
    uint32_t t_us;        /* device time */
    uint16_t seq;         /* the stream's sample sequence */
    int16_t q[4];         /* w, x, y, z, Q1.14 */
    int16_t margin;       /* 1/64 degree */
    uint8_t flags;        /* proto.h sample flags */
} qt_log_sample_t;

typedef struct {
    uint32_t model_crc;
    uint16_t rate_hz;
    uint8_t mode, calib_parts;
} qt_log_session_t;

typedef struct {
    uint8_t kind, count;
    uint32_t seq;
    uint16_t session, first_seq;
    uint32_t t0_us;
} qt_log_block_t;

typedef struct {
    const qt_log_flash_t *fl;
    int wrap;                 /* full: 1 erase the oldest sector, 0 stop (QT_ENOSPC, counted) */
    uint32_t next;            /* block index written next (0 .. nblocks-1) */
    uint32_t oldest;          /* index of the oldest valid block (= next when the log is empty):
                                 a reader walks oldest .. next-1, ring order */
    uint32_t nblocks, used;   /* blocks in the log, valid blocks it holds */
    uint32_t samples;         /* samples in those blocks */
    uint32_t seq;             /* sequence of the next block */
    uint16_t session;         /* current session (0: none started yet) */
    uint32_t refused, errors; /* samples not logged because the log is full; flash failures */
    uint8_t buf[QT_LOG_BLOCK];
    uint8_t n;                /* samples in buf */
    uint32_t last_t;
} qt_log_t;

/* Scans the flash (block headers and CRCs) and continues after the newest valid block: 0, or
 * QT_EINVAL for a geometry the format cannot use, QT_EIO for a read failure. */
int qt_log_open(qt_log_t *l, const qt_log_flash_t *fl, int wrap);
/* Writes the pending samples, then a session marker; the samples after it belong to it. */
int qt_log_session(qt_log_t *l, const qt_log_session_t *s, uint32_t t_us);
/* Adds a sample (written when its block is full): 0, QT_ENOSPC full (stop mode), QT_EIO. */
int qt_log_append(qt_log_t *l, const qt_log_sample_t *s);
/* Writes a partly filled block now (at stop, before power-off). */
int qt_log_flush(qt_log_t *l);

/* Erases every sector that holds a block (the pending samples dropped): 0 or QT_EIO. The block
 * sequence goes on. */
int qt_log_erase(qt_log_t *l);
/* The newest block's sequence (0: none written since the log was opened empty). */
uint32_t qt_log_newest_seq(const qt_log_t *l);

/* The fields of a block's header (its first QT_LOG_HEADER bytes), the CRC not checked: 0 or
 * QT_E_FIELD. */
int qt_log_header(const uint8_t b[QT_LOG_HEADER], qt_log_block_t *h);
/* Checks a block read from flash or received over the link: 0, or QT_E_CRC, QT_E_FIELD. */
int qt_log_block_check(const uint8_t b[QT_LOG_BLOCK], qt_log_block_t *h);
/* Decodes a checked samples block into out[count]: the count. */
int qt_log_block_samples(const uint8_t b[QT_LOG_BLOCK], qt_log_sample_t out[QT_LOG_PER_BLOCK]);
int qt_log_block_session(const uint8_t b[QT_LOG_BLOCK], qt_log_session_t *s);

#endif
