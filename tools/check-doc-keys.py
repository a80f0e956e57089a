#!/usr/bin/env python3
"""Keeps the docs honest where that is cheap: every config key the Markdown docs name in
backquotes (`hatch.min_edge_length_x_m`, `scan.max_hole_deg`, `pt.latency_ms`, ...) must be a
key of hatchd's resolved configuration, as `hatchd check-config` prints it for the documented
config/hatchd.yaml.

Usage: tools/check-doc-keys.py HATCHD [--config config/hatchd.yaml] [FILE.md ...]
(default: README.md, docs/*.md but the scene and status reports, tools/*/README.md but
hatch-sim's, drivers/*/README.md; lines that speak of a scene or hatch-sim are skipped)
Exit 1 naming each unknown key with its file and line; 0 when all are known.
"""
import argparse
import glob
import os
import re
import subprocess
import sys

SECTIONS = ("lidar", "pt", "scan", "geofence", "hatch", "result", "world", "server", "log",
            "plc", "http", "record")
# A key path in backquotes: section.key[.key...], optionally followed by ": value".
KEY = re.compile(r"`((?:%s)(?:\.[a-z0-9_]+)+)(?::[^`]*)?`" % "|".join(SECTIONS))


def resolved_keys(hatchd, config):
    out = subprocess.run([hatchd, "check-config", "--config", config], capture_output=True,
                         text=True, check=True).stdout
    keys, stack = set(), []
    for line in out.splitlines():
        if not line.strip() or line.lstrip().startswith("#") or line.lstrip().startswith("- "):
            continue
        m = re.match(r"^( *)([A-Za-z0-9_]+):", line)
        if not m:
            continue
        depth = len(m.group(1)) // 2
        stack = stack[:depth] + [m.group(2)]
        keys.add(".".join(stack))
    return keys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hatchd")
    ap.add_argument("--config", default="config/hatchd.yaml")
    ap.add_argument("files", nargs="*")
    args = ap.parse_args()
    keys = resolved_keys(args.hatchd, args.config)
    # A signal's settings live under pt.registers.signals.<name>; the docs name signals by
    # their own names too.
    # Left out: the scene docs (their keys are hatch-sim's: `pt.latency_s`, `hatch.yaw_deg`)
    # and the reliability and soak reports (they name status counters: `pt.timeouts`). Lines
    # that speak of a scene or hatch-sim are scene keys too.
    scene_docs = {"docs/random-suite.md", "docs/reliability.md", "docs/soak.md"}
    files = args.files or (["README.md"] +
                           [f for f in sorted(glob.glob("docs/*.md")) if f not in scene_docs] +
                           [f for f in sorted(glob.glob("tools/*/README.md"))
                            if not f.startswith("tools/hatch-sim/")] +
                           sorted(glob.glob("drivers/*/README.md")))
    bad = []
    named = 0
    for f in files:
        if not os.path.exists(f):
            continue
        for n, line in enumerate(open(f, encoding="utf-8"), 1):
            if re.search(r"scene|hatch-sim", line, re.I):
                continue
            for m in KEY.finditer(line):
                key = m.group(1)
                named += 1
                # A key and everything below it: `hatch.acceptance` names a section.
                if key not in keys and not any(k.startswith(key + ".") for k in keys):
                    bad.append(f"{f}:{n}: `{key}` is not a key of hatchd's config")
    for b in bad:
        print(b)
    print(f"check-doc-keys: {named} key references in {len(files)} files, {len(bad)} unknown")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
