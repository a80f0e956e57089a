#!/usr/bin/env bash
# Fails when a tracked C++ file differs from what clang-format (the repository's .clang-format)
# would write; lists the files. Exit 77 (ctest's skip) when clang-format is not installed.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v clang-format >/dev/null 2>&1; then
    echo "check-format: SKIP: clang-format is not installed (apt-get install clang-format)"
    exit 77
fi
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' 2>/dev/null || true)
if [ ${#files[@]} -eq 0 ]; then
    mapfile -t files < <(find include src drivers tools tests -name '*.cpp' -o -name '*.hpp')
fi
# One clang-format per batch of files, two at a time (one process per file took 30 s): the
# files it would change are those it names in its diagnostics.
mapfile -t bad < <(printf '%s\0' "${files[@]}" |
    xargs -0 -n 40 -P 2 clang-format --dry-run -Werror 2>&1 |
    sed -n 's/^\([^:]*\):[0-9]*:[0-9]*: error: code should be clang-formatted.*/\1/p' | sort -u)
if [ ${#bad[@]} -gt 0 ]; then
    echo "check-format: ${#bad[@]} file(s) not as clang-format writes them (run clang-format -i):"
    printf '  %s\n' "${bad[@]}"
    exit 1
fi
echo "check-format: ${#files[@]} files clean"
