#!/usr/bin/python3
"""A small PLC gateway for hatchd's Modbus/TCP register block (docs/plc.md): what a PLC
program does, in Python, to start from. Every period it reads the header and the integer result
block in one request (registers 0..119), checks that the daemon's heartbeat moves and that the
run id has not changed, and for each new cycle (seq) hands the corners on: here, one JSON line
on stdout. It acts only on a result that is valid; a stale heartbeat or a restart is reported.

    plc-gateway.py [--host 127.0.0.1] [--port 1502] [--unit 1] [--cycles N] [--period-s 0.1]

Needs Debian's python3-pymodbus (run with /usr/bin/python3). Exit 0 after N cycles (N=0: run
until interrupted), 2 when hatchd cannot be reached."""

import argparse
import json
import sys
import time

from pymodbus.client import ModbusTcpClient

MAP_VERSION = 1
HEARTBEAT_TIMEOUT_S = 1.0  # the heartbeat moves every 50 ms; 1 s without a change is a fault
MISSING = -(2**31)
CORNERS = ["x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"]
STATUS_BITS = ["running", "m8_ok", "pt_ok", "scan_active", "result_valid", "fault", "stopped",
               "inhibited", "control_allowed"]


def u32(r, i):  # big word order (plc.modbus.word_order: big, the default)
    return r[i] << 16 | r[i + 1]


def i32(r, i):
    v = u32(r, i)
    return v - 2**32 if v >= 2**31 else v


def corners(r, base):
    pts = [[i32(r, base + 4 * k), i32(r, base + 4 * k + 2)] for k in range(4)]
    return None if any(MISSING in p for p in pts) else dict(zip(CORNERS, pts))


def emit(obj):
    print(json.dumps(obj), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=1502)
    ap.add_argument("--unit", type=int, default=1)
    ap.add_argument("--cycles", type=int, default=0)
    ap.add_argument("--period-s", type=float, default=0.1)
    a = ap.parse_args()

    plc = ModbusTcpClient(a.host, port=a.port, timeout=2)
    if not plc.connect():
        print("plc-gateway: cannot connect to %s:%d" % (a.host, a.port), file=sys.stderr)
        return 2
    last_seq, last_run, last_beat, beat_at, seen, stale = None, None, None, time.monotonic(), 0, False
    while a.cycles == 0 or seen < a.cycles:
        rr = plc.read_holding_registers(0, 120, slave=a.unit)  # header + int block: one request
        if rr.isError():
            print("plc-gateway: read failed: %s" % rr, file=sys.stderr)
            return 2
        r = rr.registers
        if r[0] != MAP_VERSION:
            print("plc-gateway: register map version %d, expected %d" % (r[0], MAP_VERSION),
                  file=sys.stderr)
            return 2
        now = time.monotonic()
        if r[1] != last_beat:
            last_beat, beat_at, stale = r[1], now, False
        elif now - beat_at > HEARTBEAT_TIMEOUT_S and not stale:
            stale = True  # the daemon's loop has stopped: hold the crane, do not use the corners
            emit({"event": "heartbeat_stale", "since_s": round(now - beat_at, 3)})
        run_id, seq = u32(r, 16), u32(r, 18)
        if last_run is not None and run_id != last_run:
            emit({"event": "restarted", "run_id": run_id})  # seq starts again from 1
            last_seq = None
        last_run = run_id
        # One request is one image: seq at 18 and 118 always agree (docs/plc.md).
        if seq != 0 and seq != last_seq and u32(r, 118) == seq and not stale:
            last_seq = seq
            seen += 1
            status = [name for k, name in enumerate(STATUS_BITS) if r[2] >> k & 1]
            out = {"seq": seq, "run_id": run_id, "valid": bool(r[23]), "status": status}
            if r[23]:
                # Valid: these are the corners to act on (W if the platform is known, else P).
                out["corners_w_mm"] = corners(r, 36)
                out["corners_p_mm"] = corners(r, 52)
                out["corners_safe_w_mm"] = corners(r, 68)
                out["size_mm"] = [i32(r, 100), i32(r, 102)]
            emit(out)
        time.sleep(max(0.0, a.period_s - (time.monotonic() - now)))
    plc.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
