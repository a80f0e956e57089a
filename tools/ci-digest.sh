#!/usr/bin/env bash
# Why a CI part failed, in a few dozen lines: CI keeps only the end of a run's output, and the
# cause (a compiler error, a failed assertion, a fuzzer's finding) is often thousands of lines
# above it. Usage: tools/ci-digest.sh LOG...   (logs of tools/run-tests.sh, run-ci-extras.sh)
set -uo pipefail

for log in "$@"; do
    [ -f "$log" ] || continue
    echo "==== digest: $(basename "$log")"
    # The build: ninja's failed step and the compiler's first errors.
    grep -E '^FAILED: |: (fatal )?error: |CMake Error' "$log" | head -12
    # The scripts' own verdicts (every part names itself at the start of its messages).
    grep -E '^(run-tests|run-suite|run-fuzz|run-sanitizers|install-deps): ' "$log" |
        grep -viE ' ok$|without a finding|report in ' | head -20
    # ctest's list of failed tests, and each failed assertion's first lines.
    awk '/^The following tests FAILED:/ {on = 1; print; next}
         on && /^[[:space:]]+[0-9]+ - / {print; next}
         on {on = 0}' "$log" | head -30
    grep -E -A4 '^[^ ]+:[0-9]+: Failure$' "$log" | head -40
    # Sanitizer and fuzzer findings.
    grep -E '^SUMMARY: |ERROR: (Address|Leak|Thread|UndefinedBehavior)Sanitizer|ERROR: libFuzzer|deadly signal|fuzz check failed|runtime error:|Test unit written to' "$log" | head -12
    # The fuzz table (always short) when the fuzz part failed.
    if grep -q '^run-fuzz: FAILED' "$log"; then
        awk '/^target +executions/ {on = 1} on && NF == 0 {on = 0} on' "$log"
    fi
done
