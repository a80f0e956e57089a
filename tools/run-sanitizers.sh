#!/usr/bin/env bash
# The test suite under the sanitizers (issue 4 "Sanitizers"; docs/reliability.md).
#   tools/run-sanitizers.sh [asan|tsan|all] [ctest args...]        (default all)
# asan: the whole suite built with HATCH_SANITIZE=address,undefined (-fno-sanitize-recover, so
#       any UBSan report fails its test) in build-asan, then ctest.
# tsan: a ThreadSanitizer build (build-tsan) of the tests whose code crosses threads: the PT
#       poller and commander, the PT simulator, the M8 network client, the JSON server (and the
#       daemon's live tests once they exist), then ctest on those.
# Tests named *Measure.* (throughput and memory figures, meaningless under a sanitizer) are
# excluded. Environment: HATCH_JOBS (2), HATCH_ASAN_BUILD_DIR, HATCH_TSAN_BUILD_DIR,
# HATCH_SANITIZER_TIMEOUT_S (per test, 900), HATCH_ASAN_TARGETS, HATCH_TSAN_TARGETS (see below).
set -euo pipefail
cd "$(dirname "$0")/.."

MODE=${1:-all}
shift || true
case "$MODE" in
    asan | tsan | all) ;;
    *)
        echo "usage: tools/run-sanitizers.sh [asan|tsan|all] [ctest args...]" >&2
        exit 2
        ;;
esac
JOBS=${HATCH_JOBS:-2}
ASAN_DIR=${HATCH_ASAN_BUILD_DIR:-build-asan}
TSAN_DIR=${HATCH_TSAN_BUILD_DIR:-build-tsan}
TIMEOUT_S=${HATCH_SANITIZER_TIMEOUT_S:-900}
EXCLUDE='Measure\.|_NOT_BUILT$'

# Every report stops the process with a stack trace; ctest then counts the test as failed.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:abort_on_error=1:detect_leaks=1:print_stacktrace=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:abort_on_error=1:print_stacktrace=1}
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:abort_on_error=1:second_deadlock_stack=1}

# -O1 with line tables only: half the compile time of -O2 -g on this 2-core machine, still
# fast enough for the timing tests, and every report still names file and line.
OPT_FLAGS=("-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG")

# The executables the TSan run builds: those whose tests start threads (or talk to a thread).
# HATCH_TSAN_TARGETS (space-separated) replaces the list, e.g. for a quick run of the PT ones.
# pt-sim: the PollerLink tests start it as a separate process (poller_test does not depend on it).
read -r -a TSAN_TARGETS <<<"${HATCH_TSAN_TARGETS:-poller_test commander_test pt_sim_test m8_net_test json_server_test pt-sim}"
TSAN_OPTIONAL=(live_test scan_controller_test)

run_ctest() {
    local dir=$1
    shift
    local log
    log=$(mktemp)
    set +e
    ctest --test-dir "$dir" --output-on-failure -j "$JOBS" --timeout "$TIMEOUT_S" \
        -E "${EXCLUDE}" "$@" 2>&1 | tee "$log"
    local rc=${PIPESTATUS[0]}
    set -e
    if grep -q "No tests were found" "$log" || ! grep -qE "tests passed|tests failed" "$log"; then
        echo "run-sanitizers: no test ran in $dir" >&2
        rc=1
    fi
    rm -f "$log"
    return "$rc"
}

rc=0
if [ "$MODE" = asan ] || [ "$MODE" = all ]; then
    start=$(date +%s)
    echo "== AddressSanitizer + UndefinedBehaviorSanitizer: the whole suite ($ASAN_DIR)"
    cmake -S . -B "$ASAN_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${OPT_FLAGS[@]}" \
        -DHATCH_BUILD_TESTS=ON -DHATCH_BUILD_BENCHMARKS=OFF \
        -DHATCH_SANITIZE=address,undefined \
        "-DCMAKE_CXX_FLAGS=-fno-sanitize-recover=all" "-DCMAKE_C_FLAGS=-fno-sanitize-recover=all" \
        >/dev/null
    # HATCH_ASAN_TARGETS (space-separated): build only those (their tests run, the rest are
    # _NOT_BUILT and skipped), e.g. one CI job per room.
    read -r -a asan_targets <<<"${HATCH_ASAN_TARGETS:-}"
    cmake --build "$ASAN_DIR" -j "$JOBS" ${asan_targets[@]+--target "${asan_targets[@]}"}
    built=$(date +%s)
    if [ ${#asan_targets[@]} -gt 0 ]; then
        # Only GoogleTest cases (Suite.Case): the script tests need executables not built here.
        run_ctest "$ASAN_DIR" -R '[.]' "$@" || rc=1
    else
        run_ctest "$ASAN_DIR" "$@" || rc=1
    fi
    echo "run-sanitizers: asan build $((built - start)) s, tests $(($(date +%s) - built)) s"
fi

if [ "$MODE" = tsan ] || [ "$MODE" = all ]; then
    start=$(date +%s)
    echo "== ThreadSanitizer: the tests that cross threads ($TSAN_DIR)"
    cmake -S . -B "$TSAN_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${OPT_FLAGS[@]}" \
        -DHATCH_BUILD_TESTS=ON -DHATCH_BUILD_BENCHMARKS=OFF -DHATCH_SANITIZE=thread >/dev/null
    targets=("${TSAN_TARGETS[@]}")
    available=$(cmake --build "$TSAN_DIR" --target help 2>/dev/null || true)
    [ -n "${HATCH_TSAN_TARGETS:-}" ] && TSAN_OPTIONAL=()
    for t in "${TSAN_OPTIONAL[@]}"; do
        if grep -q "^$t:" <<<"$available"; then
            targets+=("$t")
        fi
    done
    cmake --build "$TSAN_DIR" -j "$JOBS" --target "${targets[@]}"
    built=$(date +%s)
    # Only the executables built above have their tests listed; the rest show as _NOT_BUILT.
    # Only GoogleTest cases (Suite.Case): the script tests (check_unit, ...) run executables not
    # built here; they belong to the asan run.
    run_ctest "$TSAN_DIR" -R '[.]' "$@" || rc=1
    echo "run-sanitizers: tsan build $((built - start)) s, tests $(($(date +%s) - built)) s"
fi

if [ "$rc" -ne 0 ]; then
    echo "run-sanitizers: FAILED" >&2
fi
exit "$rc"
