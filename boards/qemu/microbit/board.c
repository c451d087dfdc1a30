/* BBC micro:bit (nRF51822, Cortex-M0): the nRF51 UART at 0x40002000. */
#include "board.h"

#define UART_STARTRX (*(volatile uint32_t *)0x40002000u)
#define UART_STARTTX (*(volatile uint32_t *)0x40002008u)
#define UART_RXDRDY (*(volatile uint32_t *)0x40002108u) /* event: a byte is in RXD */
#define UART_TXDRDY (*(volatile uint32_t *)0x4000211Cu) /* event: the byte went out */
#define UART_ENABLE (*(volatile uint32_t *)0x40002500u) /* 4: enabled */
#define UART_RXD (*(volatile uint32_t *)0x40002518u) /* reading pops the 6-byte FIFO */
#define UART_TXD (*(volatile uint32_t *)0x4000251Cu)

/* nRF51 WDT at 0x40010000, 32.768 kHz; QEMU does not model it (the writes are ignored) */
#define WDT_START (*(volatile uint32_t *)0x40010000u)
#define WDT_CRV (*(volatile uint32_t *)0x40010504u)
#define WDT_RREN (*(volatile uint32_t *)0x40010508u)
#define WDT_RR0 (*(volatile uint32_t *)0x40010600u)

const char board_name[] = "qemu-microbit";

void board_uart_init(void)
{
    UART_ENABLE = 4u;
    UART_STARTTX = 1u;
    UART_STARTRX = 1u;
}

void board_uart_put(uint8_t c)
{
    UART_TXDRDY = 0u;
    UART_TXD = c;
    while (!UART_TXDRDY) board_pause();
}

int board_uart_get(void)
{
    if (!UART_RXDRDY) return -1;
    UART_RXDRDY = 0u; /* cleared before RXD is read: the next byte raises it again */
    return (int)(UART_RXD & 0xFFu);
}

void board_watchdog_start(uint32_t timeout_ms)
{
    WDT_CRV = 32768u / 1000u * timeout_ms; /* ticks of the 32.768 kHz clock */
    WDT_RREN = 1u;                        /* reload register 0 */
    WDT_START = 1u;
}

void board_watchdog_kick(void) { WDT_RR0 = 0x6E524635u; }
