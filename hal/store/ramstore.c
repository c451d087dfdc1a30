/* hal.h persistent store for boards without one (sim, QEMU): the limit model (and settings) kept in RAM,
 * so a model uploaded in a run survives until the run ends. */
#include <string.h>

#include "qtrack/hal.h"
#include "qtrack/err.h"

static uint8_t store[HAL_STORE_MAX];
static uint32_t store_len;

int hal_store_write(const uint8_t *d, uint32_t len)
{
    if (len > sizeof store) return QT_ENOSPC;
    memcpy(store, d, len);
    store_len = len;
    return 0;
}

uint32_t hal_store_read(uint8_t *d, uint32_t cap)
{
    uint32_t n = store_len < cap ? store_len : cap;
    memcpy(d, store, n);
    return n;
}

