/* A register-level fake of a Winbond W25Q SPI NOR flash for the driver test, written from the
 * W25Q128JV datasheet independently of hal/spiflash: JEDEC ID, Status Register-1 (BUSY, WEL),
 * Write Enable / Disable, Read Data (wrapping at the end of memory), Page Program (AND into the
 * array, wrapping inside the 256-byte page, only the last 256 bytes kept, needs WEL, clears it),
 * Sector Erase (4 KiB to 0xFF, needs WEL), Power-down / Release. While BUSY every instruction but
 * Read Status is ignored (the bus reads 0xFF). Faults: write protect (WEL never latches), a chip
 * that stays busy, bus errors, and a power cut at the n-th program or erase (half done, then the
 * chip is dead until w25q_fake_power_on). */
#ifndef QTRACK_W25Q_FAKE_H
#define QTRACK_W25Q_FAKE_H

#include <stdint.h>

#include "w25q.h"

typedef struct {
    uint8_t *mem;
    uint32_t size;
    uint8_t id[3];
    uint8_t sr;             /* bit 0 BUSY, bit 1 WEL */
    int busy_left;          /* status reads until BUSY clears */
    int busy_polls;         /* how many reads each program or erase stays busy */
    int powered_down, dead, write_protect, stuck_busy, fail_bus;
    int cut_in;             /* > 0: the power fails during the cut_in-th program/erase from now */
    uint32_t programs, erases, ignored;
} w25q_fake_t;

/* size a power of two; mem of size bytes, erased (0xFF); starts powered down */
void w25q_fake_init(w25q_fake_t *f, uint8_t *mem, uint32_t size, uint8_t manufacturer);
void w25q_fake_power_on(w25q_fake_t *f); /* after a cut: alive, idle, WEL clear, powered up */
w25q_bus_t w25q_fake_bus(w25q_fake_t *f);

#endif
