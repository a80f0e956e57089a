#!/usr/bin/env python3
"""Plots of a hatch-eval --json report ("The suite"), with matplotlib's Agg backend.

    plot-results.py RESULTS.json --out-dir DIR [--markdown FILE] [--link-prefix PREFIX]

Writes into DIR, as PNG:
  <dataset>_cycles.png        per multi-cycle dataset: x_min, x_max, y_min, y_max and the size
                              along x and y per cycle, found against truth, cycles that were not
                              found marked (the layout of the paper's Figure 12);
  <dataset>_cycle_errors.png  the same cycles as errors: edge offsets, size errors, worst corner;
  suite_histograms.png        corner error, size error x / y and T2 over every dataset, with the
                              targets drawn in.
With --markdown, also a "## Plots" section linking them (PREFIX + file name, a relative path).
Exit status: 0 written, 1 bad input, 2 bad arguments, 3 matplotlib missing.
"""
import argparse
import json
import math
import os
import re
import sys

SIDES = ("x_min", "x_max", "y_min", "y_max")
FOUND = "tab:blue"
TRUTH = "0.35"
MISSED = "tab:red"


def load_matplotlib():
    try:
        import matplotlib
    except ImportError:
        print("plot-results: matplotlib is not installed (Debian: python3-matplotlib)",
              file=sys.stderr)
        sys.exit(3)
    matplotlib.use("Agg")  # no display: files only
    import matplotlib.pyplot as plt
    return plt


