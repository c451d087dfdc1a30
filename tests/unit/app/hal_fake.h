/* A board for the device program in unit tests (hal.h): no sensor, a settable clock, the
 * link and the store in memory (the sample log in hal/store/ramlog.c's RAM flash), counters for what the app asked of the board. */
#ifndef QTRACK_HAL_FAKE_H
#define QTRACK_HAL_FAKE_H

#include <stdint.h>

#include "qtrack/hal.h"

typedef struct {
    uint32_t rate, t_us;
    int led, boot;
    int (*send)(const uint8_t *r, uint16_t len); /* NULL: kept in last[] */
    uint8_t last[64];
    int sent;
    uint8_t store[HAL_STORE_MAX];
    uint32_t store_len;
    int nimu; /* IMUs the board says it has (0: 1) */
} hal_fake_t;
extern hal_fake_t hal_fake;

#endif
