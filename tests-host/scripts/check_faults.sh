#!/bin/sh
# Fault injection (issues 6 and 16, docs/safety.md): every kind on the
# simulated robot, its detection time and the time until every duty is zero,
# against the targets, at 500 Hz, 1 kHz and 10 kHz for the kinds of issue 16;
# clean runs with encoder noise raise nothing (paths, velocity starts, stops,
# three rates, realistic motors); link loss, e-stop and the kinds of issue 16
# also through the firmware in QEMU, replayed bit-exactly.
#   check_faults.sh OMNICASTER QEMU_ELF
set -u
# shellcheck source=tests-host/scripts/lib.sh
. "$(dirname "$0")/lib.sh"
bin=$1
elf=$2
scratch

# NAME | sim arguments | expected fault | awk condition on detect (d) and zero_duty (z), ms
cat >"$tmp/cases" <<'CASES'
encoder-glitch|--trajectory circle --duration 8 --inject encoder-glitch@5|encoder-glitch|d >= 0 && d <= 2 && z >= 0 && z - d <= 5
encoder-stuck|--trajectory circle --duration 8 --inject encoder-stuck@5|encoder-stuck|d >= 0 && d <= 50 && z >= 0 && z - d <= 5
link-loss|--trajectory circle --duration 8 --inject link-loss@5|link-loss|d >= 0 && d <= 101 && z > d && z <= 1000
estop|--trajectory circle --duration 8 --inject estop@5|estop|d >= 0 && d <= 1 && z >= 0 && z - d <= 5
motor-stall|--trajectory circle --duration 8 --inject motor-stall@5|motor-stall|d >= 0 && d <= 100 && z >= 0 && z - d <= 5
nan|--trajectory circle --duration 8 --inject nan@5|nan|d >= 0 && d <= 2 && z >= 0 && z - d <= 5
encoders-frozen|--trajectory circle --duration 8 --inject encoders-frozen@5|encoders-frozen|d >= 0 && d <= 100 && z >= 0 && z - d <= 5
obstacle|--trajectory circle --duration 8 --inject obstacle@5|obstacle|d >= 0 && d <= 100 && z >= 0 && z - d <= 5
count-loss|--trajectory circle --duration 8 --inject count-loss@5|count-loss|d >= 0 && d <= 6800 && z > d && z <= d + 1000
open-lead|--trajectory circle --duration 8 --inject open-lead@5|following-error|d >= 0 && d <= 1000 && z > d && z <= d + 1000
link-loss_500|--trajectory circle --duration 7 --rate 500 --inject link-loss@5|link-loss|d >= 0 && d <= 102 && z > d && z <= 1000
link-loss_10k|--trajectory circle --duration 7 --rate 10000 --inject link-loss@5|link-loss|d >= 0 && d <= 101 && z > d && z <= 1000
encoders-frozen_500|--trajectory circle --duration 7 --rate 500 --inject encoders-frozen@5|encoders-frozen|d >= 0 && d <= 100 && z - d <= 5
encoders-frozen_10k|--trajectory circle --duration 7 --rate 10000 --inject encoders-frozen@5|encoders-frozen|d >= 0 && d <= 100 && z - d <= 5
motor-stall_500|--trajectory circle --duration 7 --rate 500 --inject motor-stall@5|motor-stall|d >= 0 && d <= 100 && z - d <= 5
motor-stall_10k|--trajectory circle --duration 7 --rate 10000 --inject motor-stall@5|motor-stall|d >= 0 && d <= 100 && z - d <= 5
obstacle_500|--trajectory circle --duration 7 --rate 500 --inject obstacle@5|obstacle|d >= 0 && d <= 100 && z - d <= 5
obstacle_10k|--trajectory circle --duration 7 --rate 10000 --inject obstacle@5|obstacle|d >= 0 && d <= 100 && z - d <= 5
count-loss_500|--trajectory circle --duration 7 --rate 500 --inject count-loss@5|count-loss|d >= 0 && d <= 6800 && z > d
count-loss_10k|--trajectory circle --duration 7 --rate 10000 --inject count-loss@5|count-loss|d >= 0 && d <= 6800 && z > d
obstacle_velocity|--velocity 0,0.3,0 --duration 4 --inject obstacle@2|obstacle|d >= 0 && d <= 100 && z - d <= 5
encoders-frozen_velocity|--velocity 0,0.3,0 --duration 4 --inject encoders-frozen@2|encoders-frozen|d >= 0 && d <= 100 && z - d <= 5
CASES

