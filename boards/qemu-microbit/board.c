/* BBC micro:bit (nRF51822, Cortex-M0): the nRF51 UART at 0x40002000. */
#include "board.h"

#define UART_STARTTX (*(volatile uint32_t *)0x40002008u)
#define UART_TXDRDY (*(volatile uint32_t *)0x4000211Cu) /* event: the byte went out */
#define UART_ENABLE (*(volatile uint32_t *)0x40002500u) /* 4: enabled */
#define UART_TXD (*(volatile uint32_t *)0x4000251Cu)

const char board_name[] = "qemu-microbit";

void board_uart_init(void)
{
    UART_ENABLE = 4u;
    UART_STARTTX = 1u;
}

void board_uart_put(uint8_t c)
{
    UART_TXDRDY = 0u;
    UART_TXD = c;
    while (!UART_TXDRDY) {
    }
}
