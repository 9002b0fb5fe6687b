#!/bin/sh
# The image you flash, on the emulated STM32F407 (docs/f407emu.md):
#  - boot: the clock tree at 168 MHz from the crystal, and on the HSI when the
#    crystal fails (the fault raised, the timers set from the clock that runs);
#  - closed loop: the circle and the ellipse against `omnicaster sim` on the
#    same run (rms within 2 %), each log replayed bit for bit;
#  - every board injection (estop-pulse, estop-race, tick-stall, hse-fail,
#    rx-flood, rx-stall, halt),
#    with what the board must do at its pins (the drivers' enable is the driver
#    board's monostable, retriggered by the tick's pulses on PD4);
#  - a HIL session (HIL_START, HIL_SAMPLEs over USART3, 50 ms host latency):
#    the power stage held off, no watchdog reset;
#  - a watchdog reset, reported at the next boot; a stack overflow caught by
#    the MPU guard (MemManage) in the F407 crash-test image and reported at the
#    next boot; a wrong register write failing the run with its name and PC.
#   check_emu.sh OMNICASTER F407_ELF F407_CRASH_ELF F407_BADREG_ELF
set -u
# shellcheck source=tests-host/scripts/lib.sh
. "$(dirname "$0")/lib.sh"
bin=$1
elf=$2
crash=$3
badreg=$4
scratch

# ---- Boot and the clock tree ------------------------------------------------
out=$("$bin" info --emulate "$elf" 2>&1)
if [ "$(field sysclk_hz "$out")" = 168000000 ] && [ "$(field hclk_hz "$out")" = 168000000 ] &&
    [ "$(field pclk1_hz "$out")" = 42000000 ] && [ "$(field pclk2_hz "$out")" = 84000000 ] &&
    [ "$(field tim_apb1_hz "$out")" = 84000000 ] && [ "$(field tim_apb2_hz "$out")" = 168000000 ] &&
    [ "$(field cpu_hz "$out")" = 168000000 ] && [ "$(field board_faults "$out")" = 0x0 ] &&
    [ "$(field board_fault_names "$out")" = none ] && [ "$(field reset_cause_names "$out")" = power ] && echo "$out" | grep -q "fault_report: none"; then
    ok "clock tree from the crystal: $(echo "$out" | grep '^emu:')"
else
    bad "clock tree from the crystal: $out"
fi
baud=$(field usart3_baud "$out")
if [ -n "$baud" ] && [ "$baud" -ge 459000 ] && [ "$baud" -le 462500 ]; then
    ok "link at $baud baud from USART3's BRR (460800 asked)"
else
    bad "link baud: ${baud:-none}"
fi
out=$("$bin" info --emulate "$elf" --hse fail 2>&1)
bf=$(field board_faults "$out")
if [ "$(field sysclk_hz "$out")" = 168000000 ] && [ -n "$bf" ] && [ $((bf & 1)) -ne 0 ] &&
    [ $((bf & 2)) -eq 0 ] && [ "$(field tim_apb1_hz "$out")" = 84000000 ] &&
    [ "$(field board_fault_names "$out")" = clock-hsi ]; then
    ok "crystal failed: PLL from the HSI, HAL_BOARD_CLOCK_HSI reported: $(echo "$out" | grep '^emu:')"
else
    bad "crystal failed: $out"
fi

# ---- The wrong register write -------------------------------------------------
out=$("$bin" info --emulate "$badreg" 2>&1)
rc=$?
if [ $rc -eq 2 ] && echo "$out" | grep -q "0x40001418" && echo "$out" | grep -q "TIM7" &&
    echo "$out" | grep -q "pc 0x0800"; then
    ok "a write to a register TIM7 does not have fails the run: $(echo "$out" | head -n 1)"
else
    bad "wrong register write (exit $rc): $out"
fi

# ---- Stack overflow: the MPU guard, the record, the report at the next boot ---
out=$("$bin" info --emulate "$crash" 2>&1)
cfsr=$(field cfsr "$out")
mmfar=$(field mmfar "$out")
if echo "$out" | grep -q "exception=4 " && [ -n "$cfsr" ] && [ $((cfsr & 0x10)) -ne 0 ] &&
    [ -n "$mmfar" ] && [ $((mmfar)) -ge $((0x20000000)) ] && [ $((mmfar)) -lt $((0x20000400)) ] &&
    [ "$(field boot_count "$out")" = 2 ]; then
    ok "stack overflow on the emulated F407: MemManage in the guard, reported after the reset: $(echo "$out" | grep '^fault_report')"
else
    bad "stack overflow on the emulated F407: $out"
fi

