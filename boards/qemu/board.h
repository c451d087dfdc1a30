/* What a bare-metal QEMU board adds to boards/qemu/replay.c: its UART and its name.
 * Prefix board_. */
#ifndef QTRACK_BOARD_H
#define QTRACK_BOARD_H

#include <stdint.h>

extern const char board_name[]; /* INFO's board field (at most 15 characters) */
void board_uart_init(void);
void board_uart_put(uint8_t c); /* blocks until the byte is taken */
/* A received byte, or -1 when none is waiting (polled: the UARTs hold one byte or a few). */
int board_uart_get(void);
/* Between polls of a peripheral that is not ready: every register read stops QEMU's vCPU for
 * the I/O lock that its main loop needs to move the bytes, so a tight poll slows both. */
static inline void board_pause(void)
{
    for (volatile uint32_t i = 0; i < 64u; i++) {
    }
}
/* The watchdog: started with a timeout, kicked once per sample; when it expires the
 * board resets (QEMU: the fault handler reports it and the run fails). */
void board_watchdog_start(uint32_t timeout_ms);
void board_watchdog_kick(void);

#endif
