#!/usr/bin/python3
"""What the commissioning page and Prometheus cost hatchd live.

hatch-sim --live serves a scene on loopback, `hatchd run` drives the sweeps with the page and
/metrics enabled, a subscriber on the JSON socket collects every cycle, and hatchd's CPU time is
read from /proc/<pid>/stat by its PID (as tools/measure-live.sh does). The run is a sequence of
phases: A, nothing on the page's port; B, five headless Chromium instances with the page open
(it updates itself by server-sent events and polls /api/status every 2 s) and Debian's
Prometheus scraping /metrics every second. Per phase it reports the cycles, hatchd's CPU, T2 and
end_known_after, and B against A in %; then the bytes of the page's first load and of each
live update.

Run it with /usr/bin/python3 (Debian's python3-selenium is importable there only):

    /usr/bin/python3 tools/measure-web-load.py --phase-s 180 --phases ABA

Needs chromium, chromium-driver, python3-selenium and prometheus (tools/install-deps.sh).
Loopback only; every process it starts is stopped by its PID; its temp folder is removed."""
import argparse
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TICK = os.sysconf("SC_CLK_TCK")
TOKEN = "measure-web-load-token"


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def proc_cpu_s(pid):
    """utime + stime of one process, in seconds (0 when it is gone)."""
    try:
        f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(f[11]) + int(f[12])) / TICK


