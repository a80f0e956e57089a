#!/usr/bin/env python3
"""Prints hatchd's cycles next to the simulator's truth: one row per cycle with the error of each
corner (matched by the two edges that meet there, frames.md), the size and T2.
Usage: demo-table.py truth.json results.ndjson   (exit status 1 when a cycle is missing)"""
import json
import math
import sys


def main():
    truth = json.load(open(sys.argv[1]))
    results = [json.loads(line) for line in open(sys.argv[2]) if line.strip()]
    names = ["x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"]
    print(f"{'cycle':>5}  {'found':5}  " + "  ".join(f"{n:>11}" for n in names) +
          f"  {'max err':>7}  {'size (truth) m':>25}  {'T2 ms':>6}")
    worst, found, missing = 0.0, 0, 0
    for i, t in enumerate(truth["cycles"]):
        start, end = t["scan"]["start"], t["scan"]["end"]
        # The result whose scan overlaps the truth's scan.
        match = [r for r in results if r["scan"]["start"] < end and r["scan"]["end"] > start]
        if not match:
            print(f"{i + 1:>5}  {'-':5}  no cycle reported for this scan")
            missing += 1
            continue
        r = match[0]
        if not r["found"]:
            print(f"{i + 1:>5}  {'no':5}  {r.get('reason', '')}")
            continue
        found += 1
        tc = {"/".join(c["edges"]): c["xy_m"] for c in t["corners_p"]}
        rc = dict(zip(r["corner_edges"], r["corners_p"]))
        errs = [math.dist(rc[n], tc[n]) for n in names]
        worst = max(worst, max(errs))
        size = f"{r['size_m'][0]:.2f} x {r['size_m'][1]:.2f} ({t['size_m'][0]:.2f} x {t['size_m'][1]:.2f})"
        print(f"{i + 1:>5}  {'yes':5}  " + "  ".join(f"{e:>9.3f} m" for e in errs) +
              f"  {max(errs):>5.3f} m  {size:>25}  {r['t2_ms']:>6.3f}")
    print(f"{found} of {len(truth['cycles'])} cycles found; largest corner error {worst:.3f} m")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
