/* mps2-an386 (Cortex-M4F): UART0 is a CMSDK APB UART at 0x40004000. */
#include "board.h"

#define UART0_DATA (*(volatile uint32_t *)0x40004000u)
#define UART0_STATE (*(volatile uint32_t *)0x40004004u) /* bit 0: TX buffer full */
#define UART0_CTRL (*(volatile uint32_t *)0x40004008u)  /* bit 0: TX enable */
#define UART0_BAUDDIV (*(volatile uint32_t *)0x40004010u) /* >= 16 */

const char board_name[] = "qemu-mps2-an386";

void board_uart_init(void)
{
    UART0_BAUDDIV = 16u;
    UART0_CTRL = 1u;
}

void board_uart_put(uint8_t c)
{
    while (UART0_STATE & 1u) {
    }
    UART0_DATA = c;
}
