/* BBC micro:bit (nRF51822, Cortex-M0): the nRF51 UART at 0x40002000; the sample log in the
 * last 64 KiB of its flash through the NVMC (nRF51 Reference Manual, NVMC: CONFIG WEN/EEN,
 * ERASEPAGE, word writes that only clear bits), as QEMU's nrf51 model does it too. */
#include <string.h>

#include "board.h"
#include "qtrack/err.h"
#include "qtrack/hal.h"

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

/* ---- the sample log: flash pages 192..255 (1 KiB each) ---- */
#define NVMC_READY (*(volatile uint32_t *)0x4001E400u)     /* 1: ready */
#define NVMC_CONFIG (*(volatile uint32_t *)0x4001E504u)    /* 0 read, 1 write, 2 erase */
#define NVMC_ERASEPAGE (*(volatile uint32_t *)0x4001E508u) /* the page's address */
#define LOG_PAGE 1024u
#define LOG_PAGES 64u
extern const uint8_t _logflash[];

static int nvmc_wait(void)
{
    for (uint32_t g = 0; g < 1000000u; g++) /* a page erase: 21 ms at most, a word 46 us */
        if (NVMC_READY & 1u) return 0;
    return QT_ETIMEDOUT;
}

static int nv_read(void *c, uint32_t a, uint8_t *b, uint32_t n) { return (void)c, memcpy(b, _logflash + a, n), 0; }

static int nv_program(void *c, uint32_t a, const uint8_t *d, uint32_t n)
{
    (void)c;
    if (a % 4u || n % 4u || a + n > LOG_PAGE * LOG_PAGES) return QT_EINVAL;
    int rc = 0;
    NVMC_CONFIG = 1u;
    for (uint32_t i = 0; i < n && !rc; i += 4u, d += 4) {
        *(volatile uint32_t *)((uintptr_t)_logflash + a + i) =
            (uint32_t)d[0] | (uint32_t)d[1] << 8 | (uint32_t)d[2] << 16 | (uint32_t)d[3] << 24;
        rc = nvmc_wait();
    }
    NVMC_CONFIG = 0u;
    return rc;
}

static int nv_erase(void *c, uint32_t page)
{
    (void)c;
    if (page >= LOG_PAGES) return QT_EINVAL;
    NVMC_CONFIG = 2u;
    NVMC_ERASEPAGE = (uint32_t)(uintptr_t)_logflash + LOG_PAGE * page;
    int rc = nvmc_wait();
    NVMC_CONFIG = 0u;
    return rc;
}

const qt_log_flash_t *hal_log_flash(void)
{
    static const qt_log_flash_t fl = {NULL, LOG_PAGE, LOG_PAGES, nv_read, nv_program, nv_erase};
    return &fl;
}
