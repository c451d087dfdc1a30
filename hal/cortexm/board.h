/* What a bare-metal QEMU board adds to hal/cortexm/replay.c: its UART and its name.
 * Prefix board_. */
#ifndef QTRACK_BOARD_H
#define QTRACK_BOARD_H

#include <stdint.h>

extern const char board_name[]; /* INFO's board field (at most 15 characters) */
void board_uart_init(void);
void board_uart_put(uint8_t c); /* blocks until the byte is taken */

#endif
