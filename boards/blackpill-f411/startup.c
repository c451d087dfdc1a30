/* Black Pill startup: the vector table, the jump to the ROM bootloader when the firmware
 * asked for it before a reset (the BOOT feature report: no BOOT0 button needed), .data and
 * .bss, the FPU, the clocks (25 MHz crystal -> PLL -> 96 MHz, USB 48 MHz), then main(). */
#include <stdint.h>
#include <string.h>

#include "board.h"
#include "f411.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];
int main(void);
void qt_reset_handler(void);
void qt_fault_handler(void);

__attribute__((section(".noinit"))) volatile uint32_t board_boot_request;

/* HSE 25 MHz / M 25 = 1 MHz; x N 192 = 192 MHz VCO; / P 2 = 96 MHz SYSCLK; / Q 4 = 48 MHz for
 * USB (it needs exactly 48). Scale 1 regulator, 3 flash wait states (RM0383 table 6, 90-100
 * MHz at 2.7-3.6 V), APB1 at 48 MHz (its limit is 50), APB2 at 96. */
__attribute__((section(".text.boot"))) static void clocks_init(void)
{
    RCC_CR |= 1u << 16; /* HSEON */
    for (uint32_t g = 0; !(RCC_CR & (1u << 17)) && g < 1000000u; g++) {
    }
    RCC_APB1ENR |= 1u << 28; /* PWR */
    PWR_CR |= 3u << 14;
    FLASH_ACR = 3u | (1u << 8) | (1u << 9) | (1u << 10);
    RCC_PLLCFGR = 25u | (192u << 6) | (0u << 16) | (1u << 22) | (4u << 24);
    RCC_CR |= 1u << 24; /* PLLON */
    while (!(RCC_CR & (1u << 25))) {
    }
    RCC_CFGR = (RCC_CFGR & ~0xFFF3u) | (4u << 10) | 2u; /* APB1 /2, AHB and APB2 /1, SW = PLL */
    while (((RCC_CFGR >> 2) & 3u) != 2u) {
    }
}

/* AN2606: the system memory holds the DFU bootloader; map it at 0, take its stack pointer
 * and reset vector. Done first after a reset, with every peripheral as the reset left it. */
__attribute__((section(".text.boot"))) static void jump_to_rom(void)
{
    RCC_APB2ENR |= 1u << 14;
    SYSCFG_MEMRMP = 1u;
    uint32_t sp = *(volatile uint32_t *)SYSMEM_BASE, pc = *(volatile uint32_t *)(SYSMEM_BASE + 4u);
    __asm__ volatile("msr msp, %0\n\tbx %1" ::"r"(sp), "r"(pc) : "memory");
}

void qt_reset_handler(void)
{
    if (board_boot_request == BOARD_BOOT_MAGIC) {
        board_boot_request = 0;
        jump_to_rom();
    }
    memcpy(_sdata, _sidata, (size_t)((uintptr_t)_edata - (uintptr_t)_sdata));
    memset(_sbss, 0, (size_t)((uintptr_t)_ebss - (uintptr_t)_sbss));
    SCB_CPACR |= 0xFu << 20; /* CP10, CP11: the FPU */
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    clocks_init();
    (void)main();
    board_reset();
}

/* a fault resets the board (the watchdog would, later) */
void qt_fault_handler(void) { board_reset(); }

typedef void (*qt_vector_t)(void);
__attribute__((section(".isr_vector"), used)) const qt_vector_t qt_vectors[16] = {
    (qt_vector_t)(uintptr_t)_estack, qt_reset_handler, qt_fault_handler, qt_fault_handler,
    qt_fault_handler,                qt_fault_handler, qt_fault_handler,
};
