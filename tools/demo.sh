#!/usr/bin/env bash
# The demo: install what is missing, build, simulate a hatch, replay it through hatchd and print
# the corners against truth. Until the daemon and the simulator land it builds and says so.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${HATCH_BUILD_DIR:-build}

tools/install-deps.sh
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j "${HATCH_JOBS:-2}"

if [ ! -x "$BUILD_DIR/src/daemon/hatchd" ] || [ ! -x "$BUILD_DIR/tools/hatch-sim/hatch-sim" ]; then
    echo "demo: not yet: hatchd and hatch-sim have not landed (issues 8 and 10)." >&2
    exit 0
fi
