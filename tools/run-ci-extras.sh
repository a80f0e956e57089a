#!/usr/bin/env bash
# CI's reliability steps after the normal run (docs/reliability.md "Fuzzing" and "Sanitizers"):
#   tools/run-ci-extras.sh [fuzz|asan|tsan|all]      (default all)
# fuzz: every libFuzzer target for HATCH_FUZZ_SECONDS (60) on its seed corpus;
# asan: the whole suite under ASan + UBSan; tsan: the threaded tests under TSan.
# Each part prints its wall time; the run fails when any part fails (every part still runs).
# docs/reliability.md has the times on the reference machine and the proposed CI split.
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
step() {
    local name=$1
    shift
    local start
    start=$(date +%s)
    echo "==== ci-extras: $name"
    if "$@"; then
        times+=("$(printf '%-6s %5d s  ok' "$name" $(($(date +%s) - start)))")
    else
        times+=("$(printf '%-6s %5d s  FAILED' "$name" $(($(date +%s) - start)))")
        rc=1
    fi
}

# step_beside NAME1 CMD1... -- NAME2 CMD2...: both at once, each with its own log, printed one
# after the other when both have ended; each gets its own line in the summary.
step_beside() {
    local name1=$1 cmd1=() name2 cmd2=() start log1 log2 rc1=0 rc2=0 pid
    shift
    while [ "$1" != -- ]; do
        cmd1+=("$1")
        shift
    done
    shift
    name2=$1
    shift
    cmd2=("$@")
    log1=$(mktemp)
    log2=$(mktemp)
    start=$(date +%s)
    echo "==== ci-extras: $name1 beside $name2"
    "${cmd1[@]}" >"$log1" 2>&1 &
    pid=$!
    "${cmd2[@]}" >"$log2" 2>&1 || rc2=$?
    local end2
    end2=$(date +%s)
    wait "$pid" || rc1=$?
    local end1
    end1=$(date +%s)
    echo "==== ci-extras: $name1"
    cat "$log1"
    echo "==== ci-extras: $name2"
    cat "$log2"
    rm -f "$log1" "$log2"
    for pair in "$name1 $rc1 $end1" "$name2 $rc2 $end2"; do
        read -r n r e <<<"$pair"
        if [ "$r" -eq 0 ]; then
            times+=("$(printf '%-6s %5d s  ok' "$n" $((e - start)))")
        else
            times+=("$(printf '%-6s %5d s  FAILED' "$n" $((e - start)))")
            rc=1
        fi
    done
}

asan_dir=${HATCH_ASAN_BUILD_DIR:-build-asan}
if [ "$PART" = all ]; then
    # The ASan tree is clang's (run-sanitizers.sh) and builds the fuzz targets with everything
    # else, so the fuzzers need no build of their own. The real-time tests under ASan and the
    # fuzzers then run side by side: each keeps about one of the two cores busy, and neither
    # asserts timing (the real-time tests are race-only there), so together they take the time
    # of the longer one.
    step asan env HATCH_ASAN_PHASE=main tools/run-sanitizers.sh asan
    if [ -x "$asan_dir/tests/m8/m8_fuzz" ]; then
        step_beside fuzz env HATCH_FUZZ_BUILD_DIR="$asan_dir" HATCH_FUZZ_NO_BUILD=1 \
            tools/run-fuzz.sh "$FUZZ_SECONDS" -- \
            asan-rt env HATCH_ASAN_PHASE=realtime tools/run-sanitizers.sh asan
    else
        step asan-rt env HATCH_ASAN_PHASE=realtime tools/run-sanitizers.sh asan
        step fuzz tools/run-fuzz.sh "$FUZZ_SECONDS"
    fi
fi
if [ "$PART" = asan ]; then
    step asan tools/run-sanitizers.sh asan
fi
if [ "$PART" = fuzz ]; then
    step fuzz tools/run-fuzz.sh "$FUZZ_SECONDS"
fi
if [ "$PART" = tsan ] || [ "$PART" = all ]; then
    step tsan tools/run-sanitizers.sh tsan
fi

echo "==== ci-extras summary"
for t in "${times[@]}"; do
    echo "$t"
done
exit "$rc"