def descendants(pid):
    """The PIDs below `pid` (children, grandchildren, ...), from /proc's ppid fields."""
    kids = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            ppid = int(open(f"/proc/{d}/stat").read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        kids.setdefault(ppid, []).append(int(d))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in kids.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def machine_busy():
    """(busy, total) jiffies of all CPUs from /proc/stat."""
    f = [int(x) for x in open("/proc/stat").readline().split()[1:]]
    idle = f[3] + f[4]
    return sum(f[:8]) - idle, sum(f[:8])


def pct(sorted_vals, p):
    """Nearest-rank percentile; with fewer than 100 values p99 is the maximum."""
    if not sorted_vals:
        return float("nan")
    k = max(0, math.ceil(p / 100.0 * len(sorted_vals)) - 1)
    return sorted_vals[k]


def change(b, a):
    return float("nan") if not a else 100.0 * (b - a) / a


class Subscriber(threading.Thread):
    """Every cycle object from the JSON socket, with its arrival time and its line's size."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.sock.sendall(b'{"cmd":"subscribe"}\n')
        self.sock.settimeout(1.0)
        self.cycles = []  # (monotonic arrival, line bytes, cycle object)
        self.stop = False
        self.lock = threading.Lock()

    def run(self):
        buf = b""
        while not self.stop:
            try:
                chunk = self.sock.recv(1 << 16)
                if not chunk:
                    return
                buf += chunk
            except socket.timeout:
                continue
            except OSError:
                return
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                try:
                    j = json.loads(line)
                except ValueError:
                    continue
                if j.get("type") == "cycle":
                    with self.lock:
                        self.cycles.append((time.monotonic(), len(line) + 1, j))

    def close(self):
        self.stop = True
        self.join(timeout=3)
        self.sock.close()


def json_request(port, obj):
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        f = s.makefile("rwb")
        f.write((json.dumps(obj) + "\n").encode())
        f.flush()
        return json.loads(f.readline())


def http_get(base, path):
    """(body bytes, header bytes) of one GET, as urllib sees them."""
    with urllib.request.urlopen(base + path, timeout=10) as r:
        body = r.read()
        head = sum(len(k) + len(v) + 4 for k, v in r.getheaders()) + len("HTTP/1.1 200 OK\r\n\r\n")
    return len(body), head


def read_events(port, want=("cycle", "view"), timeout=10.0):
    """Opens /events with a raw socket and returns {event name: bytes on the wire} for the first
    event of each name in `want` (the sticky ones, sent at once on connect)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    s.sendall(f"GET /events HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
              "Accept: text/event-stream\r\n\r\n".encode())
    buf, sizes, head = b"", {}, None
    end = time.monotonic() + timeout
    try:
        while time.monotonic() < end and len(sizes) < len(want):
            chunk = s.recv(1 << 16)
            if not chunk:
                break
            buf += chunk
            if head is None and b"\r\n\r\n" in buf:
                h, buf = buf.split(b"\r\n\r\n", 1)
                head = h.decode(errors="replace")
                if "chunked" in head.lower():
                    raise RuntimeError("/events is chunked; this reader does not decode it")
            while head is not None and b"\n\n" in buf:
                ev, buf = buf.split(b"\n\n", 1)
                name = None
                for ln in ev.split(b"\n"):
                    if ln.startswith(b"event:"):
                        name = ln[6:].strip().decode()
                if name in want and name not in sizes:
                    sizes[name] = len(ev) + 2
    finally:
        s.close()
    return sizes, head


def new_driver(chromium, chromedriver):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1400,2300"):
        opts.add_argument(a)
    service = Service(chromedriver)
    return webdriver.Chrome(service=service, options=opts), service


class Load:
    """Phase B's load: N browsers with the page open and a Prometheus scraping /metrics."""

    def __init__(self, args, page_port, work):
        self.args, self.page_port, self.work = args, page_port, work
        self.drivers, self.prom, self.prom_port = [], None, None
        self.roots = []  # PIDs whose process trees are the load (chromedriver, prometheus)

    def start(self):
        base = f"http://127.0.0.1:{self.page_port}/"
        for i in range(self.args.browsers):
            d, service = new_driver(self.args.chromium, self.args.chromedriver)
            d.set_page_load_timeout(30)
            d.get(base)
            self.drivers.append((d, service))
            self.roots.append(service.process.pid)
        if self.args.scrape_s > 0:
            cfg = os.path.join(self.work, "prometheus.yml")
            with open(cfg, "w") as f:
                ms = int(round(self.args.scrape_s * 1000))
                f.write(f"global: {{scrape_interval: {ms}ms, evaluation_interval: {ms}ms}}\n"
                        "scrape_configs:\n"
                        "  - job_name: hatchd\n"
                        f"    static_configs: [{{targets: ['127.0.0.1:{self.page_port}']}}]\n")
            self.prom_port = free_port()
            self.prom_log = open(os.path.join(self.work, "prometheus.log"), "w")
            self.prom = subprocess.Popen(
                [self.args.prometheus, "--config.file=" + cfg,
                 "--storage.tsdb.path=" + os.path.join(self.work, "prom-data"),
                 f"--web.listen-address=127.0.0.1:{self.prom_port}"],
                stdout=subprocess.DEVNULL, stderr=self.prom_log)
            self.roots.append(self.prom.pid)

            def ready():
                if self.prom.poll() is not None:
                    raise RuntimeError("prometheus exited:\n" + open(self.prom_log.name).read()[-2000:])
                try:
                    with urllib.request.urlopen(f"http://127.0.0.1:{self.prom_port}/-/ready",
                                                timeout=2) as r:
                        return r.status == 200
                except OSError:
                    return False
            wait_for(ready, 60, "Prometheus to be ready")

    def pids(self):
        out = []
        for r in self.roots:
            out.append(r)
            out.extend(descendants(r))
        return out

    def check(self, last_seq):
        """What the browsers show and what Prometheus scraped, at the phase's end."""
        shown = []
        for d, _ in self.drivers:
            try:
                shown.append(d.execute_script(
                    "var e = document.getElementById('cycle-seq'); return e ? e.textContent : null"))
            except Exception as e:  # noqa: BLE001 - reported, not fatal
                shown.append(f"error: {e}")
        scrapes = None
        if self.prom is not None:
            try:
                import urllib.parse
                q = urllib.parse.urlencode({"query": 'count_over_time(up{job="hatchd"}[1h])'})
                with urllib.request.urlopen(
                        f"http://127.0.0.1:{self.prom_port}/api/v1/query?{q}", timeout=5) as r:
                    res = json.load(r)["data"]["result"]
                q = urllib.parse.urlencode({"query": 'sum_over_time(up{job="hatchd"}[1h])'})
                with urllib.request.urlopen(
                        f"http://127.0.0.1:{self.prom_port}/api/v1/query?{q}", timeout=5) as r:
                    up = json.load(r)["data"]["result"]
                scrapes = (int(float(res[0]["value"][1])) if res else 0,
                           int(float(up[0]["value"][1])) if up else 0)
            except Exception as e:  # noqa: BLE001
                scrapes = f"error: {e}"
        return shown, scrapes

    def page_transfer(self):
        """One browser's own view of its first load (Resource Timing: the document and every
        fetched resource; the event stream is still open, so it is not listed)."""
        if not self.drivers:
            return None
        d = self.drivers[0][0]
        entries = d.execute_script(
            "return performance.getEntries().filter(e => e.entryType === 'navigation' || "
            "e.entryType === 'resource').map(e => [e.name, e.transferSize, e.encodedBodySize]);")
        first, seen = [], set()
        for name, size, body in entries:  # the first fetch of each; /api/status repeats every 2 s
            if name not in seen:
                seen.add(name)
                first.append((name, size, body))
        return first

    def stop(self):
        for d, service in self.drivers:
            try:
                d.quit()  # closes the browser and stops its chromedriver
            except Exception:  # noqa: BLE001
                pass
            p = service.process
            if p is not None and p.poll() is None:
                p.terminate()
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
        self.drivers = []
        if self.prom is not None:
            self.prom.terminate()
            try:
                self.prom.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.prom.kill()
                self.prom.wait()
            self.prom_log.close()
            self.prom = None
            shutil.rmtree(os.path.join(self.work, "prom-data"), ignore_errors=True)
        self.roots = []


def wait_for(pred, seconds, what):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.1)
    raise RuntimeError(f"timed out waiting for {what}")


