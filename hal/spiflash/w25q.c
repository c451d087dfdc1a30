/* W25Q SPI NOR flash driver (w25q.h). */
#include "w25q.h"

#include <stddef.h>

#include "qtrack/err.h"

enum {
    CMD_WREN = 0x06, CMD_RDSR1 = 0x05, CMD_READ = 0x03, CMD_PP = 0x02, CMD_SE = 0x20, CMD_RDID = 0x9F,
    CMD_RELEASE_PD = 0xAB,
    SR_BUSY = 0x01, SR_WEL = 0x02,
    WINBOND = 0xEF,
};

static int cmd(w25q_t *d, const uint8_t *tx, uint32_t ntx, uint8_t *rx, uint32_t nrx)
{
    return d->bus->xfer(d->bus->ctx, tx, ntx, rx, nrx) == 0 ? 0 : QT_EIO;
}

static int status(w25q_t *d, uint8_t *sr)
{
    const uint8_t c = CMD_RDSR1;
    return cmd(d, &c, 1, sr, 1);
}

/* polls BUSY every 10 us for at most max_us (without a delay callback: max_us / 10 polls) */
static int wait_ready(w25q_t *d, uint32_t max_us)
{
    for (uint32_t t = 0; t <= max_us; t += 10) {
        uint8_t sr;
        if (status(d, &sr)) return QT_EIO;
        d->busy_polls++;
        if (!(sr & SR_BUSY)) return 0;
        if (d->bus->delay_us) d->bus->delay_us(d->bus->ctx, 10);
    }
    return QT_ETIMEDOUT;
}

static int write_enable(w25q_t *d)
{
    const uint8_t c = CMD_WREN;
    uint8_t sr;
    if (cmd(d, &c, 1, NULL, 0) || status(d, &sr)) return QT_EIO;
    return sr & SR_WEL ? 0 : QT_EIO; /* a write-protected or absent chip does not latch WEL */
}

static void put_addr(uint8_t *p, uint32_t a) { p[0] = (uint8_t)(a >> 16), p[1] = (uint8_t)(a >> 8), p[2] = (uint8_t)a; }

int w25q_init(w25q_t *d, const w25q_bus_t *bus)
{
    d->bus = bus, d->size = 0, d->busy_polls = 0;
    const uint8_t wake = CMD_RELEASE_PD, rdid = CMD_RDID;
    if (cmd(d, &wake, 1, NULL, 0)) return QT_EIO;
    if (bus->delay_us) bus->delay_us(bus->ctx, 5); /* tRES1 3 us */
    if (cmd(d, &rdid, 1, d->id, 3)) return QT_EIO;
    if (d->id[0] != WINBOND) return QT_ENOENT;
    if (d->id[2] < 16 || d->id[2] > 27) return QT_ERANGE;
    d->size = 1u << d->id[2];
    return 0;
}

static int in_chip(const w25q_t *d, uint32_t addr, uint32_t n)
{
    return d->size && addr <= d->size && n <= d->size - addr;
}

int w25q_read(w25q_t *d, uint32_t addr, uint8_t *buf, uint32_t n)
{
    if (!in_chip(d, addr, n)) return QT_EINVAL;
    if (!n) return 0;
    uint8_t c[4] = {CMD_READ};
    put_addr(c + 1, addr);
    return cmd(d, c, 4, buf, n);
}

int w25q_program(w25q_t *d, uint32_t addr, const uint8_t *data, uint32_t n)
{
    if (!in_chip(d, addr, n)) return QT_EINVAL;
    while (n) {
        uint32_t k = W25Q_PAGE - addr % W25Q_PAGE; /* to the end of this page: the chip wraps inside it */
        if (k > n) k = n;
        uint8_t c[4 + W25Q_PAGE] = {CMD_PP};
        put_addr(c + 1, addr);
        for (uint32_t i = 0; i < k; i++) c[4 + i] = data[i];
        int r = write_enable(d);
        if (!r) r = cmd(d, c, 4 + k, NULL, 0);
        if (!r) r = wait_ready(d, 5000);
        if (r) return r;
        addr += k, data += k, n -= k;
    }
    return 0;
}

int w25q_erase_sector(w25q_t *d, uint32_t addr)
{
    if (addr % W25Q_SECTOR || !in_chip(d, addr, W25Q_SECTOR)) return QT_EINVAL;
    uint8_t c[4] = {CMD_SE};
    put_addr(c + 1, addr);
    int r = write_enable(d);
    if (!r) r = cmd(d, c, 4, NULL, 0);
    return r ? r : wait_ready(d, 500000);
}
