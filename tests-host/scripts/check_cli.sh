#!/bin/sh
# Black-box checks of the omnicaster command line (SPEC section 6): good input
# gives the documented CSV and exit 0; every bad input gives exit 2 and exactly
# one line on stderr naming where; nothing crashes (the binary under test is
# built with ASan and UBSan, whose reports would show on stderr).
# Argument: the omnicaster binary.
set -u
# shellcheck source=tests-host/scripts/lib.sh
. "$(dirname "$0")/lib.sh"
bin=$1
scratch

header="phi1,phi2,phi3,vx,vy,w,dvx,dvy,dw"

# --- good input ---
printf '%s\n0,0,0,0,0,0,0,0,0\n1.5707963,1.5707963,1.5707963,0,0.5,0.1,0,0.2,0\n\n-3,2,1e-3,0.3,-0.4,1.5,1,-1,2\n' "$header" |
    "$bin" dynamics >"$tmp/dyn.csv" 2>"$tmp/err"
rc=$?
if [ "$rc" -ne 0 ] || [ -s "$tmp/err" ]; then
    bad "dynamics good input: exit $rc, stderr $(cat "$tmp/err")"
elif [ "$(wc -l <"$tmp/dyn.csv")" -ne 4 ]; then
    bad "dynamics good input: $(wc -l <"$tmp/dyn.csv") lines, want 4"
elif [ "$(head -n 1 "$tmp/dyn.csv")" != "I11,I12,I13,I21,I22,I23,I31,I32,I33,h1,h2,h3,T1,T2,T3,eta_dot1,theta_dot1,phi_dot1,eta_dot2,theta_dot2,phi_dot2,eta_dot3,theta_dot3,phi_dot3,tau_drive1,tau_steer1,tau_drive2,tau_steer2" ]; then
    bad "dynamics header: $(head -n 1 "$tmp/dyn.csv")"
elif [ "$(awk -F, 'NR > 1 && NF != 28' "$tmp/dyn.csv" | wc -l)" -ne 0 ]; then
    bad "dynamics rows: not 28 columns"
else
    ok "dynamics good input: header and 3 rows of 28 columns"
fi

# Into a pipe the rows stream: the first row is out while the input is still open
# (3 s more); buffered, it would come only at the end.
t=$({
    printf '%s\n0,0,0,0,0,0,0,0,0\n' "$header"
    sleep 3
} | "$bin" dynamics | {
    t0=$(date +%s)
    head -n 2 >/dev/null
    echo $(($(date +%s) - t0))
})
verdict "dynamics into a pipe: the first row after ${t} s of 3 (streams)" [ "$t" -lt 2 ]

# At rest, the platform-only model's inertia is diag(5, 5, 0.025) and all else is zero.
row=$(printf '%s\n0.3,0.2,0.1,0,0,0,0,0,0\n' "$header" | "$bin" dynamics --model platform | tail -n 1)
verdict "dynamics --model platform at rest: $row" \
    [ "$row" = "5,0,0,0,5,0,0,0,0.0250000004,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0" ]

"$bin" impulse --phi 0,45,90 >"$tmp/imp.csv" 2>"$tmp/err"
if [ $? -ne 0 ] || [ "$(wc -l <"$tmp/imp.csv")" -ne 361 ] || [ "$(head -n 1 "$tmp/imp.csv")" != "angle_deg,impulse" ]; then
    bad "impulse: bad output ($(head -n 2 "$tmp/imp.csv"))"
else
    ok "impulse: 360 rows under angle_deg,impulse"
fi
off=$("$bin" impulse --phi 10,20,30 --model platform --restitution 0.5 --speed 2 |
    awk -F, 'NR > 1 { d = $2 - 15; if (d < 0) d = -d; if (d > m) m = d } END { print (NR == 361 && m < 1e-5) ? "ok" : m }')
if [ "$off" != "ok" ]; then
    bad "impulse platform-only: want (1 + 0.5) 5 kg 2 m/s = 15 N s in every direction, off by $off"
else
    ok "impulse platform-only: (1 + 0.5) 5 kg 2 m/s = 15 N s in every direction"
fi

