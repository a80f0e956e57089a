#!/usr/bin/python3
"""An independent Modbus/TCP client (pymodbus 3.0, Debian's python3-pymodbus) for hatchd's PLC
register block, used by tests/daemon/plc_*_test.cpp. It decodes the map as docs/plc.md
documents it, with its own code (not hatchd's), and prints one JSON object on stdout.

  plc_client.py read    --port P [--unit U] [--order big|little]
  plc_client.py torn    --port P --reads N            # whole int block N times, each consistent?
  plc_client.py bad     --port P [--unit U]           # refused requests and their exceptions
  plc_client.py command --port P --word W --seq S     # the handshake: write, wait for the echo
  plc_client.py poll    --port P --hz F --seconds T [--pid PID]  # a PLC's poll; its CPU cost

Run it with /usr/bin/python3: Debian's pymodbus is not visible to other interpreters."""

import argparse
import json
import math
import os
import struct
import sys
import time

from pymodbus.client import ModbusTcpClient

INT_BLOCK, INT_LEN = 16, 104
FLOAT_BLOCK, FLOAT_LEN = 128, 92
COMMAND, COMMAND_SEQ, SEQ_ECHO, RESULT = 240, 241, 242, 243
MISSING_INT = -(2**31)
WALLS = ["x_min", "x_max", "y_min", "y_max"]
WALL_STATES = {0: None, 1: "seen", 2: "carried", 3: "inferred"}
CORNERS = ["x_min/y_min", "x_max/y_min", "x_max/y_max", "x_min/y_max"]


def u32(regs, i, order):
    a, b = regs[i], regs[i + 1]
    return (a << 16 | b) if order == "big" else (b << 16 | a)


def i32(regs, i, order):
    v = u32(regs, i, order)
    return v - 2**32 if v >= 2**31 else v


def f32(regs, i, order):
    return struct.unpack(">f", struct.pack(">I", u32(regs, i, order)))[0]


def connect(port):
    client = ModbusTcpClient("127.0.0.1", port=port, timeout=3)
    if not client.connect():
        sys.exit("cannot connect to 127.0.0.1:%d" % port)
    return client


def read(client, address, count, unit):
    rr = client.read_holding_registers(address, count, slave=unit)
    if rr.isError():
        raise RuntimeError("read %d+%d: %s" % (address, count, rr))
    return rr.registers


def corners_mm(regs, base, order):
    out = []
    for k in range(4):
        x, y = i32(regs, base + 4 * k, order), i32(regs, base + 4 * k + 2, order)
        out.append(None if MISSING_INT in (x, y) else [x, y])
    return out


def decode(client, unit, order):
    head = read(client, 0, 16, unit)
    ib = read(client, INT_BLOCK, INT_LEN, unit)
    fb = read(client, FLOAT_BLOCK, FLOAT_LEN, unit)
    ctl = read(client, COMMAND, 4, unit)
    o = lambda a: a - INT_BLOCK  # noqa: E731
    f = lambda a: a - FLOAT_BLOCK  # noqa: E731
    fl = lambda a: (lambda v: None if math.isnan(v) else v)(f32(fb, f(a), order))  # noqa: E731
    return {
        "header": {
            "version": head[0],
            "heartbeat": head[1],
            "status": head[2],
            "controller_state": head[3],
            "run_id": u32(head, 4, order),
            "seq": u32(head, 6, order),
            "uptime_s": u32(head, 8, order),
        },
        "int": {
            "run_id": u32(ib, o(16), order),
            "seq": u32(ib, o(18), order),
            "scan_end": u32(ib, o(20), order) + ib[o(22)] / 1000.0,
            "valid": ib[o(23)],
            "flags": ib[o(24)],
            "source": ib[o(25)],
            "walls_seen": ib[o(26)],
            "walls": {w: WALL_STATES[ib[o(27) + k]] for k, w in enumerate(WALLS)},
            "age_cycles": ib[o(31)],
            "age_ms": i32(ib, o(32), order),
            "track_id": u32(ib, o(34), order),
            "corners_w_mm": corners_mm(ib, o(36), order),
            "corners_p_mm": corners_mm(ib, o(52), order),
            "corners_safe_w_mm": corners_mm(ib, o(68), order),
            "corners_safe_p_mm": corners_mm(ib, o(84), order),
            "size_mm": [i32(ib, o(100), order), i32(ib, o(102), order)],
            "size_sigma_um": [i32(ib, o(104), order), i32(ib, o(106), order)],
            "corner_sigma_um": [i32(ib, o(108) + 2 * k, order) for k in range(4)],
            "yaw_mdeg": i32(ib, o(116), order),
            "seq_end": u32(ib, o(118), order),
        },
        "float": {
            "run_id": u32(fb, f(128), order),
            "seq": u32(fb, f(130), order),
            "valid": fb[f(132)],
            "flags": fb[f(133)],
            "age_s": fl(134),
            "corners_w_m": [[fl(136 + 4 * k), fl(138 + 4 * k)] for k in range(4)],
            "corners_p_m": [[fl(152 + 4 * k), fl(154 + 4 * k)] for k in range(4)],
            "size_m": [fl(200), fl(202)],
            "corner_sigma_m": [fl(208 + 2 * k) for k in range(4)],
            "yaw_deg": fl(216),
            "seq_end": u32(fb, f(218), order),
        },
        "control": {"command": ctl[0], "seq": ctl[1], "echo": ctl[2], "result": ctl[3]},
    }


