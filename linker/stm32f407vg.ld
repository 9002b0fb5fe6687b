/*
 * STM32F407VG memory map (RM0090 section 2.3, datasheet section 3):
 *   flash 1 MiB at 0x08000000, SRAM1 112 KiB + SRAM2 16 KiB contiguous at
 *   0x20000000, CCM data RAM 64 KiB at 0x10000000 (core only, no DMA).
 *
 * The stack sits at the bottom of SRAM and grows down towards 0x20000000:
 * an overflow runs into the reserved space below it (a bus fault) instead of
 * silently into .data. Not in CCM: QEMU's netduinoplus2 has none, and the
 * QEMU board links with this same script. CCM stays unused; DMA buffers are
 * in SRAM, which the DMA reaches.
 */
ENTRY(reset_handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
    CCM   (rw)  : ORIGIN = 0x10000000, LENGTH = 64K
}

STACK_SIZE = 8K;

SECTIONS
{
    .isr_vector ORIGIN(FLASH) :
    {
        KEEP(*(.isr_vector))
    } > FLASH

    .text :
    {
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
        board_irqs_start = .;
        KEEP(*(.board_irqs))
        board_irqs_end = .;
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx :
    {
        *(.ARM.exidx .ARM.exidx.*)
    } > FLASH

    .stack (NOLOAD) :
    {
        /* 1 KiB the MPU makes inaccessible: more than any one frame (-Wstack-usage=512),
         * so an overflow faults in it instead of jumping over it. */
        _stack_guard = .;
        . = . + 1024;
        _stack_bottom = .;
        . = . + STACK_SIZE;
        . = ALIGN(8);
        _stack_top = .;
    } > RAM

    .data :
    {
        . = ALIGN(4);
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH
    _sidata = LOADADDR(.data);

    .bss (NOLOAD) :
    {
        . = ALIGN(4);
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM

    /* Survives a reset: the fault record. Never initialised by startup. */
    .noinit (NOLOAD) :
    {
        . = ALIGN(4);
        *(.noinit .noinit.*)
        . = ALIGN(4);
    } > RAM
}

ASSERT(_stack_guard == ORIGIN(RAM), "the stack must start at the bottom of SRAM (overflow guard)")
ASSERT(_stack_top - _stack_bottom >= 4K, "stack below 4 KiB")
ASSERT(startup_vectors == ORIGIN(FLASH), "vector table not at the start of flash")
