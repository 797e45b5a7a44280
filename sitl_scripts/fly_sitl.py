#!/usr/bin/env python3
"""Fly a riskroute mission in ArduCopter SITL, record the flight and audit it.

Usage:
  ARDUPILOT_SITL=~/ardupilot/build/sitl/bin/arducopter \\
      sitl_scripts/fly_sitl.py OUT/NAME.plan [--speedup 10] [--no-verify]

OUT is the folder `riskroute plan --out OUT` wrote: NAME.plan, path.json (the flight-time
estimate), obstacles.npy and risk.json (the obstacle voxels). The script

  1. starts SITL at the plan's planned home (`--home lat,lon,alt,heading`, `--model +`,
     `--speedup N`, ArduPilot's default copter parameters
     Tools/autotest/default_params/copter.parm next to the build, or --defaults FILE),
  2. waits until the vehicle is ready (GPS fix and EKF origin: a mission uploaded in the
     first second after boot is answered MAV_MISSION_NO_SPACE), then uploads the mission and
     its fence with `riskroute upload` (RISKROUTE_BIN, default target/debug/riskroute),
  3. sets AUTO_OPTIONS = 4, switches to GUIDED, arms and sends MAV_CMD_MISSION_START,
  4. records GLOBAL_POSITION_INT (10 Hz), MISSION_ITEM_REACHED and STATUSTEXT until the
     vehicle disarms after landing (or --timeout-s of simulated time),
  5. writes NAME.track.csv, NAME.reached.json, NAME.statustext.log and NAME.track.geojson
     beside the plan, and
  6. audits the flight (see `audit`): never above the ceiling over home ground, never inside an
     obstacle voxel, every waypoint reached, landed within --land-tolerance-m of the goal,
     airborne time within --time-tolerance of riskroute's estimate.

Exits 0 when every audit check passes, 1 when one fails, 2 when it cannot run (no
ARDUPILOT_SITL, a missing file, SITL or the upload failing). `--audit-only DIR/NAME.track.csv`
re-audits a recorded flight without SITL.

Not part of the test suite (no SITL there); its audit is (test_fly_sitl_audit.py, on the
recorded flight in tests/data/sitl-tracks/paper-6km/). Airborne time: from the first time the
altitude above home rises 0.2 m above where the vehicle stood at arming to the first time after
the last waypoint that it comes back within 0.2 m of where it stands after landing (the same
rule as the Rust check in src/flight/recorded_tests.rs).
"""
import argparse
import ast
import csv
import json
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

import pymap3d

HERE = os.path.dirname(os.path.abspath(__file__))

NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF = 16, 21, 22
TRACK_COLUMNS = ["time_boot_ms", "lat_e7", "lon_e7", "alt_amsl_mm", "relative_alt_mm",
                 "vx_cm_s", "vy_cm_s", "vz_cm_s"]
GROUND_MARGIN_M = 0.2


# ---------------------------------------------------------------------------------------------
# Inputs: the plan folder, read without numpy.

class InputError(Exception):
    """A file that cannot be read or is not what riskroute writes."""


def read_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}")
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not valid JSON: {e}")


@dataclass
class Obstacles:
    """obstacles.npy: uint8, shape (nz, ny, nx) in C order, 1 = obstacle."""
    nz: int
    ny: int
    nx: int
    data: bytes

    def at(self, i, j, k):
        if 0 <= i < self.nx and 0 <= j < self.ny and 0 <= k < self.nz:
            return self.data[(k * self.ny + j) * self.nx + i] != 0
        return False


