#!/bin/sh
# Processor in the loop and log replay (issue 5):
#  - every golden log in tests-host/logs/ replays with zero mismatches;
#  - one short closed loop of the firmware in QEMU, its log replayed bit-exactly,
#    its step cost within the instruction budget;
#  - truncated, damaged, foreign and empty logs: exit 2 with the byte offset;
#  - bad hil invocations end with exit 2, never a hang; record from a file.
#   check_pil.sh OMNICASTER QEMU_ELF
set -u
# shellcheck source=tests-host/scripts/lib.sh
. "$(dirname "$0")/lib.sh"
bin=$1
elf=$2
# The budget: at most 2000 instructions a step with the default robot
# (docs/step-cost.md), in the circle below and in the costliest modes after it.
budget=${PIL_INSN_BUDGET:-2000}
scratch

n=0
for log in tests-host/logs/*.oclog; do
    out=$("$bin" replay "$log" --check 2>&1)
    rc=$?
    steps=$(field steps "$out")
    if [ $rc -eq 0 ] && [ "${steps:-0}" -gt 0 ] && [ "$(field mismatches "$out")" = 0 ]; then
        ok "golden $(basename "$log"): $out"
        n=$((n + 1))
    else
        bad "golden $(basename "$log"): $out (exit $rc)"
    fi
done
[ $n -ge 4 ] || bad "only $n golden logs in tests-host/logs/"

# A short closed loop in QEMU.
res=$("$bin" hil --qemu "$elf" --trajectory circle --duration 1 --out "$tmp/short.oclog" 2>&1)
echo "check_pil: $res"
rms=$(field rms_pos_mm "$res")
insns=$(field isr_insns_max "$res")
mean=$(field isr_insns_mean "$res")
if holds "r < 0.5" r="$rms"; then
    ok "QEMU circle 1 s rms_pos_mm=$rms below 0.5"
else
    bad "QEMU circle: $res"
fi
if holds "i > 100 && i <= $budget" i="$insns"; then
    ok "step cost isr_insns_max=$insns isr_insns_mean=$mean within $budget instructions"
else
    bad "step cost isr_insns_max=${insns:-none} over the budget of $budget instructions"
fi
out=$("$bin" replay "$tmp/short.oclog" --check 2>&1) && echo "$out" | grep -q "steps=1000 mismatches=0" &&
    ok "fresh log replays: $out" || bad "fresh log replay: $out"

# The budget holds in the modes with the costliest steps (docs/step-cost.md):
# velocity ramps on every axis, a STOP taken during one, an index pulse in a
# ramp, the three steering index pulses and a STOP in one step (step 167 of
# the casters started at 5, 3.52 and 4.3 degrees), homing with a caster still
# unknown. Each log replays bit-exactly. The ramps are the fastest the board
# takes in their directions (ctl_velocity_check: -1,0.5,-2 and 1,1,2 ask a drive
# for more than its speed limit and are refused, OVER_SPEED, below).
for mode in "--velocity -0.8,0.4,-1.6 --stop-at 1.5 --duration 2" \
    "--velocity 0.6,0.6,1.4 --stop-at 0.5 --duration 1" \
    "--velocity -1,-0.002,-0.5 --stop-at 1.2 --duration 1.3" \
    "--velocity 0,-0.3,0 --initial-phi 5,3.52,4.3 --stop-at 0.167 --duration 0.3" \
    "--trajectory ellipse --home yes --initial-phi -3,-3,-20 --duration 0.5"; do
    # shellcheck disable=SC2086
    res=$("$bin" hil --qemu "$elf" $mode --out "$tmp/mode.oclog" 2>&1)
    insns=$(field isr_insns_max "$res")
    rep=$("$bin" replay "$tmp/mode.oclog" --check 2>&1)
    if holds "i > 100 && i <= $budget" i="$insns" && [ "$(field mismatches "$rep")" = 0 ]; then
        ok "hil $mode: isr_insns_max=$insns within $budget, $rep"
    else
        bad "hil $mode: isr_insns_max=${insns:-none} (budget $budget), $rep: $res"
    fi
done

# The firmware in QEMU drives the MuJoCo robot (issue 8) too.
res=$("$bin" hil --qemu "$elf" --plant mujoco --trajectory circle --duration 1 --out "$tmp/mj.oclog" 2>&1)
rms=$(field rms_pos_mm "$res")
if holds "r < 3" r="$rms" &&
    "$bin" replay "$tmp/mj.oclog" --check >/dev/null 2>&1; then
    ok "QEMU firmware on the MuJoCo plant, circle 1 s: rms_pos_mm=$rms, replayed bit-exactly"
else
    bad "QEMU firmware on the MuJoCo plant: $res"
fi

# Damaged logs: exit 2, the byte offset named, never a crash.
size=$(wc -c <"$tmp/short.oclog")
head -c $((size - 57)) "$tmp/short.oclog" >"$tmp/cut.oclog"
out=$("$bin" replay "$tmp/cut.oclog" 2>&1)
rc=$?
[ $rc -eq 2 ] && echo "$out" | grep -q "byte [0-9]*: record cut short" && echo "$out" | grep -q "steps=999" &&
    ok "truncated log: exit 2, prefix of 999 steps replayed" || bad "truncated log (exit $rc): $out"
cp "$tmp/short.oclog" "$tmp/flip.oclog"
printf '\377' | dd of="$tmp/flip.oclog" bs=1 seek=5000 conv=notrunc 2>/dev/null
out=$("$bin" replay "$tmp/flip.oclog" 2>&1)
rc=$?
[ $rc -eq 2 ] && echo "$out" | grep -q "byte [0-9]*: record checksum wrong" &&
    ok "damaged record: exit 2" || bad "damaged record (exit $rc): $out"
cp "$tmp/short.oclog" "$tmp/head.oclog"
printf '\001' | dd of="$tmp/head.oclog" bs=1 seek=13 conv=notrunc 2>/dev/null
out=$("$bin" replay "$tmp/head.oclog" 2>&1)
rc=$?
[ $rc -eq 2 ] && echo "$out" | grep -q "byte 60: header checksum" &&
    ok "damaged header: exit 2" || bad "damaged header (exit $rc): $out"
for f in README.md /dev/null; do
    out=$("$bin" replay "$f" 2>&1)
    rc=$?
    [ $rc -eq 2 ] && echo "$out" | grep -q "byte 0: not an .oclog" &&
        ok "foreign file $f: exit 2" || bad "foreign file $f (exit $rc): $out"
done
head -c 4000 /dev/urandom >"$tmp/noise.oclog"
"$bin" replay "$tmp/noise.oclog" >/dev/null 2>&1
rc=$?
[ $rc -eq 2 ] && ok "random bytes: exit 2" || bad "random bytes: exit $rc"

# Bad invocations: exit 2, and no hang (each bounded by timeout).
t0=$(date +%s)
for args in "--qemu /nonexistent.elf --trajectory circle --out $tmp/x.oclog" \
    "--qemu README.md --trajectory circle --out $tmp/x.oclog" \
    "--qemu $elf --trajectory square --out $tmp/x.oclog" \
    "--qemu $elf --trajectory circle" \
    "--qemu $elf --velocity 0.3,x --out $tmp/x.oclog" \
    "--qemu $elf --trajectory circle --home maybe --out $tmp/x.oclog" \
    "--qemu $elf --trajectory circle --initial-phi 1,2 --out $tmp/x.oclog" \
    "--device /nonexistent/tty --trajectory circle --out $tmp/x.oclog"; do
    # shellcheck disable=SC2086
    out=$(timeout 60 "$bin" hil $args 2>&1)
    rc=$?
    [ $rc -eq 2 ] && ok "hil $args: exit 2: $(echo "$out" | head -n 1)" || bad "hil $args: exit $rc: $out"
done
echo "check_pil: bad invocations took $(($(date +%s) - t0)) s"

# record from a "device" that is a file holding two frames of protocol 2
# (STATUS, ACK; each with its leading delimiter) and garbage.
printf '\000\066\002\202\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\001\065\021\000\000\011\002\200\002\002\007\003\003\011\001\001\003\110\023\000garbage\000' >"$tmp/dev"
out=$("$bin" record --device "$tmp/dev" --out "$tmp/rec.oclog" 2>&1)
rc=$?
[ $rc -eq 0 ] && echo "$out" | grep -q "frames=2 " && ok "record: $out" || bad "record (exit $rc): $out"
out=$("$bin" replay "$tmp/rec.oclog" 2>&1)
echo "$out" | grep -q "steps=0 mismatches=0 frames=2" && ok "recorded stream: $out" || bad "recorded stream: $out"

# A board that refuses: each refusal on stderr with its reason, then exit 2
# (before: a refused velocity printed no error, fault=none, and exit 0).
out=$(timeout 60 "$bin" hil --qemu "$elf" --velocity 1,1,2 --duration 0.2 --out "$tmp/r.oclog" 2>&1)
rc=$?
if [ $rc -eq 2 ] && echo "$out" | grep -q "^refused: COMMAND VELOCITY: OVER_SPEED (result BAD_VALUE" &&
    echo "$out" | grep -q "hil: the board refused 1 frame" && ! echo "$out" | grep -q "^result:"; then
    ok "hil against a board that refuses: exit 2, $(echo "$out" | head -n 1)"
else
    bad "hil against a board that refuses (exit $rc): $out"
fi
# Write errors: one line, exit 2, for the log, the CSV and a recording.
for args in "--out /dev/full" "--out $tmp/w.oclog --csv /dev/full"; do
    # shellcheck disable=SC2086
    out=$(timeout 60 "$bin" hil --qemu "$elf" --velocity 0.5,0,0 --duration 0.2 $args 2>&1)
    rc=$?
    if [ $rc -eq 2 ] && [ "$(echo "$out" | wc -l)" -eq 1 ] && echo "$out" | grep -q "write failed"; then
        ok "hil $args: exit 2: $out"
    else
        bad "hil $args (exit $rc): $out"
    fi
done
out=$("$bin" record --device "$tmp/dev" --out /dev/full 2>&1)
rc=$?
if [ $rc -eq 2 ] && [ "$(echo "$out" | wc -l)" -eq 1 ] && echo "$out" | grep -q "/dev/full: write failed"; then
    ok "record --out /dev/full: exit 2: $out"
else
    bad "record --out /dev/full (exit $rc): $out"
fi
finish
