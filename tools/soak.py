#!/usr/bin/env python3
"""Soak test through the live path (docs/soak.md).

hatch-sim --live serves a rail car on loopback in real time (M8 over TCP, PT over Modbus/TCP),
`hatchd run` sweeps it bidirectionally with a short pause (a crane cycle every ~6 s instead of
~60 s: the acceleration), a subscriber takes every cycle, and hatchd's RSS, open fds, threads and
CPU time are sampled from /proc by its PID. Optionally a fault is injected every N seconds,
cycling through the simulator's fault commands; cycles near a fault may be "not found" (with a
reason), never wrong.

  tools/soak.py --duration-s 7200 --out DIR [--fault-every-s 600] [--check] [--plot PNG]
  tools/soak.py --replot DIR --plot PNG           (draw a finished run again)

Writes DIR/samples.csv, DIR/results.ndjson (every cycle object as received), DIR/cycles.jsonl (a
line a cycle, with its worst corner error), DIR/status.jsonl, DIR/faults.csv, DIR/eval.json and
DIR/eval.md (hatch-eval on the run), DIR/summary.json and the processes' logs. Corner errors are
hatch-eval's: it matches every corner to the truth's by its edge pair. With --check it exits 1
unless every criterion in summary.json holds:
  - no gap in the subscription's seq and no stretch without a cycle longer than 4 cycle periods
    (outside fault windows);
  - every cycle outside a fault window found; every found cycle within --tolerance-m of truth;
  - RSS after warm-up grows by at most --rss-growth-mib (fit over the run, and max - first);
  - open fds after warm-up at most the warm-up value + 2 (a reconnect in flight), and equal to
    it at the end;
  - both processes alive to the end, hatchd exits 0 on SIGTERM.
Stops its processes by PID (never by name). Loopback only.
"""

import argparse
import csv
import json
import math
import os
import re
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

SAMPLE_FIELDS = ["t_s", "rss_kib", "fds", "threads", "cpu_s", "cycles", "found"]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The faults, in turn (tools/hatch-sim/README.md "Fault injection"). A pair is (command,
# follow-up after 3 s or None).
FAULTS = [
    ("drop", None),
    ("garbage 5000", None),
    ("stall 1500", None),
    ("reboot 3000", None),
    ("pt-drop", None),
    ("pt-exceptions 10 4", None),
    ("pt-late 4 300", None),
    ("pt-wrong 5 10", None),
    ("pt-freeze on", "pt-freeze off"),
]


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.environ.get("HATCH_BUILD_DIR", os.path.join(ROOT, "build")))
    ap.add_argument("--scene", default=os.path.join(ROOT, "config/scenes/railcar-s1-empty.yaml"))
    ap.add_argument("--speed-deg-s", type=float, default=20.0, help="sweep speed (scene and scan)")
    ap.add_argument("--pause-s", type=float, default=1.0, help="hatchd scan.pause_s between sweeps")
    ap.add_argument("--duration-s", type=float, default=120.0)
    ap.add_argument("--warmup-s", type=float, default=None,
                    help="default: the history's fill time (110 cycles), at least 10 %% of the run, at most half")
    ap.add_argument("--sample-s", type=float, default=5.0)
    ap.add_argument("--status-s", type=float, default=60.0)
    ap.add_argument("--fault-every-s", type=float, default=0.0, help="0: no faults")
    ap.add_argument("--fault-window-s", type=float, default=20.0,
                    help="cycles ending within this long after a fault may be not found")
    ap.add_argument("--tolerance-m", type=float, default=0.15)
    ap.add_argument("--rss-growth-mib", type=float, default=2.0)
    ap.add_argument("--outlier-m", type=float, default=0.05,
                    help="found cycles with a worst corner error above this go whole to outliers.jsonl")
    ap.add_argument("--pt-max-gap-ms", type=float, default=None,
                    help="hatchd pt.max_gap_ms (default: hatchd's 100 ms); a shared test VM "
                    "stalls threads for 50-100 ms at times (docs/soak.md)")
    ap.add_argument("--max-incomplete", type=int, default=0,
                    help="cycles outside fault windows the daemon may mark 'scan incomplete' (a "
                    "starved test machine's PT gaps); they must not be found")
    ap.add_argument("--nice", type=int, default=0, help="niceness of hatchd and hatch-sim (root may go negative)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--plot", default=None, help="write an RSS/fds/cycles plot (needs matplotlib)")
    ap.add_argument("--replot", default=None, metavar="DIR")
    return ap.parse_args()