def read_obstacles(path):
    """The .npy header (format 1.0 or 2.0) and the uint8 payload."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}")
    if raw[:6] != b"\x93NUMPY":
        raise InputError(f"{path}: not a .npy file")
    major = raw[6]
    if major == 1:
        (hlen,), start = struct.unpack("<H", raw[8:10]), 10
    else:
        (hlen,), start = struct.unpack("<I", raw[8:12]), 12
    try:
        header = ast.literal_eval(raw[start:start + hlen].decode("latin1"))
    except (ValueError, SyntaxError):
        raise InputError(f"{path}: unreadable .npy header")
    shape = tuple(header.get("shape", ()))
    if header.get("descr") not in ("|u1", "u1", "|b1") or header.get("fortran_order") or len(shape) != 3:
        raise InputError(f"{path}: expected a C-order uint8 array of shape (nz, ny, nx), got {header}")
    data = raw[start + hlen:]
    nz, ny, nx = shape
    if len(data) != nz * ny * nx:
        raise InputError(f"{path}: {len(data)} data bytes for shape {shape}")
    return Obstacles(nz, ny, nx, data)


def read_plan(path):
    """(home [lat, lon, alt], items [{command, params[7]}], ceiling_m or None)."""
    plan = read_json(path)
    try:
        m = plan["mission"]
        home = m["plannedHomePosition"]
        items = [{"command": it["command"], "params": it["params"]} for it in m["items"]]
    except (KeyError, TypeError):
        raise InputError(f"{path}: not a QGroundControl .plan with mission.items and plannedHomePosition")
    ceiling = (plan.get("riskroute") or {}).get("ceiling_m")
    return home, items, ceiling


def read_track(path):
    """track.csv rows as dicts of ints."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}")
    try:
        return [{k: int(r[k]) for k in TRACK_COLUMNS} for r in rows]
    except (KeyError, ValueError) as e:
        raise InputError(f"{path}: expected columns {', '.join(TRACK_COLUMNS)} of integers ({e})")


# ---------------------------------------------------------------------------------------------
# Geometry: riskroute's local frame (SPEC §1): ECEF → ENU at the grid origin, on the origin's
# altitude surface, up dropped.

def local_en(lat, lon, origin_lat, origin_lon, origin_alt):
    """East/north of a point placed at the origin's altitude (riskroute's lonlat_to_local)."""
    e, n, _ = pymap3d.geodetic2enu(lat, lon, origin_alt, origin_lat, origin_lon, origin_alt)
    return e, n


def distance_m(lat1, lon1, lat2, lon2):
    """Horizontal distance on the local tangent plane at point 1."""
    e, n = local_en(lat2, lon2, lat1, lon1, 0.0)
    return math.hypot(e, n)


# ---------------------------------------------------------------------------------------------
# The audit.

@dataclass
class Check:
    """One audit check: ok is True (passed), False (failed) or None (could not be checked)."""
    name: str
    ok: object
    detail: str


def airborne_interval(samples, last_reached_ms=None):
    """(lift-off, touchdown) in seconds since boot, interpolated between samples; None where the
    track does not show it."""
    if len(samples) < 20:
        return None, None
    t = [s["time_boot_ms"] / 1000.0 for s in samples]
    h = [s["relative_alt_mm"] / 1000.0 for s in samples]
    start = sum(h[:10]) / 10
    end = sum(h[-10:]) / 10

    def crossing(i0, level, rising):
        for i in range(i0, len(h) - 1):
            a, b = h[i], h[i + 1]
            if (rising and a < level <= b) or (not rising and a > level >= b):
                return t[i] + (t[i + 1] - t[i]) * (level - a) / (b - a)
        return None

    up = crossing(0, start + GROUND_MARGIN_M, True)
    i_after = 0
    if last_reached_ms is not None:
        i_after = next((i for i, s in enumerate(samples) if s["time_boot_ms"] >= last_reached_ms), len(samples) - 1)
    elif up is not None:
        i_after = max(range(len(h)), key=lambda i: h[i])
    down = crossing(i_after, end + GROUND_MARGIN_M, False)
    return up, down