last=$("$bin" bench --seconds 0.02 | tail -n 1)
if echo "$last" | grep -Eq '^bench: closed_form_ns=[0-9.]+ oracle_ns=[0-9.]+ ratio=[0-9.]+ mujoco_ns=[0-9.]+ mujoco_ratio=[0-9.]+$'; then
    ok "bench last line: $last"
else
    bad "bench last line: $last"
fi

# --- help: every command's usage names every option its parser compares against ---
src=$(dirname "$0")/../cli
commands=$("$bin" help | awk '/^  [a-z]/ && $1 != "help" { print $1 }')
for c in $commands; do
    "$bin" "$c" --help >"$tmp/help" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -ne 0 ] || [ -s "$tmp/err" ] || [ "$(head -n 1 "$tmp/help" | cut -d ' ' -f 1-3)" != "usage: omnicaster $c" ]; then
        bad "$c --help: exit $rc, stdout $(head -c 80 "$tmp/help"), stderr $(head -c 200 "$tmp/err")"
        continue
    fi
    if [ ! -f "$src/cmd_$c.c" ]; then
        bad "$c: no $src/cmd_$c.c"
        continue
    fi
    # The parser's options: its strcmp() against "--..." literals, and the board options
    # of hil_target_option() (--qemu where it is allowed).
    grep -o 'strcmp([a-z_]*\(\[[a-z+0-9 ]*\]\)\{0,1\}, "--[a-z0-9-]*")' "$src/cmd_$c.c" |
        grep -o -- '--[a-z0-9-]*' >"$tmp/opts"
    if grep -q 'hil_target_option(.*, true)' "$src/cmd_$c.c"; then
        printf -- '--qemu\n--device\n--baud\n' >>"$tmp/opts"
    elif grep -q 'hil_target_option(' "$src/cmd_$c.c"; then
        printf -- '--device\n--baud\n' >>"$tmp/opts"
    fi
    sort -u "$tmp/opts" -o "$tmp/opts"
    missing=""
    for o in $(cat "$tmp/opts"); do
        grep -Eq -- "$o([^a-z0-9-]|\$)" "$tmp/help" || missing="$missing $o"
    done
    # And the other way: the usage names no option the parser does not know.
    unknown=""
    for o in $(grep -o -- '--[a-z][a-z0-9-]*' "$tmp/help" | sort -u); do
        grep -qx -- "$o" "$tmp/opts" || unknown="$unknown $o"
    done
    if [ "$(wc -l <"$tmp/opts")" -eq 0 ] && [ "$c" != replay ]; then
        bad "$c --help: no options found in $src/cmd_$c.c (the grep is stale)"
    elif [ -n "$missing$unknown" ]; then
        bad "$c --help: the usage lacks${missing:- nothing}; names unknown${unknown:- nothing}"
    else
        ok "$c --help: exit 0, the usage names its $(wc -l <"$tmp/opts") options"
    fi
done
verdict "commands listed by help: $(echo $commands | wc -w), cmd_*.c files: $(ls "$src"/cmd_*.c | wc -l)" \
    [ "$(echo $commands | wc -w)" -eq "$(ls "$src"/cmd_*.c | wc -l)" ]
out=$("$bin" sim --velocity 9,9,9 --help 2>&1)
verdict "sim --help among other options: the usage" [ "$(echo "$out" | head -c 21)" = "usage: omnicaster sim" ]
out=$("$bin" --version 2>&1)
verdict "--version: $out" sh -c 'echo "$1" | grep -Eq "^omnicaster git=([0-9a-f]{7,}|[^ ]+-g[0-9a-f]{7,}|unknown)(-dirty)? protocol=[0-9]+ log_format=[0-9]+$"' sh "$out"

