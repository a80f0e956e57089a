#!/usr/bin/env python3
"""Prints hatchd's answers next to the simulator's truth: one row per cycle with the error of each
corner of the cycle's "result", its size, the scan's own measured outline's largest error, and T2.
The figures are hatch-eval's (`--json`): it matches results to truth scans and corners by the two
edges that meet there (docs/frames.md "Corners"); this script only lays them out.
Usage: demo-table.py truth.json results.ndjson   (exit status 1 when a cycle is missing)
Runs $HATCH_BUILD_DIR/tools/hatch-eval/hatch-eval (default build/), building it first if it is
not there (the demo builds only hatchd and hatch-sim)."""
import json
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NAMES = ["x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"]


def hatch_eval_binary():
    build = os.environ.get("HATCH_BUILD_DIR") or os.path.join(ROOT, "build")
    exe = os.path.join(build, "tools/hatch-eval/hatch-eval")
    if not os.access(exe, os.X_OK):
        built = subprocess.run(["cmake", "--build", build, "-j", os.environ.get("HATCH_JOBS", "2"),
                                "--target", "hatch-eval"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        if built.returncode != 0 or not os.access(exe, os.X_OK):
            sys.stderr.write(built.stdout.decode(errors="replace"))
            sys.exit(f"demo-table: {exe} not built")
    return exe


def evaluate(truth_path, results_path):
    """hatch-eval's dataset for the pair: one entry per truth cycle, in the truth's order."""
    with tempfile.TemporaryDirectory(prefix="demo-table.") as tmp:
        out = os.path.join(tmp, "eval.json")
        run = subprocess.run([hatch_eval_binary(), "--truth", truth_path, results_path, "--json", out],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        if run.returncode != 0:
            sys.exit(run.stderr.decode(errors="replace").strip() or "demo-table: hatch-eval failed")
        with open(out) as f:
            return json.load(f)["datasets"][0]


def by_name(corners):
    """Errors keyed by edge pair; a corner hatch-eval could not match counts as infinitely off."""
    errs = {c["edges"]: c["error_m"] for c in corners}
    return [math.inf if errs.get(n) is None else errs[n] for n in NAMES]


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: demo-table.py truth.json results.ndjson")
    dataset = evaluate(sys.argv[1], sys.argv[2])
    # The answer for the PLC ("result") against truth; the scan's own measurement beside it.
    print(f"{'cycle':>5}  {'valid':5}  " + "  ".join(f"{n:>11}" for n in NAMES) +
          f"  {'max err':>7}  {'size (truth) m':>25}  {'measured':>8}  {'T2 ms':>6}")
    worst, valid, missing = 0.0, 0, 0
    for i, c in enumerate(dataset["cycles"]):
        if not c["matched"]:
            print(f"{i + 1:>5}  {'-':5}  no cycle reported for this scan")
            missing += 1
            continue
        a = c["answer"]
        if not a["valid"]:
            print(f"{i + 1:>5}  {'no':5}  {a.get('reason') or c.get('reason', '')}")
            continue
        valid += 1
        errs = by_name(a["corners"])
        worst = max(worst, max(errs))
        measured = f"{max(by_name(c['corners'])):.3f} m" if c["found"] else "not found"
        got, truth = a["size_m"], c["truth_size_m"]
        size = (f"{got[0]:.2f} x {got[1]:.2f}" if got else "–") + f" ({truth[0]:.2f} x {truth[1]:.2f})"
        t2 = f"{c['t2_ms']:>6.3f}" if c["t2_ms"] is not None else f"{'–':>6}"
        print(f"{i + 1:>5}  {'yes':5}  " + "  ".join(f"{e:>9.3f} m" for e in errs) +
              f"  {max(errs):>5.3f} m  {size:>25}  {measured:>8}  {t2}")
    print(f"{valid} of {len(dataset['cycles'])} cycles with a valid answer; largest corner error "
          f"{worst:.3f} m (\"measured\": the scan's own outline, before tracking)")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
