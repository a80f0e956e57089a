#!/usr/bin/env python3
"""The page in a real browser (Debian's chromium, chromium-driver and python3-selenium): the
web harness serves a simulated scene's cycles on loopback, headless Chromium loads the page, and
the test checks that there are no console errors, that the corners shown are the JSON result's
within display rounding, that a new cycle appears within 1 s of its publication, and that the
token-gated buttons are refused without the token. Exit 77 (skip) when the browser is missing."""
import argparse
import json
import os
import shutil
import subprocess
import sys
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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--harness", required=True)
    p.add_argument("--static", required=True)
    p.add_argument("--scene", required=True)
    p.add_argument("--screenshot", default="")
    p.add_argument("--chromium", default="/usr/bin/chromium")
    p.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    args = p.parse_args()
    missing = need(args)
    if missing:
        print(f"browser_test: SKIP: {missing}")
        return SKIP
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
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
        opts = webdriver.ChromeOptions()
        opts.binary_location = args.chromium
        for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,2300",
                  "--disable-dev-shm-usage"):
            opts.add_argument(a)
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        driver = webdriver.Chrome(service=Service(args.chromedriver), options=opts)
        t_load = time.monotonic()
        driver.get(base + "/")
        wait = WebDriverWait(driver, 15, poll_frequency=0.02)
        wait.until(lambda d: d.find_element(By.ID, "cycle-seq").text == "1")
        wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#corners tbody tr")) == 4)
        print(f"page shows cycle 1 after {time.monotonic() - t_load:.2f} s", flush=True)

        # The corners shown are the JSON result's, rounded as displayed (3 decimals).
        cycle = json.load(urllib.request.urlopen(base + "/api/cycle"))
        result = cycle["result"]
        shown = {}
        for row in driver.find_elements(By.CSS_SELECTOR, "#corners tbody tr"):
            shown[row.get_attribute("data-edge")] = (
                float(row.find_element(By.CSS_SELECTOR, ".x").text),
                float(row.find_element(By.CSS_SELECTOR, ".y").text))
        for edges, (x, y) in zip(result["corner_edges"], result["corners_p"]):
            sx, sy = shown.get(edges, (None, None))
            check(sx is not None and abs(sx - x) <= 0.0005 + 1e-9 and abs(sy - y) <= 0.0005 + 1e-9,
                  f"corner {edges}: shown ({sx}, {sy}), JSON ({x:.6f}, {y:.6f})")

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
        def press(button, tok):
            field = driver.find_element(By.ID, "token")
            field.clear()
            if tok:
                field.send_keys(tok)
            before = driver.find_element(By.ID, "action-result").text
            driver.find_element(By.ID, button).click()
            wait.until(lambda d: d.find_element(By.ID, "action-result").text not in ("", before)
                       or d.find_element(By.ID, "action-result").get_attribute("data-n") == "x")
            return driver.find_element(By.ID, "action-result").text
        for button in ("btn-scan", "btn-stop"):
            text = press(button, "")
            check("refused (403" in text, f"{button} without the token: {text}")
            driver.execute_script("document.getElementById('action-result').textContent = ''")
            text = press(button, "not-the-token")
            check("refused (403" in text, f"{button} with a wrong token: {text}")
            driver.execute_script("document.getElementById('action-result').textContent = ''")
        check(driver.find_element(By.ID, "cycle-seq").text == "2", "no cycle was started")
        text = press("btn-scan", token)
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
            driver.quit()
        if harness.stdin:
            harness.stdin.close()
        try:
            harness.wait(timeout=10)
        except subprocess.TimeoutExpired:
            harness.kill()
    print("browser_test: " + ("FAILED: " + "; ".join(failures) if failures else "OK"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
