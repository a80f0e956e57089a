#!/usr/bin/env python3
"""The page in a real browser (Debian's chromium, chromium-driver and python3-selenium): the
web harness serves a simulated scene's cycles on loopback, headless Chromium loads the page, and
the test checks that there are no console errors, that the corners shown are the JSON result's
within display rounding, that a new cycle appears within 1 s of its publication, and that the
token-gated buttons are refused without the token. Exit 77 (skip) when the browser is missing.

With --hatchd and --hatch-sim the page is the daemon's own: hatch-sim simulates the scene,
`hatchd replay --serve` plays it paced, and the page must show each cycle within 1 s of the JSON
socket's line, the corners of /api/cycle, no console errors, and the buttons refused (403
without the token; with it, 409: a replay has no pan-tilt unit to move)."""
import argparse
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

SKIP = 77


def need(args):
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "python3-selenium is not installed"
    for tool in (args.chromium, args.chromedriver):
        if not shutil.which(tool):
            return f"{tool} is not installed (apt-get install chromium chromium-driver)"
    return None


def corners_shown(driver):
    """The corners table as the page shows it: {edge pair: (x, y)}."""
    from selenium.webdriver.common.by import By
    shown = {}
    for row in driver.find_elements(By.CSS_SELECTOR, "#corners tbody tr"):
        shown[row.get_attribute("data-edge")] = (
            float(row.find_element(By.CSS_SELECTOR, ".x").text),
            float(row.find_element(By.CSS_SELECTOR, ".y").text))
    return shown


def check_corners(check, driver, result):
    """The corners shown are the JSON result's, rounded as displayed (3 decimals)."""
    shown = corners_shown(driver)
    for edges, (x, y) in zip(result["corner_edges"], result["corners_p"]):
        sx, sy = shown.get(edges, (None, None))
        check(sx is not None and abs(sx - x) <= 0.0005 + 1e-9 and abs(sy - y) <= 0.0005 + 1e-9,
              f"corner {edges}: shown ({sx}, {sy}), JSON ({x:.6f}, {y:.6f})")


