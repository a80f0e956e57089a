#!/usr/bin/env bash
# The scenario suite: simulate every scene of config/scenes/, replay each capture
# through hatchd, evaluate against truth with hatch-eval, plot with tools/plot-results.py, and
# write the report (its images beside it, in images/).
# Usage: tools/run-suite.sh [--reduced] [--out DIR] [--report FILE]
#        tools/run-suite.sh --random N [--seed S] [--max-cycles K] [--out DIR] [--report FILE]
#   (environment: HATCH_BUILD_DIR, HATCH_JOBS, HATCH_PYTHON, HATCH_SUITE_NO_BUILD=1, and for
#   --random HATCH_HATCHD: another hatchd than the build's)
#   --reduced   the CI suite: one rail car and one ship scene, one cycle each;
#               report in out/suite/results.md, plots in out/suite/images/
#   --random N  N scenes drawn from docs/random-suite.md's distributions with seed S (default 1),
#               each replayed with its commissioned config and with the paper's method
#               (tools/random-suite.py); report in out/suite-random/results.md
#   default     every scene with its own cycle count; report in docs/results.md, plots and the
#               debug images of two scenes (DEBUG_SCENES) in docs/images/
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${HATCH_BUILD_DIR:-build}
OUT=out/suite
REPORT=docs/results.md
REDUCED=0
RANDOM_N=""
SEED=1
MAX_CYCLES=""
OUT_GIVEN=0
REPORT_GIVEN=0
# Full mode: these scenes are replayed with --debug-dir, and cycle DEBUG_SEQ's images are copied
# next to the report (the paper's Figures 8-10).
DEBUG_SCENES=(demo ship-s4-full)
DEBUG_SEQ=1
while [ $# -gt 0 ]; do
    case "$1" in
        --reduced) REDUCED=1; [ "$REPORT_GIVEN" = 1 ] || REPORT=out/suite/results.md ;;
        --random) RANDOM_N=${2:?--random takes a count}; shift ;;
        --seed) SEED=${2:?--seed takes a number}; shift ;;
        --max-cycles) MAX_CYCLES=${2:?--max-cycles takes a count}; shift ;;
        --out) OUT=$2; OUT_GIVEN=1; shift ;;
        --report) REPORT=$2; REPORT_GIVEN=1; shift ;;
        *) echo "run-suite: unknown argument $1" >&2; exit 2 ;;
    esac
    shift
done
if [ -n "$RANDOM_N" ] && [ "$REDUCED" = 1 ]; then
    echo "run-suite: --random and --reduced exclude each other" >&2
    exit 2
fi
if [ -z "$RANDOM_N" ] && { [ "$SEED" != 1 ] || [ -n "$MAX_CYCLES" ]; }; then
    echo "run-suite: --seed and --max-cycles go with --random" >&2
    exit 2
fi

tools/install-deps.sh
# HATCH_SUITE_NO_BUILD=1: use the binaries already in BUILD_DIR (a caller that has just built,
# or a tree others are editing while the suite runs).
if [ "${HATCH_SUITE_NO_BUILD:-0}" != 1 ]; then
    cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
    cmake --build "$BUILD_DIR" -j "${HATCH_JOBS:-2}" --target hatchd hatch-sim hatch-eval
fi

# The randomized suite: its own script (generation, simulation, two replays a scene, report).
if [ -n "$RANDOM_N" ]; then
    [ "$OUT_GIVEN" = 1 ] || OUT=out/suite-random
    [ "$REPORT_GIVEN" = 1 ] || REPORT="$OUT/results.md"
    args=(run --count "$RANDOM_N" --seed "$SEED" --out "$OUT" --report "$REPORT"
        --build-dir "$BUILD_DIR")
    [ -z "$MAX_CYCLES" ] || args+=(--max-cycles "$MAX_CYCLES")
    [ -z "${HATCH_HATCHD:-}" ] || args+=(--hatchd "$HATCH_HATCHD")
    exec python3 tools/random-suite.py "${args[@]}"
fi

# The interpreter that has Debian's python3-matplotlib (a python3 first on PATH, e.g. pyenv's,
# may not see it).
PYTHON=${HATCH_PYTHON:-}
if [ -z "$PYTHON" ]; then
    for p in python3 /usr/bin/python3; do
        if command -v "$p" >/dev/null && "$p" -c 'import matplotlib' 2>/dev/null; then
            PYTHON=$p
            break
        fi
    done