# Clean runs raise nothing: circle and ellipse, velocity starts (across the
# casters' trail too), reversals of the caster, a turn and stops, with +-2
# counts of noise at 500 Hz, 1 kHz and 10 kHz (laps at 10 kHz cut to 15 s),
# and the realistic motors.
for rate in 500 1000 10000; do
    lap=""
    [ "$rate" = 10000 ] && lap="--duration 15"
    for run in "circle:--trajectory circle $lap" "ellipse:--trajectory ellipse $lap" \
        "v0-0.6:--velocity 0,-0.6,0 --duration 5" "v0.5:--velocity 0.5,0,0 --duration 5" \
        "vturn:--velocity -0.3,-0.3,1 --duration 5" "vstop:--velocity 0,0.6,0 --stop-at 3 --duration 5" \
        "pathstop:--trajectory circle --stop-at 5 --duration 7"; do
        echo "clean_${run%%:*}_$rate|${run#*:} --rate $rate --encoder-noise 2|none|d == -1 && z == -1"
    done
done >>"$tmp/cases"
echo "clean_realistic_circle|--trajectory circle --params docs/examples/realistic-motors.params --encoder-noise 2|none|d == -1 && z == -1" >>"$tmp/cases"
echo "clean_realistic_velocity|--velocity 0.5,0,0 --duration 5 --params docs/examples/realistic-motors.params --encoder-noise 2|none|d == -1 && z == -1" >>"$tmp/cases"

# Two at a time (the machine's cores).
n=0
while IFS='|' read -r name args want cond; do
    # shellcheck disable=SC2086
    "$bin" sim $args >"$tmp/$name.out" 2>&1 &
    n=$((n + 1))
    [ $((n % 2)) -eq 0 ] && wait
done <"$tmp/cases"
wait

judge() {
    name=$1
    want=$2
    cond=$3
    line=$(grep '^result:' "$tmp/$name.out" | tail -n 1)
    fault=$(field fault "$line")
    d=$(field detect_ms "$line")
    z=$(field zero_duty_ms "$line")
    if [ "$fault" = "$want" ] && holds "$cond" d="$d" z="$z"; then
        ok "$name: fault=$fault detect_ms=$d zero_duty_ms=$z"
    else
        bad "$name (want fault=$want, $cond): $(cat "$tmp/$name.out")"
    fi
}
while IFS='|' read -r name args want cond; do
    judge "$name" "$want" "$cond"
done <"$tmp/cases"

# The firmware in QEMU: link loss (the host stops its heartbeats) and e-stop.
"$bin" hil --qemu "$elf" --trajectory circle --duration 2 --inject link-loss@0.5 \
    --out "$tmp/link.oclog" >"$tmp/qemu-link-loss.out" 2>&1
judge qemu-link-loss link-loss "d >= 0 && d <= 101 && z > d && z <= 1000"
"$bin" hil --qemu "$elf" --trajectory circle --duration 1 --inject estop@0.5 \
    --out "$tmp/estop.oclog" >"$tmp/qemu-estop.out" 2>&1
judge qemu-estop estop "d >= 0 && d <= 1 && z >= 0 && z - d <= 5"
# The new kinds through the firmware in QEMU, at 5 s as on the host: the same
# detection to the millisecond, and each log replays bit for bit.
for kind in encoders-frozen motor-stall obstacle count-loss; do
    "$bin" hil --qemu "$elf" --trajectory circle --duration 5.5 --inject "$kind@5" \
        --out "$tmp/$kind.oclog" >"$tmp/qemu-$kind.out" 2>&1 &
done
wait
judge qemu-encoders-frozen encoders-frozen "d >= 0 && d <= 100 && z - d <= 5"
judge qemu-motor-stall motor-stall "d >= 0 && d <= 100 && z - d <= 5"
judge qemu-obstacle obstacle "d >= 0 && d <= 100 && z - d <= 5"
judge qemu-count-loss count-loss "d >= 0 && d <= 500 && z > d"
for log in link estop encoders-frozen motor-stall obstacle count-loss; do
    out=$("$bin" replay "$tmp/$log.oclog" --check 2>&1)
    if [ "$(field mismatches "$out")" = 0 ]; then
        ok "replay of the QEMU $log run: $out"
    else
        bad "replay of the QEMU $log run: $out"
    fi
done
# A stack overflow at the first boot (the crash-test image): the MPU guard
# traps it (MemManage, MSTKERR), the record survives the reset in .noinit and
# is reported at the next boot; the normal image reports none.
crash=${elf%.elf}-crashtest.elf
out=$("$bin" info --qemu "$crash" 2>&1)
cfsr=$(field cfsr "$out")
mmfar=$(field mmfar "$out")
if [ "$(field exception "$out")" = 4 ] && [ -n "$cfsr" ] && [ $((cfsr & 0x10)) -ne 0 ] &&
    [ $((mmfar)) -ge $((0x20000000)) ] && [ $((mmfar)) -lt $((0x20000400)) ]; then
    ok "stack overflow in QEMU: $(echo "$out" | tail -n 1)"
else
    bad "stack overflow in QEMU: $out"
fi
out=$("$bin" info --qemu "$elf" 2>&1)
if echo "$out" | grep -q "fault_report: none" && [ "$(field boot_count "$out")" = 1 ]; then
    ok "normal boot in QEMU reports no fault"
else
    bad "normal boot in QEMU: $out"
fi
finish