def audit(samples, reached, plan, risk=None, obstacles=None, estimate_s=None,
          land_tolerance_m=5.0, time_tolerance=0.10):
    """Audit a flown track against its plan. `samples`: GLOBAL_POSITION_INT rows (dicts with
    TRACK_COLUMNS); `reached`: [{"seq", "time_boot_ms"}] (ArduPilot seq = item index + 1);
    `plan`: (home, items, ceiling_m) from read_plan; `risk`: risk.json; `obstacles`:
    Obstacles; `estimate_s`: riskroute's airborne-time estimate. Returns a list of Check."""
    home, items, plan_ceiling = plan
    checks = []
    if not samples:
        return [Check("track", False, "no position samples recorded")]

    # 1. Ceiling over home ground.
    ceiling = plan_ceiling if plan_ceiling is not None else (risk or {}).get("ceiling_m")
    top = max(samples, key=lambda s: s["relative_alt_mm"])
    top_m = top["relative_alt_mm"] / 1000.0
    if ceiling is None:
        checks.append(Check("ceiling", None, f"no ceiling in the plan or risk.json (highest {top_m:.1f} m)"))
    elif top_m > ceiling:
        checks.append(Check("ceiling", False,
                            f"{top_m:.2f} m above home at t = {top['time_boot_ms'] / 1000:.1f} s, "
                            f"above the {ceiling:g} m ceiling by {top_m - ceiling:.2f} m"))
    else:
        checks.append(Check("ceiling", True, f"highest {top_m:.2f} m above home, ceiling {ceiling:g} m"))

    # 2. Obstacle voxels.
    if risk is None or obstacles is None:
        checks.append(Check("obstacles", None, "no obstacles.npy / risk.json beside the plan"))
    elif (risk.get("city") or {}).get("terrain"):
        checks.append(Check("obstacles", None,
                            "the scenario has terrain: voxel heights are above each column's ground, "
                            "which risk.json does not carry"))
    else:
        o = risk["origin"]
        lxy, lz = float(risk["l_xy_m"]), float(risk["l_z_m"])
        # Height above the (flat) ground: above home plus home's height over the origin ground.
        home_over_origin = float(home[2]) - float(o["ground_alt_m_amsl"])
        inside = []
        for s in samples:
            h = s["relative_alt_mm"] / 1000.0 + home_over_origin
            if h < 0:
                continue
            e, n = local_en(s["lat_e7"] / 1e7, s["lon_e7"] / 1e7, o["lat_deg"], o["lon_deg"],
                            o["ground_alt_m_amsl"])
            i, j, k = math.floor(e / lxy), math.floor(n / lxy), math.floor(h / lz)
            if obstacles.at(i, j, k):
                inside.append((s["time_boot_ms"] / 1000.0, (i, j, k)))
        if inside:
            t0, v = inside[0]
            voxels = sorted({v for _, v in inside})
            checks.append(Check("obstacles", False,
                                f"{len(inside)} samples inside obstacle voxels, first at t = {t0:.1f} s "
                                f"in voxel {v}; voxels {voxels[:5]}"))
        else:
            checks.append(Check("obstacles", True,
                                f"{len(samples)} samples, none inside the "
                                f"{sum(1 for b in obstacles.data if b)} obstacle voxels"))

    # 3. Every waypoint (and the takeoff) reached.
    want = [n + 1 for n, it in enumerate(items) if it["command"] in (NAV_TAKEOFF, NAV_WAYPOINT)]
    got = {r["seq"] for r in reached}
    missing = [s for s in want if s not in got]
    if missing:
        checks.append(Check("waypoints", False,
                            f"{len(missing)} of {len(want)} items never reported reached: seq {missing[:10]}"))
    else:
        checks.append(Check("waypoints", True, f"all {len(want)} takeoff/waypoint items reached"))

    # 4. Landed on the goal.
    land = [it for it in items if it["command"] == NAV_LAND]
    last = samples[-1]
    if not land:
        checks.append(Check("landing", None, "the mission has no NAV_LAND"))
    else:
        p = land[-1]["params"]
        lat, lon = (p[4], p[5]) if (p[4] or p[5]) else (None, None)
        on_ground = abs(last["relative_alt_mm"] / 1000.0 - float(p[6] or 0.0)) <= 1.0
        if lat is None:
            checks.append(Check("landing", on_ground, "NAV_LAND in place; on the ground at the end"
                                if on_ground else "not on the ground at the end of the track"))
        else:
            d = distance_m(lat, lon, last["lat_e7"] / 1e7, last["lon_e7"] / 1e7)
            ok = on_ground and d <= land_tolerance_m
            where = "on the ground" if on_ground else f"{last['relative_alt_mm'] / 1000:.1f} m above home"
            checks.append(Check("landing", ok, f"ended {d:.1f} m from the NAV_LAND point, {where} "
                                               f"(tolerance {land_tolerance_m:g} m)"))

    # 5. Airborne time against the estimate.
    last_reached = max((r["time_boot_ms"] for r in reached), default=None)
    up, down = airborne_interval(samples, last_reached)
    if up is None or down is None:
        checks.append(Check("flight time", False, "the track does not show both lift-off and touchdown"))
    elif estimate_s is None:
        checks.append(Check("flight time", None, f"airborne {down - up:.1f} s; no estimate (path.json) to compare"))
    else:
        flown = down - up
        err = (estimate_s - flown) / flown
        checks.append(Check("flight time", abs(err) <= time_tolerance,
                            f"airborne {flown:.1f} s, riskroute estimated {estimate_s:.1f} s "
                            f"({100 * err:+.1f} %, tolerance {100 * time_tolerance:.0f} %)"))
    return checks


