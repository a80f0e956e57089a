#!/usr/bin/env bash
# CI's reliability steps after the normal run (docs/reliability.md "Fuzzing" and "Sanitizers"):
#   tools/run-ci-extras.sh [fuzz|asan|tsan|realtime|all]      (default all)
# fuzz: every libFuzzer target for HATCH_FUZZ_SECONDS (60) on its seed corpus;
# asan: the whole suite under ASan + UBSan; tsan: the threaded tests under TSan;
# realtime: the normal (Release) tree's real-time tests (ctest label `realtime`), which .ci/run
# leaves out of its tools/run-tests.sh; any that fails is run once more, alone;
# all: the real-time tests beside the ASan tree's build and tests, then the TSan tree and its
# tests, then the fuzzers (from the ASan tree) beside the real-time tests under each sanitizer
# (see below).
# Each part prints its wall time; the run fails when any part fails (every part still runs).
# docs/reliability.md "CI" has what each part costs on the 2-core machine.
set -euo pipefail
cd "$(dirname "$0")/.."

PART=${1:-all}
case "$PART" in
    fuzz | asan | tsan | realtime | all) ;;
    *)
        echo "usage: tools/run-ci-extras.sh [fuzz|asan|tsan|realtime|all]" >&2
        exit 2
        ;;
esac
FUZZ_SECONDS=${HATCH_FUZZ_SECONDS:-60}

rc=0
times=()
realtime_failed=0
# record NAME STATUS SECONDS: one line of the summary; a non-zero status fails the run, but for
# the real-time tests' first attempt: those that failed then are run again alone
# (realtime-again), whose status counts.
record() {
    if [ "$2" -ne 0 ] && [ "$1" = realtime ]; then
        times+=("$(printf '%-7s %5d s  failed: run again alone' "$1" "$3")")
        realtime_failed=1
    elif [ "$2" -eq 0 ]; then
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
release_dir=${HATCH_BUILD_DIR:-build}

# The Release tree's real-time tests: live runs against hatch-sim in real time, which assert
# rates, gaps and cycles found. Bound by the wall clock (about 375 s, a third of a core), so CI
# runs them beside the ASan tree's build, which gets only what they leave of the two cores (nice
# 19). Where one fails, it is run once more with nothing beside it and must pass then: the
# verdict on a real-time assertion is the one taken on an otherwise idle machine.
# No test with the label (a tree not built, a label lost) is a failure, not a pass.
realtime_ctest() {
    ctest --test-dir "$release_dir" --output-on-failure --timeout 600 --no-tests=error "$@"
}
realtime_tests() {
    realtime_ctest -L realtime
}
# After the first attempt: those that failed, once more and alone; that verdict counts.
realtime_again_if_failed() {
    if [ "$realtime_failed" = 1 ]; then
        echo "run-ci-extras: a real-time test failed beside the ASan tree; once more, alone:"
        step realtime-again realtime_ctest --rerun-failed
    fi
}

if [ "$PART" = all ]; then
    # The ASan tree is clang's (run-sanitizers.sh) and builds the fuzz targets with everything
    # else, so the fuzzers need no build of their own. The Release tree's real-time tests run
    # beside the ASan tree's build and tests (above); then the TSan tree is built and its other
    # tests run; then the fuzzers and the real-time tests under ASan and under TSan run side by
    # side. None of the three asserts timing (the real-time tests are race-only under
    # a sanitizer: no report, no crash, no hang), and each is bound by the wall clock, not by
    # work, so together they take about the time of the longest instead of the sum.
    step_beside realtime realtime_tests -- \
        asan nice -n 19 env HATCH_ASAN_PHASE=main tools/run-sanitizers.sh asan
    realtime_again_if_failed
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
if [ "$PART" = realtime ]; then
    step realtime realtime_tests
    realtime_again_if_failed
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