# --- every parameter key the documents name is one the parser takes ---
# Named: the first column of each "| key |" table in docs/, each `KEY = NUMBER`
# in docs/ and the README, each `word` on a line about the parameter file, and
# the example files (read whole). The parser is asked (unknown key or not).
docs=$(dirname "$0")/../../docs
readme=$(dirname "$0")/../../README.md
{
    awk -F'|' '/^\| key \|/ { t = 1; next } t && /^\|/ { print $2; next } { t = 0 }' "$docs"/*.md |
        tr ',' '\n' | sed 's/^ *//; s/ *$//' | grep -v '^---' |
        sed -E 's/^([A-Za-z_]+)1\.\.3$/\11\n\12\n\13/'
    grep -ho '`[A-Za-z_][A-Za-z0-9_]* = [-0-9.e+]*`' "$docs"/*.md "$readme" | tr -d '`' | cut -d ' ' -f 1
    grep -hi 'parameter file' "$docs"/*.md "$readme" | grep -o '`[A-Za-z_][A-Za-z0-9_]*`' | tr -d '`'
} | grep -v '^$' | sort -u >"$tmp/doc_keys"
unknown=""
for k in $(cat "$tmp/doc_keys"); do
    printf '%s = 1\n' "$k" >"$tmp/key.params"
    "$bin" dynamics --params "$tmp/key.params" </dev/null 2>&1 | grep -q "unknown key" && unknown="$unknown $k"
done
if [ "$(wc -l <"$tmp/doc_keys")" -lt 30 ]; then
    bad "keys named in docs/: only $(wc -l <"$tmp/doc_keys") found (the tables are not read)"
elif [ -n "$unknown" ]; then
    bad "keys named in docs/ that the parser refuses:$unknown"
else
    ok "keys named in docs/: all $(wc -l <"$tmp/doc_keys") taken by the parser"
fi
# And the other way: every key the parser has is in docs/params.md's tables.
undocumented=""
for k in $(grep -o '{"[A-Za-z_0-9]*", \(ROBOT\|ACT\)(' "$src/params_file.c" | cut -d '"' -f 2); do
    grep -qx -- "$k" "$tmp/doc_keys" || undocumented="$undocumented $k"
done
verdict "parser keys all documented${undocumented:+, not:$undocumented}" [ -z "$undocumented" ]
for f in "$docs"/examples/*.params; do
    printf '%s\n0,0,0,0,0,0,0,0,0\n' "$header" | "$bin" dynamics --params "$f" >/dev/null 2>"$tmp/err"
    verdict "example $(basename "$f") read: $(head -c 200 "$tmp/err")" [ ! -s "$tmp/err" ]
done

# --- bad input: exit 2, one line, saying where ---
expect_bad "no command" "no command" "$bin"
expect_bad "unknown command" "unknown command 'fly'" "$bin" fly
expect_bad "dynamics empty stdin" "<stdin>:1: no header" "$bin" dynamics </dev/null
printf 'a,b,c\n' >"$tmp/in"
expect_bad "dynamics wrong header" "<stdin>:1: header" "$bin" dynamics <"$tmp/in"
printf '%s\n1,2,3,4,5,6,7,8\n' "$header" >"$tmp/in"
expect_bad "dynamics 8 columns" "<stdin>:2: expected 9 columns, got 8" "$bin" dynamics <"$tmp/in"
printf '%s\n0,0,0,0,0,0,0,0,0\n1,2,3,4,5,6,7,8,9,10\n' "$header" >"$tmp/in"
expect_bad "dynamics 10 columns" "<stdin>:3: expected 9 columns, got more than 9" "$bin" dynamics <"$tmp/in"
printf '%s\n0,0,nan,0,0,0,0,0,0\n' "$header" >"$tmp/in"
expect_bad "dynamics NaN" "<stdin>:2: column 3 (phi3): not a finite number: 'nan'" "$bin" dynamics <"$tmp/in"
printf '%s\n0,0,0,inf,0,0,0,0,0\n' "$header" >"$tmp/in"
expect_bad "dynamics Inf" "<stdin>:2: column 4 (vx)" "$bin" dynamics <"$tmp/in"
printf '%s\n0,0,0,0,,0,0,0,0\n' "$header" >"$tmp/in"
expect_bad "dynamics empty field" "<stdin>:2: column 5 (vy)" "$bin" dynamics <"$tmp/in"
printf '%s\n0,0,0,0,0,0,0,0,1e40\n' "$header" >"$tmp/in"
expect_bad "dynamics beyond float" "<stdin>:2: column 9 (dw)" "$bin" dynamics <"$tmp/in"
# Inputs beyond the documented range, and results that are not finite, name the row.
printf '%s\n1,1,1,1e20,0,0,0,0,0\n' "$header" >"$tmp/in"
expect_bad "dynamics speed beyond range" "<stdin>:2: column 4 (vx): 1e+20 is outside \[-100, 100\]" "$bin" dynamics <"$tmp/in"
printf '%s\n0,0,0,0,0,0,0,0,0\n0,0,100001,0,0,0,0,0,0\n' "$header" >"$tmp/in"
expect_bad "dynamics angle beyond range" "<stdin>:3: column 3 (phi3): 100001 is outside \[-100000, 100000\]" "$bin" dynamics <"$tmp/in"
printf '%s\n1e5,-1e5,1e5,100,-100,100,1e4,-1e4,1e4\n' "$header" >"$tmp/in"
verdict "dynamics at the range's corner: finite" sh -c "\"\$0\" dynamics <\"\$1\" | awk -F, 'NR == 2 && NF == 28 { for (i = 1; i <= NF; i++) if (\$i !~ /^-?[0-9.e+-]+\$/) exit 1; n++ } END { exit n != 1 }'" "$bin" "$tmp/in"
printf 'r = 1e-30\nI_wheel_axle = 1e-4\nI_wheel_z = 1e-4\n' >"$tmp/tiny.params"
expect_bad "dynamics result not finite" "<stdin>:2: I11 is not finite (inf)" "$bin" dynamics --params "$tmp/tiny.params" <"$tmp/in"
{ printf '%s\n' "$header"; head -c 3000 /dev/zero | tr '\0' '1'; printf '\n'; } >"$tmp/in"
expect_bad "dynamics long line" "<stdin>:2: line too long" "$bin" dynamics <"$tmp/in"
{ printf '%s\n' "$header"; printf '0,0,0\0000,0,0,0,0,0\n'; } >"$tmp/in"
expect_bad "dynamics NUL byte" "<stdin>:2: NUL byte" "$bin" dynamics <"$tmp/in"
head -c 4096 /dev/urandom >"$tmp/in"
expect_bad "dynamics random bytes" "<stdin>:" "$bin" dynamics <"$tmp/in"
printf 'm_wheel = 0.5\nm_link = -1\n' >"$tmp/bad.params"
expect_bad "dynamics bad params" "$tmp/bad.params:2: 'm_link': value must not be negative" "$bin" dynamics --params "$tmp/bad.params" </dev/null
# Implausible robots and a new wheel without its inertias (docs/params.md).
printf 'I_wheel_axle = 1e-4\nI_wheel_z = 5e-5\nr = 40\n' >"$tmp/big.params"
expect_bad "sim wheel of 40 m" "$tmp/big.params:3: 'r': 40 m is not plausible (at most 0.5 m" \
    "$bin" sim --trajectory circle --duration 0.1 --params "$tmp/big.params"
printf 'm_platform = 1001\n' >"$tmp/big.params"
expect_bad "dynamics platform over 1000 kg" "$tmp/big.params:1: 'm_platform': 1001 kg is not plausible (at most 1000 kg" \
    "$bin" dynamics --params "$tmp/big.params" </dev/null
printf '# heavier wheels\nm_wheel = 1\n' >"$tmp/wheel.params"
expect_bad "new wheel mass without inertias" \
    "$tmp/wheel.params:2: 'm_wheel' set without 'I_wheel_axle' and 'I_wheel_z' (a uniform disc of this mass and radius: I_wheel_axle = m r^2/2 = 0.0003125, I_wheel_z = m r^2/4 = 0.0001563)" \
    "$bin" sim --trajectory circle --duration 0.1 --params "$tmp/wheel.params"
printf 'r = 0.03\nI_wheel_axle = 2.25e-4\n' >"$tmp/wheel.params"
expect_bad "new wheel radius without I_wheel_z" "$tmp/wheel.params:1: 'r' set without 'I_wheel_z' (" \
    "$bin" dynamics --params "$tmp/wheel.params" </dev/null
printf 'r = 0.03\nI_wheel_axle = 2.25e-4\nI_wheel_z = 1.125e-4\n' >"$tmp/wheel.params"
printf '%s\n0,0,0,0,0,0,0,0,0\n' "$header" >"$tmp/in"
verdict "new wheel with its inertias accepted" sh -c "\"\$0\" dynamics --params \"\$1\" <\"\$2\" >/dev/null" \
    "$bin" "$tmp/wheel.params" "$tmp/in"
expect_bad "dynamics missing params" "cannot open" "$bin" dynamics --params "$tmp/none.params" </dev/null
expect_bad "dynamics bad model" "--model takes full or platform" "$bin" dynamics --model half </dev/null
expect_bad "dynamics unknown option" "unknown or incomplete option '--fast'" "$bin" dynamics --fast </dev/null
expect_bad "impulse no phi" "--phi D1,D2,D3 is required" "$bin" impulse
expect_bad "impulse two angles" "--phi takes three angles" "$bin" impulse --phi 1,2
expect_bad "impulse four angles" "--phi takes three angles" "$bin" impulse --phi 1,2,3,4
expect_bad "impulse restitution" "--restitution takes a number from 0 to 1" "$bin" impulse --phi 0,0,0 --restitution 1.5
expect_bad "impulse speed" "--speed takes" "$bin" impulse --phi 0,0,0 --speed nan
expect_bad "impulse dangling option" "needs a value" "$bin" impulse --phi
expect_bad "impulse bad params" "$tmp/bad.params:2" "$bin" impulse --phi 0,0,0 --params "$tmp/bad.params"
expect_bad "bench bad seconds" "--seconds takes" "$bin" bench --seconds 0
expect_bad "sim no trajectory" "--trajectory circle|ellipse or --velocity VX,VY,W is required" "$bin" sim
expect_bad "sim bad velocity" "--velocity takes VX,VY,W" "$bin" sim --velocity 1,2
# Checked as a vector against each motor's speed limit, as the board does.
expect_bad "sim velocity over a motor's speed" "refused: OVER_SPEED (motor drive1 at 55.0 rad/s, its limit 43.4 rad/s)" \
    "$bin" sim --velocity 1,1,2
expect_bad "sim velocity beyond an axis" "refused: BAD_FIELD (vy = 1.5 m/s, its limit +-1 m/s)" \
    "$bin" sim --velocity 0,1.5,0
expect_bad "sim velocity just over vx" "refused: BAD_FIELD (vx = 1.01 m/s, its limit +-1 m/s)" \
    "$bin" sim --velocity 1.01,0,0 --duration 1
expect_bad "sim turn over w" "refused: BAD_FIELD (w = 2.5 rad/s, its limit +-2 rad/s)" \
    "$bin" sim --velocity 0,0,2.5 --duration 1
expect_bad "sim trajectory and velocity" "give --trajectory or --velocity, not both" \
    "$bin" sim --trajectory circle --velocity 0,0,1
expect_bad "sim velocity and trajectory" "give --trajectory or --velocity, not both" \
    "$bin" sim --velocity 0,0,1 --trajectory circle
expect_bad "hil trajectory and velocity" "give --trajectory or --velocity, not both" \
    "$bin" hil --qemu /nonexistent.elf --trajectory circle --velocity 0,0,1 --out "$tmp/x.oclog"
expect_bad "sim initial phi beyond a turn" "--initial-phi takes three angles in degrees, D1,D2,D3, each in \[-360, 360\]" \
    "$bin" sim --trajectory circle --home yes --initial-phi 1e30,0,0
expect_bad "sim initial phi just beyond" "each in \[-360, 360\]" \
    "$bin" sim --trajectory circle --home yes --initial-phi 0,-360.5,0
expect_bad "hil initial phi beyond a turn" "each in \[-360, 360\]" \
    "$bin" hil --qemu /nonexistent.elf --trajectory circle --initial-phi 1e30,0,0 --out "$tmp/x.oclog"
# A file that is not the firmware image is refused before QEMU gets it.
printf 'not a program\n' >"$tmp/notelf"
expect_bad "info --qemu not an ELF" "$tmp/notelf: not an ELF file" "$bin" info --qemu "$tmp/notelf"
expect_bad "info --qemu a host ELF" "an ELF file, but not a 32-bit ARM executable" "$bin" info --qemu "$bin"
expect_bad "info --emulate not an ELF" "$tmp/notelf: not an ELF file" "$bin" info --emulate "$tmp/notelf"
expect_bad "hil --qemu not an ELF" "$tmp/notelf: not an ELF file" "$bin" hil --qemu "$tmp/notelf" \
    --trajectory circle --out "$tmp/x.oclog"
expect_bad "sim csv write error" "error writing '/dev/full'" "$bin" sim --trajectory circle \
    --duration 0.1 --out /dev/full
expect_bad "sim bad trajectory" "--trajectory takes circle or ellipse" "$bin" sim --trajectory square
expect_bad "sim bad injection" "--inject takes KIND@SECONDS" "$bin" sim --trajectory circle --inject meteor@1
expect_bad "sim injection time" "--inject takes KIND@SECONDS" "$bin" sim --trajectory circle --inject nan@-3
expect_bad "sim bad noise" "--encoder-noise takes whole counts" "$bin" sim --trajectory circle --encoder-noise 1.5
expect_bad "sim bad distribution" "--distribution takes min-norm or least-force" "$bin" sim --trajectory circle --distribution max
expect_bad "info no board" "give exactly one of --qemu ELF and --device DEV" "$bin" info
expect_bad "replay no log" "no log given" "$bin" replay
expect_bad "sim bad rate" "--rate takes 100 to 20000 Hz" "$bin" sim --trajectory circle --rate 5
expect_bad "sim bad duration" "--duration takes" "$bin" sim --trajectory circle --duration -1
expect_bad "sim bad params" "$tmp/bad.params:2" "$bin" sim --trajectory circle --params "$tmp/bad.params"
expect_bad "sim bad home" "--home takes yes or no" "$bin" sim --trajectory circle --home maybe
expect_bad "sim bad initial phi" "--initial-phi takes three angles" "$bin" sim --trajectory circle --initial-phi 1,2
expect_bad "sim unwritable out" "cannot write" "$bin" sim --trajectory circle --duration 0.01 --out /nonexistent/x.csv

# replay --check names the motor, both values and their difference: the golden circle
# with steering motor 1's duty of the first step set to 0.5 (bytes 148 + 4 of the file:
# 64 header, 4 record head, 30 sample, 50 output before the duties) and the record's
# CRC-32 (bytes 64-251, at 252) made anew; gzip's trailer carries that CRC of its input.
logs=$(dirname "$0")/../logs
cp "$logs/circle.oclog" "$tmp/mm.oclog"
printf '\000\000\000\077' | dd of="$tmp/mm.oclog" bs=1 seek=152 conv=notrunc 2>/dev/null
dd if="$tmp/mm.oclog" bs=1 skip=64 count=188 2>/dev/null | gzip -c | tail -c 8 | head -c 4 |
    dd of="$tmp/mm.oclog" bs=1 seek=252 conv=notrunc 2>/dev/null
out=$("$bin" replay "$tmp/mm.oclog" --check 2>&1)
rc=$?
if [ "$rc" -eq 1 ] && echo "$out" | grep -Eq '^replay: steps=2000 mismatches=1 first_mismatch_step=0 field=duty element=steer1 logged=0.5 host=-?[0-9.e+-]+ difference=-0.5$'; then
    ok "replay --check, one duty changed: $out"
else
    bad "replay --check, one duty changed (exit $rc, want 1): $out"
fi

# The CSV's headings share one convention, unwrapped: turning at 2 rad/s past pi, the
# true heading against the estimate and the reference stays a plain difference.
"$bin" sim --velocity 0,0,2 --duration 2.1 --rate 500 --out "$tmp/turn.csv" >/dev/null 2>&1
verdict "sim --out headings unwrapped alike: $(awk -F, 'NR > 1 { a = $4 - $7; b = $4 - $10; if (a < 0) a = -a; if (b < 0) b = -b; if (a > ma) ma = a; if (b > mb) mb = b; t = $4 } END { print "beta_true " t ", max |true - est| " ma ", |true - des| " mb }' "$tmp/turn.csv")" \
    awk -F, 'NR == 1 && ($4 != "beta_true_rad" || $7 != "beta_est_rad" || $10 != "beta_des_rad") { exit 1 }
        NR > 1 { a = $4 - $7; b = $4 - $10; if (a < 0) a = -a; if (b < 0) b = -b; if (a > ma) ma = a; if (b > mb) mb = b; t = $4 }
        END { exit !(NR == 1051 && t > 3.3 && ma < 0.5 && mb < 0.5) }' "$tmp/turn.csv"

# export: every step of a log as a row of named columns; the changed duty above is in
# its column at step 0, the golden's other rows as logged.
out=$("$bin" export "$tmp/mm.oclog" --csv "$tmp/mm.csv" 2>&1)
rc=$?
duty=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "duty_steer1") c = i } NR == 2 { print $c }' "$tmp/mm.csv")
if [ "$rc" -eq 0 ] && [ "$out" = "export: steps=2000 frames=0 boots=0 columns=58" ] &&
    [ "$(wc -l <"$tmp/mm.csv")" -eq 2001 ] && [ "$(awk -F, '{ print NF }' "$tmp/mm.csv" | sort -u)" = 58 ] &&
    [ "$(head -n 1 "$tmp/mm.csv" | cut -d , -f 1-3)" = "step,t_s,count_drive1" ] && [ "$duty" = 0.5 ] &&
    [ "$(awk -F, 'NR == 3 { print $1 "," $2 "," $26 }' "$tmp/mm.csv")" = "1,0.001000,trajectory" ]; then
    ok "export: $out, duty_steer1 at step 0 = $duty"
else
    bad "export (exit $rc): $out; duty_steer1 $duty; $(head -c 300 "$tmp/mm.csv")"
fi
expect_bad "export not a log" "export: $tmp/notelf: byte 0" "$bin" export "$tmp/notelf" --csv "$tmp/x.csv"
expect_bad "export without --csv" "give LOG and --csv FILE" "$bin" export "$tmp/mm.oclog"
head -c 3000 "$tmp/mm.oclog" >"$tmp/cut.oclog"
expect_bad "export of a cut log" "record cut short" "$bin" export "$tmp/cut.oclog" --csv "$tmp/cut.csv"
verdict "export of a cut log keeps the steps before the cut: $(($(wc -l <"$tmp/cut.csv") - 1))" \
    [ "$(wc -l <"$tmp/cut.csv")" -eq $(((3000 - 64) / 192 + 1)) ]

# Progress: a line on stderr rewritten in place when it is a terminal (script gives the
# run one), nothing when it is not.
script -qec "$bin sim --trajectory circle --duration 0.3 2>&1 >/dev/null" /dev/null >"$tmp/tty" 2>&1
verdict "sim progress on a terminal: $(tr '\r\033' '|~' <"$tmp/tty" | head -c 120)" \
    sh -c 'grep -q "sim: 0.0 of 0.3 s simulated" "$1" && [ "$(tail -c 4 "$1" | od -An -c | tr -d " ")" = "\\r033[K" ]' sh "$tmp/tty"
"$bin" sim --trajectory circle --duration 0.3 >/dev/null 2>"$tmp/err"
verdict "sim progress into a file: none ($(wc -c <"$tmp/err") bytes on stderr)" [ ! -s "$tmp/err" ]

# A short closed loop through the command line: the result line and the CSV.
"$bin" sim --trajectory ellipse --duration 0.5 --out "$tmp/sim.csv" >"$tmp/out" 2>"$tmp/err"
if [ $? -ne 0 ] || ! tail -n 1 "$tmp/out" | grep -Eq '^result: trajectory=ellipse model=full rms_pos_mm=[0-9.]+ max_pos_mm=[0-9.]+ rms_heading_mrad=[0-9.]+ max_duty=[0-9.]+ steps=500 fault=none detect_ms=-1.0 zero_duty_ms=-1.0$' ||
    [ "$(wc -l <"$tmp/sim.csv")" -ne 501 ]; then
    bad "sim short run: $(cat "$tmp/out" "$tmp/err" | head -c 400)"
else
    ok "sim short run: $(tail -n 1 "$tmp/out")"
fi
# The controller's mode by name: tracking at the end of the run, holding after a stop.
verdict "sim final mode named: $(field final_mode "$(cat "$tmp/out")")" [ "$(field final_mode "$(cat "$tmp/out")")" = trajectory ]
"$bin" sim --velocity 0.2,0,0 --stop-at 0.3 --duration 1.5 >"$tmp/out" 2>&1
verdict "sim final mode after a stop: $(field final_mode "$(cat "$tmp/out")")" [ "$(field final_mode "$(cat "$tmp/out")")" = hold ]

finish "cli: $lib_checks checks passed"
