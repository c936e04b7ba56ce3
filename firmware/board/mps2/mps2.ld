/* Linker script of the MPS2 AN385 (Cortex-M3) and AN386 (Cortex-M4) images.
 *
 * Memory map as QEMU models these FPGA images (hw/arm/mps2.c; ARM AN385/AN386):
 *   0x00000000  ZBT SSRAM1, 4 MiB    vector table (VTOR = 0 at reset), code, read-only data,
 *                                    the initial values of .data ("flash" of this board;
 *                                    QEMU loads the ELF's segments here by physical address)
 *   0x20000000  ZBT SSRAM2&3, 4 MiB  .data, .bss, the static stack
 *   0x21000000  PSRAM, 16 MiB        unused
 * No heap: no .heap section and no `end` symbol; nothing defines _sbrk, so any malloc fails
 * to link. The stack is a fixed block after .bss (STACK_SIZE).
 */
ENTRY(Reset_Handler)

MEMORY
{
  CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  DATA (rw)  : ORIGIN = 0x20000000, LENGTH = 4M
}

/* The image's whole stack; stack_used_bytes() reports the use. 16 KiB unless the link defines
 * it (-Wl,--defsym=STACK_SIZE=...: the PIL images, firmware/app/). */
STACK_SIZE = DEFINED(STACK_SIZE) ? STACK_SIZE : 16K;

SECTIONS
{
  .vectors : ALIGN(4)
  {
    KEEP(*(.vectors))
  } > CODE
  ASSERT(ADDR(.vectors) == ORIGIN(CODE), "the vector table must be at the reset VTOR (0)")

  .text : ALIGN(4)
  {
    *(.text .text.*)
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > CODE

  /* Unwind index entries of library code (libgcc); nothing unwinds (-fno-exceptions). */
  .ARM.exidx : ALIGN(4)
  {
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
  } > CODE

  .preinit_array : ALIGN(4)
  {
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
  } > CODE

  .init_array : ALIGN(4)
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > CODE

  .data : ALIGN(4)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(4);
    __data_end = .;
  } > DATA AT > CODE
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(4)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > DATA

  /* The stack, 8-byte aligned (AAPCS), right after .bss. */
  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_bottom = .;
    . += STACK_SIZE;
    . = ALIGN(8);
    __stack_top = .;
  } > DATA

  /* Static destructors never run (the program ends with SYS_EXIT); a heap has no place. */
  /DISCARD/ :
  {
    *(.fini_array*)
    *(.heap*)
  }
}
