#!/usr/bin/env python3
"""The randomized suite (docs/random-suite.md). Python 3 standard library only.

    random-suite.py generate --count N --seed S --out DIR [--max-cycles K]
    random-suite.py run --count N --seed S --out DIR --report FILE [--build-dir B] [--hatchd PATH]
                        [--max-cycles K] [--keep-captures] [--timeout-s T]

generate: draws N scenes from the distributions of docs/random-suite.md and writes, per scene,
DIR/<name>/scene.yaml (hatch-sim), tags.json (class, conditions, what was drawn) and two hatchd
configs written as a commissioning engineer would write them from config/hatchd.yaml's
documentation, never from the truth: hatchd.yaml (the project's method, defaults) and
paper.yaml (the paper's method: hatch.edge_method nearest, the plain nearest-line rule, no
tracking). Scene i of seed S is the same whatever N is, so a small run is a prefix of a large one.

run: generate, then per scene, one after the other (both cores are shared): hatch-sim --out,
hatchd check-config on both configs, hatchd replay with each, the capture deleted; then
hatch-eval --suite over the manifest, the Markdown report to FILE and the JSON beside the scenes
(DIR/results.json). Exit status: 0 when every step ran and wrote what it should (the quality
targets are reported, never asserted), 1 when a step crashed, failed or wrote malformed output,
2 for bad arguments.
"""
import argparse
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time

# Bump when a distribution changes: the same seed then draws other scenes, and the report says so.
GENERATOR_VERSION = 1

SHIP, RAILCAR = "ship", "railcar"
SIDES = ("x_min", "x_max", "y_min", "y_max")
# Class settings a commissioning engineer takes from config/hatchd.yaml's documentation: the
# paper's 5 m minimum edge length, ~2 m for a rail car's 2.9 m end (min_edge_length_y_m), size
# bounds a little above the largest of the class, and a Hough window wider than the ±5° yaw.
# The minimum size (hatch.min_length_x_m × min_width_y_m, where the daemon has it) sits a fifth
# under the smallest of the class.
CLASS_CONFIG = {
    SHIP: {"min_edge_length_x_m": 5.0, "min_edge_length_y_m": 5.0,
           "max_length_x_m": 32.0, "max_width_y_m": 22.0,
           "min_length_x_m": 8.0, "min_width_y_m": 6.4},
    RAILCAR: {"min_edge_length_x_m": 5.0, "min_edge_length_y_m": 2.0,
              "max_length_x_m": 22.0, "max_width_y_m": 4.0,
              "min_length_x_m": 8.0, "min_width_y_m": 2.0},
}
# Keys that only newer daemons know (an unknown key is an error): written where
# `hatchd check-config` accepts them.
OPTIONAL_KEYS = {"track_cycles": "hatch: {track_cycles: false}",
                 "min_size": "hatch: {min_length_x_m: 8.0, min_width_y_m: 2.0}",
                 "calibration_sigma": "lidar: {mount: {sigma_deg: 0.1}}\n"
                                      "pt: {latency_sigma_ms: 2.0}"}
# What the commissioning states about its own errors (the σ of the draws below), written with
# them where the daemon knows the keys: the mount's angles and the PT latency.
MOUNT_ERROR_SIGMA_DEG = 0.1
LATENCY_ERROR_SIGMA_MS = 2.0
HOUGH_HALF_RANGE_DEG = 7.0
PT_TILT_LIMIT_DEG = 60.0  # the default register map's tilt_target limits
FAN_BOTTOM_DEG, FAN_TOP_DEG = -18.249, 3.197  # the M8's lowest and highest beam (hatchd.yaml)
B_E_M = 0.5  # hatch.wall_depth_m, left at its default: the shortest wall pillar that counts


def scene_rng(seed, index):
    # String seeds are hashed with SHA-512 (random.seed version 2): the same on every platform
    # and Python 3 release, and scene i does not depend on how many scenes are drawn.
    return random.Random(f"hatch-random-suite/{GENERATOR_VERSION}/{seed}/{index}")


def r3(v):
    return round(float(v), 3)


def clip(v, lo, hi):
    return max(lo, min(hi, v))


