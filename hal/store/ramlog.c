/* hal.h sample-log flash for boards without one (sim, QEMU) and the unit tests' board: RAM with
 * NOR flash's rules (programming only clears bits, an erase sets a 4 KiB sector to 0xFF), so
 * that the log's writer runs as on a chip. HAL_LOG_RAM bytes, a multiple of 4 KiB; 0: no log
 * (hal_log_flash() is NULL, unless HAL_LOG_BOARD says the board has its own). Kept until the
 * run ends. */
#include <string.h>

#include "qtrack/err.h"
#include "qtrack/hal.h"
#include "ramlog.h"
#ifndef HAL_LOG_RAM
#define HAL_LOG_RAM 0
#endif
#if HAL_LOG_RAM
static uint8_t logmem[HAL_LOG_RAM];
static uint32_t cut_at, ops;
static int dead;
void hal_ramlog_cut_at(uint32_t op) { cut_at = op, ops = 0; }
int hal_ramlog_dead(void) { return dead; }
/* 1 when this operation is the one the power cut stops halfway */
static int cut(void) { return cut_at && ++ops == cut_at ? (dead = 1) : 0; }
static int ram_read(void *ctx, uint32_t a, uint8_t *b, uint32_t n)
{
    (void)ctx;
    if (a > sizeof logmem || n > sizeof logmem - a) return QT_EINVAL;
    memcpy(b, logmem + a, n);
    return 0;
}
static int ram_program(void *ctx, uint32_t a, const uint8_t *d, uint32_t n)
{
    (void)ctx;
    if (a > sizeof logmem || n > sizeof logmem - a) return QT_EINVAL;
    if (dead) return QT_EIO;
    uint32_t m = cut() ? n / 2 : n;
    for (uint32_t i = 0; i < m; i++) logmem[a + i] &= d[i];
    return dead ? QT_EIO : 0;
}
static int ram_erase(void *ctx, uint32_t s)
{
    (void)ctx;
    if (s >= sizeof logmem / 4096u) return QT_EINVAL;
    if (dead) return QT_EIO;
    memset(logmem + 4096u * s, 0xFF, cut() ? 2048u : 4096u);
    return dead ? QT_EIO : 0;
}
uint8_t *hal_ramlog_mem(uint32_t *size)
{
    static int erased;
    if (!erased) memset(logmem, 0xFF, sizeof logmem), erased = 1;
    *size = sizeof logmem;
    return logmem;
}
const qt_log_flash_t *hal_log_flash(void)
{
    static const qt_log_flash_t fl = {NULL, 4096u, HAL_LOG_RAM / 4096u, ram_read, ram_program, ram_erase};
    uint32_t n;
    (void)hal_ramlog_mem(&n);
    return &fl;
}
#else
uint8_t *hal_ramlog_mem(uint32_t *size) { return *size = 0, NULL; }
void hal_ramlog_cut_at(uint32_t op) { (void)op; }
int hal_ramlog_dead(void) { return 0; }
#ifndef HAL_LOG_BOARD /* a board with a flash of its own defines hal_log_flash itself */
const qt_log_flash_t *hal_log_flash(void) { return NULL; }
#endif
#endif
