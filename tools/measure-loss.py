#!/usr/bin/env python3
"""How lost M8 data moves the corners: the measurement behind the loss policy's defaults
(scan.max_lost_fraction, scan.max_hole_deg; docs/beyond-paper.md "The loss policy").

For each scene: hatch-sim simulates it once; hatchd replays the capture as it is (the baseline)
and again with M8 data taken out, with the loss policy's limits opened (every scan evaluated),
and the corners of each cycle's measurement are compared with the baseline's by edge pair.
  - holes: every M8 frame inside a window of H degrees of the sweep is removed from the capture
    (tshark), at window centres every STEP degrees across the sweep;
  - random loss: the scene simulated again over UDP with udp_datagram_loss_probability p (the
    physics' noise is the same: the loss has its own random stream).

Usage: tools/measure-loss.py [--build build] [--out out/loss] [--scenes a.yaml b.yaml ...]
                             [--holes 1 2 4 8 16] [--step 4] [--fractions 0.01 0.05 0.2]
Prints a table per scene; --json FILE writes every figure.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)


def open_limits(yaml_text):
    # The limits wide open, so every scan is evaluated and its corners can be compared.
    return re.sub(r"^scan:\n", "scan:\n  max_lost_fraction: 1\n  max_hole_deg: 360\n", yaml_text,
                  count=1, flags=re.M)


def replay(build, config, capture, out_path):
    """The cycle objects of one replay, also written to out_path for hatch-eval."""
    out = run([os.path.join(build, "src/daemon/hatchd"), "replay", "--config", config, capture])
    with open(out_path, "w") as f:
        f.write(out.stdout)
    return [json.loads(line) for line in out.stdout.splitlines() if line.strip()]


def shift(build, results, reference):
    """The first cycle's largest corner shift against the reference run's first cycle, by edge
    pair (hatch-eval --reference, the one matcher); None unless both have all four corners."""
    out = run([os.path.join(build, "tools/hatch-eval/hatch-eval"), "--reference", reference,
               results])
    cycles = json.loads(out.stdout)["files"][0]["cycles"]
    return cycles[0]["max_shift_m"] if cycles else None


def scene_text_with(path, extra):
    text = open(path).read()
    return text.rstrip("\n") + "\n" + extra


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--build", default="build")
    ap.add_argument("--out", default="out/loss")
    ap.add_argument("--scenes", nargs="+", default=["config/scenes/railcar-s1-empty.yaml",
                                                    "config/scenes/demo.yaml",
                                                    "config/scenes/ship-circular.yaml"])
    ap.add_argument("--holes", nargs="+", type=float, default=[1, 2, 4, 8, 16])
    ap.add_argument("--step", type=float, default=4.0)
    ap.add_argument("--fractions", nargs="+", type=float, default=[0.01, 0.05, 0.1, 0.2, 0.3])
    ap.add_argument("--json")
    args = ap.parse_args()
    sim = os.path.join(args.build, "tools/hatch-sim/hatch-sim")
    report = {}
    for scene in args.scenes:
        name = os.path.splitext(os.path.basename(scene))[0]
        d = os.path.join(args.out, name)
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        # One cycle: the holes are per scan.
        text = open(scene).read()
        text = re.sub(r"^(\s+)count:.*$", r"\1count: 1", text, flags=re.M)
        one = os.path.join(d, "scene.yaml")
        open(one, "w").write(text)
        run([sim, one, "--out", d])
        cfg = os.path.join(d, "open.yaml")
        open(cfg, "w").write(open_limits(open(os.path.join(d, "hatchd.yaml")).read()))
        cap = os.path.join(d, "capture.pcapng")
        ref = os.path.join(d, "baseline.ndjson")
        base = replay(args.build, cfg, cap, ref)
        if not base or not base[0].get("found"):
            print(f"{name}: the baseline cycle is not found; skipped", file=sys.stderr)
            continue
        b0 = base[0]
        start = b0["scan"]["start"]
        truth = json.load(open(os.path.join(d, "truth.json")))
        pt = truth["scene"]["pt"]
        a0, a1 = pt["sweep_from_deg"], pt["sweep_to_deg"]
        speed = pt["speed_deg_s"]
        # The scan opens when the PT's motion is confirmed, a few samples after it started: the
        # sweep angle at time t is a0 + speed · (t − (the sweep's own start)); the sweep's start
        # is the scan's start less the confirmation (taken from the scan's extent).
        sweep_s = abs(a1 - a0) / speed
        t0 = b0["scan"]["end"] - sweep_s
        rows = []
        for h in args.holes:
            worst, worst_at, n = 0.0, None, 0
            lost_any = False
            c = min(a0, a1) + h / 2
            while c <= max(a0, a1) - h / 2 + 1e-9:
                tc = t0 + abs(c - a0) / speed
                lo, hi = tc - h / 2 / speed, tc + h / 2 / speed
                cut = os.path.join(d, "cut.pcapng")
                run(["tshark", "-r", cap, "-w", cut, "-Y",
                     f"not (tcp.srcport==4141 && frame.time_epoch >= {lo:.6f} && "
                     f"frame.time_epoch <= {hi:.6f})"])
                cut_results = os.path.join(d, "cut.ndjson")
                cycles = replay(args.build, cfg, cut, cut_results)
                s = shift(args.build, cut_results, ref) if cycles else None
                n += 1
                if cycles:
                    lost_any = lost_any or cycles[0]["loss"]["firings_lost"] > 0
                if s is None:
                    worst, worst_at = float("inf"), c
                elif s > worst:
                    worst, worst_at = s, c
                c += args.step
            rows.append({"hole_deg": h, "positions": n, "worst_shift_m": worst,
                         "worst_at_deg": worst_at, "loss_seen": lost_any})
            print(f"{name}: hole {h:5.1f} deg at {n} positions: worst corner shift "
                  f"{worst:.4f} m (at {worst_at} deg)")
        frows = []
        uref = os.path.join(d, "udp-baseline.ndjson")  # over UDP without loss: the baseline
        for p in [0.0] + args.fractions:
            du = os.path.join(d, f"udp{p}")
            os.makedirs(du, exist_ok=True)
            st = os.path.join(du, "scene.yaml")
            open(st, "w").write(scene_text_with(one, f"capture:\n  udp_datagram_loss_probability: {p}\n"))
            run([sim, st, "--out", du, "--udp"])
            cu = os.path.join(du, "open.yaml")
            open(cu, "w").write(open_limits(open(os.path.join(du, "hatchd.yaml")).read()))
            got = uref if p == 0.0 else os.path.join(du, "results.ndjson")
            cycles = replay(args.build, cu, os.path.join(du, "capture.pcapng"), got)
            os.remove(os.path.join(du, "capture.pcapng"))
            s = shift(args.build, got, uref) if cycles else None
            frac = cycles[0]["loss"]["fraction"] if cycles else None
            hole = cycles[0]["loss"]["largest_hole"]["deg"] if cycles else None
            frows.append({"p": p, "fraction": frac, "largest_hole_deg": hole, "shift_m": s})
            print(f"{name}: UDP datagram loss {p}: lost fraction {frac}, largest hole {hole} deg, "
                  f"corner shift {s}")
        os.remove(cap)
        report[name] = {"holes": rows, "random": frows}
    if args.json:
        json.dump(report, open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