fi
if [ -z "$PYTHON" ]; then
    echo "run-suite: no python3 with matplotlib (tools/install-deps.sh installs python3-matplotlib)" >&2
    exit 1
fi
IMAGES="$(dirname "$REPORT")/images"

if [ "$REDUCED" = 1 ]; then
    SCENES=(config/scenes/railcar-s1-empty.yaml config/scenes/ship-s3-empty.yaml)
else
    SCENES=(config/scenes/*.yaml)
fi
rm -rf "$OUT"
mkdir -p "$OUT"
args=()
failed=0
for scene in "${SCENES[@]}"; do
    name=$(basename "$scene" .yaml)
    dir="$OUT/$name"
    mkdir -p "$dir"
    if [ "$REDUCED" = 1 ]; then
        # One cycle: the same scene with cycles.count forced to 1.
        mkdir -p "$dir"
        sed -e '/^cycles:/,/^[a-z]/{s/^  count: .*/  count: 1/}' "$scene" > "$dir/scene.yaml"
        scene="$dir/scene.yaml"
    fi
    "$BUILD_DIR/tools/hatch-sim/hatch-sim" "$scene" --out "$dir" 2>"$dir/hatch-sim.log"
    debug=()
    if [ "$REDUCED" = 0 ] && [[ " ${DEBUG_SCENES[*]} " == *" $name "* ]]; then
        debug=(--debug-dir "$dir/debug")
    fi
    "$BUILD_DIR/src/daemon/hatchd" replay --config "$dir/hatchd.yaml" "$dir/capture.pcapng" \
        "${debug[@]}" >"$dir/results.ndjson" 2>"$dir/hatchd.log"
    rm -f "$dir/capture.pcapng"  # hundreds of MB each; regenerated on demand
    found=$(grep -c '"found":true' "$dir/results.ndjson" || true)
    echo "run-suite: $name: $found cycle(s) found ($(grep -c . "$dir/results.ndjson" || true) reported)"
    if [ "$REDUCED" = 1 ] && [ "$found" -lt 1 ]; then
        echo "run-suite: $name: the reduced suite's cycle was not found" >&2
        failed=1
    fi
    args+=(--truth "$dir/truth.json" "$dir/results.ndjson" --name "$name")
done

