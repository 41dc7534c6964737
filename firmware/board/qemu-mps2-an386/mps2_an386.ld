/* QEMU -M mps2-an386 (Cortex-M4F): QEMU loads the ELF into the 4 MiB SSRAM1 at 0 (the code memory, where
 * the core fetches its vector table at reset) and the data goes to SSRAM2/3 at 0x20000000. RAM is cut to
 * 128 KiB so the image fits the same budget as the STM32G474 board it stands in for. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
STACK_SIZE = 8K;
INCLUDE sections.ld
