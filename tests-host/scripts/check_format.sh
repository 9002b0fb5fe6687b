#!/bin/sh
# Fails when a tracked (or new, not ignored) C file differs from clang-format's output.
set -u
files=$(git ls-files --cached --others --exclude-standard '*.c' '*.h' 2>/dev/null)
[ -n "$files" ] || { echo "check_format: no C files found" >&2; exit 1; }
# shellcheck disable=SC2086
clang-format --dry-run -Werror $files || exit 1
echo "format: $(echo "$files" | wc -l) files clean"
