#!/usr/bin/env bash
# The scenario suite (issue 3): simulate every scene of config/scenes/, replay each capture
# through hatchd, evaluate against truth with hatch-eval, and write the report.
# Usage: tools/run-suite.sh [--reduced] [--out DIR] [--report FILE]
#   --reduced   the CI suite: one rail car and one ship scene, one cycle each
#   default     every scene with its own cycle count; report in docs/results.md
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${HATCH_BUILD_DIR:-build}
OUT=out/suite
REPORT=docs/results.md
REDUCED=0
while [ $# -gt 0 ]; do
    case "$1" in
        --reduced) REDUCED=1; REPORT=out/suite/results.md ;;
        --out) OUT=$2; shift ;;
        --report) REPORT=$2; shift ;;
        *) echo "run-suite: unknown argument $1" >&2; exit 2 ;;
    esac
    shift
done

tools/install-deps.sh
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j "${HATCH_JOBS:-2}" --target hatchd hatch-sim hatch-eval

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
    "$BUILD_DIR/src/daemon/hatchd" replay --config "$dir/hatchd.yaml" "$dir/capture.pcapng" \
        >"$dir/results.ndjson" 2>"$dir/hatchd.log"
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
trap 'rm -f "$tmp"' EXIT
# hatch-eval takes the --truth files in order and the results files as positionals.
truths=() results=() names=()
for ((i = 0; i < ${#args[@]}; i += 5)); do
    truths+=(--truth "${args[i + 1]}")
    results+=("${args[i + 2]}")
    names+=(--name "${args[i + 4]}")
done
"$BUILD_DIR/tools/hatch-eval/hatch-eval" "${truths[@]}" "${names[@]}" --markdown "$tmp" \
    --json "$OUT/results.json" "${results[@]}" >/dev/null
{
    echo "# Results: the scenario suite against ground truth"
    echo
    echo "Written by \`tools/run-suite.sh$([ "$REDUCED" = 1 ] && echo " --reduced")\` on $(date -u +%Y-%m-%d)"
    echo "from the scenes of \`config/scenes/\` (hatch-sim → \`hatchd replay\` → \`hatch-eval\`);"
    echo "per-cycle details in \`$OUT/results.json\`. Sizes and edge positions in metres."
    echo
    cat "$tmp"
    echo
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
