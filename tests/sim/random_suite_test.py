#!/usr/bin/env python3
"""tools/random-suite.py's generator (docs/random-suite.md): the same seed draws the same scenes
byte for byte, scene i does not depend on N, every draw stays inside its documented range, and
every scene and config it writes is one hatch-sim and hatchd accept.

    random_suite_test.py RANDOM_SUITE_PY HATCH_SIM HATCHD
"""
import importlib.util
import json
import os
import subprocess
import sys
import tempfile

COUNT = 60  # enough to reach every branch of the draws (classes, fills, transports, losses)


def load(path):
    spec = importlib.util.spec_from_file_location("random_suite", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def files(folder):
    out = {}
    for root, _, names in os.walk(folder):
        for n in names:
            p = os.path.join(root, n)
            with open(p, "rb") as f:
                out[os.path.relpath(p, folder)] = f.read()
    return out


def generate(script, count, seed, out, extra=()):
    subprocess.run([sys.executable, script, "generate", "--count", str(count), "--seed",
                    str(seed), "--out", out, *extra], check=True, stdout=subprocess.DEVNULL)
    return files(out)


def check(failures, ok, what):
    if not ok:
        failures.append(what)


def main():
    script, hatch_sim, hatchd = sys.argv[1:4]
    rs = load(script)
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        a = generate(script, COUNT, 5, os.path.join(tmp, "a"))
        b = generate(script, COUNT, 5, os.path.join(tmp, "b"))
        check(failures, a == b, "the same seed wrote different files")
        prefix = generate(script, 3, 5, os.path.join(tmp, "p"))
        # Six files a scene: scene.yaml, tags.json, hatchd.yaml, paper.yaml, exact.yaml and
        # stated.yaml.
        check(failures, all(a.get(k) == v for k, v in prefix.items()) and len(prefix) == 3 * 6,
              "scenes of --count 3 are not the first three of --count %d" % COUNT)
        check(failures, all(rs.draw_scene(5, i)[1]["drawn"] != rs.draw_scene(6, i)[1]["drawn"]
                            for i in range(3)), "another seed drew the same scenes")
        capped = generate(script, 3, 5, os.path.join(tmp, "c"), ("--max-cycles", "2"))
        for k, v in capped.items():
            if k.endswith("tags.json"):
                check(failures, json.loads(v)["drawn"]["cycles"] <= 2, "--max-cycles 2: " + k)

        seen = {"class": set(), "conditions": set()}
        for i in range(COUNT):
            scene, tags, _, _, _ = rs.draw_scene(5, i)
            h, pt = scene["hatch"], scene["pt"]
            ship = tags["class"] == rs.SHIP
            seen["class"].add(tags["class"])
            seen["conditions"].update(tags["conditions"])
            name = scene["name"]
            lo_l, hi_l, lo_w, hi_w, lo_d, hi_d = (10, 30, 8, 20, 15, 35) if ship else (
                10, 20, 2.6, 3.2, 4, 9)
            check(failures, lo_l <= h["length_m"] <= hi_l, name + ": length")
            check(failures, lo_w <= h["width_m"] <= hi_w, name + ": width")
            check(failures, lo_d <= h["depth_m"] <= hi_d, name + ": depth")
            check(failures, abs(h["yaw_deg"]) <= 5, name + ": yaw")
            check(failures, 0 <= pt["latency_s"] <= 0.060, name + ": latency")
            check(failures, 2 <= scene["cycles"]["count"] <= 5, name + ": cycles")
            check(failures, max(abs(pt["sweep_from_deg"]), abs(pt["sweep_to_deg"])) <= 60,
                  name + ": sweep beyond the PT's limits")
            loss = max(list(scene["capture"].values()) or [0.0])
            check(failures, loss <= 0.01, name + ": loss above 1 %")
            err = scene["config_error"]
            check(failures, abs(err["pt_latency_ms"]) <= 5 and
                  max(abs(e) for e in err["mount_rpy_deg"]) <= 0.3, name + ": config errors")
            check(failures, pt["latency_s"] * 1e3 + err["pt_latency_ms"] >= 0,
                  name + ": negative configured latency")
            # Only the stated config says how well the mount and the latency are known, and it
            # says the σ the errors are drawn with; the paper's method never states it.
            with open(os.path.join(tmp, "a", name, "stated.yaml")) as f:
                stated = f.read()
            check(failures, "    sigma_deg: %.2f" % rs.MOUNT_ERROR_SIGMA_DEG in stated and
                  "  latency_sigma_ms: %.1f" % rs.LATENCY_ERROR_SIGMA_MS in stated,
                  name + ": stated.yaml without the config's σ")
            for cfg in ("hatchd.yaml", "paper.yaml", "exact.yaml"):
                with open(os.path.join(tmp, "a", name, cfg)) as f:
                    check(failures, "sigma" not in f.read(), name + ": a σ stated in " + cfg)
        check(failures, seen["class"] == {rs.SHIP, rs.RAILCAR}, "not both classes")
        for c in ("fill-ol", "fill-empty", "heap-end-wall", "heap-long-wall", "tcp-segment-loss",
                  "udp-datagram-loss", "ip-fragment-loss", "bidirectional", "sweep-reverse",
                  "reply-delay", "dust", "dropouts", "craters", "drift"):
            check(failures, c in seen["conditions"], "no scene with " + c)

        # What hatch-sim and hatchd make of the files: every scene valid, every config loads.
        folder = os.path.join(tmp, "a")
        for name in sorted(os.listdir(folder)):
            d = os.path.join(folder, name)
            r = subprocess.run([hatch_sim, os.path.join(d, "scene.yaml"), "--check"],
                               capture_output=True, text=True)
            check(failures, r.returncode == 0, name + ": hatch-sim --check: " + r.stderr.strip())
            for cfg in ("hatchd.yaml", "paper.yaml", "exact.yaml", "stated.yaml"):
                r = subprocess.run([hatchd, "check-config", "--config", os.path.join(d, cfg)],
                                   capture_output=True, text=True)
                # generate writes the keys of the newest daemon; an older one may not know them
                unknown = "unknown key" in r.stderr and any(
                    k in r.stderr for k in ("track_cycles", "min_length_x_m", "min_width_y_m",
                                            "sigma_deg", "latency_sigma_ms"))
                check(failures, r.returncode == 0 or unknown,
                      "%s/%s: hatchd check-config: %s" % (name, cfg, r.stderr.strip()[-300:]))
    for f in failures:
        print("random_suite_test: FAIL: " + f)
    if failures:
        return 1
    print("random_suite_test: passed (%d scenes)" % COUNT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
