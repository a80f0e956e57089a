#!/usr/bin/env bash
# The demo: install what is missing, build hatchd and hatch-sim, simulate the paper's ship hatch
# over three crane cycles (config/scenes/demo.yaml), replay the capture through hatchd, and print
# each cycle's corners against the truth. Nothing to download, nothing to configure.
# Usage: tools/demo.sh [SCENE.yaml]    (output in out/demo/)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${HATCH_BUILD_DIR:-build}
SCENE=${1:-config/scenes/demo.yaml}
OUT=out/demo

# Only what the build needs: the tests' packages (Chromium, Prometheus, clang, ...) are
# tools/run-tests.sh's.
tools/install-deps.sh --build
# No tests or benchmarks here (their packages are not installed): tools/run-tests.sh turns them
# back on in the same build folder.
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DHATCH_BUILD_TESTS=OFF \
    -DHATCH_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$BUILD_DIR" -j "${HATCH_JOBS:-2}" --target hatchd hatch-sim

rm -rf "$OUT"
echo "== hatch-sim $SCENE --out $OUT"
"$BUILD_DIR/tools/hatch-sim/hatch-sim" "$SCENE" --out "$OUT" 2>&1 | grep -v '^hatch-sim: wrote'
echo "== hatchd replay --config $OUT/hatchd.yaml $OUT/capture.pcapng"
"$BUILD_DIR/src/daemon/hatchd" replay --config "$OUT/hatchd.yaml" "$OUT/capture.pcapng" \
    >"$OUT/results.ndjson" 2>"$OUT/hatchd.log" || { cat "$OUT/hatchd.log" >&2; exit 1; }
grep -E ' info (replay|cycle)' "$OUT/hatchd.log" | cut -d' ' -f3- | sed 's/^/   /'
echo "== corners against truth"
python3 tools/demo-table.py "$OUT/truth.json" "$OUT/results.ndjson"
