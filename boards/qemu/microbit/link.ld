/* BBC micro:bit (QEMU microbit, nRF51822): 256 KiB flash at 0 (the program in the first
 * 192 KiB, the sample log in the last 64 KiB: 64 pages of 1 KiB), 16 KiB RAM at 0x20000000,
 * the stack at its top. */
MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 192K
  LOG  (r)   : ORIGIN = 0x00030000, LENGTH = 64K
  RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}
ENTRY(qt_reset_handler)
SECTIONS
{
  .text : {
    KEEP(*(.isr_vector))
    *(.text*) *(.rodata*)
    . = ALIGN(4);
  } > CODE
  .ARM.exidx : { *(.ARM.exidx*) } > CODE
  _sidata = LOADADDR(.data);
  .data : { _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > RAM AT > CODE
  .bss (NOLOAD) : { _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > RAM
  _estack = ORIGIN(RAM) + LENGTH(RAM);
  _logflash = ORIGIN(LOG);
  /* room for the stack */
  ASSERT(_ebss + 2048 <= _estack, "RAM: less than 2 KiB left for the stack")
}
