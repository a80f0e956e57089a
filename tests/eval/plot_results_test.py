#!/usr/bin/env python3
"""tools/plot-results.py writes valid PNGs and the Markdown that links them.

    plot_results_test.py PLOT_RESULTS_PY [HATCH_EVAL_EXE]

A small hand-made hatch-eval JSON (one three-cycle dataset with a cycle not found, one
single-cycle dataset) goes through the script; every PNG must start with the 8-byte signature,
carry an IHDR of the figure's size (inches × 80 dpi) and end with IEND. With HATCH_EVAL_EXE, the
same on hatch-eval's own --json output for a generated pair, so that the fields the script reads
cannot drift from the ones hatch-eval writes. Exit 77 (ctest SKIP_RETURN_CODE) without matplotlib.
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile

SKIP = 77
SIDES = ("x_min", "x_max", "y_min", "y_max")


def python_with_matplotlib():
    """This interpreter, or Debian's (python3-matplotlib lives there), if it imports matplotlib."""
    for exe in (sys.executable, "/usr/bin/python3"):
        if exe and os.path.exists(exe) and subprocess.run(
                [exe, "-c", "import matplotlib"], capture_output=True).returncode == 0:
            return exe
    return None


def png_size(path):
    """(width, height) from the IHDR; raises AssertionError on anything but a whole PNG."""
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: no PNG signature"
    length, kind = struct.unpack(">I4s", data[8:16])
    assert kind == b"IHDR" and length == 13, f"{path}: first chunk is not IHDR"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 0 and height > 0, f"{path}: IHDR {width} x {height}"
    assert data[-8:-4] == b"IEND", f"{path}: no IEND at the end (truncated?)"
    return width, height


def cycle(i, found, dx=0.0):
    """A hatch-eval per-cycle object for a 10 × 6 m hatch, found dx off in x_max."""
    edges = {}
    for s, rho in zip(SIDES, (-5.0, 5.0, -3.0, 3.0)):
        off = (dx if s == "x_max" else 0.0) if found else None
        edges[s] = {"offset_m": off, "angle_deg": 0.0 if found else None,
                    "truth": {"rho_m": rho, "theta_deg": 0.0 if s[0] == "x" else 90.0},
                    "truth_position_m": rho,
                    "found_position_m": None if off is None else rho + off,
                    "votes": 100 if found else None, "length_m": None,
                    "stretch_deviation_m": None}
    err = [0.0, abs(dx), abs(dx), 0.0] if found else [None] * 4
    return {"truth_index": i, "matched": True, "found": found, "seq": i + 1,
            "reason": None if found else "no edge found for x_min",
            "scan": {"start": 1000.0 + 20 * i, "end": 1008.0 + 20 * i},
            "all_walls_visible": True, "walls_visible_known": False,
            "corners": [{"edges": n, "error_m": e} for n, e in
                        zip(("x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"), err)],
            "edges": edges, "truth_size_m": [10.0, 6.0],
            "found_size_m": [10.0 + dx, 6.0] if found else None,
            "size_error_m": [dx, 0.0] if found else [None, None],
            "t2_ms": 0.2}


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True)


def check_plots(python, script, report_path, out, expected):
    md = os.path.join(out, "plots.md")
    r = run([python, script, report_path, "--out-dir", os.path.join(out, "images"),
             "--markdown", md, "--link-prefix", "images/"])
    assert r.returncode == 0, f"plot-results failed ({r.returncode}): {r.stderr}"
    names = sorted(os.listdir(os.path.join(out, "images")))
    assert names == sorted(expected), f"written {names}, expected {sorted(expected)}"
    sizes = {n: png_size(os.path.join(out, "images", n)) for n in names}
    with open(md, encoding="utf-8") as f:
        text = f.read()
    assert text.startswith("## Plots\n"), text[:40]
    for n in names:
        assert f"](images/{n})" in text, f"{n} not linked in:\n{text}"
    return sizes