def integer_cycles(ax):
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def file_stem(name):
    """A dataset name as a file name: letters, digits, '-', '_' and '.' only."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._")
    return stem or "dataset"


def value(x):
    """A JSON number, or NaN for null (matplotlib leaves a gap there)."""
    return float("nan") if x is None else float(x)


def targets_of(report):
    t = report.get("targets", {}).get("thresholds", {})
    return {
        "corner_p95": t.get("corner_p95_max_m", 0.10),
        "corner_max": t.get("corner_max_max_m", 0.20),
        "ash": t.get("ash_abs_max_m", 0.10),
        "t2": t.get("t2_p99_max_ms", 0.5),
    }


def mark_not_found(axes, cycles):
    """A red band over every cycle that was not found (or had no result), on every panel."""
    for c in cycles:
        if not c["found"]:
            for ax in axes:
                ax.axvspan(c["truth_index"] - 0.4, c["truth_index"] + 0.4, color=MISSED,
                           alpha=0.15, lw=0)


def plot_cycles(plt, d, path):
    cycles = d["cycles"]
    idx = [c["truth_index"] for c in cycles]
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    panels = [(s, "edge", s) for s in SIDES] + [(0, "size", "size along x"),
                                                (1, "size", "size along y")]
    for ax, (key, kind, title) in zip(axes.flat, panels):
        if kind == "edge":
            truth = [value(c["edges"][key]["truth_position_m"]) for c in cycles]
            found = [value(c["edges"][key]["found_position_m"]) if c["found"] else math.nan
                     for c in cycles]
            ax.set_ylabel("position (m)")
        else:
            truth = [value(c["truth_size_m"][key]) for c in cycles]
            found = [value(c["found_size_m"][key]) if c.get("found_size_m") else math.nan
                     for c in cycles]
            ax.set_ylabel("size (m)")
        ax.plot(idx, truth, "-", color=TRUTH, lw=1.5, label="truth")
        ax.plot(idx, found, "o", color=FOUND, ms=4, label="found")
        miss_x = [i for i, c in zip(idx, cycles) if not c["found"]]
        miss_y = [t for t, c in zip(truth, cycles) if not c["found"]]
        if miss_x:
            ax.plot(miss_x, miss_y, "x", color=MISSED, ms=7, mew=2, label="not found")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False)  # metres as read, not "+1.53e1"
    mark_not_found(axes.flat, cycles)
    for ax in axes[-1]:
        ax.set_xlabel("cycle")
        integer_cycles(ax)
    axes[0][0].legend(loc="best", fontsize=8)
    fig.suptitle(f"{d['name']}: edges (along the truth normal, at the truth midpoint) and sizes "
                 f"per cycle, found vs truth")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_cycle_errors(plt, d, path, targets):
    cycles = d["cycles"]
    idx = [c["truth_index"] for c in cycles]
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for s, marker in zip(SIDES, "o^sv"):
        off = [value(c["edges"][s]["offset_m"]) if c["found"] else math.nan for c in cycles]
        axes[0].plot(idx, off, marker + "-", ms=4, lw=0.8, label=s)
    axes[0].set_ylabel("edge offset (m)")
    axes[0].set_title("found − truth along the truth normal (+x / +y)")
    for a, marker in ((0, "o"), (1, "s")):
        err = [value(c["size_error_m"][a]) for c in cycles]
        axes[1].plot(idx, err, marker + "-", ms=4, lw=0.8, label="along " + "xy"[a])
    for lim in (targets["ash"], -targets["ash"]):
        axes[1].axhline(lim, color=MISSED, ls="--", lw=0.8)
    axes[1].set_ylabel("size error (m)")
    axes[1].set_title(f"size found − truth (dashed: |ASH| target {targets['ash']:.2f} m)")
    worst = []
    for c in cycles:
        errs = [k["error_m"] for k in c["corners"] if k["error_m"] is not None]
        worst.append(max(errs) if errs else math.nan)
    axes[2].plot(idx, worst, "o-", color=FOUND, ms=4, lw=0.8, label="worst corner")
    axes[2].axhline(targets["corner_p95"], color="tab:orange", ls="--", lw=0.8,
                    label=f"p95 target {targets['corner_p95']:.2f} m")
    axes[2].axhline(targets["corner_max"], color=MISSED, ls="--", lw=0.8,
                    label=f"max target {targets['corner_max']:.2f} m")
    axes[2].set_ylabel("corner error (m)")
    axes[2].set_xlabel("cycle")
    axes[2].set_ylim(bottom=0)
    integer_cycles(axes[2])
    mark_not_found(axes, cycles)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{d['name']}: errors per cycle (red bands: not found)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def histogram(ax, data, title, xlabel, lines=()):
    data = [x for x in data if x is not None and math.isfinite(x)]
    if data:
        ax.hist(data, bins=min(40, max(5, len(data) // 3)), color=FOUND, alpha=0.8)
    else:
        ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
    for x, colour, label in lines:
        ax.axvline(x, color=colour, ls="--", lw=1, label=label)
    if lines:
        ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{title} (n = {len(data)})")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("count")
    ax.grid(True, alpha=0.3)


def plot_histograms(plt, datasets, path, targets):
    corners, size_x, size_y, t2 = [], [], [], []
    for d in datasets:
        for c in d["cycles"]:
            corners += [k["error_m"] for k in c["corners"]]
            size_x.append(c["size_error_m"][0])
            size_y.append(c["size_error_m"][1])
            t2.append(c.get("t2_ms"))
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    histogram(axes[0][0], corners, "corner error, every corner", "m",
              [(targets["corner_p95"], "tab:orange", "p95 target"),
               (targets["corner_max"], MISSED, "max target")])
    histogram(axes[0][1], t2, "T2, every cycle", "ms", [(targets["t2"], MISSED, "p99 target")])
    histogram(axes[1][0], size_x, "size error along x", "found − truth (m)")
    histogram(axes[1][1], size_y, "size error along y", "found − truth (m)")
    fig.suptitle(f"the suite: {len(datasets)} dataset(s)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def check_report(report):
    """The fields read here, checked up front so that bad input gives one clear message."""
    if not isinstance(report, dict) or not isinstance(report.get("datasets"), list):
        raise ValueError("expected {\"datasets\": [...]} (hatch-eval --json)")
    for i, d in enumerate(report["datasets"]):
        where = f"datasets[{i}]"
        if not isinstance(d.get("name"), str) or not isinstance(d.get("cycles"), list):
            raise ValueError(f"{where}: expected name and cycles")
        for k, c in enumerate(d["cycles"]):
            at = f"{where}.cycles[{k}]"
            for key in ("truth_index", "found", "edges", "corners", "truth_size_m",
                        "size_error_m"):
                if key not in c:
                    raise ValueError(f"{at}.{key}: missing (hatch-eval too old?)")
            if not isinstance(c["edges"], dict):
                raise ValueError(f"{at}.edges: expected an object")
            for s in SIDES:
                e = c["edges"].get(s)
                if not isinstance(e, dict) or "truth_position_m" not in e:
                    raise ValueError(f"{at}.edges.{s}.truth_position_m: missing")


def main(argv):
    ap = argparse.ArgumentParser(description="plots of a hatch-eval --json report")
    ap.add_argument("report", help="hatch-eval --json output")
    ap.add_argument("--out-dir", required=True, help="where the PNG files go")
    ap.add_argument("--markdown", help="also write a '## Plots' section linking them here")
    ap.add_argument("--link-prefix", default="images/",
                    help="prefix of the links in the Markdown (relative to the report)")
    args = ap.parse_args(argv)
    try:
        with open(args.report, encoding="utf-8") as f:
            report = json.load(f)
        check_report(report)
    except (OSError, ValueError) as e:
        print(f"plot-results: {args.report}: {e}", file=sys.stderr)
        return 1
    plt = load_matplotlib()
    os.makedirs(args.out_dir, exist_ok=True)
    targets = targets_of(report)
    datasets = report["datasets"]
    md = ["## Plots", "",
          "Written by `tools/plot-results.py` from hatch-eval's JSON. Per multi-cycle scene: "
          "each edge's position (along the truth normal, at the truth edge's midpoint) and the "
          "size per cycle, found against truth, as the paper's Figure 12; red bands mark cycles "
          "that were not found. Then the same cycles as errors, and histograms over the suite.",
          ""]
    written = []
    for d in datasets:
        if len(d["cycles"]) < 2:
            continue  # one cycle is no series; it shows in the histograms
        stem = file_stem(d["name"])
        for suffix, draw in (("_cycles.png", lambda p: plot_cycles(plt, d, p)),
                             ("_cycle_errors.png",
                              lambda p: plot_cycle_errors(plt, d, p, targets))):
            name = stem + suffix
            draw(os.path.join(args.out_dir, name))
            written.append(name)
        nf = sum(1 for c in d["cycles"] if not c["found"])
        md += [f"### {d['name']} ({len(d['cycles'])} cycles, {nf} not found)", "",
               f"![{d['name']}: per cycle]({args.link_prefix}{stem}_cycles.png)", "",
               f"![{d['name']}: errors per cycle]({args.link_prefix}{stem}_cycle_errors.png)", ""]
    plot_histograms(plt, datasets, os.path.join(args.out_dir, "suite_histograms.png"), targets)
    written.append("suite_histograms.png")
    md += ["### Error histograms over the suite", "",
           f"![error histograms]({args.link_prefix}suite_histograms.png)", ""]
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as f:
            f.write("\n".join(md))
    for name in written:
        print(os.path.join(args.out_dir, name))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
