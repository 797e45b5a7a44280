#!/usr/bin/env python3
"""Independent check of a riskroute mission: NAME.plan (QGroundControl JSON) against
NAME.waypoints (QGC WPL 110, loaded with pymavlink's mavwp, as MAVProxy loads it).

Usage: check_plan.py PLAN.plan WAYPOINTS.waypoints [--ceiling 120] [--no-change-speed] [--map DIR]

Checks:
  - the .plan schema keys QGroundControl requires (fileType "Plan", version 1, groundStation,
    mission {version 2, firmwareType, plannedHomePosition, items}, geoFence {version 2, circles,
    polygons}, rallyPoints {version 2, points}; every item a SimpleItem with 7 params ...);
  - both files hold the same items: command, frame, params 1-4, lat/lon to 1e-7 degrees, altitude
    to 1 cm, and the same home (.waypoints line 0 = plannedHomePosition);
  - every altitude <= the ceiling, per frame (3 relative and 10 terrain: the altitude itself; 0
    AMSL: altitude minus the home altitude). The ceiling is --ceiling, or the plan's own
    riskroute.ceiling_m when that is lower;
  - every positional item (takeoff, waypoints, land) inside every inclusion polygon and outside
    every exclusion polygon (point in polygon in lat/lon);
  - the sequence: NAV_TAKEOFF, then NAV_WAYPOINT / DO_CHANGE_SPEED, then NAV_LAND or
    NAV_RETURN_TO_LAUNCH last, with at least one waypoint;
  - DO_CHANGE_SPEED right after the takeoff (riskroute's default, SPEC 7): speed type 0 or 1,
    param2 = the plan's cruiseSpeed (> 0), param3 -1 or 0 (throttle unchanged); with
    --no-change-speed, no DO_CHANGE_SPEED at all;
  - with --map DIR (a `riskroute plan --out DIR` folder: risk.json and obstacles.npy, flat
    terrain): no leg touches an obstacle voxel's closed box, edges and corners included (a
    segment-box slab test in local ENU metres from pymap3d, 1 micrometre of tolerance; independent
    of riskroute's voxel traversal). Legs: the climb above home, the straight lines between
    positional items, and the landing (at the previous altitude to the landing point, then down).

Prints each failure on its own line and exits 1 (2 if a file cannot be read at all); exits 0
with a one-line OK summary.
"""
import argparse
import ast
import json
import math
import os
import sys

import pymap3d
from pymavlink import mavwp

NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED = 16, 20, 21, 22, 178
POSITIONAL = {NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF}
NAMES = {16: "NAV_WAYPOINT", 20: "NAV_RETURN_TO_LAUNCH", 21: "NAV_LAND", 22: "NAV_TAKEOFF", 178: "DO_CHANGE_SPEED"}
LATLON_TOL = 1e-7
ALT_TOL = 0.01


def name(cmd):
    return NAMES.get(cmd, f"CMD_{cmd}")


