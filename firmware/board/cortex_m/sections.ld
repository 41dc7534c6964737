/* Section layout shared by the Cortex-M4F images. The board script defines the memory regions FLASH and
 * RAM, the region alias FASTTEXT (where the fast loop's code runs) and the symbol STACK_SIZE, then INCLUDEs
 * this file.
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

  /* The fast loop's code, run from the board's zero-wait-state code RAM (region FASTTEXT, which the board
   * script aliases: CCM SRAM on the STM32G474, where flash has 4 wait states at 170 MHz and the ART cache holds
   * 1 KiB; FLASH itself on QEMU, where it runs in place) and loaded from flash; the reset handler copies it
   * before anything runs.
   * The functions are the tick's (-ffunction-sections gives each its own input section, matched here by its
   * mangled name): the app's tick, output stage, duty map and watchdog, the board engine's step, and the core
   * code it runs (face tracking, the sticky node's lean tick and method 600 with the relaxation for the other
   * techniques, the push-face step and the contact force), plus newlib's memset, which the compiler calls to
   * clear result structs (fw_report.py prints the section's size). Left in flash, because the 32 KiB do not hold
   * them as well: the general node evaluation (node_terms and the lean walk's fallback general_node_step: the step
   * of a node whose springs are crushed below half their rest length, whose step is longer than a quarter of its
   * shortest rest length, that has a zero-rest spring or a home spring with a rest length; and the push face's and
   * full loop's node terms). Whole objects would not fit either (download validation and the rest).
   * check_image.py --fast-symbol checks that the tick's functions ended up here. This section comes before
   * .text so these input sections match here first. */
  .fasttext : ALIGN(8)
  {
    _sfasttext = .;
    *(.text.*FirmwareApp4tick*)
    *(.text.*OutputStage4step*)
    *(.text.*DutyMap3map*)
    *(.text.*HostWatchdog4tick*)
    *(.text.*HostWatchdog4feed*)
    *(.text.*PatchContactEngine4step*)
    *(.text.*track_contact*)
    *(.text.*method600*)
    *(.text.*relax_ordered*)
    /* Inlined into the functions above today; here should GCC ever emit one out of line. */
    *(.text.*lean_node_step*)
    *(.text.*hooke_net_force*)
    *(.text.*relax_walk_squared*)
    *(.text.*propagate_bounded*)
    *(.text.*select_sticky*)
    *(.text.*friction_force*)
    *(.text.*push_face_step*)
    *(.text.*contact_force*)
    *(.text.*static_net_force*)
    *libc_nano.a:lib_a-memset.o(.text .text.*)
    . = ALIGN(8);
    _efasttext = .;
  } > FASTTEXT AT > FLASH
  _sifasttext = LOADADDR(.fasttext);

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
