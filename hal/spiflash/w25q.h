/* Winbond W25Q-series SPI NOR flash (W25Q16JV .. W25Q128JV and their kin), the chip the WeAct
 * Black Pill has a footprint for: where the device's sample log will live (issue 24). Written
 * from the W25Q128JV datasheet (rev. F): JEDEC ID 0x9F (manufacturer 0xEF, memory type, capacity
 * 2^n bytes), Write Enable 0x06, Read Status Register-1 0x05 (bit 0 BUSY, bit 1 WEL), Read Data
 * 0x03 (24-bit address, any length), Page Program 0x02 (at most 256 bytes, wrapping inside the
 * page: the driver splits at page boundaries), Sector Erase 0x20 (4 KiB), Release Power-down
 * 0xAB (tRES1 3 us). Programming only clears bits; an erase sets a sector to 0xFF. Prefix w25q_.
 * No dynamic memory; every wait is bounded. */
#ifndef QTRACK_W25Q_H
#define QTRACK_W25Q_H

#include <stdint.h>

/* One SPI transaction with chip select held: ntx bytes out, then nrx bytes in (clocking out
 * 0xFF). 0, or < 0 on a bus failure. delay_us may be NULL (the status polls then only count). */
typedef struct {
    int (*xfer)(void *ctx, const uint8_t *tx, uint32_t ntx, uint8_t *rx, uint32_t nrx);
    void (*delay_us)(void *ctx, uint32_t us);
    void *ctx;
} w25q_bus_t;

#define W25Q_PAGE 256u
#define W25Q_SECTOR 4096u

typedef struct {
    const w25q_bus_t *bus; /* kept: it must outlive the driver */
    uint8_t id[3];         /* JEDEC: manufacturer, memory type, capacity code */
    uint32_t size;         /* bytes, 2^capacity code */
    uint32_t busy_polls;   /* status reads spent waiting, all operations (for the benchmarks) */
} w25q_t;

/* Wakes the chip (release power-down), reads its JEDEC ID: 0, QT_ENOENT (not a Winbond part,
 * or no chip: the ID reads 00 or FF), QT_ERANGE (capacity code outside 2^16..2^27), QT_EIO. */
int w25q_init(w25q_t *d, const w25q_bus_t *bus);
/* Reads n bytes at addr. QT_EINVAL outside the chip. */
int w25q_read(w25q_t *d, uint32_t addr, uint8_t *buf, uint32_t n);
/* Programs n bytes at addr (already erased there, or only clearing bits), page by page, each
 * after Write Enable and followed by a wait for BUSY to clear (at most 5 ms a page: tPP max 3 ms).
 * QT_EINVAL outside the chip, QT_EIO write enable not latched, QT_ETIMEDOUT still busy. */
int w25q_program(w25q_t *d, uint32_t addr, const uint8_t *data, uint32_t n);
/* Erases the 4 KiB sector at addr (a multiple of W25Q_SECTOR); waits at most 500 ms (tSE max
 * 400 ms). Errors as w25q_program. */
int w25q_erase_sector(w25q_t *d, uint32_t addr);

#endif
