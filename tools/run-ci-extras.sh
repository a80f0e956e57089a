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

# The ASan tree is clang's (run-sanitizers.sh) and builds the fuzz targets with everything else:
# with `all`, the fuzzers run from it after the ASan tests instead of from a build of their own.
if [ "$PART" = asan ] || [ "$PART" = all ]; then
    step asan tools/run-sanitizers.sh asan
fi
if [ "$PART" = fuzz ] || [ "$PART" = all ]; then
    asan_dir=${HATCH_ASAN_BUILD_DIR:-build-asan}
    if [ "$PART" = all ] && [ -x "$asan_dir/tests/m8/m8_fuzz" ]; then
        step fuzz env HATCH_FUZZ_BUILD_DIR="$asan_dir" HATCH_FUZZ_NO_BUILD=1 \
            tools/run-fuzz.sh "$FUZZ_SECONDS"
    else
        step fuzz tools/run-fuzz.sh "$FUZZ_SECONDS"
    fi
fi
if [ "$PART" = tsan ] || [ "$PART" = all ]; then
    step tsan tools/run-sanitizers.sh tsan
fi

echo "==== ci-extras summary"
for t in "${times[@]}"; do
    echo "$t"
done
exit "$rc"
