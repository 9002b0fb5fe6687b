#!/bin/sh
# Runs every host test and prints one closing line "N passed, N failed".
# Arguments: cmocka test executables, or "script:COMMAND" for a check script
# that counts as one test (exit 0 = passed). Each output goes to
# build/test/logs/NAME.log; a failing one is printed in full.
set -u
logdir=build/test/logs
mkdir -p "$logdir"
passed=0
failed=0
for arg in "$@"; do
    case "$arg" in
    script:*)
        cmd=${arg#script:}
        name=$(echo "$cmd" | sed 's/^sh //; s/ .*//; s#.*/##; s/\.sh$//')
        log="$logdir/$name.log"
        if sh -c "$cmd" >"$log" 2>&1; then
            passed=$((passed + 1))
            echo "PASS  $name ($(tail -n 1 "$log"))"
        else
            failed=$((failed + 1))
            echo "FAIL  $name"
            sed 's/^/    /' "$log"
        fi
        ;;
    *)
        name=$(basename "$arg")
        log="$logdir/$name.log"
        "$arg" >"$log" 2>&1
        rc=$?
        # cmocka: "[  PASSED  ] N test(s)." and "[  FAILED  ] N test(s)..."
        p=$(sed -n 's/.*\[  PASSED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -n 1)
        f=$(sed -n 's/.*\[  FAILED  \] \([0-9]*\) test.*/\1/p' "$log" | tail -n 1)
        p=${p:-0}
        f=${f:-0}
        if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
            f=1 # crashed or sanitizer report before cmocka's summary
        fi
        passed=$((passed + p))
        failed=$((failed + f))
        if [ "$f" -eq 0 ] && [ "$p" -gt 0 ]; then
            echo "PASS  $name ($p tests)"
        else
            [ "$p" -eq 0 ] && [ "$f" -eq 0 ] && failed=$((failed + 1))
            echo "FAIL  $name (exit $rc)"
            sed 's/^/    /' "$log"
        fi
        ;;
    esac
done
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
