#!/bin/sh
# The firmware image's checks (issue 4), from the built ELF and the
# compiler's call-graph and stack-usage files.
#   check_firmware.sh FWCHECK ELF BAD_ELF OBJDIR
set -u
# shellcheck source=tests-host/scripts/lib.sh
. "$(dirname "$0")/lib.sh"
fwcheck=$1
elf=$2
bad_elf=$3
objdir=$4
scratch

# Vector table, stack pointer, reset handler, symbols, sizes, interrupts.
"$fwcheck" "$elf" 65536 49152 || bad "fwcheck $elf"

# The checker must reject an image with soft double and a heap call.
out=$("$fwcheck" "$bad_elf" 65536 49152 2>&1)
if [ $? -ne 1 ] || ! echo "$out" | grep -q "forbidden __aeabi_d" ||
    ! echo "$out" | grep -q "undefined malloc"; then
    bad "fwcheck did not reject $bad_elf"
else
    ok "fwcheck rejects $bad_elf (soft double, malloc)"
fi

# Layers (STYLE.md): startup -> hal (the application, the boards) -> control -> dynamics,
# the boards -> drivers. No file includes a header of a layer it must not see.
# layer WHAT "FILES" "HEADERS": none of FILES includes any of HEADERS
layer() {
    # shellcheck disable=SC2086
    found=$(sed -n 's/^#include "\(.*\)"/\1/p' $2 | sort -u | while read -r h; do
        case " $3 " in *" $h "*) printf ' %s' "$h" ;; esac
    done)
    if [ -n "$found" ]; then
        bad "layers: $1 include$found"
    else
        ok "layers: $1: no header of a layer it must not see"
    fi
}
startup_h=$(cd startup && echo *.h)
drivers_h=$(cd drivers && echo *.h)
upper_h="app.h app_config.h $(cd control && echo *.h) $(cd dynamics && echo *.h)"
board_h="board.h cortex_m.h fault_record.h $drivers_h"
layer "the application (hal/app*, hal/protocol*)" "hal/app*.[ch] hal/protocol.[ch]" "$startup_h $board_h"
layer "the boards (hal/f407/, hal/qemu/, hal/cortex_m.*)" "hal/f407/* hal/qemu/* hal/cortex_m.[ch]" \
    "$startup_h $upper_h"
layer "the drivers" "drivers/*" "$startup_h $upper_h board.h cortex_m.h fault_record.h hal.h protocol.h"
layer "startup" "startup/*" "$upper_h board.h"

# Stack: each entry's deepest call path, then the worst nesting of them all.
# The image's own objects only (the test images' extra objects live under tests-host/;
# the libraries are in the image as obj/unity, their per-file objects are not).
ci=$(find "$objdir" -name '*.ci' -not -path '*/tests-host/*' -not -path "$objdir/dynamics/*" \
    -not -path "$objdir/control/*" | sort)
# The tick's interrupt runs the handler the application attached (hal_tick_attach()).
path_bytes() {
    # shellcheck disable=SC2086
    sh tests-host/scripts/stack_path.sh "$1" "$2" --indirect cortex_m_tick=hal/app.c:control_tick \
        $ci >"$tmp/path" || bad "stack: $1's deepest path"
    cat "$tmp/path"
    eval "$3=$(field path_bytes "$(cat "$tmp/path")")"
}
path_bytes app_main 1792 main
path_bytes tim7_isr 1280 tick
path_bytes usart3_isr 256 link
path_bytes dma1_stream1_isr 256 linkrx
path_bytes exti4_isr 256 estop
path_bytes startup_fault 256 faultp
# Each exception entry stacks 26 words with the FPU context (lazy stacking reserves them).
frame=104
total=$((main + frame + link + frame + linkrx + frame + tick + frame + estop + frame + faultp))
# The usable stack: from its bottom to its top (the MPU guard below it apart).
bottom=$(arm-none-eabi-nm "$elf" | awk '$3 == "_stack_bottom" { print $1 }')
top=$(arm-none-eabi-nm "$elf" | awk '$3 == "_stack_top" { print $1 }')
stack=$((0x$top - 0x$bottom))
limit=$((stack / 2))
echo "check_firmware: stack worst_nesting_bytes=$total (main $main + link $link + link rx $linkrx + tick $tick + e-stop $estop + fault $faultp + 5 exception frames of $frame) stack_bytes=$stack limit=$limit"
[ "$total" -le "$limit" ] || bad "worst-case stack over half the stack"

# Every target object built with -Wstack-usage: no function reports dynamic stack.
dyn=$(cat $(find "$objdir" -name '*.su') | awk -F '\t' '$3 ~ /dynamic/')
if [ -n "$dyn" ]; then
    bad "functions with dynamic stack use"
    echo "$dyn"
else
    ok "no function with dynamic stack use"
fi

sh tests-host/scripts/fw_size.sh arm-none-eabi-size "$elf"
finish