def is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_schema(plan, fail):
    """Returns True when the structure is sound enough to go on."""
    if not isinstance(plan, dict):
        fail("plan: top level is not a JSON object")
        return False
    if plan.get("fileType") != "Plan":
        fail(f"plan: fileType is {plan.get('fileType')!r}, expected 'Plan'")
    if plan.get("version") != 1:
        fail(f"plan: version is {plan.get('version')!r}, expected 1")
    if not isinstance(plan.get("groundStation"), str):
        fail("plan: groundStation missing or not a string")
    ok = True
    for key, version in (("mission", 2), ("geoFence", 2), ("rallyPoints", 2)):
        sec = plan.get(key)
        if not isinstance(sec, dict):
            fail(f"plan: {key} missing or not an object")
            ok = False
        elif sec.get("version") != version:
            fail(f"plan: {key}.version is {sec.get('version')!r}, expected {version}")
    if not ok:
        return False
    m = plan["mission"]
    if not is_num(m.get("firmwareType")):
        fail("plan: mission.firmwareType missing or not a number")
    home = m.get("plannedHomePosition")
    if not (isinstance(home, list) and len(home) == 3 and all(is_num(x) for x in home)):
        fail("plan: mission.plannedHomePosition is not [lat, lon, alt]")
        ok = False
    items = m.get("items")
    if not isinstance(items, list):
        fail("plan: mission.items missing or not an array")
        return False
    for n, it in enumerate(items):
        where = f"plan: mission.items[{n}]"
        if not isinstance(it, dict):
            fail(f"{where} is not an object")
            ok = False
            continue
        for key in ("type", "command", "frame", "params", "autoContinue", "doJumpId"):
            if key not in it:
                fail(f"{where}.{key} missing")
                ok = False
        if it.get("type") != "SimpleItem":
            fail(f"{where}.type is {it.get('type')!r}, expected 'SimpleItem'")
        p = it.get("params")
        if not (isinstance(p, list) and len(p) == 7 and all(x is None or is_num(x) for x in p)):
            fail(f"{where}.params is not 7 numbers or nulls")
            ok = False
        if it.get("command") in POSITIONAL:
            for key in ("Altitude", "AltitudeMode", "AMSLAltAboveTerrain"):
                if key not in it:
                    fail(f"{where}.{key} missing")
    fence = plan["geoFence"]
    if not isinstance(fence.get("circles"), list):
        fail("plan: geoFence.circles missing or not an array")
    polys = fence.get("polygons")
    if not isinstance(polys, list):
        fail("plan: geoFence.polygons missing or not an array")
        ok = False
    else:
        for n, poly in enumerate(polys):
            verts = poly.get("polygon") if isinstance(poly, dict) else None
            if not (isinstance(verts, list) and len(verts) >= 3 and all(isinstance(v, list) and len(v) == 2 and all(is_num(x) for x in v) for v in verts)):
                fail(f"plan: geoFence.polygons[{n}].polygon is not >= 3 [lat, lon] vertices")
                ok = False
            elif not isinstance(poly.get("inclusion"), bool):
                fail(f"plan: geoFence.polygons[{n}].inclusion missing or not a boolean")
                ok = False
    if not isinstance(plan["rallyPoints"].get("points"), list):
        fail("plan: rallyPoints.points missing or not an array")
    return ok


def on_segment(p, a, b, eps=1e-12):
    (y, x), (ay, ax), (by, bx) = p, a, b
    cross = (bx - ax) * (y - ay) - (by - ay) * (x - ax)
    if abs(cross) > eps:
        return False
    return min(ax, bx) - eps <= x <= max(ax, bx) + eps and min(ay, by) - eps <= y <= max(ay, by) + eps


def point_in_polygon(p, verts):
    """'inside', 'boundary' or 'outside' for p = (lat, lon) and verts [(lat, lon), ...]."""
    n = len(verts)
    for k in range(n):
        if on_segment(p, verts[k], verts[(k + 1) % n]):
            return "boundary"
    lat, lon = p
    inside = False
    for k in range(n):
        (y1, x1), (y2, x2) = verts[k], verts[(k + 1) % n]
        if (y1 > lat) != (y2 > lat):
            x = x1 + (lat - y1) * (x2 - x1) / (y2 - y1)
            if x > lon:
                inside = not inside
    return "inside" if inside else "outside"


def same_param(a, b):
    a = float("nan") if a is None else float(a)
    b = float("nan") if b is None else float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= 1e-6 * max(1.0, abs(a))