class Proc:
    """A child process we started, stopped by its PID."""

    def __init__(self, argv, out_path, err_path, stdin=None, nice=0):
        self.out = open(out_path, "wb")
        self.err = open(err_path, "wb")
        pre = (lambda: os.nice(nice)) if nice else None
        self.p = subprocess.Popen(argv, stdin=stdin, stdout=self.out, stderr=self.err, preexec_fn=pre)
        self.pid = self.p.pid
        if nice:
            # With sched_autogroup (sched(7)), nice orders threads only within one session; the
            # session's own weight against the others (a build beside the soak) is the
            # autogroup's nice. Root may lower it; otherwise this is a no-op.
            try:
                with open(f"/proc/{self.pid}/autogroup", "w") as f:
                    f.write(str(nice))
            except OSError:
                pass

    def alive(self):
        return self.p.poll() is None

    def stop(self, timeout_s=10.0):
        if self.p.poll() is None:
            os.kill(self.pid, signal.SIGTERM)
            try:
                self.p.wait(timeout_s)
            except subprocess.TimeoutExpired:
                os.kill(self.pid, signal.SIGKILL)
                self.p.wait()
        self.out.close()
        self.err.close()
        return self.p.returncode


def wait_for(pred, timeout_s, what):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    raise RuntimeError(f"soak: timed out waiting for {what}")


def file_text(path):
    try:
        with open(path, "r", errors="replace") as f:
            return f.read()
    except FileNotFoundError:
        return ""


def proc_sample(pid):
    tick = os.sysconf("SC_CLK_TCK")
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    cpu_s = (int(fields[11]) + int(fields[12])) / tick
    rss_kib = threads = 0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss_kib = int(line.split()[1])
            elif line.startswith("Threads:"):
                threads = int(line.split()[1])
    fds = len(os.listdir(f"/proc/{pid}/fd"))
    return cpu_s, rss_kib, fds, threads


def worst_corner_errors(args, out, truth_path, cycles):
    """Each cycle's largest corner error (m) from hatch-eval on DIR/results.ndjson against the live
    truth: None for a cycle not found, inf for a found one with a corner hatch-eval could not match
    to the truth (never a match by position)."""
    hatch_eval = os.path.join(args.build_dir, "tools/hatch-eval/hatch-eval")
    report = os.path.join(out, "eval.json")
    with open(os.path.join(out, "eval.md"), "w") as md:
        run = subprocess.run([hatch_eval, "--truth", truth_path, os.path.join(out, "results.ndjson"), "--name",
                              "soak", "--json", report], stdout=md, stderr=subprocess.PIPE)
    if run.returncode != 0:
        raise RuntimeError("soak: hatch-eval: " + run.stderr.decode(errors="replace").strip())
    evals = json.load(open(report))["datasets"][0]["cycles"]
    if [e.get("seq") for e in evals] != [c["seq"] for c in cycles]:
        raise RuntimeError(f"soak: hatch-eval's cycles ({report}) are not the cycles received")
    worst = []
    for e in evals:
        errs = [k["error_m"] for k in e["corners"]]
        worst.append(None if not e["found"] else math.inf if None in errs else max(errs))
    return worst


class JsonClient:
    def __init__(self, port):
        self.s = socket.create_connection(("127.0.0.1", port), timeout=5.0)
        self.s.setblocking(False)
        self.buf = b""
        self.next_id = 1

    def send(self, obj):
        self.s.setblocking(True)
        self.s.sendall((json.dumps(obj) + "\n").encode())
        self.s.setblocking(False)

    def ask(self, cmd):
        rid = self.next_id
        self.next_id += 1
        self.send({"cmd": cmd, "id": rid})
        return rid

    def poll(self, timeout_s):
        """Lines received within timeout_s (possibly none)."""
        r, _, _ = select.select([self.s], [], [], timeout_s)
        if r:
            chunk = self.s.recv(1 << 20)
            if not chunk:
                raise RuntimeError("soak: hatchd closed the JSON connection")
            self.buf += chunk
        out = []
        while b"\n" in self.buf:
            line, self.buf = self.buf.split(b"\n", 1)
            if line.strip():
                out.append(json.loads(line))
        return out


