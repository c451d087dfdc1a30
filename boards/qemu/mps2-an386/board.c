/* mps2-an386 (Cortex-M4F): UART0 is a CMSDK APB UART at 0x40004000. */
#include "board.h"

#define UART0_DATA (*(volatile uint32_t *)0x40004000u)
#define UART0_STATE (*(volatile uint32_t *)0x40004004u) /* bit 0: TX buffer full, bit 1: RX full */
#define UART0_CTRL (*(volatile uint32_t *)0x40004008u)  /* bit 0: TX enable, bit 1: RX enable */
#define UART0_BAUDDIV (*(volatile uint32_t *)0x40004010u) /* >= 16 */

/* CMSDK APB watchdog at 0x40008000, clocked at SYSCLK (25 MHz); its interrupt is the NMI */
#define WDOG_LOAD (*(volatile uint32_t *)0x40008000u)
#define WDOG_CTRL (*(volatile uint32_t *)0x40008008u)   /* bit 0 INTEN, bit 1 RESEN */
#define WDOG_INTCLR (*(volatile uint32_t *)0x4000800Cu) /* any write: clear and reload */
#define WDOG_LOCK (*(volatile uint32_t *)0x40008C00u)
#define SYSCLK_HZ 25000000u

const char board_name[] = "qemu-mps2-an386";

void board_uart_init(void)
{
    UART0_BAUDDIV = 16u;
    UART0_CTRL = 3u;
}

void board_uart_put(uint8_t c)
{
    while (UART0_STATE & 1u) board_pause();
    UART0_DATA = c;
}

int board_uart_get(void) { return UART0_STATE & 2u ? (int)(UART0_DATA & 0xFFu) : -1; }

void board_watchdog_start(uint32_t timeout_ms)
{
    WDOG_LOCK = 0x1ACCE551u; /* unlock */
    WDOG_LOAD = SYSCLK_HZ / 1000u * timeout_ms;
    WDOG_CTRL = 3u; /* the NMI at the first expiry, reset at the second */
    WDOG_LOCK = 0;
}

void board_watchdog_kick(void)
{
    WDOG_LOCK = 0x1ACCE551u;
    WDOG_INTCLR = 1u;
    WDOG_LOCK = 0;
}
