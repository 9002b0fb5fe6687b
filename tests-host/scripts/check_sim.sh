#!/bin/sh
# Closed-loop acceptance of the controller against the simulated robot
# (issue 3): the numbers in README.md come from these runs.
# Argument: the omnicaster binary (the optimized one: these are long runs).
set -u
# shellcheck source=tests-host/scripts/lib.sh
. "$(dirname "$0")/lib.sh"
bin=$1
scratch

# value NAME KEY: the value of KEY= in NAME's last two lines
value() {
    field "$2" "$(tail -n 2 "$tmp/$1")"
}

# check NAME EXPR [FAULT]: the run ended with fault FAULT (default none) and
# EXPR holds, an awk expression over rms, max, head, duty, sat, final,
# speed, steer (final true speed and steering rate), mode (final mode),
# homing (seconds it took), phi_err (steering error right after it) and
# vx, vy, w (the final true body velocity)
check() {
    name=$1
    expr=$2
    want_fault=${3:-none}
    line=$(tail -n 1 "$tmp/$name")
    if awk -v rms="$(value "$name" rms_pos_mm)" -v max="$(value "$name" max_pos_mm)" \
        -v head="$(value "$name" rms_heading_mrad)" -v duty="$(value "$name" max_duty)" \
        -v sat="$(value "$name" saturated_steps)" -v final="$(value "$name" final_pos_mm)" \
        -v fault="$(value "$name" fault)" -v speed="$(value "$name" final_speed_m_s)" \
        -v steer="$(value "$name" final_steer_rate_rad_s)" -v mode="$(value "$name" final_mode)" \
        -v homing="$(value "$name" homing_s)" -v phi_err="$(value "$name" homing_phi_err_rad)" \
        -v vx="$(value "$name" final_vx)" -v vy="$(value "$name" final_vy)" -v w="$(value "$name" final_w)" \
        -v want_fault="$want_fault" "BEGIN { exit !(fault == want_fault && ($expr)) }"; then
        ok "$name: $line"
    else
        bad "$name (want $expr): $(cat "$tmp/$name")"
    fi
}

heavy=docs/examples/heavy-wheels.params

spawn circle "$bin" sim --trajectory circle
spawn ellipse "$bin" sim --trajectory ellipse
wait
check circle "rms <= 1 && max <= 3 && head <= 2"
check ellipse "rms <= 2 && max <= 5"

spawn heavy_full "$bin" sim --trajectory ellipse --params "$heavy"
spawn heavy_platform "$bin" sim --trajectory ellipse --params "$heavy" --model platform
wait
check heavy_full "rms <= 2"
check heavy_platform "rms <= 10"
ratio=$(awk -v p="$(value heavy_platform rms_pos_mm)" -v f="$(value heavy_full rms_pos_mm)" 'BEGIN { printf "%.2f", p / f }')
verdict "heavy wheels: platform-only rms / full rms = $ratio (want >= 5)" holds "r >= 5" r="$ratio"

for rate in 500 2000; do spawn "rate_$rate" "$bin" sim --trajectory circle --rate "$rate"; done
wait
for rate in 5000 10000; do spawn "rate_$rate" "$bin" sim --trajectory circle --rate "$rate"; done
wait
for rate in 500 2000 5000 10000; do check "rate_$rate" "rms <= 1 && max <= 3 && head <= 2"; done

spawn mass_0.8 "$bin" sim --trajectory ellipse --mass-scale 0.8
spawn mass_1.2 "$bin" sim --trajectory ellipse --mass-scale 1.2
wait
check mass_0.8 "rms <= 3 && max <= 8"
check mass_1.2 "rms <= 3 && max <= 8"

# Four times faster than the motors can go: the command is scaled within the
# duty limit, the robot falls behind, and the following error (over 20 mm for
# 100 ms, docs/safety.md) comes before 2 s of persistent saturation would: a
# controlled stop, then the motors off (mode idle) at rest.
spawn saturation "$bin" sim --trajectory circle --period 15 --duration 40
# A velocity setpoint beyond the motors, (1, 1, 2), no longer reaches the
# controller: it is refused before the run (OVER_SPEED through the inverse
# kinematics, check_cli.sh), so no steady velocity the board takes saturates.
wait
check saturation "sat > 1000 && duty <= 0.95 && speed < 0.01 && mode == \"idle\"" following-error

# A stop mid-lap: decelerates along the path, then holds (mode hold) at rest
# with the steering still; realistic motors (rotor inertia, gear friction).
spawn stop "$bin" sim --trajectory circle --stop-at 20 --duration 30
spawn realistic "$bin" sim --trajectory circle --params docs/examples/realistic-motors.params
wait
check stop "max <= 3 && final <= 0.1 && speed <= 1e-4 && steer <= 1e-3 && mode == \"hold\""
check realistic "rms <= 1 && max <= 3 && head <= 2"

# Homing from steering angles the controller does not know: every caster
# crosses its index, each angle is then right to one count (3.1e-5 rad), and
# a short stretch of the path follows. The path starts with the casters where
# homing left them, not trailing, so the first metre carries the transient of
# their swivel (up to 6.7 mm measured from (0, 0, 0) deg).
spawn home_a "$bin" sim --trajectory circle --home yes --initial-phi 0,0,0 --duration 10
spawn home_b "$bin" sim --trajectory circle --home yes --initial-phi 40,200,298 --duration 10
wait
spawn home_c "$bin" sim --trajectory ellipse --home yes --initial-phi 120,240,0 --duration 10
spawn home_d "$bin" sim --trajectory ellipse --home yes --initial-phi 45,135,225 --duration 10
wait
# From here caster 3 is still unknown after casters 1 and 2: the translation circle homes it.
spawn home_e "$bin" sim --trajectory circle --home yes --initial-phi 270,90,180 --duration 10
wait
for h in home_a home_b home_c home_d home_e; do
    check "$h" "homing <= 30 && phi_err <= 3.1e-5 && max <= 10"
done

# Velocity setpoints: along the casters' direction; one that makes them swivel
# (realistic motors: see docs/control.md for the frictionless case); and a
# stop from a velocity setpoint, which must end at rest in HOLD.
spawn vel_aligned "$bin" sim --velocity 0,0.3,0 --duration 6
spawn vel_turn "$bin" sim --velocity 0.3,0.2,0.5 --duration 6 --params docs/examples/realistic-motors.params
wait
spawn vel_stop "$bin" sim --velocity 0.3,0.2,0.5 --duration 8 --stop-at 4
wait
check vel_aligned "max <= 3 && vy > 0.299 && vy < 0.301 && vx * vx < 1e-6 && w * w < 1e-6"
check vel_turn "max <= 5 && (vx - 0.3) ^ 2 < 1e-5 && (vy - 0.2) ^ 2 < 1e-5 && (w - 0.5) ^ 2 < 1e-5"
check vel_stop "speed <= 1e-4 && mode == \"hold\""

finish "sim: $lib_checks closed-loop checks passed"