def draw_carrier(r, cls, conditions):
    """The steel: size, depth, surround, yaw, where it stands relative to the PT."""
    if cls == SHIP:
        length, width, depth = r.uniform(10, 30), r.uniform(8, 20), r.uniform(15, 35)
        thickness = r.uniform(0.15, 0.4)
        floor = depth + r.uniform(12, 20)
        if r.random() < 0.5:
            # A deck below the coaming top (§4.1 scenarios 1, 2).
            surround, gap = depth + r.uniform(0.8, 2.5), 0.0
            deck = surround
            conditions.append("surround-low")
        else:
            # Hatch covers or quay higher than the coaming, a deck between (scenarios 3, 4).
            surround, gap = depth - r.uniform(0.5, 2.0), r.uniform(1.5, 4.0)
            deck = depth + r.uniform(1.0, 2.5)
            conditions.append("surround-high")
        base = deck if gap > 0 else surround
        wall_depth = max(base - depth + 0.2, r.uniform(10, 15))
        centre = [r.uniform(-0.15, 0.15) * length, r.uniform(-0.2, 0.2) * width]
        cell = 0.1
    else:
        length, width, depth = r.uniform(10, 20), r.uniform(2.6, 3.2), r.uniform(4, 9)
        thickness = r.uniform(0.06, 0.12)
        surround, gap = depth + r.uniform(2.5, 4.0), 0.0  # the ground around the car
        deck = surround
        floor = depth + r.uniform(2.0, 2.4)  # the car's floor, above the ground
        wall_depth = surround - depth + 0.01  # the side plates reach the ground line
        centre = [r.uniform(-0.1, 0.1) * length, r.uniform(-0.5, 0.5)]
        cell = 0.05
    yaw = r.uniform(-5, 5)
    if abs(yaw) > 3:
        conditions.append("yaw>3deg")
    return {"length_m": length, "width_m": width, "centre_xy_m": centre, "yaw_deg": yaw,
            "depth_m": depth, "wall_thickness_m": thickness, "wall_depth_m": wall_depth,
            "deck_depth_m": deck, "floor_depth_m": floor}, {"depth_m": surround, "gap_m": gap}, cell


def wall_ridge(r, hatch, side, rise_m, count, repose_deg):
    """`count` cones centred on one wall's top edge (in H), `rise_m` above it, spaced so that
    their flanks still meet above the coaming: a heap hiding one stretch of that wall."""
    l2, w2 = hatch["length_m"] / 2, hatch["width_m"] / 2
    reach = rise_m / math.tan(math.radians(repose_deg))  # radius above the top
    along = w2 if side in ("x_min", "x_max") else l2
    span = 1.5 * reach * (count - 1)
    start = r.uniform(-along, max(-along, along - span))
    piles = []
    for k in range(count):
        u = clip(start + 1.5 * reach * k, -along, along)
        xy = {"x_min": [-l2, u], "x_max": [l2, u], "y_min": [u, -w2], "y_max": [u, w2]}[side]
        piles.append({"centre_xy_m": xy, "peak_depth_m": hatch["depth_m"] - rise_m,
                      "repose_deg": repose_deg})
    return piles


def draw_cargo(r, cls, hatch, cell, conditions):
    depth, floor = hatch["depth_m"], hatch["floor_depth_m"]
    space = floor - depth
    ship = cls == SHIP
    fill = r.choices(["empty", "partial", "full", "ol"], weights=[0.25, 0.25, 0.2, 0.3])[0]
    conditions.append("fill-" + fill)
    if fill == "empty":
        level = floor - r.uniform(0.05, 0.3 * space)
    elif fill == "partial":
        level = depth + r.uniform(0.35, 0.7) * space
    else:
        # Full (and the level around 'OL' heaps): just below the top, some walls' faces shallower
        # than the 0.5 m a pillar needs.
        level = depth + (r.uniform(0.3, 1.5) if ship else r.uniform(0.25, 0.8))
    piles, craters = [], []
    l2, w2 = hatch["length_m"] / 2, hatch["width_m"] / 2
    # 'OL': cargo heaped above the coaming top against one or two walls.
    walls = []
    if fill == "ol":
        walls = r.sample(SIDES, r.choice([1, 1, 2]))
    elif r.random() < 0.25:
        walls = [r.choice(("x_min", "x_max"))]  # a heap over part of an end wall
    for side in walls:
        rise = r.uniform(0.2, 2.0) if ship else r.uniform(0.1, 0.8)
        repose = r.uniform(30, 40)
        count = r.choice([1, 2, 3]) if side in ("y_min", "y_max") else 1
        piles += wall_ridge(r, hatch, side, rise, count, repose)
        conditions.append("heap-end-wall" if side in ("x_min", "x_max") else "heap-long-wall")
    # Heaps inside the opening, below the top or a little above it in the middle.
    inside = r.choice([0, 0, 1, 2, 3])
    for _ in range(inside):
        apex = clip(level - r.uniform(0.5, 4.0 if ship else 1.0), depth - (1.5 if ship else 0.3),
                    400)
        piles.append({"centre_xy_m": [r.uniform(-0.8, 0.8) * l2, r.uniform(-0.8, 0.8) * w2],
                      "peak_depth_m": apex, "repose_deg": r.uniform(30, 40)})
    if inside:
        conditions.append("heaps-inside")
    if fill != "empty" and r.random() < 0.3:
        for _ in range(r.choice([1, 2])):
            radius = r.uniform(0.8, 3.0) if ship else r.uniform(0.4, 1.0)
            craters.append({"centre_xy_m": [r.uniform(-0.7, 0.7) * l2, r.uniform(-0.7, 0.7) * w2],
                            "radius_m": radius,
                            "depth_m": r.uniform(0.3, 1.5) if ship else r.uniform(0.2, 0.6)})
        conditions.append("craters")
    return {"level_depth_m": level, "cell_m": cell, "piles": piles, "craters": craters}


