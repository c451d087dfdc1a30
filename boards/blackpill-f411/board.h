/* Black Pill board internals shared by startup.c and board.c. Prefix board_. */
#ifndef QTRACK_BLACKPILL_BOARD_H
#define QTRACK_BLACKPILL_BOARD_H

#include <stdint.h>

#define BOARD_BOOT_MAGIC 0xB007B007u /* in board_boot_request across a reset: start the ROM DFU */
extern volatile uint32_t board_boot_request;
__attribute__((noreturn)) void board_reset(void);

#endif