def torn(client, unit, reads, order):
    """The publisher of plc_modbus_test writes images whose every int32 of the block is a
    function of the seq: any mixture of two images shows."""
    bad, seqs = 0, set()
    for _ in range(reads):
        ib = read(client, INT_BLOCK, INT_LEN, unit)
        seq = u32(ib, 2, order)
        seqs.add(seq)
        ok = u32(ib, INT_LEN - 2, order) == seq
        for k in range(16):  # corners in W: x = seq * 10 + k (mm)
            ok = ok and i32(ib, 20 + 2 * k, order) == seq * 10 + k
        bad += 0 if ok else 1
    return {"reads": reads, "torn": bad, "distinct_seqs": len(seqs)}


def exception_code(rr):
    return getattr(rr, "exception_code", None) if rr.isError() else None


def bad(client, unit):
    out = {
        "wrong_unit": exception_code(client.read_holding_registers(0, 4, slave=unit + 1)),
        "out_of_range": exception_code(client.read_holding_registers(250, 10, slave=unit)),
        "too_many": exception_code(client.read_holding_registers(0, 126, slave=unit)),
        "write_read_only": exception_code(client.write_registers(16, [1, 2], slave=unit)),
        "write_echo": exception_code(client.write_register(SEQ_ECHO, 7, slave=unit)),
        "coils": exception_code(client.read_coils(0, 8, slave=unit)),
    }
    # ... and the server still serves.
    out["after"] = len(read(client, INT_BLOCK, INT_LEN, unit))
    return out


def command(client, unit, word, seq, timeout_s=10.0):
    rr = client.write_registers(COMMAND, [word, seq], slave=unit)
    if rr.isError():
        return {"written": False, "exception": exception_code(rr)}
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        ctl = read(client, SEQ_ECHO, 2, unit)
        if ctl[0] == seq:
            head = read(client, 0, 4, unit)
            return {"written": True, "echo": ctl[0], "result": ctl[1], "status": head[2],
                    "controller_state": head[3]}
        time.sleep(0.01)  # a PLC's next cycle
    return {"written": True, "echo": None}


def thread_cpu_s(pid, name):
    """utime + stime of the threads of `pid` called `name` (Linux /proc), in seconds."""
    total, tick = 0.0, os.sysconf("SC_CLK_TCK")
    for tid in os.listdir("/proc/%d/task" % pid):
        try:
            with open("/proc/%d/task/%s/comm" % (pid, tid)) as f:
                if f.read().strip() != name:
                    continue
            with open("/proc/%d/task/%s/stat" % (pid, tid)) as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
        except OSError:
            continue
    return total


def process_cpu_s(pid):
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def poll(client, unit, hz, seconds, pid):
    period = 1.0 / hz
    start = time.monotonic()
    t0_thread = thread_cpu_s(pid, "hatchd-plc") if pid else None
    t0_proc = process_cpu_s(pid) if pid else None
    n, worst, nxt = 0, 0.0, start
    while time.monotonic() - start < seconds:
        a = time.monotonic()
        read(client, INT_BLOCK, INT_LEN, unit)
        worst = max(worst, time.monotonic() - a)
        n += 1
        nxt += period
        time.sleep(max(0.0, nxt - time.monotonic()))
    wall = time.monotonic() - start
    out = {"polls": n, "wall_s": wall, "rate_hz": n / wall, "worst_ms": worst * 1e3}
    if pid:
        out["plc_thread_cpu_s"] = thread_cpu_s(pid, "hatchd-plc") - t0_thread
        out["plc_thread_cpu_percent"] = 100.0 * out["plc_thread_cpu_s"] / wall
        out["process_cpu_s"] = process_cpu_s(pid) - t0_proc
        out["process_cpu_percent"] = 100.0 * out["process_cpu_s"] / wall
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["read", "torn", "bad", "command", "poll"])
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--unit", type=int, default=1)
    ap.add_argument("--order", choices=["big", "little"], default="big")
    ap.add_argument("--reads", type=int, default=1000)
    ap.add_argument("--word", type=int, default=0)
    ap.add_argument("--seq", type=int, default=1)
    ap.add_argument("--hz", type=float, default=100.0)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--pid", type=int, default=0)
    a = ap.parse_args()
    client = connect(a.port)
    try:
        if a.what == "read":
            out = decode(client, a.unit, a.order)
        elif a.what == "torn":
            out = torn(client, a.unit, a.reads, a.order)
        elif a.what == "bad":
            out = bad(client, a.unit)
        elif a.what == "command":
            out = command(client, a.unit, a.word, a.seq)
        else:
            out = poll(client, a.unit, a.hz, a.seconds, a.pid)
    finally:
        client.close()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