# ---- The fault record: kept across pin resets until a CLEAR_FAULT -------------
# The crash image's record (MemManage at boot 1) and a watchdog reset's (the
# first boot's tick stalled): each reported on every GET_INFO of two more
# boots (the reset button), with its interlock in STATUS, naming the boot
# that crashed; gone after a CLEAR_FAULT, and after one more reset too.
check_record() { # what image stall kind fault_bit
    out=$("$bin" info --emulate "$2" --stall-tick "$3" --pin-resets 2 --clear-fault yes \
        --status yes 2>&1)
    reports=$(echo "$out" | grep -c "^fault_report: .* kind=$4 .*crashed_boot=1 ")
    held=$(echo "$out" | grep "^status:" | head -n 3 | grep -c "app_faults=.*")
    boots=$(echo "$out" | grep "^info:" | sed -n 's/.* boot_count=\([0-9]*\).*/\1/p' | tr '\n' ' ')
    faults=$(echo "$out" | grep "^status:" | sed -n 's/.*app_faults=\(0x[0-9a-f]*\).*/\1/p' | tr '\n' ' ')
    # The fault bit in the first three STATUS (boots 2, 3, 4), not in the last two.
    i=0
    bits=ok
    for v in $faults; do
        i=$((i + 1))
        if [ $i -le 3 ]; then [ $((v & $5)) -ne 0 ] || bits=bad; else [ $((v & $5)) -eq 0 ] || bits=bad; fi
    done
    if [ "$reports" = 3 ] && [ "$held" = 3 ] && [ "$boots" = "2 3 4 4 5 " ] && [ $i = 5 ] &&
        [ "$bits" = ok ] &&
        echo "$out" | grep -q "^clear_fault: result=0" &&
        [ "$(echo "$out" | grep -c '^fault_report: none')" = 2 ]; then
        ok "$1: reported at boots 2, 3, 4 (two pin resets) with crashed_boot=1, app_faults $faults; cleared for good"
    else
        bad "$1: $out"
    fi
}
check_record "stack overflow record" "$crash" no exception 0x100
check_record "watchdog record" "$elf" yes watchdog 0x200

# ---- Closed loop against the host simulation ---------------------------------
# The F407 tick's budget: the controller's 2000 instructions (docs/step-cost.md,
# held on QEMU by check_pil.sh) plus 300 for what only this board executes in
# the tick, reading six encoder timers and writing the PWM, direction and
# enable pins (245 measured, tests-host/scripts/profile_emu.sh), counted here
# from the tick's exception entry to its return.
f407_budget=${F407_INSN_BUDGET:-2300}
# Homing from just short of the index (350 deg) takes under 0.5 s.
start="--initial-phi 350,350,350"
# The lap starts when the robot has been at rest for 200 ms after homing
# (about 1.1 s: the hold settles the heading first), so 4 s leave it 2.4 s.
for traj in circle ellipse; do
    emu=$("$bin" hil --emulate "$elf" --trajectory $traj --duration 4 $start \
        --out "$tmp/$traj.oclog" 2>&1)
    sim=$("$bin" sim --trajectory $traj --duration 4 --home yes $start 2>&1 | tail -n 1)
    echo "check_emu: emulated: $emu"
    echo "check_emu: host sim: $sim"
    e=$(field rms_pos_mm "$emu")
    s=$(field rms_pos_mm "$sim")
    if [ -n "$e" ] && [ -n "$s" ] &&
        awk -v e="$e" -v s="$s" 'BEGIN { d = e - s; if (d < 0) d = -d; exit !(d <= 0.02 * s) }'; then
        ok "$traj: rms_pos_mm $e on the emulated F407, $s on the host: within 2 %"
    else
        bad "$traj: rms_pos_mm ${e:-none} emulated against ${s:-none} on the host"
    fi
    # The enable's pulses come once a tick: the longest gap between two must stay
    # under the driver board's monostable at its shortest (1.275 ms, docs/board.md).
    gap=$(field enable_gap_max_us "$emu")
    if [ -n "$gap" ] && awk -v g="$gap" 'BEGIN { exit !(g > 500 && g < 1275) }'; then
        ok "$traj: the longest gap between two enable pulses ${gap} us, under the monostable's 1275 us"
    else
        bad "$traj: enable_gap_max_us=${gap:-none} (1275 us at most)"
    fi
    insns=$(field isr_insns_max "$emu")
    if [ -n "$insns" ] && [ "$insns" -gt 100 ] && [ "$insns" -le "$f407_budget" ]; then
        ok "$traj: control tick isr_insns_max=$insns (emulator's count) within $f407_budget"
    else
        bad "$traj: isr_insns_max=${insns:-none} over the F407 tick's $f407_budget"
    fi
    out=$("$bin" replay "$tmp/$traj.oclog" --check 2>&1)
    rc=$?
    steps=$(field steps "$out")
    if [ $rc -eq 0 ] && [ "${steps:-0}" -gt 3000 ] && echo "$out" | grep -q " mismatches=0"; then
        ok "$traj: the emulated board's log replays bit for bit: $out"
    else
        bad "$traj: replay: $out"
    fi
