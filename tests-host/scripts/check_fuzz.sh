#!/bin/sh
# Runs every fuzz target from its committed seed corpus for a fixed time.
#   check_fuzz.sh SECONDS FUZZ_DIR
# The seeds (tests-host/fuzz/corpus/NAME/) are read only; what the fuzzer
# finds goes to a scratch corpus. A crash, a hang (-timeout), a leak or a
# sanitizer report fails the run and leaves the input in build/fuzz/.
# Each target's coverage at the end (libFuzzer's cov: edges and ft: features)
# is reported; a target that prints an "unreached:" line at exit (fuzz_session:
# the frame types, command kinds and invariant checks never reached) fails
# unless it says none.
set -u
# shellcheck source=tests-host/scripts/lib.sh
. "$(dirname "$0")/lib.sh"
seconds=$1
dir=$2
for bin in "$dir"/fuzz_*; do
    case $bin in *.d) continue ;; esac
    name=${bin##*/fuzz_}
    scratch=$(mktemp -d)
    if "$bin" -max_total_time="$seconds" -timeout=5 -rss_limit_mb=1024 -print_final_stats=1 \
        -artifact_prefix="$dir/crash-$name-" "$scratch" "tests-host/fuzz/corpus/$name" \
        >"$dir/$name.log" 2>&1; then
        runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/$name.log")
        cov=$(sed -n 's/^#[0-9]*[[:space:]]*DONE[[:space:]]*\(cov: [0-9]* ft: [0-9]*\).*/\1/p' "$dir/$name.log" | tail -n 1)
        unreached=$(sed -n 's/^fuzz_[a-z]*: unreached: *//p' "$dir/$name.log" | tail -n 1)
        sed -n 's/^\(fuzz_[a-z]*: .*\)/    \1/p' "$dir/$name.log"
        if [ -n "$unreached" ] && [ "$unreached" != none ]; then
            bad "$name: never reached: $unreached (see $dir/$name.log)"
        else
            ok "$name: $runs inputs in ${seconds} s, ${cov:-no cov line}, no finding"
        fi
    else
        bad "$name (see $dir/$name.log)"
        tail -n 20 "$dir/$name.log"
    fi
    rm -rf "$scratch"
done
finish