def report(checks, out=sys.stdout):
    """Print one line per check; returns True when none failed."""
    marks = {True: "PASS", False: "FAIL", None: "SKIP"}
    for c in checks:
        print(f"  {marks[c.ok]:4}  {c.name:12} {c.detail}", file=out)
    return all(c.ok is not False for c in checks)


# ---------------------------------------------------------------------------------------------
# Outputs.

def write_outputs(base, samples, reached, texts, estimate_s=None):
    with open(base + ".track.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=TRACK_COLUMNS)
        w.writeheader()
        w.writerows(samples)
    with open(base + ".reached.json", "w") as f:
        json.dump(reached, f)
    with open(base + ".statustext.log", "w") as f:
        f.write("".join(t + "\n" for t in texts))
    up, down = airborne_interval(samples, max((r["time_boot_ms"] for r in reached), default=None))
    geo = {
        "type": "FeatureCollection",
        "features": [{
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": [
                [s["lon_e7"] / 1e7, s["lat_e7"] / 1e7, s["alt_amsl_mm"] / 1000.0] for s in samples]},
            "properties": {
                "name": "flown track (ArduCopter SITL)",
                "samples": len(samples),
                "airborne_s": None if up is None or down is None else round(down - up, 1),
                "estimated_s": estimate_s,
                "altitude": "metres AMSL",
            },
        }],
    }
    with open(base + ".track.geojson", "w") as f:
        json.dump(geo, f)
        f.write("\n")


# ---------------------------------------------------------------------------------------------
# Flying (needs an ArduCopter SITL build and pymavlink).

def find_riskroute():
    b = os.environ.get("RISKROUTE_BIN") or os.path.join(HERE, "..", "target", "debug", "riskroute")
    return os.path.abspath(b)


def stream(mav, mavutil, msg_id, hz):
    """Ask for a message at `hz` (MAV_CMD_SET_MESSAGE_INTERVAL; SITL streams nothing unasked)."""
    mav.mav.command_long_send(mav.target_system, mav.target_component,
                              mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                              msg_id, int(1e6 / hz), 0, 0, 0, 0, 0)


def wait_ready(mav, mavutil, timeout_s):
    """Until the vehicle has a 3D GPS fix and sends its EKF origin-based position."""
    stream(mav, mavutil, mavutil.mavlink.MAVLINK_MSG_ID_GPS_RAW_INT, 2)
    stream(mav, mavutil, mavutil.mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 2)
    deadline = time.time() + timeout_s
    fix = pos = False
    while time.time() < deadline and not (fix and pos):
        m = mav.recv_match(type=["GPS_RAW_INT", "GLOBAL_POSITION_INT"], blocking=True, timeout=1)
        if m is None:
            continue
        if m.get_type() == "GPS_RAW_INT" and m.fix_type >= 3:
            fix = True
        if m.get_type() == "GLOBAL_POSITION_INT" and m.lat != 0:
            pos = True
    return fix and pos


def command(mav, mavutil, cmd, *params, timeout_s=5):
    p = list(params) + [0] * (7 - len(params))
    mav.mav.command_long_send(mav.target_system, mav.target_component, cmd, 0, *p)
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        ack = mav.recv_match(type="COMMAND_ACK", blocking=True, timeout=1)
        if ack is not None and ack.command == cmd:
            return ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    return False


