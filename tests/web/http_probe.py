#!/usr/bin/env python3
"""A real HTTP client for the web tests: Python's http.client for well-formed requests, a raw
socket for what http.client refuses to send (garbage, slow-loris, oversized headers). Every
command prints one JSON object on stdout (events print one per line) and exits; nothing waits
longer than --timeout."""
import argparse
import http.client
import json
import socket
import sys
import time


def parse_args():
    p = argparse.ArgumentParser()
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, required=True)
    p.add_argument("--timeout", type=float, default=10.0)
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("request")
    g.add_argument("method")
    g.add_argument("path")
    g.add_argument("--body", default=None)
    g.add_argument("--header", action="append", default=[])
    g.add_argument("--repeat", type=int, default=1, help="requests on one keep-alive connection")
    r = sub.add_parser("raw", help="send bytes as given (\\r\\n escapes), read until close")
    r.add_argument("data")
    s = sub.add_parser("slowloris", help="a header trickled one byte per interval")
    s.add_argument("--interval", type=float, default=0.5)
    e = sub.add_parser("events", help="read N events from /events")
    e.add_argument("--count", type=int, default=1)
    e.add_argument("--path", default="/events")
    st = sub.add_parser("stall", help="open /events and never read; exit when stdin closes")
    st.add_argument("--rcvbuf", type=int, default=4096)
    return p.parse_args()


def headers_of(resp):
    return {k.lower(): v for k, v in resp.getheaders()}


def cmd_request(a):
    conn = http.client.HTTPConnection(a.host, a.port, timeout=a.timeout)
    out = []
    for _ in range(a.repeat):
        hdrs = {}
        for h in a.header:
            k, v = h.split(":", 1)
            hdrs[k.strip()] = v.strip()
        body = a.body.encode() if a.body is not None else None
        conn.request(a.method, a.path, body=body, headers=hdrs)
        resp = conn.getresponse()
        data = resp.read()
        out.append({"status": resp.status, "headers": headers_of(resp),
                    "body": data.decode("utf-8", "replace"), "length": len(data)})
    conn.close()
    print(json.dumps(out[0] if a.repeat == 1 else {"responses": out}))


def read_until_close(sock, limit_s):
    sock.settimeout(limit_s)
    data = b""
    try:
        while True:
            chunk = sock.recv(65536)
            if not chunk:
                break
            data += chunk
    except (socket.timeout, ConnectionResetError):
        pass
    return data


def status_of(data):
    line = data.split(b"\r\n", 1)[0].decode("latin-1")
    parts = line.split(" ")
    return int(parts[1]) if len(parts) > 1 and parts[0].startswith("HTTP/") else None


def cmd_raw(a):
    sock = socket.create_connection((a.host, a.port), timeout=a.timeout)
    payload = a.data.encode("latin-1").decode("unicode_escape").encode("latin-1")
    try:
        sock.sendall(payload)
    except (BrokenPipeError, ConnectionResetError):
        pass
    t0 = time.monotonic()
    data = read_until_close(sock, a.timeout)
    print(json.dumps({"status": status_of(data), "closed_after_s": time.monotonic() - t0,
                      "reply": data[:2000].decode("latin-1")}))


def cmd_slowloris(a):
    sock = socket.create_connection((a.host, a.port), timeout=a.timeout)
    header = b"GET /api/status HTTP/1.1\r\nHost: 127.0.0.1\r\n" + b"X-Slow: " + b"a" * 100000
    t0 = time.monotonic()
    sent = 0
    closed = False
    sock.settimeout(a.interval)
    while time.monotonic() - t0 < a.timeout:
        try:
            sock.send(header[sent:sent + 1])
            sent += 1
            # The server ends the connection by closing: recv then returns b"" or data.
            chunk = sock.recv(4096)
            if not chunk:
                closed = True
                break
        except socket.timeout:
            continue
        except (BrokenPipeError, ConnectionResetError):
            closed = True
            break
    print(json.dumps({"closed": closed, "closed_after_s": time.monotonic() - t0,
                      "bytes_sent": sent}))


def cmd_events(a):
    sock = socket.create_connection((a.host, a.port), timeout=a.timeout)
    sock.sendall(f"GET {a.path} HTTP/1.1\r\nHost: {a.host}\r\n\r\n".encode())
    f = sock.makefile("rb")
    status = f.readline().decode("latin-1").strip()
    headers = {}
    while True:
        line = f.readline().decode("latin-1").strip()
        if not line:
            break
        k, v = line.split(":", 1)
        headers[k.strip().lower()] = v.strip()
    print(json.dumps({"status_line": status, "headers": headers}), flush=True)
    if " 200 " not in status + " ":
        return
    got = 0
    event = None
    deadline = time.monotonic() + a.timeout
    while got < a.count and time.monotonic() < deadline:
        line = f.readline()
        if not line:
            break
        line = line.decode("utf-8").rstrip("\n")
        if line.startswith("event: "):
            event = line[len("event: "):]
        elif line.startswith("data: "):
            print(json.dumps({"event": event, "data": json.loads(line[len("data: "):]),
                              "t": time.monotonic()}), flush=True)
            got += 1


def cmd_stall(a):
    sock = socket.socket(socket.AF_INET6 if ":" in a.host else socket.AF_INET)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, a.rcvbuf)
    sock.connect((a.host, a.port))
    sock.sendall(f"GET /events HTTP/1.1\r\nHost: {a.host}\r\n\r\n".encode())
    print(json.dumps({"connected": True}), flush=True)
    sys.stdin.read()  # never reads the socket; ends when the test closes our stdin


def main():
    a = parse_args()
    {"request": cmd_request, "raw": cmd_raw, "slowloris": cmd_slowloris,
     "events": cmd_events, "stall": cmd_stall}[a.cmd](a)


if __name__ == "__main__":
    main()