def patch_config(path, scan_s, pause_s):
    """server on a free port, the page and /metrics on, and (optionally) the sweep speed that
    makes the scan last scan_s seconds."""
    s = open(path).read()
    s = re.sub(r"(?m)^server:\n(  .*\n)*", "", s)
    s = re.sub(r"(?m)^http:\n(  .*\n)*", "", s)
    note = ""
    if scan_s > 0:
        lo = float(re.search(r"(?m)^  from_deg: *(\S+)", s).group(1))
        hi = float(re.search(r"(?m)^  to_deg: *(\S+)", s).group(1))
        speed = abs(hi - lo) / scan_s
        s, n = re.subn(r"(?m)^  speed_deg_s: *\S+", f"  speed_deg_s: {speed:.4f}", s)
        if n != 1:
            raise RuntimeError("scan.speed_deg_s not found once in the generated config")
        note = f"sweep {lo:g}..{hi:g} deg at {speed:.4f} deg/s = {scan_s:g} s"
    if pause_s >= 0:
        s, n = re.subn(r"(?m)^  pause_s: *\S+", f"  pause_s: {pause_s:g}", s)
        if n != 1:
            raise RuntimeError("scan.pause_s not found once in the generated config")
    s += ("server:\n  port: 0\n"
          f"http: {{enabled: true, port: 0, control_token: {TOKEN}}}\n")
    open(path, "w").write(s)
    return note


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scene", default="config/scenes/ship-s3-empty.yaml")
    p.add_argument("--phase-s", type=float, default=180.0, help="length of each phase")
    p.add_argument("--phases", default="ABA", help="A: nothing connected; B: browsers + Prometheus")
    p.add_argument("--settle-s", type=float, default=10.0,
                   help="after the load starts or stops, before the phase's window opens")
    p.add_argument("--scan-s", type=float, default=12.0,
                   help="sweep speed set so that a scan lasts this long (0: the scene's)")
    p.add_argument("--pause-s", type=float, default=1.0, help="scan.pause_s (-1: the scene's)")
    p.add_argument("--browsers", type=int, default=5)
    p.add_argument("--scrape-s", type=float, default=1.0, help="Prometheus scrape interval (0: none)")
    p.add_argument("--build-dir", default=os.environ.get("HATCH_BUILD_DIR", "build"))
    p.add_argument("--chromium", default="/usr/bin/chromium")
    p.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    p.add_argument("--prometheus", default="/usr/bin/prometheus")
    p.add_argument("--json-out", default="", help="also write the figures as JSON here")
    args = p.parse_args()
    os.chdir(ROOT)
    if not set(args.phases) <= {"A", "B"} or "A" not in args.phases or "B" not in args.phases:
        p.error("--phases: a sequence of A and B with at least one of each")
    if "B" in args.phases:
        try:
            import selenium  # noqa: F401
        except ImportError:
            p.error("python3-selenium is not importable: run with /usr/bin/python3")
        for tool in (args.chromium, args.chromedriver) + ((args.prometheus,) if args.scrape_s else ()):
            if not shutil.which(tool):
                p.error(f"{tool} is not installed")

    work = tempfile.mkdtemp(prefix="hatch-measure-web.")
    procs = []
    load = None
    sub = None
    try:
        sim_out = open(os.path.join(work, "sim.out"), "w+")
        sim = subprocess.Popen(
            [os.path.join(args.build_dir, "tools/hatch-sim/hatch-sim"), args.scene, "--live",
             "--m8-port", "0", "--pt-port", "0", "--device-info-port", "-1",
             "--config-out", os.path.join(work, "hatchd.yaml"),
             "--truth-out", os.path.join(work, "truth.json")],
            stdin=subprocess.DEVNULL, stdout=sim_out,
            stderr=open(os.path.join(work, "sim.err"), "w"))
        procs.append(sim)
        wait_for(lambda: "READY" in open(sim_out.name).read(), 30, "hatch-sim's READY line")
        scan_note = patch_config(os.path.join(work, "hatchd.yaml"), args.scan_s, args.pause_s)
        err_path = os.path.join(work, "hatchd.err")
        hatchd = subprocess.Popen(
            [os.path.join(args.build_dir, "src/daemon/hatchd"), "run", "--config",
             os.path.join(work, "hatchd.yaml")],
            stdin=subprocess.DEVNULL, stdout=open(os.path.join(work, "hatchd.out"), "w"),
            stderr=open(err_path, "w"))
        procs.append(hatchd)

        def ports():
            if hatchd.poll() is not None:
                raise RuntimeError("hatchd exited:\n" + open(err_path).read()[-3000:])
            t = open(err_path).read()
            j = re.search(r"JSON [0-9.]*:(\d+)", t)
            w = re.search(r"the page: http://127\.0\.0\.1:(\d+)/", t)
            return (int(j.group(1)), int(w.group(1))) if j and w else None
        json_port, page_port = wait_for(ports, 30, "hatchd's JSON and page ports")
        base = f"http://127.0.0.1:{page_port}"
        log(f"hatchd pid {hatchd.pid}: JSON 127.0.0.1:{json_port}, page {base}/; {scan_note}")
        sub = Subscriber(json_port)
        sub.start()
        # The first cycle is a warm-up (the PT moves to the sweep start): wait for it.
        wait_for(lambda: len(sub.cycles) >= 1, 120, "the first cycle")
        log("first cycle in; phases start")

        phases = []
        load = Load(args, page_port, work)
        for k, ph in enumerate(args.phases):
            want_load = ph == "B"
            if want_load and not load.drivers:
                log(f"phase {k + 1} ({ph}): starting {args.browsers} browsers and Prometheus")
                load.start()
            elif not want_load and load.drivers:
                log(f"phase {k + 1} ({ph}): stopping the browsers and Prometheus")
                load.stop()
            time.sleep(args.settle_s)
            lp = load.pids()
            t0, c0 = time.monotonic(), proc_cpu_s(hatchd.pid)
            m0 = machine_busy()
            l0 = sum(proc_cpu_s(x) for x in lp)
            log(f"phase {k + 1} ({ph}): {args.phase_s:.0f} s window opens")
            time.sleep(args.phase_s)
            t1, c1 = time.monotonic(), proc_cpu_s(hatchd.pid)
            m1 = machine_busy()
            l1 = sum(proc_cpu_s(x) for x in lp)  # the same processes as at the start
            load1 = open("/proc/loadavg").read().split()[0]
            with sub.lock:
                cyc = [(t, n, c) for t, n, c in sub.cycles if t0 <= t < t1]
            rec = {"phase": ph, "wall_s": t1 - t0, "hatchd_cpu_s": c1 - c0,
                   "cpu_pct": 100.0 * (c1 - c0) / (t1 - t0),
                   "machine_busy_pct": 100.0 * (m1[0] - m0[0]) / max(1, m1[1] - m0[1]),
                   "load_cpu_pct": 100.0 * (l1 - l0) / (t1 - t0),
                   "loadavg_1m_end": float(load1),
                   "cycles": len(cyc), "found": sum(1 for _, _, c in cyc if c.get("found")),
                   "t2_ms": sorted(c.get("t2_ms", float("nan")) for _, _, c in cyc),
                   "eka_ms": sorted(c.get("end_known_after_ms", float("nan")) for _, _, c in cyc),
                   "cycle_line_bytes": [n for _, n, _ in cyc],
                   "not_found": [(c.get("seq"), c.get("reason")) for _, _, c in cyc
                                 if not c.get("found")]}
            if want_load:
                last_seq = cyc[-1][2].get("seq") if cyc else None
                rec["browsers_show"], rec["prometheus_scrapes_up"] = load.check(last_seq)
                rec["last_seq"] = last_seq
                rec["page_transfer"] = load.page_transfer()
            phases.append(rec)
            log(f"phase {k + 1} ({ph}): {rec['cycles']} cycles, hatchd CPU {rec['cpu_pct']:.2f} %, "
                f"machine {rec['machine_busy_pct']:.0f} % busy")
        if load.drivers:
            load.stop()

        # Bytes: the page's first load (what index.html and app.js fetch at start) and the
        # live updates (the sticky events on /events, the cycle lines, the view's size).
        first = {}
        for path in ("/", "/style.css", "/app.js", "/api/history", "/api/config", "/api/status"):
            first[path] = http_get(base, path)
        with urllib.request.urlopen(base + "/api/history", timeout=10) as r:
            hist = json.load(r)
        hist_entries = [len(json.dumps(e, separators=(",", ":"))) for e in hist]
        ev_sizes, ev_head = read_events(page_port)
        status = json_request(json_port, {"cmd": "status"})
        view = ((status.get("status") or {}).get("http") or {}).get("view", {})
        with urllib.request.urlopen(base + "/metrics", timeout=10) as r:
            metrics = r.read().decode()
    finally:
        if sub is not None:
            sub.close()
        if load is not None:
            load.stop()
        for pr in reversed(procs):  # hatchd, then hatch-sim: our own children, by PID
            if pr.poll() is None:
                pr.send_signal(signal.SIGTERM)
                try:
                    pr.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    pr.kill()
                    pr.wait()
        shutil.rmtree(work, ignore_errors=True)

    report(args, scan_note, phases, first, ev_sizes, view, metrics, sub, hist_entries)
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump({"scene": args.scene, "scan": scan_note, "phases": phases,
                       "first_load": first, "events": ev_sizes, "view": view}, f, indent=1)
    return 0