def fly(args):
    from pymavlink import mavutil  # imported here: the audit needs no pymavlink

    sitl = os.environ.get("ARDUPILOT_SITL")
    if not sitl:
        raise InputError("ARDUPILOT_SITL is not set: point it at an ArduCopter SITL binary, e.g. "
                         "ARDUPILOT_SITL=~/ardupilot/build/sitl/bin/arducopter (build it with "
                         "./waf configure --board sitl && ./waf copter)")
    if not os.access(sitl, os.X_OK):
        raise InputError(f"ARDUPILOT_SITL={sitl}: not an executable file")
    plan_path = os.path.abspath(args.plan)
    folder = os.path.dirname(plan_path)
    home, items, _ = read_plan(plan_path)
    defaults = args.defaults or os.path.join(os.path.dirname(sitl), "..", "..", "..", "Tools",
                                             "autotest", "default_params", "copter.parm")
    work = tempfile.mkdtemp(prefix="fly_sitl-")
    cmd = [sitl, "--model", args.model, "--speedup", str(args.speedup), "-I0",
           "--home", f"{home[0]},{home[1]},{home[2]},{args.heading}"]
    if os.path.isfile(defaults):
        cmd += ["--defaults", os.path.abspath(defaults)]
    log = open(os.path.join(work, "sitl.log"), "w")
    proc = subprocess.Popen(cmd, cwd=work, stdout=log, stderr=subprocess.STDOUT)
    addr = f"tcp:127.0.0.1:{args.port}"
    try:
        mav = None
        for _ in range(60):
            try:
                mav = mavutil.mavlink_connection(addr, source_system=250)
                break
            except OSError:
                time.sleep(0.5)
        if mav is None or mav.wait_heartbeat(timeout=30) is None:
            raise InputError(f"no HEARTBEAT from SITL on {addr} (log: {work}/sitl.log)")
        if not wait_ready(mav, mavutil, 120):
            raise InputError("SITL has no GPS fix / position after 120 s")
        mav.close()
        # The upload, with riskroute itself (SITL serves one TCP client at a time).
        up = [find_riskroute(), "upload", "--connect", f"tcpout:127.0.0.1:{args.port}",
              "--plan", plan_path, "--fence", "--heartbeat-timeout-ms", "20000"]
        if args.no_verify:
            up.append("--no-verify")
        r = subprocess.run(up, capture_output=True, text=True, timeout=300)
        sys.stdout.write(r.stdout)
        if r.returncode != 0:
            raise InputError(f"riskroute upload exited {r.returncode}: {r.stderr.strip()}")
        mav = mavutil.mavlink_connection(addr, source_system=250)
        mav.wait_heartbeat(timeout=30)
        mav.mav.param_set_send(mav.target_system, mav.target_component, b"AUTO_OPTIONS", 4,
                               mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
        stream(mav, mavutil, mavutil.mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 10)
        mav.set_mode("GUIDED")
        armed = False
        for _ in range(60):
            if command(mav, mavutil, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1):
                armed = True
                break
            time.sleep(1)
        if not armed:
            raise InputError("SITL refused to arm for 60 s (pre-arm checks)")
        samples, reached, texts = [], [], []
        if not command(mav, mavutil, mavutil.mavlink.MAV_CMD_MISSION_START, 0, 0):
            raise InputError("MAV_CMD_MISSION_START was not accepted")
        sim_limit_ms = args.timeout_s * 1000
        wall_deadline = time.time() + args.timeout_s / args.speedup + 300
        t0 = None
        was_armed = True
        while True:
            if time.time() > wall_deadline:
                texts.append("fly_sitl.py: stopped, no end of flight within the wall-clock limit")
                break
            m = mav.recv_match(type=["GLOBAL_POSITION_INT", "MISSION_ITEM_REACHED", "STATUSTEXT",
                                     "HEARTBEAT", "SYSTEM_TIME"], blocking=True, timeout=5)
            if m is None:
                continue
            kind = m.get_type()
            if kind == "GLOBAL_POSITION_INT":
                samples.append({"time_boot_ms": m.time_boot_ms, "lat_e7": m.lat, "lon_e7": m.lon,
                                "alt_amsl_mm": m.alt, "relative_alt_mm": m.relative_alt,
                                "vx_cm_s": m.vx, "vy_cm_s": m.vy, "vz_cm_s": m.vz})
                t0 = m.time_boot_ms if t0 is None else t0
                if m.time_boot_ms - t0 > sim_limit_ms:
                    texts.append(f"fly_sitl.py: stopped after {args.timeout_s} s of simulated time")
                    break
            elif kind == "MISSION_ITEM_REACHED":
                last_t = samples[-1]["time_boot_ms"] if samples else 0
                reached.append({"time_boot_ms": last_t, "seq": m.seq})
            elif kind == "STATUSTEXT":
                texts.append(m.text)
            elif kind == "HEARTBEAT" and m.get_srcComponent() == 1:
                now_armed = bool(m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                if was_armed and not now_armed and reached:
                    break
                was_armed = now_armed
        base = os.path.splitext(plan_path)[0]
        estimate = load_estimate(folder)
        write_outputs(base, samples, reached, texts, estimate)
        print(f"wrote {base}.track.csv, .reached.json, .statustext.log, .track.geojson")
        return samples, reached
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.close()
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


def load_estimate(folder):
    p = os.path.join(folder, "path.json")
    if not os.path.isfile(p):
        return None
    ft = read_json(p).get("flight_time") or {}
    return ft.get("estimated_s")


def load_grid(folder):
    risk_p, obs_p = os.path.join(folder, "risk.json"), os.path.join(folder, "obstacles.npy")
    if not (os.path.isfile(risk_p) and os.path.isfile(obs_p)):
        return None, None
    return read_json(risk_p), read_obstacles(obs_p)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("plan", help="NAME.plan in the folder `riskroute plan --out` wrote")
    p.add_argument("--speedup", type=float, default=10, help="SITL speed-up (default 10)")
    p.add_argument("--model", default="+", help="SITL frame model (default +, a quadcopter)")
    p.add_argument("--heading", type=float, default=0, help="heading at home, degrees (default 0)")
    p.add_argument("--port", type=int, default=5760, help="SITL's SERIAL0 TCP port (default 5760 with -I0)")
    p.add_argument("--defaults", help="SITL parameter defaults file (default: "
                   "Tools/autotest/default_params/copter.parm of the ArduPilot tree of ARDUPILOT_SITL)")
    p.add_argument("--no-verify", action="store_true", help="upload with riskroute upload --no-verify")
    p.add_argument("--timeout-s", type=float, default=7200, help="stop recording after this much simulated time, s")
    p.add_argument("--land-tolerance-m", type=float, default=5.0, help="landing distance allowed from the goal, m")
    p.add_argument("--time-tolerance", type=float, default=0.10,
                   help="allowed relative error of riskroute's flight-time estimate (default 0.10)")
    p.add_argument("--keep", action="store_true", help="keep SITL's working folder (logs, eeprom)")
    p.add_argument("--audit-only", metavar="TRACK.csv",
                   help="no SITL: audit a recorded track (NAME.track.csv with NAME.reached.json beside it)")
    a = p.parse_args(argv)
    try:
        folder = os.path.dirname(os.path.abspath(a.plan))
        plan = read_plan(a.plan)
        if a.audit_only:
            samples = read_track(a.audit_only)
            rp = a.audit_only.replace(".track.csv", ".reached.json")
            if rp == a.audit_only or not os.path.isfile(rp):
                rp = os.path.join(os.path.dirname(a.audit_only), "reached.json")
            reached = read_json(rp)
        else:
            samples, reached = fly(a)
        risk, obstacles = load_grid(folder)
        checks = audit(samples, reached, plan, risk, obstacles, load_estimate(folder),
                       a.land_tolerance_m, a.time_tolerance)
    except InputError as e:
        print(f"fly_sitl.py: {e}", file=sys.stderr)
        return 2
    print(f"audit of {a.audit_only or a.plan}:")
    return 0 if report(checks) else 1


if __name__ == "__main__":
    sys.exit(main())