def main(argv):
    if len(argv) < 1:
        print("usage: plot_results_test.py PLOT_RESULTS_PY [HATCH_EVAL_EXE]", file=sys.stderr)
        return 2
    script = argv[0]
    python = python_with_matplotlib()
    if python is None:
        print("plot_results_test: matplotlib not installed, skipped")
        return SKIP
    tmp = tempfile.mkdtemp(prefix="plot-results-")
    try:
        # 1. Hand-made report: "three" (cycle 1 not found) gets its two series; "one" does not.
        report = {"datasets": [
            {"name": "three", "cycles": [cycle(0, True), cycle(1, False), cycle(2, True, 0.12)]},
            {"name": "one", "cycles": [cycle(0, True, 0.03)]}],
            "targets": {"thresholds": {"corner_p95_max_m": 0.1, "corner_max_max_m": 0.2,
                                       "ash_abs_max_m": 0.1, "t2_p99_max_ms": 0.5}}}
        path = os.path.join(tmp, "report.json")
        with open(path, "w", encoding="utf-8") as f:
            json.dump(report, f)
        sizes = check_plots(python, script, path, os.path.join(tmp, "a"),
                            ["three_cycles.png", "three_cycle_errors.png",
                             "suite_histograms.png"])
        # Figure sizes in the script at 80 dpi: 11 × 9, 10 × 8 and 11 × 8 inches.
        assert sizes["three_cycles.png"] == (880, 720), sizes
        assert sizes["three_cycle_errors.png"] == (800, 640), sizes
        assert sizes["suite_histograms.png"] == (880, 640), sizes

        # 2. A report without the per-cycle positions: exit 1, the message names the field.
        del report["datasets"][0]["cycles"][2]["edges"]["y_max"]["truth_position_m"]
        with open(path, "w", encoding="utf-8") as f:
            json.dump(report, f)
        r = run([python, script, path, "--out-dir", os.path.join(tmp, "bad")])
        assert r.returncode == 1, f"exit {r.returncode} on a bad report"
        assert "datasets[0].cycles[2].edges.y_max.truth_position_m" in r.stderr, r.stderr

        # 3. hatch-eval's own JSON for a generated two-cycle pair.
        if len(argv) > 1:
            truth = {"cycles": []}
            lines = []
            for i in range(2):
                t0 = 1000.0 + 20 * i
                xy = {"x_min/y_min": [-5, -3], "x_max/y_min": [5, -3],
                      "x_max/y_max": [5, 3], "x_min/y_max": [-5, 3]}
                truth["cycles"].append({
                    "index": i, "scan": {"start": t0, "end": t0 + 8},
                    "corners_p": [{"edges": k.split("/"), "xy_m": v} for k, v in xy.items()],
                    "edges": {s: {"rho_m": r, "theta_deg": 0.0 if s[0] == "x" else 90.0}
                              for s, r in zip(SIDES, (-5.0, 5.0, -3.0, 3.0))},
                    "size_m": [10, 6]})
                lines.append(json.dumps({
                    "type": "cycle", "seq": i + 1,
                    "scan": {"start": t0 + 0.1, "end": t0 + 7.9}, "found": True,
                    "corner_edges": list(xy), "corners_p": list(xy.values()),
                    "edges": {s: {"rho_m": r, "theta_deg": 0.0 if s[0] == "x" else 90.0,
                                  "votes": 50, "length_m": 5.0}
                              for s, r in zip(SIDES, (-5.0, 5.0, -3.0, 3.0))},
                    "size_m": [10, 6], "t2_ms": 0.3}))
            with open(os.path.join(tmp, "truth.json"), "w", encoding="utf-8") as f:
                json.dump(truth, f)
            with open(os.path.join(tmp, "results.ndjson"), "w", encoding="utf-8") as f:
                f.write("\n".join(lines) + "\n")
            eval_json = os.path.join(tmp, "eval.json")
            r = run([argv[1], "--truth", os.path.join(tmp, "truth.json"),
                     os.path.join(tmp, "results.ndjson"), "--name", "pair", "--json", eval_json])
            assert r.returncode == 0, f"hatch-eval failed: {r.stderr}"
            check_plots(python, script, eval_json, os.path.join(tmp, "b"),
                        ["pair_cycles.png", "pair_cycle_errors.png", "suite_histograms.png"])
    except AssertionError as e:
        print(f"plot_results_test: FAILED: {e}", file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("plot_results_test: passed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
