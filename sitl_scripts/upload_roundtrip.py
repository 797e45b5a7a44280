#!/usr/bin/env python3
"""Round trip: start fake_vehicle.py on a free loopback port, run `riskroute upload`, and compare
what the vehicle stored with what should have been sent. Exits non-zero on any difference.

The expected wire items are computed here independently of the Rust code (degrees -> degE7
rounded half away from zero, INT frames, ArduPilot home at seq 0, fence vertices 5001/5002 with
param1 = vertex count, rally 5100), so this also checks riskroute's conversion.

  upload_roundtrip.py [--bin target/debug/riskroute] [--mission-json FILE | --items N]
                      [--autopilot ardupilot|px4] [--fence] [--rally]
                      [--vehicle-args "--drop-in 10 ..."] [--riskroute-args "--retries 20"]
                      [--expect-exit N]

The binary defaults to $RISKROUTE_BIN, then target/debug/riskroute.
"""
import argparse
import json
import math
import os
import shlex
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
INT_FRAME = {0: 5, 3: 6, 10: 11}


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def e7(deg):
    v = deg * 1e7
    return int(math.floor(abs(v) + 0.5)) * (1 if v >= 0 else -1)


def sample_mission(n=20, frame=3):
    """A Mission (riskroute serde JSON shape) with n items: takeoff, waypoints, land."""
    items = [dict(command=22, frame=frame, params=[0.0, 0.0, 0.0, None], lat_deg=47.397742,
                  lon_deg=8.545594, alt_m=30.0, autocontinue=True)]
    for i in range(1, max(n, 2) - 1):
        items.append(dict(command=16, frame=frame, params=[0.0, 2.0, 0.0, None],
                          lat_deg=47.397742 + i * 1.2345678e-5,
                          lon_deg=8.545594 + i * 2.3456789e-5,
                          alt_m=30.0 + (i % 50) * 1.237, autocontinue=True))
    items.append(dict(command=21, frame=frame, params=[0.0, 0.0, 0.0, 0.0], lat_deg=47.3979,
                      lon_deg=8.5461, alt_m=0.0, autocontinue=True))
    return dict(
        home=dict(lat_deg=47.397742, lon_deg=8.545594, alt_m=488.0),
        items=items,
        frame={3: "relative", 10: "terrain", 0: "amsl"}[frame],
        ceiling_m=120.0,
        cruise_speed_mps=10.0,
        fence=[
            dict(inclusion=True, vertices=[[47.39, 8.54], [47.40, 8.54], [47.40, 8.55], [47.39, 8.55]]),
            dict(inclusion=False, vertices=[[47.395, 8.545], [47.396, 8.545], [47.396, 8.546]]),
        ],
        rally=[dict(lat_deg=47.398, lon_deg=8.546, alt_m=40.0)],
    )


def nan_or(v):
    return float("nan") if v is None else float(v)


def expected_items(m, autopilot):
    """The wire items riskroute must send, per mission type name."""
    out = {"mission": [], "fence": [], "rally": []}
    mis = out["mission"]
    if autopilot == "ardupilot":
        h = m["home"]
        mis.append(dict(command=16, frame=5, params=[0.0] * 4, x=e7(h["lat_deg"]),
                        y=e7(h["lon_deg"]), z=h["alt_m"]))
    for it in m["items"]:
        mis.append(dict(command=it["command"], frame=INT_FRAME.get(it["frame"], it["frame"]),
                        params=[nan_or(p) for p in it["params"]], x=e7(it["lat_deg"]),
                        y=e7(it["lon_deg"]), z=it["alt_m"]))
    for poly in m["fence"]:
        cmd = 5001 if poly["inclusion"] else 5002
        for lat, lon in poly["vertices"]:
            out["fence"].append(dict(command=cmd, frame=5, params=[float(len(poly["vertices"])), 0.0, 0.0, 0.0],
                                     x=e7(lat), y=e7(lon), z=0.0))
    for p in m["rally"]:
        out["rally"].append(dict(command=5100, frame=6, params=[0.0] * 4, x=e7(p["lat_deg"]),
                                 y=e7(p["lon_deg"]), z=p["alt_m"]))
    for name, lst in out.items():
        for i, it in enumerate(lst):
            it["seq"] = i
    return out


def same_f32(a, b):
    a, b = f32(a), f32(b)
    return a == b or (math.isnan(a) and math.isnan(b))


