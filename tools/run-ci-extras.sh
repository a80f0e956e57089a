#!/usr/bin/env bash
# CI's reliability steps after the normal run (docs/reliability.md "Fuzzing" and "Sanitizers"):
#   tools/run-ci-extras.sh [fuzz|asan|tsan|all]      (default all)
# fuzz: every libFuzzer target for HATCH_FUZZ_SECONDS (60) on its seed corpus;
# asan: the whole suite under ASan + UBSan; tsan: the threaded tests under TSan;
# all: both sanitizer trees and their tests, then the fuzzers (from the ASan tree) beside the
# real-time tests under each sanitizer (see below).
# Each part prints its wall time; the run fails when any part fails (every part still runs).
# docs/reliability.md "CI" has what each part costs on the 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."

PART=${1:-all}
case "$PART" in
    fuzz | asan | tsan | all) ;;
    *)
        echo "usage: tools/run-ci-extras.sh [fuzz|asan|tsan|all]" >&2
        exit 2
        ;;
esac
FUZZ_SECONDS=${HATCH_FUZZ_SECONDS:-60}

rc=0
times=()
# record NAME STATUS SECONDS: one line of the summary; a non-zero status fails the run.
record() {
    if [ "$2" -eq 0 ]; then
        times+=("$(printf '%-7s %5d s  ok' "$1" "$3")")
    else
        times+=("$(printf '%-7s %5d s  FAILED' "$1" "$3")")
        rc=1
    fi
}
step() {
    local name=$1 start status=0
    shift
    start=$(date +%s)
    echo "==== ci-extras: $name"
    "$@" || status=$?
    record "$name" "$status" $(($(date +%s) - start))
}

# step_beside NAME CMD... [-- NAME CMD...]...: all at once, each with its own log, printed one
# after the other when all have ended; each gets its own line in the summary.
step_beside() {
    local names=() cmds=() cur=() start i
    local -a pids logs ends
    while [ $# -gt 0 ]; do
        names+=("$1")
        shift
        cur=()
        while [ $# -gt 0 ] && [ "$1" != -- ]; do
            cur+=("$(printf '%q' "$1")")
            shift
        done
        [ $# -gt 0 ] && shift
        cmds+=("${cur[*]}")
    done
    start=$(date +%s)
    echo "==== ci-extras: ${names[*]}, side by side"
    for i in "${!names[@]}"; do
        logs[i]=$(mktemp)
        ends[i]=$(mktemp)
        # Each command's exit status and end time go to its own file, read after `wait`.
        (
            rc=0
            eval "${cmds[i]}" >"${logs[i]}" 2>&1 || rc=$?
            echo "$rc $(date +%s)" >"${ends[i]}"
        ) &
        pids[i]=$!
    done
    for i in "${!names[@]}"; do
        wait "${pids[i]}" || true
    done
    for i in "${!names[@]}"; do
        local r e
        read -r r e <"${ends[i]}"
        echo "==== ci-extras: ${names[i]}"
        cat "${logs[i]}"
        rm -f "${logs[i]}" "${ends[i]}"
        record "${names[i]}" "$r" $((e - start))
    done
}

asan_dir=${HATCH_ASAN_BUILD_DIR:-build-asan}
if [ "$PART" = all ]; then
    # The ASan tree is clang's (run-sanitizers.sh) and builds the fuzz targets with everything
    # else, so the fuzzers need no build of their own. Both sanitizer trees are built and their
    # other tests run first; then the fuzzers and the real-time tests under ASan and under TSan
    # run side by side. None of the three asserts timing (the real-time tests are race-only under
    # a sanitizer: no report, no crash, no hang), and each is bound by the wall clock, not by
    # work, so together they take about the time of the longest instead of the sum.
    step asan env HATCH_ASAN_PHASE=main tools/run-sanitizers.sh asan
    step tsan env HATCH_TSAN_PHASE=main tools/run-sanitizers.sh tsan
    fuzz=(tools/run-fuzz.sh "$FUZZ_SECONDS")
    if [ -x "$asan_dir/tests/m8/m8_fuzz" ]; then
        fuzz=(env HATCH_FUZZ_BUILD_DIR="$asan_dir" HATCH_FUZZ_NO_BUILD=1 "${fuzz[@]}")
    fi
    step_beside fuzz "${fuzz[@]}" -- \
        asan-rt env HATCH_ASAN_PHASE=realtime tools/run-sanitizers.sh asan -- \
        tsan-rt env HATCH_TSAN_PHASE=realtime tools/run-sanitizers.sh tsan
fi
if [ "$PART" = asan ]; then
    step asan tools/run-sanitizers.sh asan
fi
if [ "$PART" = fuzz ]; then
    step fuzz tools/run-fuzz.sh "$FUZZ_SECONDS"
fi
if [ "$PART" = tsan ]; then
    step tsan tools/run-sanitizers.sh tsan
fi

echo "==== ci-extras summary"
for t in "${times[@]}"; do
    echo "$t"
done
exit "$rc"
