/* Section layout shared by the Cortex-M4F images. The board script defines the memory regions FLASH and
 * RAM and the symbol STACK_SIZE, then INCLUDEs this file.
 *
 * The stack sits at the very bottom of RAM, below .data and .bss: an overflow then runs off the start of
 * RAM into unmapped (QEMU) or reserved (STM32) addresses and faults, instead of silently overwriting the
 * patch and the safety state. The painted canary at _stack_limit catches a near miss earlier. */
ENTRY(Reset_Handler)

SECTIONS
{
  .isr_vector : ALIGN(512)
  {
    __vector_table = .;
    KEEP(*(.isr_vector))
  } > FLASH

  .text : ALIGN(4)
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : ALIGN(4)
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > FLASH

  .preinit_array : ALIGN(4)
  {
    __preinit_array_start = .;
    KEEP(*(.preinit_array*))
    __preinit_array_end = .;
  } > FLASH

  .init_array : ALIGN(4)
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array*))
    __init_array_end = .;
  } > FLASH

  .stack (NOLOAD) : ALIGN(8)
  {
    _stack_limit = .;
    . = . + STACK_SIZE;
    . = ALIGN(8);
    _estack = .;
  } > RAM

  .data : ALIGN(4)
  {
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH
  _sidata = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  /* Flash used, for the size report and the image check. */
  _flash_end = LOADADDR(.data) + SIZEOF(.data);

  /DISCARD/ : { *(.ARM.attributes.discard) }
}