done

# The costliest mode of check_pil.sh on this board: a velocity ramp on every
# axis with a STOP during it.
out=$("$bin" hil --emulate "$elf" --velocity -0.8,0.4,-1.6 --stop-at 1.5 --duration 2 $start \
    --out "$tmp/ramp.oclog" 2>&1)
insns=$(field isr_insns_max "$out")
rep=$("$bin" replay "$tmp/ramp.oclog" --check 2>&1)
gap=$(field enable_gap_max_us "$out")
if [ -n "$insns" ] && [ "$insns" -le "$f407_budget" ] && echo "$rep" | grep -q " mismatches=0" &&
    [ -n "$gap" ] && awk -v g="$gap" 'BEGIN { exit !(g > 500 && g < 1275) }'; then
    ok "ramp with a STOP: isr_insns_max=$insns within $f407_budget, enable_gap_max_us=$gap, $rep"
else
    bad "ramp with a STOP: $out; $rep"
fi

# ---- Injections only a board shows -------------------------------------------
run_inject() {
    inject="--inject $1"
    [ "$1" = none ] && inject=""
    "$bin" hil --emulate "$elf" --velocity 0,0.3,0 $start --duration "$2" $inject \
        --out "$tmp/inject.oclog" 2>&1
}
# A 0.3 ms opening of the e-stop loop between two ticks: the e-stop interrupt
# cuts the drivers and latches, so they stay off (APP_FAULT_ESTOP) after it closes.
out=$(run_inject estop-pulse@0.5 1.5)
echo "check_emu: estop-pulse: $out"
off=$(field motors_off_ms "$out")
af=$(field app_faults "$out")
if [ -n "$off" ] && awk -v t="$off" 'BEGIN { exit !(t >= 0 && t < 0.05) }' &&
    [ "$(field motors_on_again_ms "$out")" = -1.000 ] && [ -n "$af" ] && [ $((af & 0x2)) -ne 0 ]; then
    ok "estop-pulse: drivers off ${off} ms after the loop opened, off for good, APP_FAULT_ESTOP latched"
else
    bad "estop-pulse: $out"
fi
# The e-stop loop opens inside hal_motors_write, N instructions after its entry
# (between its e-stop check and the enable edge, and during the compares'
# writes; the emulator drives PE4 before that instruction): the drivers are off
# at once (the handler forces the zero compares in with an update event), not
# driven on until the next tick (1 ms, measured with the old hal_motors_write).
for n in 10 40 80 120; do
    out=$("$bin" hil --emulate "$elf" --velocity 0,0.3,0 $start --duration 0.7 \
        --inject estop-race@0.5 --race-insn $n --out "$tmp/race.oclog" 2>&1)
    off=$(field motors_off_ms "$out")
    af=$(field app_faults "$out")
    if [ -n "$off" ] && awk -v t="$off" 'BEGIN { exit !(t >= 0 && t < 0.02) }' &&
        [ "$(field motors_on_again_ms "$out")" = -1.000 ] && [ -n "$af" ] && [ $((af & 0x2)) -ne 0 ]; then
        ok "estop-race at instruction $n of hal_motors_write: drivers off ${off} ms after the edge, for good"
    else
        bad "estop-race at instruction $n: $out"
    fi
done
# The control interrupt stops: the watchdog resets the board, the motors stay off,
# and the next boot reports the watchdog.
out=$(run_inject tick-stall@0.5 1.2)
echo "check_emu: tick-stall: $out"
reset=$(field detect_ms "$out")
af=$(field app_faults "$out")
if [ "$(field fault "$out")" = watchdog-reset ] && [ "$(field resets "$out")" = 1 ] &&
    awk -v t="$reset" 'BEGIN { exit !(t > 2 && t < 30) }' &&
    [ "$(field motors_on_again_ms "$out")" = -1.000 ] && [ -n "$af" ] && [ $((af & 0x200)) -ne 0 ]; then
    ok "tick-stall: watchdog reset ${reset} ms after the stall, motors off from $(field motors_off_ms "$out") ms, APP_FAULT_WATCHDOG at the next boot"
else
    bad "tick-stall: $out"
