#!/bin/sh
# Flash and static RAM use of a firmware image, from the section sizes.
#   fw_size.sh SIZE_TOOL ELF
# Flash = .isr_vector + .text + .ARM.exidx + .data (its load image);
# RAM = .data + .bss + .noinit; the stack (.stack, also in SRAM) apart.
set -eu
"$1" -A "$2" | awk -v elf="$2" '
    $1 == ".isr_vector" || $1 == ".text" || $1 == ".ARM.exidx" { flash += $2 }
    $1 == ".data" { flash += $2; ram += $2 }
    $1 == ".bss" || $1 == ".noinit" { ram += $2 }
    $1 == ".stack" { stack += $2 }
    END {
        printf "size: %s flash_bytes=%d (%.1f KiB) ram_bytes=%d (%.1f KiB) stack_bytes=%d\n",
            elf, flash, flash / 1024, ram, ram / 1024, stack
    }'
