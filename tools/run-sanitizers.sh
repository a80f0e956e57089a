#!/usr/bin/env bash
# The test suite under the sanitizers (docs/reliability.md).
#   tools/run-sanitizers.sh [asan|tsan|all] [ctest args...]        (default all)
# asan: the whole suite built with HATCH_SANITIZE=address,undefined (-fno-sanitize-recover, so
#       any UBSan report fails its test) in build-asan, then ctest.
# tsan: a ThreadSanitizer build (build-tsan) of the tests whose code crosses threads: the PT
#       poller and commander, the PT simulator, the M8 network client, the JSON server, the
#       scan controller and the daemon's live tests (LiveDaemon with the PT poller thread against
#       hatch-sim's LiveServer threads), then ctest on those.
# Verdict: every sanitizer report fails the run, also one from a child process whose stderr a
# test throws away (hatchctl, hatchd, pt-sim): each sanitizer writes to log_path=<dir>/<name>,
# and any file there is printed and fails the run. A test that fails without a report is run
# once or twice more, alone (a real-time assertion on a starved 2-core machine); it must pass
# then. The real-time live tests (REALTIME below) cannot keep up with the simulator's real-time
# M8 stream in a sanitizer build on 2 cores, so there they are sanitizer checks only: they must
# end without a crash, a timeout or a report; their real-time assertions (rates, gaps, cycles
# found) are the normal run's, which asserts them in full.
# Tests named *Measure.* (throughput and memory figures, meaningless under a sanitizer) are
# excluded. Environment: HATCH_JOBS (2), HATCH_ASAN_BUILD_DIR, HATCH_TSAN_BUILD_DIR,
# HATCH_SANITIZER_TIMEOUT_S (per test, 900), HATCH_ASAN_TARGETS, HATCH_TSAN_TARGETS,
# HATCH_SANITIZER_FULL (1: also the slow tests SKIP_SLOW leaves out; see below).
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
# soak_short (tools/soak.py, 150 s real time) asserts flat RSS, which ASan's quarantine and
# shadow memory grow by design, like the *Measure.* figures: both belong to the normal run.
EXCLUDE='Measure\.|_NOT_BUILT$|^soak_short$'
# The real-time live tests (the daemon's against hatch-sim's LiveServer, and the LiveServer's
# own rate and timing tests): under a sanitizer checks for reports only (see the top). Measured:
# under ASan -O1 the simulator streams 630 of the M8's 1,077 packets/s, under TSan fewer, so
# their rate, gap and cycle assertions fail for want of CPU, not for a defect.
REALTIME='^(Live|LiveFaults|SimLive)\.'
# Left out of both sanitizer runs unless HATCH_SANITIZER_FULL=1, to keep CI near 30 min: the
# longest tests, which only repeat code paths shorter tests run under the sanitizer too (times
# under ASan -O1 here):
# - LiveFaults.PtDrop...: waits up to eight good cycles after each PT fault, which a sanitizer
#   build on 2 cores never delivers: it ends only at the 900 s timeout (measured under TSan). The
#   same PT fault paths across the poller thread run in poller_test (SimTcp, PollerLink, RtuLate).
# - SimLive.PtFaults (433 s): the simulator's PT faults in real time; pt_sim_test has them.
# - SimulatorTest.EverySampleSceneSeesAllFourInnerFaces (296 s): every scene file through the
#   simulator; sim_simulator_test's other cases run the same code on one scene.
# - Calibrate*, CalibrateBidirectional* (526 s): minutes of generated capture through replay;
#   ReplayFixture.* and sim_replay's unit cases run replay.
# - Scenes/SimReplay.* (the scenario suite, ~50 s a scene): the normal run has it (and
#   run-suite.sh); the same pipeline runs under the sanitizer in ReplayFixture.* and scan_engine.
SKIP_SLOW='^LiveFaults\.PtDrop|^SimLive\.PtFaults$|^SimulatorTest\.EverySampleSceneSeesAllFourInnerFaces$|^Calibrate(Bidirectional)?\.|^Scenes/SimReplay\.'
# Left out of the ASan run too (same switch), to keep CI under 40 min: tests whose code under
# test is already run under ASan by shorter ones, or is not ours (times under ASan here):
# - ReplayedCycles.* (94 s): the JSON schema of replayed cycles; the replays are ReplayFixture's
#   and the schema is the normal run's;
# - web_browser_<scene> (70 s): Chromium driving the page against two scenes;
#   web_browser_replay_serve runs the same server code, and the Server.* cases its every route;
# - web_prometheus (36 s): Prometheus scraping /metrics, which Server.* and WebWiringLive read;
# - check_package (14 s), plot_results_test (3 s): cpack and a Python plot, no code of ours;
# - CalibrateMount.{SweepsBoth...,TwoPans...,NoSurface...} (108 s of the four's 134 s): each
#   simulates a rail car and replays it through `hatchd calibrate mount`, as
#   CalibrateMount.GivesTheTrueMountBack... does under ASan; the fit's own cases (the slope, the
#   reversal, too little surface) are mount_fit_test's;
# - RingReplay.ARingThatLetTheStartGo... (about half of the two's 72 s): the ring's segments
#   replayed as one stream, as RingReplay.ASavedRing... does; a stream joined mid-way is
#   ReplayFixture's (the next part of a recording) and the reassembler's own tests'.
SKIP_ASAN='^ReplayedCycles\.|^web_browser_(ship|railcar)|^web_prometheus$|^check_package$|^plot_results_test$'
SKIP_ASAN+='|^CalibrateMount\.(SweepsBothWaysCancelAWrongLatency|TwoPansFitTheSlopeAndTheMount|NoSurfaceInTheDepthRangeGivesNoEstimate)$'
SKIP_ASAN+='|^RingReplay\.ARingThatLetTheStartGoReplaysTheScansItHoldsBitForBit$'
if [ "${HATCH_SANITIZER_FULL:-0}" = 1 ]; then
    SKIP_SLOW='^$'
    SKIP_ASAN='^$'