def linear_slope(xs, ys):
    n = len(xs)
    if n < 2:
        return 0.0
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return 0.0
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx


def write_scene(args, path):
    text = open(args.scene).read()
    text, n = re.subn(r"(?m)^(\s*speed_deg_s:\s*)[0-9.]+", lambda m: m.group(1) + f"{args.speed_deg_s:g}", text)
    if n != 1:
        raise RuntimeError(f"soak: {args.scene}: expected one pt speed_deg_s, found {n}")
    with open(path, "w") as f:
        f.write(text)


def tweak_hatchd_yaml(path, args):
    """The generated config with a free JSON port, bidirectional sweeps and the soak's pause."""
    text = open(path).read()
    text = re.sub(r"(?m)^server:\n(  .*\n)*", "", text)
    text, n = re.subn(r"(?m)^  pause_s: .*$", f"  pause_s: {args.pause_s:g}\n  bidirectional: true", text)
    if n != 1:
        raise RuntimeError(f"soak: {path}: no scan.pause_s to replace")
    if args.pt_max_gap_ms is not None:
        text, n = re.subn(r"(?m)^(  latency_ms: .*)$", lambda m: m.group(1) + f"\n  max_gap_ms: {args.pt_max_gap_ms:g}",
                          text)
        if n != 1:
            raise RuntimeError(f"soak: {path}: no pt.latency_ms to put max_gap_ms after")
    text += "server:\n  port: 0\n"
    with open(path, "w") as f:
        f.write(text)