def compare(expected, stored, types):
    """List of differences (empty = identical) for the given type names."""
    diffs = []
    for t in types:
        exp, got = expected[t], stored.get(t, [])
        if len(exp) != len(got):
            diffs.append("%s: %d items stored, %d expected" % (t, len(got), len(exp)))
            continue
        for e, g in zip(exp, got):
            for k in ("seq", "command", "frame", "x", "y"):
                if e[k] != g[k]:
                    diffs.append("%s item %d: %s expected %r stored %r" % (t, e["seq"], k, e[k], g[k]))
            for k in range(4):
                if not same_f32(e["params"][k], g["params"][k]):
                    diffs.append("%s item %d: param%d expected %r stored %r" % (t, e["seq"], k + 1, e["params"][k], g["params"][k]))
            if not same_f32(e["z"], g["z"]):
                diffs.append("%s item %d: z expected %r stored %r" % (t, e["seq"], e["z"], g["z"]))
        if t == "mission":
            cur = [g["seq"] for g in got if g["current"]]
            if cur != [0]:
                diffs.append("mission: current items %r, expected [0]" % cur)
    return diffs


def find_bin(explicit=None):
    b = explicit or os.environ.get("RISKROUTE_BIN")
    if not b:
        b = os.path.join(HERE, "..", "target", "debug", "riskroute")
    return os.path.abspath(b)


class FakeVehicle:
    """Context manager: fake_vehicle.py on 127.0.0.1 (free port), killed on exit."""

    def __init__(self, args, store=None, lifetime=60, listen=True, connect=None):
        cmd = [sys.executable, os.path.join(HERE, "fake_vehicle.py"), "--lifetime", str(lifetime)]
        cmd += ["--listen", "127.0.0.1:0"] if listen else ["--connect", connect]
        if store:
            cmd += ["--store", store]
        self.cmd = cmd + list(args)
        self.proc = None
        self.port = None

    def __enter__(self):
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().split()
        if not line or line[0] != "READY":
            self.__exit__(None, None, None)
            raise RuntimeError("fake vehicle did not start: %r %s" % (line, self.proc.stderr.read()))
        if len(line) > 1:
            self.port = int(line[1])
        return self

    def __exit__(self, *exc):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc:
            self.stderr = self.proc.stderr.read()
            self.proc.stdout.close()
            self.proc.stderr.close()
        return False


def run_riskroute(binary, args, timeout=90):
    t0 = time.monotonic()
    p = subprocess.run([binary] + args, capture_output=True, text=True, timeout=timeout)
    return p.returncode, p.stdout, p.stderr, time.monotonic() - t0


def roundtrip(binary, mission, autopilot="ardupilot", vehicle_args=(), riskroute_args=(),
              fence=False, rally=False, workdir=None):
    """Runs one upload; returns (rc, stdout, stderr, elapsed, stored, diffs)."""
    own = workdir is None
    tmp = tempfile.mkdtemp(prefix="rr-roundtrip-") if own else workdir
    mj = os.path.join(tmp, "mission.json")
    store = os.path.join(tmp, "store.json")
    with open(mj, "w") as f:
        json.dump(mission, f)
    with FakeVehicle(["--autopilot", autopilot] + list(vehicle_args), store=store) as v:
        args = ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--mission-json", mj]
        if fence:
            args.append("--fence")
        if rally:
            args.append("--rally")
        rc, out, err, dt = run_riskroute(binary, args + list(riskroute_args))
    stored = {}
    if os.path.exists(store):
        with open(store) as f:
            stored = json.load(f)
    types = ["mission"] + (["fence"] if fence else []) + (["rally"] if rally else [])
    diffs = compare(expected_items(mission, autopilot), stored, types) if rc == 0 else []
    return rc, out, err, dt, stored, diffs


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bin")
    p.add_argument("--mission-json")
    p.add_argument("--items", type=int, default=20)
    p.add_argument("--autopilot", choices=["ardupilot", "px4"], default="ardupilot")
    p.add_argument("--fence", action="store_true")
    p.add_argument("--rally", action="store_true")
    p.add_argument("--vehicle-args", default="")
    p.add_argument("--riskroute-args", default="")
    p.add_argument("--expect-exit", type=int, default=0)
    a = p.parse_args()
    mission = sample_mission(a.items)
    if a.mission_json:
        with open(a.mission_json) as f:
            mission = json.load(f)
    rc, out, err, dt, stored, diffs = roundtrip(
        find_bin(a.bin), mission, a.autopilot, shlex.split(a.vehicle_args),
        shlex.split(a.riskroute_args), a.fence, a.rally)
    sys.stdout.write(out)
    sys.stderr.write(err)
    print("riskroute exit %d in %.2f s" % (rc, dt))
    if rc != a.expect_exit:
        print("FAIL: expected exit %d" % a.expect_exit)
        return 1
    if diffs:
        print("FAIL: stored mission differs:")
        for d in diffs[:20]:
            print("  " + d)
        return 1
    if rc == 0:
        print("OK: vehicle stored exactly what was expected")
    return 0


if __name__ == "__main__":
    sys.exit(main())