def read_npy_u8(path):
    """A C-order uint8/bool .npy as (shape, bytes): the format's header, no numpy needed."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:6] != b"\x93NUMPY":
        raise ValueError(f"{path}: not a .npy file")
    major = data[6]
    hlen_size = 2 if major == 1 else 4
    hlen = int.from_bytes(data[8:8 + hlen_size], "little")
    start = 8 + hlen_size
    header = ast.literal_eval(data[start:start + hlen].decode("latin1"))
    if header["descr"] not in ("|u1", "|b1") or header["fortran_order"]:
        raise ValueError(f"{path}: expected a C-order uint8 or bool array, got {header}")
    return tuple(header["shape"]), data[start + hlen:]


def segment_touches_box(a, b, lo, hi, eps):
    """True when the closed segment a-b meets the closed box [lo - eps, hi + eps] (slab test)."""
    t0, t1 = 0.0, 1.0
    for k in range(3):
        d = b[k] - a[k]
        lo_k, hi_k = lo[k] - eps, hi[k] + eps
        if d == 0.0:
            if a[k] < lo_k or a[k] > hi_k:
                return False
            continue
        ta, tb = (lo_k - a[k]) / d, (hi_k - a[k]) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
        if t0 > t1:
            return False
    return True


def check_clearance(map_dir, plan, items, home, fail):
    """Closed-box obstacle clearance of every leg (see the module docstring). Returns a summary
    fragment for the OK line."""
    with open(os.path.join(map_dir, "risk.json")) as f:
        meta = json.load(f)
    if meta.get("city", {}).get("terrain"):
        return "obstacle clearance not checked (terrain)"
    (nz, ny, nx), cells = read_npy_u8(os.path.join(map_dir, "obstacles.npy"))
    lxy, lz = float(meta["l_xy_m"]), float(meta["l_z_m"])
    o = meta["origin"]
    lat0, lon0, g0 = o["lat_deg"], o["lon_deg"], o["ground_alt_m_amsl"]

    def local(lat, lon, alt, frame):
        e, n, _ = pymap3d.geodetic2enu(lat, lon, g0, lat0, lon0, g0)
        z = {3: home[2] + alt - g0, 0: alt - g0, 10: alt}[frame]
        return (e, n, z)

    pos = [(n, it) for n, it in enumerate(items) if it["command"] in POSITIONAL]
    legs = []
    prev = None
    for n, it in pos:
        p = it["params"]
        here = local(p[4], p[5], p[6], it["frame"])
        if it["command"] == NAV_TAKEOFF:
            # The climb from home on the ground (0 m above home) to the takeoff altitude.
            legs.append((n, local(home[0], home[1], 0.0, 3), here))
        elif it["command"] == NAV_LAND and prev is not None:
            over = (here[0], here[1], prev[2])
            legs.append((n, prev, over))
            legs.append((n, over, here))
        elif prev is not None:
            legs.append((n, prev, here))
        prev = here
    eps = 1e-6
    touched = 0
    for n, a, b in legs:
        i0 = max(0, int(math.floor(min(a[0], b[0]) / lxy)) - 1)
        i1 = min(nx - 1, int(math.floor(max(a[0], b[0]) / lxy)) + 1)
        j0 = max(0, int(math.floor(min(a[1], b[1]) / lxy)) - 1)
        j1 = min(ny - 1, int(math.floor(max(a[1], b[1]) / lxy)) + 1)
        k0 = max(0, int(math.floor(min(a[2], b[2]) / lz)) - 1)
        k1 = min(nz - 1, int(math.floor(max(a[2], b[2]) / lz)) + 1)
        hit = []
        for k in range(k0, k1 + 1):
            for j in range(j0, j1 + 1):
                row = (k * ny + j) * nx
                for i in range(i0, i1 + 1):
                    if cells[row + i] and segment_touches_box(
                        a, b, (i * lxy, j * lxy, k * lz), ((i + 1) * lxy, (j + 1) * lxy, (k + 1) * lz), eps
                    ):
                        hit.append((i, j, k))
        if hit:
            touched += 1
            label = f"item {n + 1} ({name(items[n]['command'])})"
            fail(f"{label}: the leg to this item touches obstacle voxel(s) {', '.join(map(str, hit[:5]))} (closed boxes)")
    return f"{len(legs)} legs clear of {sum(cells)} obstacle voxels (closed boxes)" if not touched else ""


def check(plan_path, wp_path, ceiling_arg, no_change_speed=False, map_dir=None):
    failures = []
    fail = failures.append
    try:
        with open(plan_path) as f:
            plan = json.load(f)
    except (OSError, ValueError) as e:
        return [f"plan: cannot read {plan_path}: {e}"], None, 2
    loader = mavwp.MAVWPLoader()
    try:
        loader.load(wp_path)
    except Exception as e:  # mavwp raises MAVWPError, ValueError, OSError...
        return [f"waypoints: cannot load {wp_path} with pymavlink mavwp: {e}"], None, 2

    if not check_schema(plan, fail):
        return failures, None, 1
    mission = plan["mission"]
    items = mission["items"]
    home = mission["plannedHomePosition"]
    ceiling = float(ceiling_arg)
    rr = plan.get("riskroute")
    if isinstance(rr, dict) and is_num(rr.get("ceiling_m")) and rr["ceiling_m"] < ceiling:
        ceiling = float(rr["ceiling_m"])

    # Same items in both files (.waypoints line 0 is home).
    wps = [loader.wp(i) for i in range(loader.count())]
    if not wps:
        fail("waypoints: no lines")
        return failures, None, 1
    h = wps[0]
    if abs(h.x - home[0]) > LATLON_TOL or abs(h.y - home[1]) > LATLON_TOL or abs(h.z - home[2]) > ALT_TOL:
        fail(f"home: .waypoints line 0 ({h.x}, {h.y}, {h.z}) differs from plannedHomePosition {home}")
    if len(wps) - 1 != len(items):
        fail(f"items: .plan has {len(items)} items, .waypoints has {len(wps) - 1}")
    for n, (it, w) in enumerate(zip(items, wps[1:])):
        label = f"item {n + 1} ({name(it['command'])})"
        p = it["params"]
        if w.command != it["command"]:
            fail(f"{label}: command {it['command']} in .plan, {w.command} in .waypoints")
        if w.frame != it["frame"]:
            fail(f"{label}: frame {it['frame']} in .plan, {w.frame} in .waypoints")
        for k, wv in enumerate((w.param1, w.param2, w.param3, w.param4)):
            if not same_param(p[k], wv):
                fail(f"{label}: param{k + 1} {p[k]} in .plan, {wv} in .waypoints")
        for k, wv, tol, what in ((4, w.x, LATLON_TOL, "latitude"), (5, w.y, LATLON_TOL, "longitude"), (6, w.z, ALT_TOL, "altitude")):
            pv = float("nan") if p[k] is None else p[k]
            if not (abs(pv - wv) <= tol):
                fail(f"{label}: {what} {pv} in .plan, {wv} in .waypoints")
        if w.autocontinue != int(bool(it["autoContinue"])):
            fail(f"{label}: autoContinue differs")

    # Sequence.
    cmds = [it["command"] for it in items]
    if not cmds:
        fail("sequence: no items")
    else:
        if cmds[0] != NAV_TAKEOFF:
            fail(f"sequence: item 1 is {name(cmds[0])}, expected NAV_TAKEOFF")
        if len(cmds) < 2 or cmds[-1] not in (NAV_LAND, NAV_RTL):
            fail(f"sequence: last item is {name(cmds[-1])}, expected NAV_LAND or NAV_RETURN_TO_LAUNCH")
        for n, c in enumerate(cmds[1:-1], start=2):
            if c not in (NAV_WAYPOINT, DO_CHANGE_SPEED):
                fail(f"sequence: item {n} is {name(c)}, only NAV_WAYPOINT / DO_CHANGE_SPEED may come between takeoff and the end")
        if NAV_WAYPOINT not in cmds:
            fail("sequence: no NAV_WAYPOINT")
        # DO_CHANGE_SPEED right after takeoff (or none at all with --no-change-speed).
        speeds = [n for n, c in enumerate(cmds) if c == DO_CHANGE_SPEED]
        if no_change_speed:
            for n in speeds:
                fail(f"item {n + 1} (DO_CHANGE_SPEED): present although --no-change-speed")
        elif len(cmds) < 2 or cmds[1] != DO_CHANGE_SPEED:
            fail("sequence: item 2 is not DO_CHANGE_SPEED (the cruise speed right after takeoff)")
        else:
            p = items[1]["params"]
            cruise = mission.get("cruiseSpeed")
            if p[0] not in (0, 1):
                fail(f"item 2 (DO_CHANGE_SPEED): speed type {p[0]}, expected 0 (airspeed) or 1 (ground speed)")
            if not (is_num(p[1]) and p[1] > 0):
                fail(f"item 2 (DO_CHANGE_SPEED): speed {p[1]} is not > 0 m/s")
            elif is_num(cruise) and abs(p[1] - cruise) > 1e-9:
                fail(f"item 2 (DO_CHANGE_SPEED): speed {p[1]} m/s differs from the plan's cruiseSpeed {cruise}")
            if p[2] not in (-1, 0):
                fail(f"item 2 (DO_CHANGE_SPEED): throttle {p[2]}, expected -1 or 0 (unchanged)")

    # Ceiling per frame, and the fence.
    polys = plan["geoFence"]["polygons"]
    inclusions = [[tuple(v) for v in p["polygon"]] for p in polys if p["inclusion"]]
    exclusions = [(n, [tuple(v) for v in p["polygon"]]) for n, p in enumerate(polys) if not p["inclusion"]]
    if not inclusions:
        fail("fence: no inclusion polygon (the grid boundary) in geoFence")
    max_h = -math.inf
    n_wp = 0
    for n, it in enumerate(items):
        label = f"item {n + 1} ({name(it['command'])})"
        if it["command"] not in POSITIONAL:
            continue
        n_wp += it["command"] == NAV_WAYPOINT
        lat, lon, alt = it["params"][4:7]
        if not all(is_num(v) and math.isfinite(v) for v in (lat, lon, alt)):
            fail(f"{label}: position ({lat}, {lon}, {alt}) is not finite")
            continue
        frame = it["frame"]
        if frame in (3, 10):
            hgt, what = alt, "above home" if frame == 3 else "above ground"
        elif frame == 0:
            hgt, what = alt - home[2], "above home (AMSL minus home altitude)"
        else:
            fail(f"{label}: frame {frame} is not one of 3 (relative), 10 (terrain), 0 (AMSL)")
            continue
        max_h = max(max_h, hgt)
        if hgt > ceiling + 1e-9:
            fail(f"{label}: altitude {hgt:.1f} m {what} exceeds the {ceiling:g} m ceiling by {hgt - ceiling:.1f} m")
        for poly in inclusions:
            if point_in_polygon((lat, lon), poly) == "outside":
                fail(f"{label}: ({lat:.7f}, {lon:.7f}) is outside the inclusion fence")
        for k, poly in exclusions:
            if point_in_polygon((lat, lon), poly) == "inside":
                fail(f"{label}: ({lat:.7f}, {lon:.7f}) is inside exclusion polygon {k}")
    clearance = ""
    if map_dir is not None:
        try:
            clearance = check_clearance(map_dir, plan, items, home, fail)
        except (OSError, ValueError, KeyError) as e:
            return failures + [f"map: cannot read {map_dir}: {e}"], None, 2
    summary = (
        f"OK: {len(items)} items ({n_wp} waypoints) identical in both files, "
        f"max altitude {max_h:.1f} m <= {ceiling:g} m ceiling, "
        f"inside {len(inclusions)} inclusion / outside {len(exclusions)} exclusion polygon(s)"
        + (f", {clearance}" if clearance else "")
    )
    return failures, summary, 1 if failures else 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("plan", help="NAME.plan (QGroundControl JSON)")
    ap.add_argument("waypoints", help="NAME.waypoints (QGC WPL 110)")
    ap.add_argument("--ceiling", type=float, default=120.0, help="ceiling in metres above ground/home (default 120)")
    ap.add_argument("--no-change-speed", action="store_true", help="the mission was planned without DO_CHANGE_SPEED")
    ap.add_argument("--map", metavar="DIR", help="the plan's output folder (risk.json, obstacles.npy): check obstacle clearance")
    a = ap.parse_args(argv)
    failures, summary, code = check(a.plan, a.waypoints, a.ceiling, a.no_change_speed, a.map)
    for f in failures:
        print(f"FAIL {f}")
    if code == 0:
        print(summary)
    return code


if __name__ == "__main__":
    sys.exit(main())
