#!/bin/sh
# make run (until the QEMU processor-in-the-loop run lands): what the model
# says about the default robot, from the host command line.
# Argument: the omnicaster binary.
set -eu
bin=$1
out=build/run
mkdir -p "$out"
echo "== inertia and forces along the circle pose, steering (90, 90, 90) deg, vy = 0.5 m/s"
printf 'phi1,phi2,phi3,vx,vy,w,dvx,dvy,dw\n1.5707963,1.5707963,1.5707963,0,0.5,0.1,0,0.1,0.05\n' |
    "$bin" dynamics | tee "$out/dynamics.csv" |
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) name[i] = $i; next }
             { for (i = 1; i <= NF; i++) printf "  %-11s %s\n", name[i], $i }'
for phi in 0,0,0 45,45,45 240,120,0 60,135,315; do
    "$bin" impulse --phi "$phi" >"$out/impulse_$(echo "$phi" | tr , _).csv"
    awk -F, -v phi="$phi" 'NR > 1 { if (min == "" || $2 < min) min = $2; if ($2 > max) max = $2 }
        END { printf "== impulse at steering (%s) deg, e = 0.8, 1 m/s: %.4f .. %.4f N s\n", phi, min, max }' \
        "$out/impulse_$(echo "$phi" | tr , _).csv"
done
"$bin" bench --seconds 0.3 | tail -n 1
echo "run: outputs in $out/"
