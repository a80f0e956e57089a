#!/usr/bin/env bash
# The full test run: install what is missing, configure, build (-j2), run every test.
# Fails when any test fails or when no test ran. Usage: tools/run-tests.sh [ctest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${HATCH_BUILD_DIR:-build}
JOBS=${HATCH_JOBS:-2}

tools/install-deps.sh
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DHATCH_BUILD_TESTS=ON \
    -DHATCH_BUILD_BENCHMARKS=ON ${HATCH_CMAKE_ARGS:-} >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
# The scenario suite on its reduced set first (simulate, replay, evaluate end to end), so that
# ctest's summary is the run's closing line.
HATCH_BUILD_DIR="$BUILD_DIR" tools/run-suite.sh --reduced
# A fixed-seed sample of the randomized suite (docs/random-suite.md): four scenes of two cycles.
# It fails only when a step crashes or writes malformed output; its targets are reported in
# out/suite-random-ci/results.md, not asserted.
HATCH_BUILD_DIR="$BUILD_DIR" HATCH_SUITE_NO_BUILD=1 tools/run-suite.sh --random 4 --seed 11 \
    --max-cycles 2 --out out/suite-random-ci

log=$(mktemp)
trap 'rm -f "$log"' EXIT
set +e
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "$JOBS" --timeout 600 "$@" 2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
set -e
if grep -q "No tests were found" "$log" || ! grep -qE "tests passed|tests failed" "$log"; then
    echo "run-tests: no test ran" >&2
    exit 1
fi
exit "$rc"
