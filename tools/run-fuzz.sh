#!/usr/bin/env bash
# Every libFuzzer target for a bounded time (docs/reliability.md).
#   tools/run-fuzz.sh [SECONDS_PER_TARGET] [TARGET...]     (default 60 s, every target)
# Configures a clang build (CC=clang CXX=clang++; libFuzzer + ASan + UBSan from
# hatch_add_fuzzer), builds the targets, runs each on a temporary copy of its seed corpus
# (tests/fuzz/<corpus>/ is never written) and prints per target: executions, exec/s, corpus size
# and coverage. Fails on any crash, leak, timeout, out-of-memory or sanitizer report; the
# offending input is kept and its path printed.
# Environment: HATCH_FUZZ_BUILD_DIR (build-fuzz), HATCH_JOBS (2), HATCH_FUZZ_KEEP_DIR (when set,
# the grown corpora and logs go there instead of a temporary directory removed at the end),
# HATCH_FUZZ_RSS_MB (2048), HATCH_FUZZ_TIMEOUT_S (per input, 25; libFuzzer measures wall time, so
# a run at nice 19 on a loaded machine wants more, e.g. 300), HATCH_FUZZ_NO_BUILD (set: run
# what is already built, e.g. a second run beside one that is still fuzzing).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

SECONDS_PER_TARGET=${1:-60}
shift || true
if ! [[ "$SECONDS_PER_TARGET" =~ ^[0-9]+$ ]] || [ "$SECONDS_PER_TARGET" -lt 1 ]; then
    echo "usage: tools/run-fuzz.sh [SECONDS_PER_TARGET] [TARGET...]" >&2
    exit 2
fi
BUILD_DIR=${HATCH_FUZZ_BUILD_DIR:-build-fuzz}
JOBS=${HATCH_JOBS:-2}
RSS_MB=${HATCH_FUZZ_RSS_MB:-2048}
TIMEOUT_S=${HATCH_FUZZ_TIMEOUT_S:-25}

# target  binary (relative to the build dir)  seed corpus (under tests/fuzz/)
TARGETS=(
    "m8_fuzz tests/m8/m8_fuzz m8_corpus"
    "capture_fuzz tests/capture/capture_fuzz capture_corpus"
    "pt_fuzz tests/pt/pt_fuzz pt_corpus"
    "config_fuzz tests/daemon/config_fuzz config_corpus"
    "json_request_fuzz tests/daemon/json_request_fuzz json_corpus"
    "json_server_fuzz tests/daemon/json_server_fuzz json_corpus"
)
if [ $# -gt 0 ]; then
    selected=()
    for want in "$@"; do
        found=0
        for t in "${TARGETS[@]}"; do
            if [ "${t%% *}" = "$want" ]; then
                selected+=("$t")
                found=1
            fi
        done
        if [ "$found" = 0 ]; then
            echo "run-fuzz: unknown target '$want'" >&2
            exit 2
        fi
    done
    TARGETS=("${selected[@]}")
fi

for tool in clang clang++; do
    if ! command -v "$tool" >/dev/null; then
        echo "run-fuzz: $tool not found (apt-get install clang)" >&2
        exit 1
    fi
done

names=()
for t in "${TARGETS[@]}"; do
    names+=("${t%% *}")
done
# HATCH_WERROR=OFF: the warnings gate is the normal (GCC) build; a clang-only warning in code
# outside the fuzz targets must not stop the fuzzing.
if [ -z "${HATCH_FUZZ_NO_BUILD:-}" ]; then
    CC=clang CXX=clang++ cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DHATCH_BUILD_TESTS=ON -DHATCH_BUILD_BENCHMARKS=OFF -DHATCH_WERROR=OFF >/dev/null
    cmake --build "$BUILD_DIR" -j "$JOBS" --target "${names[@]}"
fi

if [ -n "${HATCH_FUZZ_KEEP_DIR:-}" ]; then
    WORK=$HATCH_FUZZ_KEEP_DIR
    mkdir -p "$WORK"
else
    WORK=$(mktemp -d /tmp/hatch-fuzz.XXXXXX)
    trap 'rm -rf "$WORK"' EXIT
fi

# halt_on_error: the first report ends the run (UBSan's checks are recoverable in the build, so
# this is what makes them fatal); the fuzzer's own -error_exitcode then fails it.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:detect_leaks=1:abort_on_error=0:print_stacktrace=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}

failed=0
summary=()
for t in "${TARGETS[@]}"; do
    read -r name bin corpus <<<"$t"
    exe="$BUILD_DIR/$bin"
    if [ ! -x "$exe" ]; then
        echo "run-fuzz: $exe was not built" >&2
        failed=1
        summary+=("$(printf '%-18s %s' "$name" "NOT BUILT")")
        continue
    fi
    dir="$WORK/$name"
    mkdir -p "$dir/corpus" "$dir/artifacts"
    cp -r "$ROOT/tests/fuzz/$corpus/." "$dir/corpus/"
    log="$dir/fuzz.log"
    echo "== $name: ${SECONDS_PER_TARGET} s on $(ls "$dir/corpus" | wc -l) inputs"
    set +e
    "$exe" -max_total_time="$SECONDS_PER_TARGET" -rss_limit_mb="$RSS_MB" \
        -timeout="$TIMEOUT_S" -detect_leaks=1 -print_final_stats=1 \
        -artifact_prefix="$dir/artifacts/" "$dir/corpus" >"$log" 2>&1
    rc=$?
    set -e
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
    last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
    cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
    ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
    corp=$(sed -n 's/.* corp: \([0-9]*\/[0-9a-zA-Z]*\).*/\1/p' <<<"$last")
    artifacts=$(ls "$dir/artifacts" | wc -l)
    status=ok
    if [ "$rc" -ne 0 ] || [ "$artifacts" -ne 0 ] ||
        grep -qE 'runtime error:|ERROR: (Address|Leak|UndefinedBehavior)Sanitizer|==[0-9]+==ERROR' "$log"; then
        status=FAILED
        failed=1
        echo "run-fuzz: $name failed (exit $rc); log $log" >&2
        grep -E 'runtime error:|ERROR:|SUMMARY:|Test unit written to|deadly signal|timeout|fuzz check failed' "$log" \
            | head -20 >&2 || true
        if [ -z "${HATCH_FUZZ_KEEP_DIR:-}" ]; then
            keep=$(mktemp -d /tmp/hatch-fuzz-failed.XXXXXX)
            cp -r "$dir" "$keep/"
            echo "run-fuzz: log and inputs kept in $keep/$name" >&2
        fi
    fi
    summary+=("$(printf '%-18s %12s %9s %12s %7s %7s  %s' "$name" "${execs:-?}" "${rate:-?}" \
        "${corp:-?}" "${cov:-?}" "${ft:-?}" "$status")")
done

echo
printf '%-18s %12s %9s %12s %7s %7s  %s\n' target executions exec/s corpus cov ft result
for line in "${summary[@]}"; do
    echo "$line"
done
if [ "$failed" -ne 0 ]; then
    echo "run-fuzz: FAILED" >&2
    exit 1
fi
echo "run-fuzz: every target ran ${SECONDS_PER_TARGET} s without a finding"