fi
SKIP_TSAN=$SKIP_SLOW

# Every report stops the process with a stack trace; ctest then counts the test as failed.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:abort_on_error=1:detect_leaks=1:print_stacktrace=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:abort_on_error=1:print_stacktrace=1}
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:abort_on_error=1:second_deadlock_stack=1}

# -O1 with line tables only: half the compile time of -O2 -g on this 2-core machine, still
# fast enough for the timing tests, and every report still names file and line.
OPT_FLAGS=("-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG")
# Clang builds the sanitizer trees (HATCH_SANITIZER_CC=gcc for GCC's): measured, it compiles
# this code under ASan + UBSan 35-45 % faster than GCC 12 (estimator_test 4.4 s against 8.2 s,
# m8 net_test 14.6 against 21.0), and the fuzz targets are clang's anyway, so the ASan tree
# builds them too and run-fuzz.sh needs no build of its own (HATCH_FUZZ_BUILD_DIR). Warnings
# are GCC's gate in the normal build (clang's differ): not errors here.
if [ "${HATCH_SANITIZER_CC:-clang}" = clang ] && command -v clang++ >/dev/null; then
    export CC=clang CXX=clang++
    COMPILER_FLAGS=(-DHATCH_WERROR=OFF)
else
    export CC=gcc CXX=g++
    COMPILER_FLAGS=()
fi
# A tree configured with the other compiler cannot be reconfigured: start it afresh.
fresh_if_other_compiler() {
    local dir=$1 cache=$1/CMakeCache.txt
    if [ -f "$cache" ] && ! grep -q "^CMAKE_CXX_COMPILER:[A-Z]*=.*$CXX\$" "$cache"; then
        echo "run-sanitizers: $dir was configured with another compiler; configuring it afresh"
        rm -rf "$dir"
    fi
}

# The executables the TSan run builds: those whose tests start threads (or talk to a thread).
# HATCH_TSAN_TARGETS (space-separated) replaces the list, e.g. for a quick run of the PT ones.
# pt-sim: the PollerLink tests start it as a separate process. live_test builds hatchd itself.
read -r -a TSAN_TARGETS <<<"${HATCH_TSAN_TARGETS:-poller_test commander_test pt_sim_test m8_net_test json_server_test pt-sim}"
TSAN_OPTIONAL=(live_test scan_controller_test)

# Sanitizer reports of every process of one ctest run (tests and the children they start) go to
# files here (log_path), so a report on a child's discarded stderr is not lost.
REPORT_DIR=$(mktemp -d)
trap 'rm -rf "$REPORT_DIR"' EXIT

# Prints the reports written so far and fails when there is one.
check_reports() {
    local files
    files=$(find "$REPORT_DIR" -type f | sort)
    [ -z "$files" ] && return 0
    for f in $files; do
        echo "==== sanitizer report: $f" >&2
        cat "$f" >&2
    done
    echo "run-sanitizers: $(wc -l <<<"$files") sanitizer report(s)" >&2
    return 1
}

