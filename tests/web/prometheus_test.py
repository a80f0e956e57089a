#!/usr/bin/env python3
"""A real Prometheus (Debian's `prometheus` package) scrapes the web harness's /metrics on
loopback every second; the test reads the values back through Prometheus's HTTP API and compares
them with what the harness's own /metrics says. Exit 77 (skip) when prometheus is not installed."""
import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request

SKIP = 77


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def query(base, expr):
    url = base + "/api/v1/query?" + urllib.parse.urlencode({"query": expr})
    with urllib.request.urlopen(url, timeout=5) as r:
        body = json.load(r)
    return body["data"]["result"] if body.get("status") == "success" else []


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--harness", required=True)
    p.add_argument("--static", required=True)
    p.add_argument("--scene", required=True)
    p.add_argument("--prometheus", default="prometheus")
    args = p.parse_args()
    if not shutil.which(args.prometheus):
        print("prometheus_test: SKIP: prometheus is not installed (apt-get install prometheus)")
        return SKIP
    work = tempfile.mkdtemp(prefix="hatch_prom_")
    harness = subprocess.Popen([args.harness, "--scene", args.scene, "--static", args.static,
                                "--cycles", "2"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               text=True)
    prom = None
    failures = []
    try:
        port = None
        while port is None:
            line = harness.stdout.readline()
            if not line:
                raise RuntimeError("the harness ended before it listened")
            if line.startswith("port "):
                port = int(line.split()[1])
        for _ in range(2):  # three cycles published in all
            harness.stdin.write("next\n")
            harness.stdin.flush()
            harness.stdout.readline()
        with open(os.path.join(work, "prometheus.yml"), "w") as f:
            f.write("global: {scrape_interval: 1s, evaluation_interval: 1s}\n"
                    "scrape_configs:\n"
                    "  - job_name: hatchd\n"
                    f"    static_configs: [{{targets: ['127.0.0.1:{port}']}}]\n")
        prom_port = free_port()
        prom = subprocess.Popen([args.prometheus, "--config.file=" + os.path.join(work, "prometheus.yml"),
                                 "--storage.tsdb.path=" + os.path.join(work, "data"),
                                 f"--web.listen-address=127.0.0.1:{prom_port}"],
                                stdout=subprocess.DEVNULL, stderr=open(os.path.join(work, "log"), "w"))
        base = f"http://127.0.0.1:{prom_port}"
        deadline = time.monotonic() + 60
        result = []
        # Prometheus needs a scrape or two after it starts: ask until the series is there.
        while time.monotonic() < deadline and not result:
            try:
                result = query(base, 'hatchd_cycles_total{outcome="valid"}')
            except OSError:
                result = []
            if not result:
                time.sleep(0.2)
        if not result:
            print(open(os.path.join(work, "log")).read()[-2000:])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics") as r:
            own = r.read().decode()
        print(own[:400])

        def check(ok, what):
            print(("ok   " if ok else "FAIL ") + what, flush=True)
            if not ok:
                failures.append(what)

        check(bool(result), "Prometheus has hatchd_cycles_total")
        if result:
            check(result[0]["value"][1] == "3", f"valid cycles read back: {result[0]['value'][1]}")
        up = query(base, 'up{job="hatchd"}')
        check(bool(up) and up[0]["value"][1] == "1", f"the scrape target is up: {up}")
        count = query(base, "hatchd_t2_seconds_count")
        check(bool(count) and count[0]["value"][1] == "3", f"T2 histogram count: {count}")
        info = query(base, "hatchd_build_info")
        check(bool(info) and info[0]["metric"].get("version") == "0.1.0", f"build info: {info}")
        quant = query(base, "histogram_quantile(0.5, hatchd_corner_sigma_meters_bucket)")
        check(bool(quant) and 0.0 < float(quant[0]["value"][1]) < 0.05,
              f"median corner σ from the buckets: {quant}")
        pkts = query(base, "hatchd_m8_packets_per_second")
        check(bool(pkts) and abs(float(pkts[0]["value"][1]) - 1076.7) < 1e-6, f"M8 rate: {pkts}")
    finally:
        if prom is not None:
            prom.terminate()
            try:
                prom.wait(timeout=15)
            except subprocess.TimeoutExpired:
                prom.kill()
        harness.stdin.close()
        harness.wait(timeout=10)
        shutil.rmtree(work, ignore_errors=True)
    print("prometheus_test: " + ("FAILED: " + "; ".join(failures) if failures else "OK"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
