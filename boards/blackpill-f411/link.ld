/* STM32F411CE (WeAct Black Pill): 512 KiB flash, 128 KiB RAM.
 * Flash sectors 0-3 are 16 KiB, 4 is 64 KiB, 5-7 are 128 KiB (RM0383 3.3). The vector table
 * and startup take sector 0; sectors 1 and 2 are the two slots of the model store
 * (hal/store); the program continues from sector 3 through 5; sectors 6 and 7 hold the sample
 * log when no SPI flash chip is fitted (docs/log.md). */
MEMORY
{
  BOOT  (rx)  : ORIGIN = 0x08000000, LENGTH = 16K
  STORE (r)   : ORIGIN = 0x08004000, LENGTH = 32K
  FLASH (rx)  : ORIGIN = 0x0800C000, LENGTH = 208K
  LOG   (r)   : ORIGIN = 0x08040000, LENGTH = 256K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
ENTRY(qt_reset_handler)
SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) *(.text.qt_reset_handler) *(.text.boot*) } > BOOT
  .text : { *(.text*) *(.rodata*) . = ALIGN(4); } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  _store0 = ORIGIN(STORE);
  _store1 = ORIGIN(STORE) + 16K;
  _logflash = ORIGIN(LOG);
  _sidata = LOADADDR(.data);
  /* .ramfunc: the flash erase/program loop, which cannot run from the flash it writes */
  .data : { _sdata = .; *(.data*) *(.ramfunc*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  .bss (NOLOAD) : { _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > RAM
  /* survives a reset: the request to start the ROM bootloader */
  .noinit (NOLOAD) : { *(.noinit*) } > RAM
  _estack = ORIGIN(RAM) + LENGTH(RAM);
  ASSERT(_ebss + 8192 <= _estack, "RAM: less than 8 KiB left for the stack")
}