# ctest with the sanitizers' reports sent to REPORT_DIR; prints the log, returns ctest's status.
ctest_logged() {
    local log=$1
    shift
    set +e
    ASAN_OPTIONS="$ASAN_OPTIONS:log_path=$REPORT_DIR/asan" \
        UBSAN_OPTIONS="$UBSAN_OPTIONS:log_path=$REPORT_DIR/ubsan" \
        TSAN_OPTIONS="$TSAN_OPTIONS:log_path=$REPORT_DIR/tsan" \
        ctest --output-on-failure --timeout "$TIMEOUT_S" "$@" 2>&1 | tee "$log"
    local rc=${PIPESTATUS[0]}
    set -e
    return "$rc"
}

# run_ctest DIR [ctest args...]: the tests must pass; a test that fails without a sanitizer
# report gets up to two more attempts, alone (real-time assertions on a starved machine, e.g.
# SimTcp.SlowRoundTripsAreFlagged failed 1 run in 3 under TSan at load 6); any report fails.
run_ctest() {
    local dir=$1
    shift
    local log rc=0
    log=$(mktemp)
    ctest_logged "$log" --test-dir "$dir" -j "$JOBS" -E "${EXCLUDE}" "$@" || rc=$?
    if grep -q "No tests were found" "$log" || ! grep -qE "tests passed|tests failed" "$log"; then
        echo "run-sanitizers: no test ran in $dir" >&2
        rc=1
    elif ! check_reports; then
        rc=1
    elif [ "$rc" -ne 0 ]; then
        local attempt
        for attempt in 2 3; do
            echo "run-sanitizers: failed without a sanitizer report; attempt $attempt, alone:" >&2
            grep -E '^[[:space:]]*[0-9]+ - ' "$log" >&2 || true
            rc=0
            ctest_logged "$log" --test-dir "$dir" -j 1 --rerun-failed || rc=$?
            check_reports || rc=1
            [ "$rc" -eq 0 ] && break
        done
    fi
    rm -f "$log"
    return "$rc"
}

# run_race_only DIR REGEX EXCLUDE: the tests must end without a crash, a timeout or a sanitizer
# report; their own assertions may fail (real-time ones, asserted in full by the normal run).
run_race_only() {
    local dir=$1 regex=$2 exclude=$3 log rc=0
    log=$(mktemp)
    ctest_logged "$log" --test-dir "$dir" -j 1 -R "$regex" -E "$exclude" || true
    if grep -q "No tests were found" "$log"; then
        echo "run-sanitizers: no real-time test built in $dir (partial build)"
    fi
    if grep -E '^[[:space:]]*[0-9]+ - .*\((Timeout|SEGFAULT|Subprocess aborted|Child aborted|Exception|ILLEGAL|BUS|Failed to start)' "$log" >&2; then
        echo "run-sanitizers: a race-only test crashed or hung" >&2
        rc=1
    fi
    check_reports || rc=1
    if grep -qE '^[[:space:]]*[0-9]+ - .*\(Failed\)' "$log"; then
        echo "run-sanitizers: real-time tests above missed their real-time assertions (no report, no crash: not a failure here)"
    fi
    rm -f "$log"
    return "$rc"
}

# HATCH_ASAN_PHASE: all (default); main (build, then every test but the real-time ones); realtime
# (the real-time tests, race-only, on a tree main built). CI runs realtime beside the fuzzers:
# neither asserts timing, and each keeps about one core busy (run-ci-extras.sh).
# phase_of VAR: the value of HATCH_<VAR>_PHASE (all when unset); exits 2 on any other word.
phase_of() {
    local name=HATCH_$1_PHASE
    local value=${!name:-all}
    case "$value" in
        all | main | realtime) echo "$value" ;;
        *)
            echo "run-sanitizers: $name must be all, main or realtime, not '$value'" >&2
            exit 2
            ;;
    esac
}
ASAN_PHASE=$(phase_of ASAN)

rc=0
if { [ "$MODE" = asan ] || [ "$MODE" = all ]; } && [ "$ASAN_PHASE" = realtime ]; then
    start=$(date +%s)
    echo "== AddressSanitizer + UndefinedBehaviorSanitizer: the real-time tests ($ASAN_DIR)"
    run_race_only "$ASAN_DIR" "$REALTIME" "${EXCLUDE}|${SKIP_SLOW}" || rc=1
    echo "run-sanitizers: asan real-time tests $(($(date +%s) - start)) s"
