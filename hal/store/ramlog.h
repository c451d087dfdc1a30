/* The RAM sample-log flash of boards without a chip (ramlog.c): its bytes, for a board that
 * keeps them in a file across runs (the sim board's --log-image). Prefix hal_. */
#ifndef QTRACK_HAL_RAMLOG_H
#define QTRACK_HAL_RAMLOG_H

#include <stdint.h>

/* The memory (erased on the first call) and its size in bytes; NULL when HAL_LOG_RAM is 0. */
uint8_t *hal_ramlog_mem(uint32_t *size);
/* A power cut at the op-th program or erase from now (1 the next; 0 none): that operation
 * stops halfway (a program leaves the second half of its bytes as they were, an erase the
 * second half of its sector), and every later one fails. hal_ramlog_dead() says it came. */
void hal_ramlog_cut_at(uint32_t op);
int hal_ramlog_dead(void);

#endif