fi
# The dynamic enable: no tick, no pulse, so the driver board's monostable drops
# the drivers within its 1.5 ms, long before the watchdog's reset.
eoff=$(field enable_off_ms "$out")
if [ -n "$eoff" ] && awk -v t="$eoff" 'BEGIN { exit !(t >= 0 && t < 2) }'; then
    ok "tick-stall: the drivers' enable (the monostable) off ${eoff} ms after the stall"
else
    bad "tick-stall: enable_off_ms=${eoff:-none} (2 ms allowed): $out"
fi
# The watchdog's record names where the hung boot was: the hold after homing
# (the host waits for rest before its lap, docs/safety.md), the last tick's
# count, the main loop asleep as the tick stopped.
if [ "$(field report_kind "$out")" = watchdog ] && [ "$(field report_crashed_boot "$out")" = 1 ] &&
    [ "$(field report_tick_mode "$out")" = hold ] && [ "$(field report_main_stage "$out")" = asleep ] &&
    [ "$(field report_tick_step "$out")" -gt 400 ]; then
    ok "tick-stall: the watchdog record: boot 1, mode hold, tick $(field report_tick_step "$out"), main loop asleep"
else
    bad "tick-stall: the watchdog record: $out"
fi
out=$("$bin" replay "$tmp/inject.oclog" --check 2>&1)
if echo "$out" | grep -q " mismatches=0" && echo "$out" | grep -q "boots=1"; then
    ok "tick-stall: the log across the reset replays: $out"
else
    bad "tick-stall: replay: $out"
fi
# A slow LSI makes the watchdog slower, never absent.
out=$("$bin" hil --emulate "$elf" --velocity 0,0.3,0 $start --duration 1.2 --lsi-hz 17000 \
    --inject tick-stall@0.5 --out "$tmp/inject.oclog" 2>&1)
slow=$(field detect_ms "$out")
if [ "$(field fault "$out")" = watchdog-reset ] && awk -v a="$reset" -v b="$slow" 'BEGIN { exit !(b > a) }'; then
    ok "tick-stall at LSI 17 kHz: reset after $slow ms (32 kHz: $reset ms)"
else
    bad "tick-stall at LSI 17 kHz: $out"
fi
# The crystal never starts: the image runs on the HSI's PLL, says so, and
# moves as it does on the crystal (the same 168 MHz, the timers set from it).
base=$(run_inject none 1.5)
out=$(run_inject hse-fail 1.5)
echo "check_emu: hse-fail: $out"
af=$(field app_faults "$out")
rms=$(field rms_pos_mm "$out")
rms0=$(field rms_pos_mm "$base")
if [ -n "$af" ] && [ $((af & 0x10000)) -ne 0 ] && [ -n "$rms" ] && [ -n "$rms0" ] &&
    awk -v r="$rms" -v b="$rms0" 'BEGIN { d = r - b; if (d < 0) d = -d; exit !(d <= 0.02 * b) }'; then
    ok "hse-fail: APP_FAULT_CLOCK raised, rms_pos_mm=$rms on the HSI ($rms0 on the crystal)"
else
    bad "hse-fail: $out (on the crystal: $base)"
fi
# A second of random bytes at full baud: no crash, no motion lost beyond a stop.
out=$(run_inject rx-flood@0.5 2)
echo "check_emu: rx-flood: $out"
fw=$(field fw_rx_overruns "$out")
# Every frame starts with a delimiter (protocol v2), so the heartbeats come
# through the noise whole: no link loss (before v2 they drowned in it).
if [ -n "$(field rms_pos_mm "$out")" ] && [ "$(field resets "$out")" = 0 ] && [ -n "$fw" ] &&
    [ "$fw" = "$(field rx_overruns "$out")" ] && [ "$(field fault "$out")" = none ]; then
    ok "rx-flood: the board kept running (no reset), the heartbeats came through: fault=none; STATUS rx_overruns=$fw, the emulator's ORE count $(field rx_overruns "$out")"
else
    bad "rx-flood: $out"
fi
# The main loop stalls for 15 ms while the link is flooded: the DMA ring (512
# bytes, 11 ms at full rate) is overtaken with no read between, and counted.
# (LSI 17 kHz: the watchdog's 22 ms outlast the stall.)
out=$("$bin" hil --emulate "$elf" --velocity 0,0.3,0 $start --duration 2 --lsi-hz 17000 \
    --inject rx-stall@0.5 --out "$tmp/inject.oclog" 2>&1)