elif [ "$MODE" = asan ] || [ "$MODE" = all ]; then
    start=$(date +%s)
    echo "== AddressSanitizer + UndefinedBehaviorSanitizer: the whole suite ($ASAN_DIR)"
    fresh_if_other_compiler "$ASAN_DIR"
    cmake -S . -B "$ASAN_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${OPT_FLAGS[@]}" \
        "${COMPILER_FLAGS[@]}" -DHATCH_BUILD_TESTS=ON -DHATCH_BUILD_BENCHMARKS=OFF \
        -DHATCH_SANITIZE=address,undefined \
        "-DCMAKE_CXX_FLAGS=-fno-sanitize-recover=all" "-DCMAKE_C_FLAGS=-fno-sanitize-recover=all" \
        >/dev/null
    # HATCH_ASAN_TARGETS (space-separated): build only those (their tests run, the rest are
    # _NOT_BUILT and skipped), e.g. one CI job per room.
    read -r -a asan_targets <<<"${HATCH_ASAN_TARGETS:-}"
    if [ ${#asan_targets[@]} -eq 0 ]; then
        # Every target but the benchmarks (never run by ctest, some rooms build them regardless
        # of HATCH_BUILD_BENCHMARKS): a few minutes less on 2 cores.
        mapfile -t every < <(cmake --build "$ASAN_DIR" --target help |
            sed -n 's/^\([A-Za-z0-9_.+-]*\): phony$/\1/p' |
            grep -vxE 'all|clean|help|package|package_source|test|edit_cache|rebuild_cache|list_install_components|install|.*_bench')
        cmake --build "$ASAN_DIR" -j "$JOBS" --target "${every[@]}"
    else
        cmake --build "$ASAN_DIR" -j "$JOBS" --target "${asan_targets[@]}"
    fi
    built=$(date +%s)
    if [ ${#asan_targets[@]} -gt 0 ]; then
        # Only GoogleTest cases (Suite.Case): the script tests need executables not built here.
        run_ctest "$ASAN_DIR" -R '[.]' -E "${EXCLUDE}|${REALTIME}|${SKIP_SLOW}|${SKIP_ASAN}" "$@" || rc=1
    else
        run_ctest "$ASAN_DIR" -E "${EXCLUDE}|${REALTIME}|${SKIP_SLOW}|${SKIP_ASAN}" "$@" || rc=1
    fi
    if [ "$ASAN_PHASE" = all ]; then
        run_race_only "$ASAN_DIR" "$REALTIME" "${EXCLUDE}|${SKIP_SLOW}" || rc=1
    fi
    echo "run-sanitizers: asan build $((built - start)) s, tests $(($(date +%s) - built)) s"
fi

# HATCH_TSAN_PHASE: all (default), main (build, then the tests but the real-time ones) or realtime
# (the real-time tests, race-only, on a tree main built), as HATCH_ASAN_PHASE.
TSAN_PHASE=$(phase_of TSAN)
tsan_realtime_wanted() {
    [ -z "${HATCH_TSAN_TARGETS:-}" ] || grep -qw live_test <<<"${HATCH_TSAN_TARGETS}"
}

if { [ "$MODE" = tsan ] || [ "$MODE" = all ]; } && [ "$TSAN_PHASE" = realtime ]; then
    start=$(date +%s)
    echo "== ThreadSanitizer: the real-time tests ($TSAN_DIR)"
    if tsan_realtime_wanted; then
        run_race_only "$TSAN_DIR" "$REALTIME" "${EXCLUDE}|${SKIP_TSAN}" || rc=1
    fi
    echo "run-sanitizers: tsan real-time tests $(($(date +%s) - start)) s"
elif [ "$MODE" = tsan ] || [ "$MODE" = all ]; then
    start=$(date +%s)
    echo "== ThreadSanitizer: the tests that cross threads ($TSAN_DIR)"
    fresh_if_other_compiler "$TSAN_DIR"
    cmake -S . -B "$TSAN_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${OPT_FLAGS[@]}" \
        "${COMPILER_FLAGS[@]}" -DHATCH_BUILD_TESTS=ON -DHATCH_BUILD_BENCHMARKS=OFF \
        -DHATCH_SANITIZE=thread >/dev/null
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
    run_ctest "$TSAN_DIR" -R '[.]' -E "${EXCLUDE}|${REALTIME}|${SKIP_TSAN}" "$@" || rc=1
    if [ "$TSAN_PHASE" = all ] && tsan_realtime_wanted; then
        run_race_only "$TSAN_DIR" "$REALTIME" "${EXCLUDE}|${SKIP_TSAN}" || rc=1
    fi
    echo "run-sanitizers: tsan build $((built - start)) s, tests $(($(date +%s) - built)) s"
fi

if [ "$rc" -ne 0 ]; then
    echo "run-sanitizers: FAILED" >&2
fi
exit "$rc"
