#!/bin/sh
# The cross-compiled dynamics/ and control/ objects must call no soft-double
# routine (__aeabi_d*, __aeabi_[fil]2d, ...) and no libm or libc function:
# every undefined symbol must be one of the libraries' own, except the four
# that GCC may emit for struct copies even when freestanding (memcpy, memmove,
# memset, memcmp), which the firmware provides itself.
# Arguments: NM OBJECT...
set -u
nm_tool=$1
shift
[ "$#" -gt 0 ] || { echo "check_target_objects: no objects" >&2; exit 1; }
defined=$("$nm_tool" --defined-only "$@" | awk 'NF == 3 {print $3}' | sort -u)
undefined=$("$nm_tool" --undefined-only "$@" | awk 'NF >= 2 {print $NF}' | sort -u)
bad=""
for sym in $undefined; do
    case "$sym" in memcpy | memmove | memset | memcmp) continue ;; esac
    if ! echo "$defined" | grep -qx "$sym"; then
        bad="$bad $sym"
    fi
done
if [ -n "$bad" ]; then
    echo "check_target_objects: external symbols referenced:$bad" >&2
    exit 1
fi
doubles=$("$nm_tool" "$@" | grep -E '__aeabi_(d|.2d|d2)' || true)
if [ -n "$doubles" ]; then
    echo "check_target_objects: soft-double routines: $doubles" >&2
    exit 1
fi
echo "target objects: $# files, no external symbol, no soft-double"