echo "check_emu: rx-stall: $out"
fw=$(field fw_rx_overruns "$out")
if [ "$(field resets "$out")" = 0 ] && [ -n "$fw" ] && [ "$fw" -ge 1 ] &&
    [ "$(field ticks_missing "$out")" = 0 ]; then
    ok "rx-stall: the ring overtaken while the main loop stood 15 ms: STATUS rx_overruns=$fw"
else
    bad "rx-stall: $out"
fi
# A debugger halt of 50 ms.
out=$(run_inject halt@0.5 1.5)
echo "check_emu: halt: $out"
eoff=$(field enable_off_ms "$out")
if [ -n "$(field rms_pos_mm "$out")" ] && [ "$(field resets "$out")" = 0 ] && [ -n "$eoff" ] &&
    awk -v t="$eoff" 'BEGIN { exit !(t >= 0 && t < 2) }'; then
    ok "halt: no watchdog reset while halted (DBGMCU freeze); the drivers' enable off ${eoff} ms after the halt (the monostable, no more pulses)"
else
    bad "halt: enable_off_ms=${eoff:-none} (2 ms allowed): $out"
fi

# ---- HIL mode on the emulated board: the power stage held off ----------------
# HIL_START and HIL_SAMPLEs over USART3, 50 ms of host latency on every frame
# (a USB-serial adapter's): the steps compute duties (max_duty), but the board
# never pulses the enable, every compare stays zero, and the watchdog waits.
out=$("$bin" hil --emulate "$elf" --samples yes --velocity 0,0.3,0 --duration 0.04 \
    --host-latency-ms 50 --out "$tmp/samples.oclog" 2>&1)
echo "check_emu: HIL session: $out"
md=$(field max_duty "$out")
if [ "$(field steps "$out")" = 40 ] && [ "$(field resets "$out")" = 0 ] &&
    [ "$(field hil_enable_edges "$out")" = 0 ] && [ "$(field hil_enable_on "$out")" = 0 ] &&
    [ "$(field hil_compare_on "$out")" = 0 ] && [ "${out#*hil_pin_checks=}" != "$out" ] &&
    [ "$(field hil_pin_checks "$out")" -gt 40 ] && [ -n "$md" ] &&
    awk -v d="$md" 'BEGIN { exit !(d > 0) }'; then
    ok "HIL session, 50 ms host latency: 40 samples, no reset, max_duty=$md computed, the enable never pulsed and every compare zero at $(field hil_pin_checks "$out") checks"
else
    bad "HIL session: $out"
fi

# A host whose frames come 150 ms late, but every 20 ms: the board homes and
# follows; the link monitor sees the gaps between frames, not their age.
out=$("$bin" hil --emulate "$elf" --velocity 0,0.3,0 $start --duration 1.5 --host-latency-ms 150 \
    --out "$tmp/latency.oclog" 2>&1)
if [ "$(field fault "$out")" = none ] && [ -n "$(field rms_pos_mm "$out")" ]; then
    ok "host latency 150 ms: homed and ran, fault=none (rms_pos_mm=$(field rms_pos_mm "$out"))"
else
    bad "host latency 150 ms: $out"
fi

# ---- Bad invocations: exit 2, one line naming the problem -------------------
expect_bad "a missing image" "none.elf" "$bin" hil --emulate "$tmp/none.elf" --trajectory circle \
    --out "$tmp/x.oclog"
printf 'not an elf' >"$tmp/bad.elf"
expect_bad "not an ELF" "bad.elf: not an ELF" "$bin" info --emulate "$tmp/bad.elf"
expect_bad "--home no" "always homes" "$bin" hil --emulate "$elf" --trajectory circle --home no \
    --out "$tmp/x.oclog"
expect_bad "--inject nan" "needs HIL samples" "$bin" hil --emulate "$elf" --trajectory circle \
    --inject nan@1 --out "$tmp/x.oclog"
expect_bad "a board injection on QEMU" "need --emulate" "$bin" hil --qemu "$elf" \
    --trajectory circle --inject halt@1 --out "$tmp/x.oclog"
expect_bad "--lsi-hz out of range" "17000 to 47000" "$bin" hil --emulate "$elf" \
    --trajectory circle --lsi-hz 50000 --out "$tmp/x.oclog"
expect_bad "info --lsi-hz out of range" "17000 to 47000" "$bin" info --emulate "$elf" --lsi-hz 5
expect_bad "--profile on QEMU" "need --emulate" "$bin" hil --qemu "$elf" --trajectory circle \
    --profile "$tmp/p" --out "$tmp/x.oclog"
expect_bad "--samples on QEMU" "needs --emulate" "$bin" hil --qemu "$elf" --trajectory circle \
    --samples yes --out "$tmp/x.oclog"

finish "check_emu: all $lib_checks checks passed"