def draw_scene(seed, index, max_cycles=None, supported=frozenset()):
    """One scene: (scene dict for hatch-sim, tags dict, the commissioned config text, the same
    config without the drawn mount and latency errors). What the
    daemon supports (OPTIONAL_KEYS) changes the config only, never what is drawn."""
    r = scene_rng(seed, index)
    conditions = []
    cls = r.choice([SHIP, RAILCAR])
    hatch, surround, cell = draw_carrier(r, cls, conditions)
    cargo = draw_cargo(r, cls, hatch, cell, conditions)
    ship = cls == SHIP

    sensor = {}
    if r.random() < 0.3:
        sensor["dust_probability"] = r.uniform(0.002, 0.02)
        conditions.append("dust")
    if r.random() < 0.3:
        sensor["dropout_probability"] = r.uniform(0.005, 0.05)
        conditions.append("dropouts")
    if r.random() < 0.2:
        sensor["clock"] = "free_running"
        sensor["drift_ppm"] = r.uniform(-50, 50)
        conditions.append("free-running-clock")

    # What the commissioning engineer knows: where the carrier stands (to a metre or so, half
    # that for a car on its track) and how deep its top is, never the truth itself.
    pos_err = 1.0 if ship else 0.5
    expected_centre = [hatch["centre_xy_m"][0] + r.uniform(-pos_err, pos_err),
                       hatch["centre_xy_m"][1] + r.uniform(-pos_err, pos_err)]
    expected_depth = hatch["depth_m"] + (r.uniform(-1.0, 1.0) if ship else r.uniform(-0.3, 0.3))
    expected_size = [hatch["length_m"] * r.uniform(0.95, 1.05),
                     hatch["width_m"] * r.uniform(0.95, 1.05)]

    # The sweep the engineer sets: every beam of the M8's fan over the expected opening and 1 m
    # beyond each end, within the PT's tilt limits. With the swipe mount a beam of elevation e
    # points β + e from the vertical at tilt β, and the fan spans −18.25° … +3.2°, so the +x end
    # needs 18.25° more tilt and the −x end 3.2° less (a long car close under the PT may not
    # fit: fewer beams, or none, reach its end wall, and truth says so).
    x_lo = expected_centre[0] - expected_size[0] / 2 - 1.0
    x_hi = expected_centre[0] + expected_size[0] / 2 + 1.0
    tilt_lo = clip(math.degrees(math.atan2(x_lo, expected_depth)) - FAN_TOP_DEG,
                   -PT_TILT_LIMIT_DEG, 0)
    tilt_hi = clip(math.degrees(math.atan2(x_hi, expected_depth)) - FAN_BOTTOM_DEG, 0,
                   PT_TILT_LIMIT_DEG)
    sweep_from, sweep_to = tilt_lo, tilt_hi
    if r.random() < 0.5:
        sweep_from, sweep_to = tilt_hi, tilt_lo
        conditions.append("sweep-reverse")
    bidirectional = r.random() < 0.3
    if bidirectional:
        conditions.append("bidirectional")
    speed = r.uniform(6, 10)
    latency_ms = r.uniform(0, 60)
    conditions.append("pt-latency-%d-%dms" % (20 * min(2, int(latency_ms // 20)),
                                             20 * min(2, int(latency_ms // 20)) + 20))
    pt = {"sweep_from_deg": sweep_from, "sweep_to_deg": sweep_to, "speed_deg_s": speed,
          "return_speed_deg_s": 20.0, "bidirectional": bidirectional, "poll_rate_hz": 50.0,
          "latency_s": latency_ms / 1000.0}
    if r.random() < 0.5:
        lo = r.uniform(0.2, 2.0)
        pt["reply_delay_ms"] = [lo, lo + r.uniform(0.5, 4.0)]
        point = r.choice(["request", "midpoint", "reply"])
        pt["sample_point"] = point
        conditions.append("reply-delay")
        if point != "midpoint":
            conditions.append("sample-at-" + point)

    # Lost data: TCP segments missing from the capture, or UDP datagrams or fragments.
    udp = r.random() < 0.4
    conditions.append("udp" if udp else "tcp")
    capture = {}
    if r.random() < 0.6:
        if not udp:
            capture["tcp_segment_loss_probability"] = r.uniform(0.0005, 0.01)
            conditions.append("tcp-segment-loss")
        elif r.random() < 0.5:
            capture["udp_datagram_loss_probability"] = r.uniform(0.0005, 0.01)
            conditions.append("udp-datagram-loss")
        else:
            # Five fragments a datagram: up to 1 % of the datagrams.
            capture["ip_fragment_loss_probability"] = r.uniform(0.0001, 0.002)
            conditions.append("ip-fragment-loss")

    # The commissioning's errors: a latency measured a few ms off, a mount a few tenths of a
    # degree off.
    latency_error = clip(r.gauss(0.0, LATENCY_ERROR_SIGMA_MS), -5.0, 5.0)
    # Never below zero as hatch-sim reads it: the scene keeps the latency to 1 µs (latency_s to
    # six decimals), so the error stops 1 µs short of cancelling that.
    latency_error = max(latency_error, -round(latency_ms, 3) + 0.001)
    mount_error = [clip(r.gauss(0.0, MOUNT_ERROR_SIGMA_DEG), -0.3, 0.3) for _ in range(3)]
    if abs(latency_error) > 2.0:
        conditions.append("latency-error>2ms")
    if max(abs(e) for e in mount_error) > 0.15:
        conditions.append("mount-error>0.15deg")

    count = r.randint(2, 5)
    if max_cycles:
        count = min(count, max_cycles)
    sweep_s = abs(sweep_to - sweep_from) / speed
    return_s = 0.0 if bidirectional else abs(sweep_to - sweep_from) / 20.0
    cycles = {"count": count, "period_s": sweep_s + return_s + r.uniform(1.0, 4.0)}
    if r.random() < 0.6:
        cycles["motion"] = {"drift_xy_m_per_cycle": [r.uniform(-0.03, 0.03),
                                                     r.uniform(-0.03, 0.03)]}
        conditions.append("drift")

    name = "r%d-%04d" % (seed, index)
    scene = {"name": name, "seed": r.getrandbits(32), "hatch": hatch, "surround": surround,
             "cargo": cargo, "sensor": sensor, "pt": pt, "cycles": cycles, "capture": capture,
             "config_error": {"pt_latency_ms": latency_error, "mount_rpy_deg": mount_error}}
    cls_cfg = CLASS_CONFIG[cls]
    tags = {"generator_version": GENERATOR_VERSION, "seed": seed, "index": index, "class": cls,
            "conditions": sorted(set(conditions)), "m8_transport": "udp" if udp else "tcp",
            "min_edge_length_x_m": cls_cfg["min_edge_length_x_m"],
            "min_edge_length_y_m": cls_cfg["min_edge_length_y_m"], "b_e_m": B_E_M,
            "expected": {"centre_xy_m": [r3(v) for v in expected_centre],
                         "depth_m": r3(expected_depth),
                         "size_m": [r3(v) for v in expected_size]},
            "drawn": {"length_m": r3(hatch["length_m"]), "width_m": r3(hatch["width_m"]),
                      "depth_m": r3(hatch["depth_m"]), "yaw_deg": r3(hatch["yaw_deg"]),
                      "pt_latency_ms": r3(latency_ms), "latency_error_ms": r3(latency_error),
                      "mount_error_deg": [r3(v) for v in mount_error], "cycles": count}}
    config = commissioning_config(cls, udp, expected_centre, expected_depth, expected_size,
                                  pt, latency_ms + latency_error, mount_error, supported)
    # The same commissioning stating how well it knows the mount and the latency (the σ of the
    # draws): the answer's σ then carries what no scan can see.
    stated = commissioning_config(cls, udp, expected_centre, expected_depth, expected_size,
                                  pt, latency_ms + latency_error, mount_error, supported,
                                  state_sigma=True)
    # The same commissioning without its errors: what the estimator does when the config is
    # right. A mount or latency error moves every corner by what no scan can show (a pitch of
    # 0.2 deg at 30 m is 0.1 m); this run tells the estimator's own errors from the config's.
    # It states no σ for them: there are none.
    exact = commissioning_config(cls, udp, expected_centre, expected_depth, expected_size,
                                 pt, latency_ms, [0.0, 0.0, 0.0], supported)
    return scene, tags, config, exact, stated


def commissioning_config(cls, udp, centre, depth, size, pt, latency_ms, mount_error, supported,
                         state_sigma=False):
    """hatchd.yaml from config/hatchd.yaml's documentation and what the site survey gave: the
    capture's flows (hatch-sim's addresses), the mount and latency as measured (with their
    errors, and with state_sigma how well they are known), the sweep as set on the PT, a
    geofence around the expected opening with metres of margin, and the class's documented edge
    lengths and size bounds."""
    sigma = state_sigma and "calibration_sigma" in supported
    c = CLASS_CONFIG[cls]
    ship = cls == SHIP
    margin = 3.0 if ship else 1.5
    hx, hy = size[0] / 2 + margin, size[1] / 2 + margin
    z = [depth - 4.0, depth + 10.0] if ship else [depth - 1.5, depth + 3.0]
    rpy = [mount_error[0], 90.0 + mount_error[1], mount_error[2]]
    lines = [
        "# hatchd config for a generated scene, as commissioned (tools/random-suite.py).",
        "lidar:",
        "  transport: " + ("udp" if udp else "tcp"),
        "  host: 127.0.0.2",
        "  port: 4141",
        '  returns: "0"',
        "  mount:",
        "    xyz_m: [0.0, 0.0, 0.0]",
        "    rpy_deg: [%.4f, %.4f, %.4f]" % tuple(rpy),
    ] + (["    sigma_deg: %.2f" % MOUNT_ERROR_SIGMA_DEG] if sigma else []) + [
        "pt:",
        "  link: tcp",
        "  tcp: {host: 127.0.0.3, port: 502}",
        "  unit_id: 1",
        "  poll_rate_hz: %.1f" % pt["poll_rate_hz"],
        "  latency_ms: %.3f" % latency_ms,
    ] + (["  latency_sigma_ms: %.1f" % LATENCY_ERROR_SIGMA_MS] if sigma else []) + [
        "scan:",
        "  mode: swipe",
        "  trigger: auto",
        "  from_deg: %.3f" % pt["sweep_from_deg"],
        "  to_deg: %.3f" % pt["sweep_to_deg"],
        "  speed_deg_s: %.3f" % pt["speed_deg_s"],
    ]
    if pt["bidirectional"]:
        lines.append("  bidirectional: true")
    lines += [
        "geofence:",
        "  x_m: [%.3f, %.3f]" % (centre[0] - hx, centre[0] + hx),
        "  y_m: [%.3f, %.3f]" % (centre[1] - hy, centre[1] + hy),
        "  z_m: [%.3f, %.3f]" % (z[0], z[1]),
        "hatch:",
        "  hough_half_range_deg: %.1f" % HOUGH_HALF_RANGE_DEG,
        "  min_edge_length_x_m: %.1f" % c["min_edge_length_x_m"],
        "  min_edge_length_y_m: %.1f" % c["min_edge_length_y_m"],
        "  max_length_x_m: %.1f" % c["max_length_x_m"],
        "  max_width_y_m: %.1f" % c["max_width_y_m"],
    ]
    if "min_size" in supported:
        lines += ["  min_length_x_m: %.1f" % c["min_length_x_m"],
                  "  min_width_y_m: %.1f" % c["min_width_y_m"]]
    return "\n".join(lines) + "\n"


def paper_config(config, supported):
    """The paper's method on the same site: Eq. (7)'s nearest line as is, the plain nearest-line
    rule, no track (each scan alone)."""
    extra = ["  edge_method: nearest", "  suppress_duplicate_lines: false",
             "  track_window: false"]
    if "track_cycles" in supported:
        extra.append("  track_cycles: false")
    return config.rstrip("\n") + "\n" + "\n".join(extra) + "\n"


def yaml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return repr(round(v, 6))
    if isinstance(v, str):
        return v
    if isinstance(v, list):
        return "[" + ", ".join(yaml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join("%s: %s" % (k, yaml_value(x)) for k, x in v.items()) + "}"
    raise TypeError(type(v))


def scene_yaml(scene, tags):
    out = ["# Generated by tools/random-suite.py (generator %d, seed %d, scene %d): %s, %s." % (
        tags["generator_version"], tags["seed"], tags["index"], tags["class"],
        ", ".join(tags["conditions"]))]
    for key, value in scene.items():
        if isinstance(value, dict):
            if not value:
                continue
            out.append("%s:" % key)
            for k, v in value.items():
                if isinstance(v, list) and v and isinstance(v[0], dict):
                    out.append("  %s:" % k)
                    out += ["    - " + yaml_value(item) for item in v]
                elif isinstance(v, list) and not v:
                    out.append("  %s: []" % k)
                else:
                    out.append("  %s: %s" % (k, yaml_value(v)))
        else:
            out.append("%s: %s" % (key, yaml_value(value)))
    return "\n".join(out) + "\n"


def write_scenes(count, seed, out, max_cycles, supported):
    entries = []
    for i in range(count):
        scene, tags, config, exact, stated = draw_scene(seed, i, max_cycles, supported)
        d = os.path.join(out, scene["name"])
        os.makedirs(d, exist_ok=True)
        with open(os.path.join(d, "scene.yaml"), "w") as f:
            f.write(scene_yaml(scene, tags))
        with open(os.path.join(d, "tags.json"), "w") as f:
            json.dump(tags, f, indent=2)
            f.write("\n")
        with open(os.path.join(d, "hatchd.yaml"), "w") as f:
            f.write(config)
        with open(os.path.join(d, "paper.yaml"), "w") as f:
            f.write(paper_config(config, supported))
        with open(os.path.join(d, "exact.yaml"), "w") as f:
            f.write(exact)
        with open(os.path.join(d, "stated.yaml"), "w") as f:
            f.write(stated)
        entries.append((scene["name"], d, tags))
    return entries


def run_step(cmd, log_path, timeout_s, stdout_path=None):
    """Runs one step; returns (ok, seconds, what went wrong)."""
    t0 = time.monotonic()
    with open(log_path, "w") as log:
        out = open(stdout_path, "w") if stdout_path else subprocess.DEVNULL
        try:
            rc = subprocess.run(cmd, stdout=out, stderr=log, timeout=timeout_s).returncode
        except subprocess.TimeoutExpired:
            return False, time.monotonic() - t0, "timed out after %d s" % timeout_s
        finally:
            if stdout_path:
                out.close()
    dt = time.monotonic() - t0
    if rc < 0:
        return False, dt, "crashed (signal %d)" % -rc
    if rc != 0:
        return False, dt, "exit status %d" % rc
    return True, dt, ""


def check_ndjson(path):
    """Every line a JSON object; at least one cycle. Returns what is wrong, or ''."""
    n = 0
    with open(path) as f:
        for k, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                j = json.loads(line)
            except ValueError as e:
                return "%s:%d: not JSON (%s)" % (path, k, e)
            if not isinstance(j, dict):
                return "%s:%d: not an object" % (path, k)
            n += j.get("type", "cycle") == "cycle"
    return "" if n else "%s: no cycle" % path


def probe_keys(hatchd, workdir):
    """Which of OPTIONAL_KEYS this hatchd knows (hatch.track_cycles and the minimum size came
    with the rectangle estimator): unknown keys are errors, so the configs name them only
    where they exist."""
    supported = set()
    path = os.path.join(workdir, "probe.yaml")
    for name, yaml in OPTIONAL_KEYS.items():
        with open(path, "w") as f:
            f.write("geofence: {x_m: [-1, 1], y_m: [-1, 1], z_m: [1, 2]}\n" + yaml + "\n")
        rc = subprocess.run([hatchd, "check-config", "--config", path],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
        if rc == 0:
            supported.add(name)
    os.remove(path)
    # `hatchd calibrate --mount` (the mount from a level surface) is a command, not a key.
    help_text = subprocess.run([hatchd, "calibrate", "--help"], capture_output=True,
                               text=True).stdout
    if "--mount" in help_text:
        supported.add("calibrate_mount")
    return frozenset(supported)


def calibrated_config(hatchd_yaml, calibration):
    """hatchd.yaml with the mount `hatchd calibrate --mount` measured: its rpy_deg and the σ it
    suggests; unchanged when it gave no estimate (a commissioning would keep what it had)."""
    if not calibration.get("ok"):
        return hatchd_yaml
    out = []
    for line in hatchd_yaml.splitlines():
        if line.startswith("    rpy_deg: "):
            out.append("    rpy_deg: [%.4f, %.4f, %.4f]" % tuple(calibration["rpy_deg"]))
            out.append("    sigma_deg: %.3f" % calibration["suggested_sigma_deg"])
        elif not line.startswith("    sigma_deg: "):
            out.append(line)
    return "\n".join(out) + "\n"


def run(args):
    build = args.build_dir
    hatch_sim = os.path.join(build, "tools/hatch-sim/hatch-sim")
    hatchd = args.hatchd or os.path.join(build, "src/daemon/hatchd")
    hatch_eval = os.path.join(build, "tools/hatch-eval/hatch-eval")
    for exe in (hatch_sim, hatchd, hatch_eval):
        if not os.access(exe, os.X_OK):
            print("random-suite: %s is missing (build it first)" % exe, file=sys.stderr)
            return 2
    if os.path.exists(args.out):
        shutil.rmtree(args.out)
    os.makedirs(args.out)
    supported = probe_keys(hatchd, args.out)
    t_start = time.monotonic()
    entries = write_scenes(args.count, args.seed, args.out, args.max_cycles, supported)
    calibrate = "calibrate_mount" in supported
    failures, timings, manifest_scenes = [], [], []
    for k, (name, d, tags) in enumerate(entries, 1):
        t = {"scene": name}
        ok = True
        for cfg in ("hatchd.yaml", "paper.yaml", "exact.yaml", "stated.yaml"):
            good, _, why = run_step([hatchd, "check-config", "--config", os.path.join(d, cfg)],
                                    os.path.join(d, "check-config.log"), args.timeout_s)
            if not good:
                failures.append("%s: hatchd check-config %s: %s" % (name, cfg, why))
                ok = False
        sim_cmd = [hatch_sim, os.path.join(d, "scene.yaml"), "--out", os.path.join(d, "sim")]
        if tags["m8_transport"] == "udp":
            sim_cmd.append("--udp")
        if ok:
            good, t["sim_s"], why = run_step(sim_cmd, os.path.join(d, "hatch-sim.log"),
                                             args.timeout_s)
            if not good:
                failures.append("%s: hatch-sim: %s" % (name, why))
                ok = False
        capture = os.path.join(d, "sim", "capture.pcapng")
        methods = [("project", "hatchd.yaml"), ("paper", "paper.yaml"),
                   ("exact", "exact.yaml"), ("stated", "stated.yaml")]
        if ok and calibrate:
            # The commissioning measures the mount on a level surface: every surface of a
            # generated scene is level, so the scene's own capture serves.
            calibration_json = os.path.join(d, "calibrate-mount.json")
            good, t["calibrate_s"], why = run_step(
                [hatchd, "calibrate", "--mount", "--config", os.path.join(d, "hatchd.yaml"),
                 capture], os.path.join(d, "calibrate-mount.log"), args.timeout_s,
                calibration_json)
            try:
                with open(calibration_json) as f:
                    calibration = json.load(f)
            except (OSError, ValueError) as e:
                calibration, why = {}, why or "no JSON from calibrate --mount: %s" % e
            if why and calibration.get("ok") is not False:
                failures.append("%s: hatchd calibrate --mount: %s" % (name, why))
                ok = False
            else:
                with open(os.path.join(d, "hatchd.yaml")) as f:
                    text = calibrated_config(f.read(), calibration)
                with open(os.path.join(d, "calibrated.yaml"), "w") as f:
                    f.write(text)
                methods.append(("calibrated", "calibrated.yaml"))
        if ok:
            t["capture_mb"] = round(os.path.getsize(capture) / 1e6, 1)
            for method, cfg in methods:
                results = os.path.join(d, method + ".ndjson")
                good, t[method + "_replay_s"], why = run_step(
                    [hatchd, "replay", "--config", os.path.join(d, cfg), capture],
                    os.path.join(d, method + "-replay.log"), args.timeout_s, results)
                why = why or check_ndjson(results)
                if why:
                    failures.append("%s: hatchd replay (%s): %s" % (name, method, why))
                    ok = False
        if not args.keep_captures and os.path.exists(capture):
            os.remove(capture)  # hundreds of MB; hatch-sim makes it again from scene.yaml
        if ok:
            shutil.move(os.path.join(d, "sim", "truth.json"), os.path.join(d, "truth.json"))
            manifest_scenes.append({"name": name, "truth": os.path.join(name, "truth.json"),
                                    "tags": os.path.join(name, "tags.json"),
                                    "results": {"project": os.path.join(name, "project.ndjson"),
                                                "paper": os.path.join(name, "paper.ndjson"),
                                                "exact": os.path.join(name, "exact.ndjson"),
                                                "stated": os.path.join(name, "stated.ndjson")}})
            if calibrate:
                manifest_scenes[-1]["results"]["calibrated"] = os.path.join(name,
                                                                            "calibrated.ndjson")
        timings.append(t)
        print("random-suite: %d/%d %s (%s, %s)%s" % (
            k, len(entries), name, tags["class"], ", ".join(tags["conditions"]),
            "" if ok else ": FAILED"), flush=True)
    wall_s = time.monotonic() - t_start
    info = {"seed": args.seed, "count": args.count, "generator_version": GENERATOR_VERSION,
            "max_cycles": args.max_cycles, "optional_keys": sorted(supported),
            "failures": failures, "wall_s": round(wall_s, 1), "timings": timings}
    title = "Randomized suite: seed %d, N = %d" % (args.seed, args.count)
    manifest = {"title": title, "info": info,
                "methods": [{"key": "project", "label": "hatchd"},
                            {"key": "paper", "label": "paper's method"},
                            {"key": "exact", "label": "hatchd, config without its errors"},
                            {"key": "stated", "label": "hatchd, the config's σ stated"}] +
               ([{"key": "calibrated", "label": "hatchd, mount calibrated"}] if calibrate else []),
                "scenes": manifest_scenes}
    manifest_path = os.path.join(args.out, "manifest.json")
    with open(manifest_path, "w") as f:
        json.dump(manifest, f, indent=2)
        f.write("\n")
    body = tempfile.NamedTemporaryFile("r", suffix=".md", delete=False)
    body.close()
    good, _, why = run_step([hatch_eval, "--suite", manifest_path, "--markdown", body.name,
                             "--json", os.path.join(args.out, "results.json")],
                            os.path.join(args.out, "hatch-eval.log"), args.timeout_s)
    if not good:
        failures.append("hatch-eval --suite: %s (%s)" % (why, os.path.join(args.out,
                                                                          "hatch-eval.log")))
        os.remove(body.name)
        report_failures(failures)
        return 1
    with open(body.name) as f:
        md = f.read()
    os.remove(body.name)
    md += how_it_was_made(args, supported, wall_s, timings, failures)
    os.makedirs(os.path.dirname(os.path.abspath(args.report)), exist_ok=True)
    with open(args.report, "w") as f:
        f.write(md)
    print("random-suite: report in %s (%.0f s)" % (args.report, wall_s))
    if failures:
        report_failures(failures)
        return 1
    return 0


def report_failures(failures):
    for f in failures:
        print("random-suite: " + f, file=sys.stderr)


def how_it_was_made(args, supported, wall_s, timings, failures):
    def total(key):
        return sum(t.get(key, 0.0) for t in timings)
    md = ["", "## How this report was made", ""]
    md.append("`tools/run-suite.sh --random %d --seed %d%s` (generator version %d): the "
              "distributions of docs/random-suite.md; each scene simulated by hatch-sim, replayed "
              "by `hatchd replay` with its commissioned config (**hatchd**), with the paper's "
              "method (**paper's method**: `hatch.edge_method: nearest`, "
              "`suppress_duplicate_lines: false`, `track_window: false`%s), with the "
              "commissioned config less the mount and latency errors drawn for it (**hatchd, "
              "config without its errors**: what a perfect commissioning would give), and with "
              "it stating the σ its errors are drawn with (**hatchd, the config's σ stated**: "
              "`lidar.mount.sigma_deg`, `pt.latency_sigma_ms`)%s, evaluated "
              "by `hatch-eval --suite`. Per-cycle figures: `%s/results.json`; scenes, tags and "
              "configs in `%s/`." % (
                  args.count, args.seed,
                  " --max-cycles %d" % args.max_cycles if args.max_cycles else "",
                  GENERATOR_VERSION,
                  ", `track_cycles: false`" if "track_cycles" in supported else
                  "; this hatchd has no `track_cycles`, and without `result` each scan is judged "
                  "on its own measurement anyway",
                  "; last, with the commissioned config's mount replaced by what `hatchd "
                  "calibrate --mount` measured on the scene's own capture, whose surfaces are "
                  "all level, with the σ it suggests (**hatchd, mount calibrated**; the latency "
                  "error stays)" if "calibrate_mount" in supported else "",
                  args.out, args.out))
    md.append("")
    md.append("Time: %.0f s in all; hatch-sim %.0f s, replays %.0f s (hatchd), %.0f s (paper's "
              "method), %.0f s (without the config's errors) and %.0f s (its σ stated)%s, %.0f MB "
              "of captures written and deleted." % (
                  wall_s, total("sim_s"), total("project_replay_s"), total("paper_replay_s"),
                  total("exact_replay_s"), total("stated_replay_s"),
                  ", %.0f s (calibrate --mount) and %.0f s (mount calibrated)" % (
                      total("calibrate_s"), total("calibrated_replay_s"))
                  if "calibrate_mount" in supported else "", total("capture_mb")))
    if failures:
        md += ["", "**Steps that failed** (the run exits 1):", ""] + ["- " + f for f in failures]
    return "\n".join(md) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    for name in ("generate", "run"):
        p = sub.add_parser(name)
        p.add_argument("--count", type=int, required=True, help="scenes to draw (N)")
        p.add_argument("--seed", type=int, required=True, help="suite seed (S)")
        p.add_argument("--out", required=True, help="folder for the scenes (replaced)")
        p.add_argument("--max-cycles", type=int, default=None,
                       help="cap each scene's cycle count (the CI sample)")
        if name == "run":
            p.add_argument("--report", required=True, help="the Markdown report")
            p.add_argument("--build-dir", default="build")
            p.add_argument("--hatchd", default=None, help="another hatchd than the build's")
            p.add_argument("--keep-captures", action="store_true")
            p.add_argument("--timeout-s", type=int, default=900, help="per step")
    args = ap.parse_args()
    if args.count < 1 or args.seed < 0 or (args.max_cycles is not None and args.max_cycles < 1):
        print("random-suite: --count >= 1, --seed >= 0, --max-cycles >= 1", file=sys.stderr)
        return 2
    if args.command == "generate":
        if os.path.exists(args.out):
            shutil.rmtree(args.out)
        os.makedirs(args.out)
        everything = frozenset(OPTIONAL_KEYS)  # a newer daemon's configs
        for name, d, tags in write_scenes(args.count, args.seed, args.out, args.max_cycles,
                                          everything):
            print("%s: %s, %s" % (name, tags["class"], ", ".join(tags["conditions"])))
        return 0
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