def report(args, scan_note, phases, first, ev_sizes, view, metrics, sub, hist_entries):
    print(f"scene {args.scene}; {scan_note or 'the scene sweep'}; scan.pause_s {args.pause_s:g}; "
          f"phases {args.phases} of {args.phase_s:.0f} s (after {args.settle_s:.0f} s settling); "
          f"B = {args.browsers} headless Chromium with the page open + Prometheus every "
          f"{args.scrape_s:g} s")
    print("| phase | cycles (found) | hatchd CPU, % of one core | T2 p50 / p99 (ms) | "
          "end_known_after p50 / p99 (ms) | machine busy (2 cores) | browsers + Prometheus CPU |")
    print("|---|---|---|---|---|---|---|")
    for k, r in enumerate(phases):
        other = f"{r['load_cpu_pct']:.0f} %" if r["phase"] == "B" else "–"
        print(f"| {k + 1} {r['phase']} | {r['cycles']} ({r['found']}) | {r['cpu_pct']:.2f} | "
              f"{pct(r['t2_ms'], 50):.3f} / {pct(r['t2_ms'], 99):.3f} | "
              f"{pct(r['eka_ms'], 50):.1f} / {pct(r['eka_ms'], 99):.1f} | "
              f"{r['machine_busy_pct']:.0f} % | {other} |")

    def pooled(ph):
        rs = [r for r in phases if r["phase"] == ph]
        wall = sum(r["wall_s"] for r in rs)
        return {"cpu": 100.0 * sum(r["hatchd_cpu_s"] for r in rs) / wall,
                "t2": sorted(x for r in rs for x in r["t2_ms"]),
                "eka": sorted(x for r in rs for x in r["eka_ms"]),
                "n": sum(r["cycles"] for r in rs)}
    a, b = pooled("A"), pooled("B")
    print(f"B against A (A pooled: {a['n']} cycles; B: {b['n']} cycles; p99 of fewer than 100 "
          "values is their maximum):")
    for name, fa, fb in (("hatchd CPU", a["cpu"], b["cpu"]),
                         ("T2 p50", pct(a["t2"], 50), pct(b["t2"], 50)),
                         ("T2 p99", pct(a["t2"], 99), pct(b["t2"], 99)),
                         ("end_known_after p50", pct(a["eka"], 50), pct(b["eka"], 50)),
                         ("end_known_after p99", pct(a["eka"], 99), pct(b["eka"], 99))):
        print(f"  {name}: A {fa:.3f}, B {fb:.3f}: {change(fb, fa):+.1f} %")
    for k, r in enumerate(phases):
        for seq, why in r["not_found"]:
            print(f"phase {k + 1}: cycle {seq} not found: {why}")
        if r["phase"] == "B":
            print(f"phase {k + 1}: the browsers show cycle {r.get('browsers_show')} "
                  f"(last cycle in the window: {r.get('last_seq')}); Prometheus scrapes "
                  f"(total, up): {r.get('prometheus_scrapes_up')}")
            if r.get("page_transfer"):
                tr = r["page_transfer"]
                print(f"phase {k + 1}: one browser's Resource Timing: "
                      + ", ".join(f"{n.split('/', 3)[-1] or '/'} {t} B" for n, t, _ in tr)
                      + f"; sum {sum(t for _, t, _ in tr)} B")
    body = sum(v[0] for v in first.values())
    head = sum(v[1] for v in first.values())
    print("first load (bodies): " + ", ".join(f"{k} {v[0]} B" for k, v in first.items())
          + f"; events on connect: " + ", ".join(f"{k} {v} B" for k, v in ev_sizes.items()))
    total = body + sum(ev_sizes.values())
    print(f"first load: {body} B of bodies (+{head} B of headers) + {sum(ev_sizes.values())} B of "
          f"sticky events = {total + head} B = {(total + head) / 1024:.1f} KiB (target < 1 MiB)")
    if hist_entries:
        # CycleHistory keeps the last 500 cycles (cycle_history.hpp): the first load after a long run.
        per = max(hist_entries) + 1
        full = total + head - first["/api/history"][0] + 2 + 500 * per
        print(f"/api/history: {len(hist_entries)} entries of {min(hist_entries)}..{max(hist_entries)} B; "
              f"with its 500 entries full at {per} B each the first load would be "
              f"{full} B = {full / 1024:.0f} KiB")
    lines = sorted(n for _, n, _ in sub.cycles)
    print(f"live update: cycle event {ev_sizes.get('cycle')} B on the wire (cycle lines on the "
          f"socket {lines[0] if lines else '?'}..{lines[-1] if lines else '?'} B over "
          f"{len(lines)} cycles); view event {ev_sizes.get('view')} B on the wire; "
          f"status.http.view: last_bytes {view.get('last_bytes')}, max_bytes {view.get('max_bytes')} "
          f"over {view.get('views')} views, build {view.get('last_ms', 0):.1f} ms last, "
          f"{view.get('max_ms', 0):.1f} ms max (target < 100 KiB = 102400 B)")
    st = first.get("/api/status", (0, 0))
    print(f"each open page also polls /api/status every 2 s: {st[0]} B + {st[1]} B of headers")
    for ln in metrics.splitlines():
        if ln.startswith("hatchd_http_") and not ln.startswith("#"):
            print("metrics: " + ln)


if __name__ == "__main__":
    sys.exit(main())