def press(driver, wait, button, tok):
    """Clicks a button with the token field set to `tok`: the action's result line."""
    from selenium.webdriver.common.by import By
    field = driver.find_element(By.ID, "token")
    field.clear()
    if tok:
        field.send_keys(tok)
    driver.execute_script("document.getElementById('action-result').textContent = ''")
    driver.find_element(By.ID, button).click()
    wait.until(lambda d: d.find_element(By.ID, "action-result").text != "")
    return driver.find_element(By.ID, "action-result").text


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--harness", default="")
    p.add_argument("--hatchd", default="", help="serve through hatchd replay --serve instead")
    p.add_argument("--hatch-sim", default="")
    p.add_argument("--static", default="")
    p.add_argument("--scene", required=True)
    p.add_argument("--screenshot", default="")
    p.add_argument("--chromium", default="/usr/bin/chromium")
    p.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    args = p.parse_args()
    missing = need(args)
    if missing:
        print(f"browser_test: SKIP: {missing}")
        return SKIP
    if args.hatchd:
        return replay_main(args)
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    token = "browser-test-token-123"
    harness = subprocess.Popen([args.harness, "--scene", args.scene, "--static", args.static,
                                "--token", token, "--cycles", "2"],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        if not ok:
            failures.append(what)

    driver = None
    try:
        port = None
        while port is None:
            line = harness.stdout.readline()
            if not line:
                raise RuntimeError("the harness ended before it listened")
            if line.startswith("port "):
                port = int(line.split()[1])
        base = f"http://127.0.0.1:{port}"
        driver = new_driver(args)
        t_load = time.monotonic()
        driver.get(base + "/")
        wait = WebDriverWait(driver, 15, poll_frequency=0.02)
        wait.until(lambda d: d.find_element(By.ID, "cycle-seq").text == "1")
        wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#corners tbody tr")) == 4)
        print(f"page shows cycle 1 after {time.monotonic() - t_load:.2f} s", flush=True)

        cycle = json.load(urllib.request.urlopen(base + "/api/cycle"))
        check_corners(check, driver, cycle["result"])

        # A new cycle is on the page within 1 s of its publication.
        harness.stdin.write("next\n")
        harness.stdin.flush()
        line = harness.stdout.readline().strip()
        t_pub = time.monotonic()
        check(line == "published 2", f"harness: {line}")
        wait.until(lambda d: d.find_element(By.ID, "cycle-seq").text == "2")
        latency = time.monotonic() - t_pub
        check(latency < 1.0, f"cycle 2 shown {latency * 1000:.0f} ms after it was published")
        # Let the view of cycle 2 draw (its images decode asynchronously) before the logs.
        wait.until(lambda d: d.execute_script(
            "return state.view && state.view.seq === 2"))
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        check(not errors, f"console errors: {errors}")

        # Without the token, and with a wrong one, both buttons are refused; with it, allowed.
        for button in ("btn-scan", "btn-stop"):
            text = press(driver, wait, button, "")
            check("refused (403" in text, f"{button} without the token: {text}")
            text = press(driver, wait, button, "not-the-token")
            check("refused (403" in text, f"{button} with a wrong token: {text}")
        check(driver.find_element(By.ID, "cycle-seq").text == "2", "no cycle was started")
        text = press(driver, wait, "btn-scan", token)
        check(text.startswith("scan: done"), f"btn-scan with the token: {text}")
        wait.until(lambda d: d.find_element(By.ID, "cycle-seq").text == "3")
        check(True, "the scan the token holder asked for was shown")

        if args.screenshot:
            wait.until(lambda d: d.execute_script("return state.view && state.view.seq === 3"))
            os.makedirs(os.path.dirname(os.path.abspath(args.screenshot)), exist_ok=True)
            driver.save_screenshot(args.screenshot)
            print(f"screenshot: {args.screenshot}")
    finally:
        if driver is not None:
            close_driver(driver)
        if harness.stdin:
            harness.stdin.close()
        try:
            harness.wait(timeout=10)
        except subprocess.TimeoutExpired:
            harness.kill()
    print("browser_test: " + ("FAILED: " + "; ".join(failures) if failures else "OK"))
    return 1 if failures else 0


def loopback_service(path, env=None):
    """chromedriver's service, reached at 127.0.0.1: Selenium's own names "localhost", which a
    machine without an /etc/hosts entry for it (a bare debootstrap root) cannot resolve."""
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common import utils

    class LoopbackService(Service):
        @property
        def service_url(self):
            return f"http://127.0.0.1:{self.port}"

        def is_connectable(self):
            return utils.is_connectable(self.port, "127.0.0.1")

    return LoopbackService(path, env=env)


def new_driver(args):
    """Chromium under chromedriver, with its profile and its temporary files (the singleton
    socket directory it leaves in $TMPDIR when it is ended rather than closed) in one directory
    of the test's, which close_driver removes: a test leaves nothing in /tmp."""
    from selenium import webdriver
    home = tempfile.mkdtemp(prefix="hatch_chromium_")
    opts = webdriver.ChromeOptions()
    opts.binary_location = args.chromium
    # The browser over a pipe, not a DevTools port chromedriver would reach as "localhost".
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,2300",
              "--disable-dev-shm-usage", "--remote-debugging-pipe",
              f"--user-data-dir={home}/profile"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    env = dict(os.environ, TMPDIR=home)
    try:
        driver = webdriver.Chrome(service=loopback_service(args.chromedriver, env), options=opts)
    except Exception:
        shutil.rmtree(home, ignore_errors=True)
        raise
    driver.hatch_home = home
    return driver


def close_driver(driver):
    try:
        driver.quit()
    finally:
        shutil.rmtree(driver.hatch_home, ignore_errors=True)


def replay_main(args):
    """The page as `hatchd replay --serve` serves a simulated capture."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    token = "browser-test-token-123"
    tmp = tempfile.mkdtemp(prefix="hatchd_browser_")
    failures = []

    def check(ok, what):
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        if not ok:
            failures.append(what)

    subprocess.run([args.hatch_sim, args.scene, "--out", tmp], check=True,
                   stdout=subprocess.DEVNULL)
    truth = json.load(open(os.path.join(tmp, "truth.json")))
    scans = [c["scan"] for c in truth["cycles"]]
    duration = max(c["end"] - c["start"] for c in scans) if scans else 10.0
    # Paced so that a scan takes about 3 s: the page is loaded before the first cycle ends.
    rate = max(1.0, duration / 3.0)
    config = os.path.join(tmp, "serve.yaml")
    with open(os.path.join(tmp, "hatchd.yaml")) as f, open(config, "w") as out:
        out.write(f.read() + "\nserver: {port: 0}\n"
                  f"http: {{port: 0, control_token: {token}}}\n")
    log = open(os.path.join(tmp, "hatchd.log"), "w+")
    hatchd = subprocess.Popen([args.hatchd, "replay", "--serve", "--rate", f"{rate:.3f}",
                               "--config", config, os.path.join(tmp, "capture.pcapng")],
                              stdout=log, stderr=subprocess.STDOUT, text=True)
    driver = None
    sock = None
    try:
        def log_text():
            log.flush()
            with open(log.name) as f:
                return f.read()
        end = time.monotonic() + 30
        m = None
        while m is None and time.monotonic() < end and hatchd.poll() is None:
            m = re.search(r"serving JSON on 127\.0\.0\.1:(\d+) and the page on "
                          r"http://127\.0\.0\.1:(\d+)/", log_text())
            time.sleep(0.02)  # polling a log file the child writes; nothing to wait on
        if m is None:
            raise RuntimeError("hatchd did not say where it serves:\n" + log_text())
        json_port, port = int(m.group(1)), int(m.group(2))
        base = f"http://127.0.0.1:{port}"
        sock = socket.create_connection(("127.0.0.1", json_port), timeout=60)
        sock.sendall(b'{"cmd":"subscribe","id":1}\n')
        reader = sock.makefile("r")
        driver = new_driver(args)
        driver.get(base + "/")
        wait = WebDriverWait(driver, 30, poll_frequency=0.02)
        wait.until(lambda d: d.execute_script("return typeof state === 'object'"))
        shown = 0
        for line in reader:
            msg = json.loads(line)
            if msg.get("type") != "cycle":
                continue
            t_line = time.monotonic()
            seq = str(msg["seq"])
            wait.until(lambda d: d.find_element(By.ID, "cycle-seq").text == seq)
            latency = time.monotonic() - t_line
            check(latency < 1.0, f"cycle {seq} shown {latency * 1000:.0f} ms after its JSON line")
            shown += 1
            if shown == len(scans):
                break
        check(shown == len(scans), f"{shown} of {len(scans)} cycles shown")
        end = time.monotonic() + 60
        while "still serving" not in log_text() and time.monotonic() < end:
            time.sleep(0.05)  # the replay's end, as its log says it
        cycle = json.load(urllib.request.urlopen(base + "/api/cycle"))
        result = cycle.get("result") or {}
        if cycle.get("found") and result.get("corners_p"):
            wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#corners tbody tr")) == 4)
            check_corners(check, driver, result)
        else:
            check(False, f"the last cycle was not found: {cycle.get('reason')}")
        wait.until(lambda d: d.execute_script(
            f"return state.view && state.view.seq === {cycle['seq']}"))
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        check(not errors, f"console errors: {errors}")
        # A replay has no links to be down: the badges say where the data comes from.
        end = time.monotonic() + 5  # the page asks for the status every 2 s
        m8 = driver.find_element(By.ID, "link-m8").text
        while m8 != "M8 from a capture" and time.monotonic() < end:
            time.sleep(0.05)  # reading what the page shows; nothing to wait on
            m8 = driver.find_element(By.ID, "link-m8").text
        check(m8 == "M8 from a capture", f"the M8 badge of a replay: {m8!r}")

        for button in ("btn-scan", "btn-stop", "btn-save"):
            text = press(driver, wait, button, "")
            check("refused (403" in text, f"{button} without the token: {text}")
            text = press(driver, wait, button, token)
            check("refused (409 unavailable" in text, f"{button} with the token: {text}")
        if args.screenshot:
            os.makedirs(os.path.dirname(os.path.abspath(args.screenshot)), exist_ok=True)
            driver.save_screenshot(args.screenshot)
            print(f"screenshot: {args.screenshot}")
    finally:
        if driver is not None:
            close_driver(driver)
        if sock is not None:
            sock.close()
        if hatchd.poll() is None:
            hatchd.send_signal(signal.SIGTERM)  # our own child, by its PID
        try:
            rc = hatchd.wait(timeout=20)
        except subprocess.TimeoutExpired:
            hatchd.kill()
            rc = hatchd.wait()
        log.close()
    check(rc == 0, f"hatchd replay --serve exited {rc} on SIGTERM")
    if not failures:
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        print(f"kept {tmp}")
    print("browser_test: " + ("FAILED: " + "; ".join(failures) if failures else "OK"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
