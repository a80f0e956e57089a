#!/usr/bin/env python3
"""Prints hatchd's answers next to the simulator's truth: one row per cycle with the error of each
corner of the cycle's "result" (matched by the two edges that meet there, docs/cycle-object.md),
its size, the scan's own measured outline's largest error, and T2.
Usage: demo-table.py truth.json results.ndjson   (exit status 1 when a cycle is missing)"""
import json
import math
import sys


def errors(corners, edges, truth_corners, names):
    got = dict(zip(edges, corners))
    return [math.dist(got[n], truth_corners[n]) for n in names]


def main():
    truth = json.load(open(sys.argv[1]))
    results = [json.loads(line) for line in open(sys.argv[2]) if line.strip()]
    names = ["x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"]
    # The answer for the PLC ("result") against truth; the scan's own measurement beside it.
    print(f"{'cycle':>5}  {'valid':5}  " + "  ".join(f"{n:>11}" for n in names) +
          f"  {'max err':>7}  {'size (truth) m':>25}  {'measured':>8}  {'T2 ms':>6}")
    worst, valid, missing = 0.0, 0, 0
    for i, t in enumerate(truth["cycles"]):
        start, end = t["scan"]["start"], t["scan"]["end"]
        # The result whose scan overlaps the truth's scan.
        match = [r for r in results if r["scan"]["start"] < end and r["scan"]["end"] > start]
        if not match:
            print(f"{i + 1:>5}  {'-':5}  no cycle reported for this scan")
            missing += 1
            continue
        r = match[0]
        a = r.get("result") or {}
        if not a.get("valid"):
            print(f"{i + 1:>5}  {'no':5}  {a.get('reason') or r.get('reason', '')}")
            continue
        valid += 1
        tc = {"/".join(c["edges"]): c["xy_m"] for c in t["corners_p"]}
        errs = errors(a["corners_p"], a["corner_edges"], tc, names)
        worst = max(worst, max(errs))
        measured = (f"{max(errors(r['corners_p'], r['corner_edges'], tc, names)):.3f} m"
                    if r.get("found") else "not found")
        size = f"{a['size_m'][0]:.2f} x {a['size_m'][1]:.2f} ({t['size_m'][0]:.2f} x {t['size_m'][1]:.2f})"
        print(f"{i + 1:>5}  {'yes':5}  " + "  ".join(f"{e:>9.3f} m" for e in errs) +
              f"  {max(errs):>5.3f} m  {size:>25}  {measured:>8}  {r['t2_ms']:>6.3f}")
    print(f"{valid} of {len(truth['cycles'])} cycles with a valid answer; largest corner error "
          f"{worst:.3f} m (\"measured\": the scan's own outline, before tracking)")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