def run(args, out):
    hatchd = os.path.join(args.build_dir, "src/daemon/hatchd")
    sim = os.path.join(args.build_dir, "tools/hatch-sim/hatch-sim")
    for exe in (hatchd, sim, os.path.join(args.build_dir, "tools/hatch-eval/hatch-eval")):
        if not os.access(exe, os.X_OK):
            raise RuntimeError(f"soak: {exe} not built")
    # The history (server.history_cycles, 100) fills in 100 cycle periods: RSS grows until then
    # (docs/soak.md), so the default warm-up covers it.
    period_s = 100.0 / args.speed_deg_s + args.pause_s
    warmup_s = args.warmup_s if args.warmup_s is not None else min(
        0.5 * args.duration_s, max(20.0, 0.1 * args.duration_s, 110.0 * period_s))

    scene = os.path.join(out, "scene.yaml")
    write_scene(args, scene)
    cfg = os.path.join(out, "hatchd.yaml")
    truth_path = os.path.join(out, "truth.json")
    sim_p = Proc([sim, scene, "--live", "--m8-port", "0", "--pt-port", "0", "--device-info-port", "-1",
                  "--config-out", cfg, "--truth-out", truth_path],
                 os.path.join(out, "sim.out"), os.path.join(out, "sim.err"), stdin=subprocess.PIPE, nice=args.nice)
    procs = [sim_p]
    try:
        wait_for(lambda: "READY" in file_text(os.path.join(out, "sim.out")) or not sim_p.alive(), 20, "hatch-sim READY")
        if not sim_p.alive():
            raise RuntimeError("soak: hatch-sim exited: " + file_text(os.path.join(out, "sim.err"))[-2000:])
        tweak_hatchd_yaml(cfg, args)
        d_p = Proc([hatchd, "run", "--config", cfg], os.path.join(out, "hatchd.out"),
                   os.path.join(out, "hatchd.err"), nice=args.nice)
        procs.append(d_p)
        port_m = wait_for(lambda: re.search(r"JSON [0-9.]+:([0-9]+)", file_text(os.path.join(out, "hatchd.err")))
                          or (None if d_p.alive() else "dead"), 20, "hatchd's JSON port")
        if port_m == "dead":
            raise RuntimeError("soak: hatchd exited: " + file_text(os.path.join(out, "hatchd.err"))[-2000:])
        client = JsonClient(int(port_m.group(1)))
        client.ask("subscribe")

        samples, cycles, faults = [], [], []
        status_f = open(os.path.join(out, "status.jsonl"), "w")
        # Streamed as they come, so that a run cut short still has its record.
        results_f = open(os.path.join(out, "results.ndjson"), "w")
        samples_f = open(os.path.join(out, "samples.csv"), "w", newline="")
        samples_w = csv.DictWriter(samples_f, fieldnames=SAMPLE_FIELDS)
        samples_w.writeheader()
        t0 = time.monotonic()
        next_sample = next_status = 0.0
        next_fault = args.fault_every_s if args.fault_every_s > 0 else math.inf
        fault_k, follow_up = 0, None
        last_status = None
        while True:
            now = time.monotonic() - t0
            if now >= args.duration_s:
                break
            if not sim_p.alive() or not d_p.alive():
                break
            for msg in client.poll(0.2):
                if msg.get("type") == "cycle":
                    results_f.write(json.dumps(msg) + "\n")
                    msg["_t_s"] = time.monotonic() - t0
                    cycles.append(msg)
                elif isinstance(msg.get("status"), dict):
                    last_status = msg
                    status_f.write(json.dumps({"t_s": now, "status": msg}) + "\n")
            if now >= next_sample:
                cpu, rss, fds, threads = proc_sample(d_p.pid)
                samples.append({"t_s": round(now, 2), "rss_kib": rss, "fds": fds, "threads": threads,
                                "cpu_s": cpu, "cycles": len(cycles),
                                "found": sum(1 for c in cycles if c.get("found"))})
                samples_w.writerow(samples[-1])
                samples_f.flush()
                results_f.flush()
                next_sample += args.sample_s
            if now >= next_status:
                client.ask("status")
                next_status += args.status_s
            if follow_up and now >= follow_up[0]:
                sim_p.p.stdin.write((follow_up[1] + "\n").encode())
                sim_p.p.stdin.flush()
                follow_up = None
            if now >= next_fault:
                cmd, after = FAULTS[fault_k % len(FAULTS)]
                fault_k += 1
                sim_p.p.stdin.write((cmd + "\n").encode())
                sim_p.p.stdin.flush()
                faults.append({"t_s": round(now, 2), "cmd": cmd})
                if after:
                    follow_up = (now + 3.0, after)
                next_fault += args.fault_every_s
        end_s = time.monotonic() - t0
        alive_to_end = sim_p.alive() and d_p.alive()
        # A last status for the counters.
        if d_p.alive():
            client.ask("status")
            for msg in client.poll(2.0):
                if isinstance(msg.get("status"), dict):
                    last_status = msg
                    status_f.write(json.dumps({"t_s": end_s, "status": msg}) + "\n")
        status_f.close()
        results_f.close()
        samples_f.close()
        hatchd_rc = d_p.stop()
        procs.remove(d_p)
    finally:
        for p in procs:
            p.stop()

    with open(os.path.join(out, "faults.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["t_s", "cmd"])
        w.writeheader()
        w.writerows(faults)
    err_m = worst_corner_errors(args, out, truth_path, cycles)
    with open(os.path.join(out, "cycles.jsonl"), "w") as cycles_f, \
            open(os.path.join(out, "outliers.jsonl"), "w") as outliers_f:
        for c, e in zip(cycles, err_m):
            slim = {k: c.get(k) for k in ("seq", "found", "reason", "t2_ms", "_t_s")}
            slim["err_m"] = e
            cycles_f.write(json.dumps(slim) + "\n")
            if e is not None and e > args.outlier_m:
                # The whole cycle object (edges, lines, σ, track) for a found cycle far from the
                # typical error, to be explained afterwards.
                outliers_f.write(json.dumps(c) + "\n")
    return evaluate(args, out, samples, cycles, err_m, faults, warmup_s, end_s, alive_to_end, hatchd_rc,
                    last_status)


def evaluate(args, out, samples, cycles, err_m, faults, warmup_s, end_s, alive_to_end, hatchd_rc, last_status):
    period_s = 2 * 100.0 / args.speed_deg_s / 2 + args.pause_s  # one sweep of the ±50° scene + pause

    def in_fault_window(t):
        return any(f["t_s"] - period_s <= t <= f["t_s"] + args.fault_window_s for f in faults)

    seqs = [c["seq"] for c in cycles]
    seq_gaps = [(a, b) for a, b in zip(seqs, seqs[1:]) if b != a + 1]
    times = [0.0] + [c["_t_s"] for c in cycles] + [end_s]
    long_silences = [(a, b) for a, b in zip(times, times[1:])
                     if b - a > 4 * period_s + 10 and not (in_fault_window(a) or in_fault_window(b))
                     and a > 0.0]
    not_found_clean = [{"seq": c["seq"], "t_s": round(c["_t_s"], 1), "reason": c.get("reason")}
                       for c in cycles if not c.get("found") and not in_fault_window(c["_t_s"])]
    incomplete_clean = [c for c in not_found_clean if (c["reason"] or "").startswith("scan incomplete")]
    reasons = {}
    for c in cycles:
        if not c.get("found"):
            key = re.sub(r"[0-9.]+ %", "N %", c.get("reason") or "")
            reasons[key] = reasons.get(key, 0) + 1
    not_found_fault = [c for c in cycles if not c.get("found") and in_fault_window(c["_t_s"])]
    errors = [e for e in err_m if e is not None]
    wrong = [{"seq": c["seq"], "err_m": round(e, 3)} for c, e in zip(cycles, err_m)
             if e is not None and e > args.tolerance_m]
    t2 = sorted(c["t2_ms"] for c in cycles if "t2_ms" in c)

    post = [s for s in samples if s["t_s"] >= warmup_s]
    rss_ok = fds_ok = True
    rss = {}
    if len(post) >= 2:
        xs = [s["t_s"] / 3600.0 for s in post]
        ys = [s["rss_kib"] / 1024.0 for s in post]
        slope = linear_slope(xs, ys)
        fit_growth = slope * (xs[-1] - xs[0])
        rss = {"warmup_mib": round(ys[0], 2), "min_mib": round(min(ys), 2), "max_mib": round(max(ys), 2),
               "end_mib": round(ys[-1], 2), "slope_mib_per_h": round(slope, 3),
               "fit_growth_mib": round(fit_growth, 3), "max_minus_first_mib": round(max(ys) - ys[0], 2)}
        rss_ok = fit_growth <= args.rss_growth_mib and max(ys) - ys[0] <= args.rss_growth_mib
        fd0 = post[0]["fds"]
        fds_ok = max(s["fds"] for s in post) <= fd0 + 2 and post[-1]["fds"] == fd0
    fds = {"warmup": post[0]["fds"] if post else None, "min": min((s["fds"] for s in post), default=None),
           "max": max((s["fds"] for s in post), default=None), "end": post[-1]["fds"] if post else None}
    cpu = {}
    if len(samples) >= 2:
        dt = samples[-1]["t_s"] - samples[0]["t_s"]
        cpu = {"percent_of_one_core": round(100.0 * (samples[-1]["cpu_s"] - samples[0]["cpu_s"]) / dt, 2) if dt else None}

    criteria = {
        "alive_to_end": alive_to_end,
        "hatchd_exit_0": hatchd_rc == 0,
        "no_seq_gap": not seq_gaps,
        "no_long_silence": not long_silences,
        # Outside fault windows every cycle is found, except at most --max-incomplete ones the
        # daemon itself marked incomplete (and so did not report as found).
        "found_outside_faults": len(not_found_clean) == len(incomplete_clean)
        and len(incomplete_clean) <= args.max_incomplete,
        "never_wrong": not wrong,
        "rss_flat": rss_ok,
        "fds_flat": fds_ok,
        "cycles_seen": len(cycles) >= max(1, int(0.5 * (end_s - warmup_s) / period_s)),
    }
    counters = {}
    if last_status:
        st = last_status.get("status", last_status)
        for path in (("m8", "disconnects"), ("m8", "silence_timeouts"), ("m8", "framer_resyncs"),
                     ("m8", "connects"), ("pt", "timeouts"), ("pt", "reconnects"), ("pt", "protocol_errors"),
                     ("pt", "exceptions"), ("pt", "track_inserts"), ("pipeline", "cycles"),
                     ("pipeline", "cycles_found"), ("pipeline", "scans_discarded"),
                     ("pipeline", "firings_dropped_pt"), ("m8", "loss")):
            v = st
            for k in path:
                v = v.get(k) if isinstance(v, dict) else None
            counters[".".join(path)] = v
    summary = {
        "duration_s": round(end_s, 1), "warmup_s": warmup_s, "cycle_period_s": period_s,
        "cycles": len(cycles), "found": len(errors), "not_found_in_fault_windows": len(not_found_fault),
        "not_found_outside_faults": not_found_clean, "not_found_by_reason": reasons, "wrong": wrong, "seq_gaps": seq_gaps,
        "long_silences": long_silences, "faults": len(faults),
        "corner_error_m": {"median": round(sorted(errors)[len(errors) // 2], 4) if errors else None,
                           "p95": round(sorted(errors)[int(0.95 * (len(errors) - 1))], 4) if errors else None,
                           "max": round(max(errors), 4) if errors else None},
        "t2_ms": {"median": t2[len(t2) // 2] if t2 else None, "p99": t2[int(0.99 * (len(t2) - 1))] if t2 else None,
                  "max": t2[-1] if t2 else None},
        "rss": rss, "fds": fds, "cpu": cpu, "counters_at_end": counters,
        "criteria": criteria, "ok": all(criteria.values()),
    }
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    return summary


def plot(out, png):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("soak: matplotlib not available (python3-matplotlib); no plot", file=sys.stderr)
        return False
    rows = list(csv.DictReader(open(os.path.join(out, "samples.csv"))))
    faults = list(csv.DictReader(open(os.path.join(out, "faults.csv"))))
    summary = json.load(open(os.path.join(out, "summary.json")))
    t = [float(r["t_s"]) / 60.0 for r in rows]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axes[0].plot(t, [int(r["rss_kib"]) / 1024.0 for r in rows], lw=1)
    axes[0].set_ylabel("hatchd RSS (MiB)")
    axes[1].plot(t, [int(r["fds"]) for r in rows], lw=1, label="open fds")
    axes[1].plot(t, [int(r["threads"]) for r in rows], lw=1, label="threads")
    axes[1].set_ylabel("count")
    axes[1].legend(loc="upper right")
    axes[2].plot(t, [int(r["cycles"]) for r in rows], lw=1, label="cycles")
    axes[2].plot(t, [int(r["found"]) for r in rows], lw=1, label="found")
    axes[2].set_ylabel("cycles")
    axes[2].set_xlabel("time (min)")
    axes[2].legend(loc="upper left")
    for ax in axes:
        ax.axvline(summary["warmup_s"] / 60.0, color="grey", ls=":", lw=1)
        for f in faults:
            ax.axvline(float(f["t_s"]) / 60.0, color="tab:red", alpha=0.25, lw=0.8)
    axes[0].set_title(f"hatchd soak: {summary['duration_s'] / 3600:.2f} h, {summary['cycles']} cycles, "
                      f"{summary['faults']} faults (red), warm-up dotted")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    return True


def main():
    # SIGTERM unwinds like an exception, so the children are stopped by the finally blocks.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit("soak: terminated"))
    args = parse_args()
    if args.replot:
        if not args.plot:
            sys.exit("soak: --replot needs --plot PNG")
        sys.exit(0 if plot(args.replot, args.plot) else 1)
    out = args.out or tempfile.mkdtemp(prefix="hatch-soak.")
    os.makedirs(out, exist_ok=True)
    summary = run(args, out)
    if args.plot:
        plot(out, args.plot)
    brief = {k: summary[k] for k in ("duration_s", "cycles", "found", "not_found_in_fault_windows", "faults",
                                     "not_found_by_reason",
                                     "corner_error_m", "t2_ms", "rss", "fds", "cpu", "criteria", "ok")}
    print(json.dumps(brief, indent=2))
    if args.out is None and summary["ok"] and not args.plot:
        shutil.rmtree(out, ignore_errors=True)  # a temporary run that passed leaves nothing
        print("soak: OK")
    else:
        print(f"soak: {'OK' if summary['ok'] else 'FAILED'} ({out}/summary.json)")
    if args.check and not summary["ok"]:
        sys.exit(1)


if __name__ == "__main__":
    main()
