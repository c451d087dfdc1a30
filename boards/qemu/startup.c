/* Minimal Cortex-M startup for the bare-metal boards (no vendor SDK): the vector table,
 * .data copied from its load address, .bss cleared, the FPU enabled on cores that have
 * one, then main(). Symbols come from the board's linker script. */
#include <stdint.h>
#include <string.h>

#include "semihost.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[], _estack[];
int main(void);
void qt_reset_handler(void);
void qt_fault_handler(void);

void qt_nmi_handler(void);
void qt_nmi_handler(void)
{
    semi_puts("qtrack: watchdog expired (NMI)\n");
    semi_exit(1);
}

void qt_fault_handler(void)
{
    semi_puts("qtrack: fault\n");
    semi_exit(1);
}

void qt_reset_handler(void)
{
    memcpy(_sdata, _sidata, (size_t)((uintptr_t)_edata - (uintptr_t)_sdata));
    memset(_sbss, 0, (size_t)((uintptr_t)_ebss - (uintptr_t)_sbss));
#if defined(__ARM_FP)
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u; /* CP10, CP11 full access */
    *cpacr |= 0xFu << 20;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    semi_exit(main());
}

typedef void (*qt_vector_t)(void);
/* initial SP, reset, NMI (the watchdog), HardFault, then the faults Armv7-M adds */
__attribute__((section(".isr_vector"), used)) const qt_vector_t qt_vectors[16] = {
    (qt_vector_t)(uintptr_t)_estack, qt_reset_handler, qt_nmi_handler, qt_fault_handler,
    qt_fault_handler,                qt_fault_handler, qt_fault_handler,
};
