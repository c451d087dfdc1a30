/* hal/spiflash/w25q.c against the register-level fake (w25q_fake.c): identification, reads,
 * programs across pages (checked against a shadow of the array kept here: programming ANDs,
 * an erase sets 0xFF), erases, the BUSY wait, write enable, bounded waits, bus errors, bad
 * arguments, and a power cut in the middle of a program. */
#include <stdint.h>
#include <string.h>

#include "../check.h"
#include "qtrack/err.h"
#include "w25q.h"
#include "w25q_fake.h"

#define SIZE (2u << 20) /* a W25Q16JV: 2 MiB, capacity code 0x15 */
static uint8_t mem[SIZE], shadow[SIZE], buf[8192];

static uint64_t rng = 0x9E3779B97F4A7C15u;
static uint32_t rnd(uint32_t n)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (uint32_t)(rng % n);
}

int main(void)
{
    w25q_fake_t f;
    w25q_t d;

    /* identification: the fake starts powered down, so the driver must release it first */
    w25q_fake_init(&f, mem, SIZE, 0xEF);
    w25q_bus_t bus = w25q_fake_bus(&f);
    CHECK(w25q_init(&d, &bus) == 0, "init");
    CHECK(d.id[0] == 0xEF && d.id[1] == 0x40 && d.id[2] == 0x15 && d.size == SIZE, "JEDEC ID EF 40 15, 2 MiB: %02x %02x %02x %u",
          d.id[0], d.id[1], d.id[2], d.size);
    w25q_fake_t other;
    static uint8_t small[1u << 16];
    w25q_fake_init(&other, small, sizeof small, 0xC2); /* a Macronix part */
    w25q_bus_t obus = w25q_fake_bus(&other);
    w25q_t od;
    CHECK(w25q_init(&od, &obus) == QT_ENOENT, "another maker's chip: QT_ENOENT");
    other.dead = 1; /* nothing on the bus: the ID reads FF FF FF */
    CHECK(w25q_init(&od, &obus) == QT_ENOENT && od.size == 0, "no chip: QT_ENOENT");
    CHECK(w25q_read(&od, 0, buf, 1) == QT_EINVAL, "no reads from a chip that did not identify");

    /* an erased chip reads FF; a program across three pages reads back; its neighbours stay */
    memset(shadow, 0xFF, SIZE);
    CHECK(w25q_read(&d, 0, buf, 4096) == 0 && buf[0] == 0xFF && buf[4095] == 0xFF, "erased: 0xFF");
    uint8_t data[1000];
    for (int i = 0; i < 1000; i++) data[i] = (uint8_t)(i * 7 + 3);
    CHECK(w25q_program(&d, 250, data, sizeof data) == 0, "program 1000 bytes at 250");
    for (int i = 0; i < 1000; i++) shadow[250 + i] &= data[i];
    CHECK(f.programs == 5, "split at the page boundaries 256, 512, 768, 1024: %u page programs", f.programs);
    CHECK(w25q_read(&d, 0, buf, 2048) == 0 && !memcmp(buf, shadow, 2048), "read back, neighbours untouched");
    CHECK(d.busy_polls >= 5 * 3, "waited on BUSY after every page: %u polls", d.busy_polls);

    /* programming clears bits only: 0x0F over 0xF0 reads 0x00 (no implicit erase) */
    uint8_t a = 0xF0, b = 0x0F;
    CHECK(w25q_program(&d, 5000, &a, 1) == 0 && w25q_program(&d, 5000, &b, 1) == 0, "two programs");
    shadow[5000] &= a, shadow[5000] &= b;
    CHECK(w25q_read(&d, 5000, buf, 1) == 0 && buf[0] == 0x00, "AND of the two: %02x", buf[0]);

    /* erase: the sector, only it */
    CHECK(w25q_erase_sector(&d, 4096) == 0, "erase sector 1");
    memset(shadow + 4096, 0xFF, 4096);
    CHECK(w25q_read(&d, 0, buf, 8192) == 0 && !memcmp(buf, shadow, 8192), "sector 1 erased, sector 0 kept");
    CHECK(w25q_erase_sector(&d, 4097) == QT_EINVAL && w25q_erase_sector(&d, SIZE) == QT_EINVAL, "unaligned, past the end");
    CHECK(w25q_read(&d, SIZE - 4, buf, 8) == QT_EINVAL && w25q_program(&d, SIZE, data, 1) == QT_EINVAL &&
              w25q_read(&d, SIZE, buf, 0) == 0,
          "ranges past the end refused, an empty read at the end allowed");
    CHECK(w25q_read(&d, 0xFFFFFFF0u, buf, 32) == QT_EINVAL, "an address whose end wraps 32 bits refused");

    /* a random mix of programs and erases against the shadow, then the whole chip compared */
    for (int k = 0; k < 300; k++) {
        if (rnd(10) == 0) {
            uint32_t s = rnd(SIZE / W25Q_SECTOR) * W25Q_SECTOR;
            CHECK(w25q_erase_sector(&d, s) == 0, "erase %u", s);
            memset(shadow + s, 0xFF, W25Q_SECTOR);
        } else {
            uint32_t n = 1 + rnd(700), at = rnd(SIZE - n);
            for (uint32_t i = 0; i < n; i++) buf[i] = (uint8_t)rnd(256);
            CHECK(w25q_program(&d, at, buf, n) == 0, "program %u at %u", n, at);
            for (uint32_t i = 0; i < n; i++) shadow[at + i] &= buf[i];
        }
    }
    static uint8_t all[SIZE];
    CHECK(w25q_read(&d, 0, all, SIZE) == 0 && !memcmp(all, shadow, SIZE), "300 random operations: the chip = the shadow");
    CHECK(f.ignored == 0, "the driver never sent an instruction the chip had to ignore: %u", f.ignored);

    /* write protect: WEL never latches, nothing changes */
    f.write_protect = 1;
    uint8_t z = 0;
    CHECK(w25q_program(&d, 100, &z, 1) == QT_EIO && w25q_erase_sector(&d, 0) == QT_EIO, "no WEL: QT_EIO");
    CHECK(w25q_read(&d, 100, buf, 1) == 0 && buf[0] == shadow[100], "unchanged");
    f.write_protect = 0;

    /* a chip that stays busy: the wait ends (no delay callback: a bounded number of polls) */
    f.stuck_busy = 1;
    uint32_t p0 = d.busy_polls;
    CHECK(w25q_program(&d, 200, &z, 1) == QT_ETIMEDOUT, "stuck BUSY: QT_ETIMEDOUT");
    CHECK(d.busy_polls - p0 == 501, "a page's wait is bounded (5 ms in 10 us polls): %u", d.busy_polls - p0);
    f.stuck_busy = 0, f.sr = 0;
    shadow[200] = 0;

    /* bus errors */
    f.fail_bus = 1;
    CHECK(w25q_read(&d, 0, buf, 1) == QT_EIO && w25q_program(&d, 0, &z, 1) == QT_EIO, "bus failure: QT_EIO");
    f.fail_bus = 0;

    /* a power cut in the second page of a program: the first page whole, the second half
     * written, the rest untouched; after power-on the chip identifies and works again */
    CHECK(w25q_erase_sector(&d, 8192) == 0, "erase for the cut");
    memset(shadow + 8192, 0xFF, 4096);
    for (int i = 0; i < 1000; i++) data[i] = (uint8_t)(i ^ 0x5A);
    f.cut_in = 2;
    int r = w25q_program(&d, 8192, data, 512);
    CHECK(r == QT_ETIMEDOUT || r == QT_EIO, "the cut is an error: %d", r);
    w25q_fake_power_on(&f);
    CHECK(w25q_init(&d, &bus) == 0, "identifies after power-on");
    CHECK(w25q_read(&d, 8192, buf, 512) == 0 && !memcmp(buf, data, 256) && !memcmp(buf + 256, data + 256, 128),
          "the page before the cut whole, half the page being written");
    int rest = 1;
    for (int i = 384; i < 512; i++) rest &= buf[i] == 0xFF;
    CHECK(rest, "the rest of the interrupted page still erased");
    CHECK(w25q_program(&d, 8192 + 600, data, 10) == 0 && w25q_read(&d, 8192 + 600, buf, 10) == 0 && !memcmp(buf, data, 10),
          "it programs again");
    return check_report("test_w25q");
}