tmp=$(mktemp)
plots_md=$(mktemp)
trap 'rm -f "$tmp" "$plots_md"' EXIT
# hatch-eval takes the --truth files in order and the results files as positionals.
truths=() results=() names=()
for ((i = 0; i < ${#args[@]}; i += 5)); do
    truths+=(--truth "${args[i + 1]}")
    results+=("${args[i + 2]}")
    names+=(--name "${args[i + 4]}")
done
"$BUILD_DIR/tools/hatch-eval/hatch-eval" "${truths[@]}" "${names[@]}" --markdown "$tmp" \
    --json "$OUT/results.json" "${results[@]}" >/dev/null

# Plots from hatch-eval's JSON; the report links them relative to itself (images/...).
# Only the files this script writes are replaced (the folder may hold others).
mkdir -p "$IMAGES"
rm -f "$IMAGES"/*_cycles.png "$IMAGES"/*_cycle_errors.png "$IMAGES"/suite_histograms.png \
    "$IMAGES"/*_cycle[0-9]*_pm[xy].png "$IMAGES"/*_cycle[0-9]*_hough_[xy].png
"$PYTHON" tools/plot-results.py "$OUT/results.json" --out-dir "$IMAGES" --markdown "$plots_md" \
    --link-prefix images/ >/dev/null

# Debug images of one cycle of each DEBUG_SCENES scene (full mode): PM^x, PM^y, both Hough
# accumulators. The PLY of G stays in $OUT (tens of MB).
debug_md=""
if [ "$REDUCED" = 0 ]; then
    for name in "${DEBUG_SCENES[@]}"; do
        src="$OUT/$name/debug"
        [ -f "$src/cycle_${DEBUG_SEQ}_pmx.png" ] || { echo "run-suite: no debug images for $name" >&2; exit 1; }
        for kind in pmx pmy hough_x hough_y; do
            cp "$src/cycle_${DEBUG_SEQ}_$kind.png" "$IMAGES/${name}_cycle${DEBUG_SEQ}_$kind.png"
        done
        find "$src" -name '*.ply' ! -name "cycle_${DEBUG_SEQ}_*" -delete
        debug_md+="### $name, cycle seq $DEBUG_SEQ"$'\n\n'
        debug_md+="PM^x (lines along x: the y_min and y_max edges) and PM^y (lines along y: x_min and x_max):"$'\n\n'
        debug_md+="![${name} PM^x](images/${name}_cycle${DEBUG_SEQ}_pmx.png) ![${name} PM^y](images/${name}_cycle${DEBUG_SEQ}_pmy.png)"$'\n\n'
        debug_md+="Hough accumulators of PM^x and PM^y (θ down the rows, ρ along the columns):"$'\n\n'
        debug_md+="![${name} Hough x](images/${name}_cycle${DEBUG_SEQ}_hough_x.png) ![${name} Hough y](images/${name}_cycle${DEBUG_SEQ}_hough_y.png)"$'\n\n'
        debug_md+="The voxel cloud of G (Figure 8) is \`$src/cycle_${DEBUG_SEQ}_g.ply\` after a full run (binary PLY, P frame, z down; too large for the repository)."$'\n\n'
    done
fi
{
    echo "# Results: the scenario suite against ground truth"
    echo
    echo "Written by \`tools/run-suite.sh$([ "$REDUCED" = 1 ] && echo " --reduced")\` on $(date -u +%Y-%m-%d)"
    echo "from the scenes of \`config/scenes/\` (hatch-sim → \`hatchd replay\` → \`hatch-eval\`);"
    echo "per-cycle details in \`$OUT/results.json\`. Sizes and edge positions in metres."
    echo
    cat "$tmp"
    echo
    cat "$plots_md"
    echo
    if [ -n "$debug_md" ]; then
        echo "## Debug images (as the paper's Figures 8-10)"
        echo
        echo "From \`hatchd replay --debug-dir DIR\` (one set per cycle: \`cycle_<seq>_pmx.png\`,"
        echo "\`_pmy.png\`, \`_hough_x.png\`, \`_hough_y.png\`, \`_g.ply\`). Pillar images: one pixel"
        echo "per cell, x to the right, y up; occupied pixels black, candidate lines accepted in green,"
        echo "rejected in red, the chosen edges in blue, the P origin (the PT) as a magenta cross."
        echo "Hough heat maps: votes on a dark-to-hot square-root scale. To see any cycle named in"
        echo "\"Where we fall short\", replay that scene's capture (\`hatch-sim SCENE --out DIR\`"
        echo "regenerates it) with \`--debug-dir\` and open the cycle's image by its seq."
        echo
        printf '%s' "$debug_md"
    fi
    # The randomized suite's full run sits beside the fixed scenes: its targets here, the whole
    # report in its own file (written by `--random 200 --seed S --report docs/results-random.md`).
    random_report="$(dirname "$REPORT")/results-random.md"
    if [ "$REDUCED" = 0 ] && [ -f "$random_report" ]; then
        echo "## The randomized suite"
        echo
        echo "$(head -1 "$random_report" | sed 's/^# //'), drawn from docs/random-suite.md's"
        echo "distributions (which seeds tuned the defaults and which reports them: its \"Seeds\");"
        echo "the whole report in [results-random.md](results-random.md)."
        echo
        awk '/^## Targets/ {on = 1; next} on && /^## / {exit} on' "$random_report"
    fi
    echo "## The paper's figures (Table 1, 608 cycles from 24 real datasets), for comparison"
    echo
    echo "| | ASH x / y | MSH x / y | HSTD x / y | PSTD | T2 |"
    echo "|---|---|---|---|---|---|"
    echo "| worst dataset | −0.27 / −0.21 | −0.34 / −0.25 | 0.12 / 0.06 | max 0.09 | mean 2.69 ms, max 4.29 ms |"
    echo
    echo "The paper measured against a known hatch size only (no ground truth for positions); its"
    echo "sizes are short by 0.2–0.3 m by design (the nearest line on each side, §7.3)."
} >"$REPORT"
echo "run-suite: report in $REPORT"
exit "$failed"
