#!/usr/bin/env bash
# Live at real time, measured: hatch-sim --live serves a scene on
# loopback (M8 over TCP, PT over Modbus/TCP), `hatchd run` drives the sweeps, a subscriber
# collects every cycle; hatchd's CPU time, RSS and open fds are sampled from /proc by its PID.
# Usage: tools/measure-live.sh [SECONDS=60] [SCENE=config/scenes/demo.yaml]
# HATCHD_CPUS / SIM_CPUS (taskset lists, e.g. 1 and 0) pin hatchd and hatch-sim to cores, as a
# crane PC's unit would with CPUAffinity= (docs/deployment.md "The core hatchd runs on").
set -euo pipefail
cd "$(dirname "$0")/.."
SECS=${1:-60}
SCENE=${2:-config/scenes/demo.yaml}
BUILD_DIR=${HATCH_BUILD_DIR:-build}
OUT=$(mktemp -d /tmp/hatch-measure-live.XXXXXX)
SIM_PIN=() HATCHD_PIN=()
[[ -n "${SIM_CPUS:-}" ]] && SIM_PIN=(taskset -c "$SIM_CPUS")
[[ -n "${HATCHD_CPUS:-}" ]] && HATCHD_PIN=(taskset -c "$HATCHD_CPUS")
trap 'kill "${HATCHD_PID:-}" "${SIM_PID:-}" 2>/dev/null || true; rm -rf "$OUT"' EXIT

"${SIM_PIN[@]}" "$BUILD_DIR/tools/hatch-sim/hatch-sim" "$SCENE" --live --m8-port 0 --pt-port 0 \
    --device-info-port -1 --config-out "$OUT/hatchd.yaml" --truth-out "$OUT/truth.json" \
    >"$OUT/sim.out" 2>"$OUT/sim.err" &
SIM_PID=$!
for _ in $(seq 100); do grep -q '^READY' "$OUT/sim.out" 2>/dev/null && break; sleep 0.1; done
grep -q '^READY' "$OUT/sim.out" || { echo "measure-live: hatch-sim did not start" >&2; cat "$OUT/sim.err" >&2; exit 1; }
# A free JSON port for this run.
python3 - "$OUT/hatchd.yaml" <<'PY'
import sys, re
p = sys.argv[1]; s = open(p).read()
s = re.sub(r"(?m)^server:\n(  .*\n)*", "", s) + "server:\n  port: 0\n"
open(p, "w").write(s)
PY
"${HATCHD_PIN[@]}" "$BUILD_DIR/src/daemon/hatchd" run --config "$OUT/hatchd.yaml" >"$OUT/hatchd.out" 2>"$OUT/hatchd.err" &
HATCHD_PID=$!
for _ in $(seq 100); do grep -q 'JSON ' "$OUT/hatchd.err" 2>/dev/null && break; sleep 0.1; done
PORT=$(grep -o 'JSON [0-9.]*:[0-9]*' "$OUT/hatchd.err" | head -1 | sed 's/.*://')
python3 - "$PORT" "$SECS" "$HATCHD_PID" "$OUT/truth.json" "$BUILD_DIR/tools/hatch-eval/hatch-eval" \
    "$OUT" <<'PY'
import json, math, os, socket, subprocess, sys, time
port, secs, pid, truth_path = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
hatch_eval, out = sys.argv[5], sys.argv[6]
tick = os.sysconf("SC_CLK_TCK")
def cpu_s():
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / tick
def rss_mib():
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
def fds():
    return len(os.listdir(f"/proc/{pid}/fd"))
truth = json.load(open(truth_path))["cycles"][0]["corners_p"]
s = socket.create_connection(("127.0.0.1", port)); f = s.makefile("rwb")
f.write(b'{"cmd":"subscribe"}\n'); f.flush(); f.readline()
s.settimeout(1.0)
t0, c0 = time.monotonic(), cpu_s()
cycles, rss, fd = [], [], []
buf = b""
while time.monotonic() - t0 < secs:
    try:
        chunk = s.recv(65536)
        buf += chunk
    except socket.timeout:
        pass
    while b"\n" in buf:
        line, buf = buf.split(b"\n", 1)
        j = json.loads(line)
        if j.get("type") == "cycle":
            cycles.append(j)
    rss.append(rss_mib()); fd.append(fds())
wall, cpu = time.monotonic() - t0, cpu_s() - c0
# Corner errors are hatch-eval's (each corner matched to the truth's by its edge pair).
with open(os.path.join(out, "results.ndjson"), "w") as r:
    for c in cycles:
        r.write(json.dumps(c) + "\n")
subprocess.run([hatch_eval, "--truth", truth_path, os.path.join(out, "results.ndjson"), "--json",
                os.path.join(out, "eval.json")], stdout=subprocess.DEVNULL, check=True)
worst = {}
for e in json.load(open(os.path.join(out, "eval.json")))["datasets"][0]["cycles"]:
    errs = [k["error_m"] for k in e["corners"]]
    worst[e.get("seq")] = math.inf if None in errs else max(errs)
def err(c):
    return worst.get(c["seq"], math.inf)
found = [c for c in cycles if c.get("found")]
t2 = sorted(c["t2_ms"] for c in cycles)
waits = sorted(c.get("last_firing_wait_ms", 0.0) for c in cycles)
ends = sorted(c.get("end_known_after_ms", 0.0) for c in cycles)
print(f"live: {wall:.1f} s, hatchd CPU {cpu:.2f} s = {100*cpu/wall:.1f} % of one core")
print(f"live: RSS {min(rss):.1f}..{max(rss):.1f} MiB, open fds {min(fd)}..{max(fd)}")
print(f"live: {len(cycles)} cycles, {len(found)} found; worst corner error per found cycle (m): "
      + ", ".join(f"{err(c):.3f}" for c in found))
for c in cycles:
    if not c.get("found"):
        print(f"live: cycle {c['seq']} not found: {c.get('reason')}")
if t2:
    print(f"live: T2 ms: min {t2[0]:.3f} median {t2[len(t2)//2]:.3f} max {t2[-1]:.3f}; "
          f"last firing waited for its PT sample (ms): median {waits[len(waits)//2]:.2f} max {waits[-1]:.2f}; "
          f"scan end known after the last firing (ms): median {ends[len(ends)//2]:.1f} max {ends[-1]:.1f}")
PY
kill -TERM "$HATCHD_PID"; wait "$HATCHD_PID" || true
kill -TERM "$SIM_PID"; wait "$SIM_PID" || true
grep '^SUMMARY' "$OUT/sim.out" | sed 's/^/hatch-sim: /' || true
