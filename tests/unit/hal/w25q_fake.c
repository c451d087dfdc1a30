/* The W25Q register-level fake (w25q_fake.h). */
#include "w25q_fake.h"

#include <string.h>

void w25q_fake_init(w25q_fake_t *f, uint8_t *mem, uint32_t size, uint8_t manufacturer)
{
    memset(f, 0, sizeof *f);
    f->mem = mem, f->size = size;
    memset(mem, 0xFF, size);
    uint8_t code = 0;
    while ((1u << code) < size) code++;
    f->id[0] = manufacturer, f->id[1] = 0x40, f->id[2] = code; /* 0x40: the JV series' memory type */
    f->busy_polls = 3;
    f->powered_down = 1;
}

void w25q_fake_power_on(w25q_fake_t *f)
{
    f->dead = 0, f->sr = 0, f->busy_left = 0, f->powered_down = 0, f->cut_in = 0;
}

static int power_cut(w25q_fake_t *f)
{
    if (f->cut_in > 0 && --f->cut_in == 0) return f->dead = 1, 1;
    return 0;
}

static uint32_t addr24(const uint8_t *tx) { return (uint32_t)tx[1] << 16 | (uint32_t)tx[2] << 8 | tx[3]; }

static void page_program(w25q_fake_t *f, uint32_t a, const uint8_t *data, uint32_t n)
{
    if (n > 256) data += n - 256, n = 256; /* the page buffer keeps the last 256 bytes sent */
    uint32_t page = (a % f->size) & ~0xFFu, col = a & 0xFFu;
    int cut = power_cut(f);
    uint32_t m = cut ? n / 2 : n;
    for (uint32_t i = 0; i < m; i++) f->mem[page + ((col + i) & 0xFFu)] &= data[i];
    f->programs++;
}

static void sector_erase(w25q_fake_t *f, uint32_t a)
{
    uint32_t s = (a % f->size) & ~0xFFFu;
    int cut = power_cut(f);
    memset(f->mem + s, 0xFF, cut ? 2048u : 4096u);
    f->erases++;
}

static int xfer(void *ctx, const uint8_t *tx, uint32_t ntx, uint8_t *rx, uint32_t nrx)
{
    w25q_fake_t *f = ctx;
    if (f->fail_bus) return -1;
    for (uint32_t i = 0; i < nrx; i++) rx[i] = 0xFF; /* MISO pulled up when nothing drives it */
    if (f->dead || ntx < 1) return 0;
    uint8_t op = tx[0];
    if (f->powered_down) {
        if (op == 0xAB) f->powered_down = 0;
        else f->ignored++;
        return 0;
    }
    if (op == 0x05) {
        if (nrx) rx[0] = f->sr;
        if ((f->sr & 1) && !f->stuck_busy && --f->busy_left <= 0) f->sr = 0; /* done: BUSY and WEL clear */
        return 0;
    }
    if (f->sr & 1) return f->ignored++, 0;
    switch (op) {
    case 0x9F:
        for (uint32_t i = 0; i < nrx && i < 3; i++) rx[i] = f->id[i];
        break;
    case 0x06:
        if (!f->write_protect) f->sr |= 2;
        break;
    case 0x04:
        f->sr &= (uint8_t)~2u;
        break;
    case 0x03:
        if (ntx >= 4)
            for (uint32_t i = 0; i < nrx; i++) rx[i] = f->mem[(addr24(tx) + i) % f->size];
        break;
    case 0x02:
    case 0x20:
        if (ntx < 4 || !(f->sr & 2)) return f->ignored++, 0;
        if (op == 0x02) page_program(f, addr24(tx), tx + 4, ntx - 4);
        else sector_erase(f, addr24(tx));
        f->sr = 3, f->busy_left = f->busy_polls; /* BUSY; WEL stays set until the end */
        break;
    case 0xB9:
        f->powered_down = 1;
        break;
    case 0xAB:
        break;
    default:
        f->ignored++;
    }
    return 0;
}

w25q_bus_t w25q_fake_bus(w25q_fake_t *f)
{
    w25q_bus_t b = {xfer, NULL, f};
    return b;
}
