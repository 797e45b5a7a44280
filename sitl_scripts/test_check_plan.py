#!/usr/bin/env python3
"""check_plan.py on the golden good plan (tests/data/good.plan + good.waypoints, written by the
Rust test `export::tests::golden_plan_and_waypoints`) and on broken variants of it.

Run:  /tmp/venv-mission/bin/python -m unittest discover -s sitl_scripts -p 'test_*.py' -v
"""
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "tests", "data")
SCRIPT = os.path.join(HERE, "check_plan.py")


def load_good():
    with open(os.path.join(DATA, "good.plan")) as f:
        plan = json.load(f)
    with open(os.path.join(DATA, "good.waypoints")) as f:
        lines = f.read().splitlines()
    rows = [l.split("\t") for l in lines[1:]]
    return plan, lines[0], rows


def set_item(plan, rows, n, lat=None, lon=None, alt=None):
    """Change item n (1-based) consistently in both files."""
    it = plan["mission"]["items"][n - 1]
    row = rows[n]
    if lat is not None:
        it["params"][4] = lat
        row[8] = f"{lat:.10f}"
    if lon is not None:
        it["params"][5] = lon
        row[9] = f"{lon:.10f}"
    if alt is not None:
        it["params"][6] = alt
        it["Altitude"] = alt
        row[10] = f"{alt:.6f}"


class CheckPlan(unittest.TestCase):
    def run_check(self, plan, header, rows, *args):
        with tempfile.TemporaryDirectory() as d:
            pp, wp = os.path.join(d, "m.plan"), os.path.join(d, "m.waypoints")
            with open(pp, "w") as f:
                json.dump(plan, f, indent=4)
            with open(wp, "w") as f:
                f.write("\n".join([header] + ["\t".join(r) for r in rows]) + "\n")
            r = subprocess.run([sys.executable, SCRIPT, pp, wp, *args], capture_output=True, text=True)
        return r.returncode, r.stdout + r.stderr

    def assert_fails(self, code, out, *needles):
        self.assertEqual(code, 1, out)
        for n in needles:
            self.assertIn(n, out)
        for line in out.strip().splitlines():
            self.assertTrue(line.startswith("FAIL "), line)

    def test_good_plan_passes(self):
        code, out = self.run_check(*load_good())
        self.assertEqual(code, 0, out)
        self.assertTrue(out.startswith("OK: 9 items"), out)
        self.assertEqual(len(out.strip().splitlines()), 1)

    def test_committed_files_directly(self):
        r = subprocess.run([sys.executable, SCRIPT, os.path.join(DATA, "good.plan"), os.path.join(DATA, "good.waypoints")], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

    def test_altitude_over_ceiling(self):
        plan, h, rows = load_good()
        set_item(plan, rows, 5, alt=131.0)
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "item 5 (NAV_WAYPOINT): altitude 131.0 m above home exceeds the 120 m ceiling by 11.0 m")

    def test_lower_ceiling_flag(self):
        code, out = self.run_check(*load_good(), "--ceiling", "100")
        self.assert_fails(code, out, "exceeds the 100 m ceiling by 5.0 m")

    def test_waypoint_in_exclusion_zone(self):
        plan, h, rows = load_good()
        zone = [p for p in plan["geoFence"]["polygons"] if not p["inclusion"]][0]["polygon"]
        lat = sum(v[0] for v in zone) / len(zone)
        lon = sum(v[1] for v in zone) / len(zone)
        set_item(plan, rows, 5, lat=lat, lon=lon)
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "item 5 (NAV_WAYPOINT)", "inside exclusion polygon 1")

    def test_waypoint_outside_inclusion_fence(self):
        plan, h, rows = load_good()
        set_item(plan, rows, 4, lat=plan["mission"]["items"][3]["params"][4] + 0.01)
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "item 4 (NAV_WAYPOINT)", "outside the inclusion fence")

    def test_missing_geofence(self):
        plan, h, rows = load_good()
        del plan["geoFence"]
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "geoFence missing")

    def test_no_inclusion_polygon(self):
        plan, h, rows = load_good()
        plan["geoFence"]["polygons"] = [p for p in plan["geoFence"]["polygons"] if not p["inclusion"]]
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "no inclusion polygon")

    def test_wrong_order(self):
        plan, h, rows = load_good()
        items = plan["mission"]["items"]
        items[0], items[2] = items[2], items[0]
        rows[1][1:], rows[3][1:] = rows[3][1:], rows[1][1:]
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "sequence: item 1 is NAV_WAYPOINT, expected NAV_TAKEOFF", "sequence: item 3 is NAV_TAKEOFF")

    def test_missing_land(self):
        plan, h, rows = load_good()
        plan["mission"]["items"].pop()
        rows.pop()
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "expected NAV_LAND or NAV_RETURN_TO_LAUNCH")

    def test_items_differ_between_files(self):
        plan, h, rows = load_good()
        rows[3][10] = "50.000000"  # item 3 altitude only in .waypoints
        rows[4][3] = "17"  # item 4 command
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "item 3 (NAV_WAYPOINT): altitude 45.0 in .plan, 50.0 in .waypoints", "item 4 (NAV_WAYPOINT): command 16 in .plan, 17 in .waypoints")

    def test_item_count_differs(self):
        plan, h, rows = load_good()
        rows.insert(4, list(rows[4]))
        for k, r in enumerate(rows):
            r[0] = str(k)
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, ".plan has 9 items, .waypoints has 10")

    def test_bad_params_count(self):
        plan, h, rows = load_good()
        plan["mission"]["items"][2]["params"].pop()
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "mission.items[2].params is not 7 numbers or nulls")

    def test_change_speed_after_takeoff(self):
        code, out = self.run_check(*load_good(), "--no-change-speed")
        self.assert_fails(code, out, "item 2 (DO_CHANGE_SPEED): present although --no-change-speed")
        plan, h, rows = load_good()
        plan["mission"]["items"][1]["params"][1] = 7.0
        rows[2][5] = "7.000000"
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "item 2 (DO_CHANGE_SPEED): speed 7.0 m/s differs from the plan's cruiseSpeed 10")
        plan, h, rows = load_good()
        del plan["mission"]["items"][1]
        del rows[2]
        for k, r in enumerate(rows):
            r[0] = str(k)
        code, out = self.run_check(plan, h, rows)
        self.assert_fails(code, out, "sequence: item 2 is not DO_CHANGE_SPEED")
        code, out = self.run_check(plan, h, rows, "--no-change-speed")
        self.assertEqual(code, 0, out)

    def write_sample_map(self, d):
        """The obstacles of the golden plan's sample (src/export/mod.rs `sample_setup`): 8 x 6
        columns of 100 m, 4 layers of 30 m, origin 1.27 N 103.8 E at 10 m, a full-height no-fly
        zone over column i = 3, j = 1..4 (all obstacle voxels)."""
        nx, ny, nz = 8, 6, 4
        cells = bytearray(nx * ny * nz)
        for k in range(nz):
            for j in range(1, 5):
                cells[(k * ny + j) * nx + 3] = 1
        header = "{'descr': '|u1', 'fortran_order': False, 'shape': (%d, %d, %d), }" % (nz, ny, nx)
        header += " " * (64 - (10 + len(header) + 1) % 64) + "\n"
        with open(os.path.join(d, "obstacles.npy"), "wb") as f:
            f.write(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode("latin1") + bytes(cells))
        with open(os.path.join(d, "risk.json"), "w") as f:
            json.dump({"l_xy_m": 100.0, "l_z_m": 30.0, "nx": nx, "ny": ny, "nz": nz, "city": {"terrain": False},
                       "origin": {"lat_deg": 1.27, "lon_deg": 103.8, "ground_alt_m_amsl": 10.0}}, f)

    def test_obstacle_clearance_with_closed_boxes(self):
        import pymap3d
        with tempfile.TemporaryDirectory() as m:
            self.write_sample_map(m)
            code, out = self.run_check(*load_good(), "--map", m)
            self.assertEqual(code, 0, out)
            self.assertIn("legs clear of 16 obstacle voxels (closed boxes)", out)
            # The old sample path cut the zone's corner: (2, 4, 3) -> (3, 5, 3) -> (4, 4, 3) both
            # pass exactly over an edge of obstacle voxel (3, 4, 3), zero clearance.
            plan, h, rows = load_good()
            def centroid(i, j):
                lat, lon, _ = pymap3d.enu2geodetic((i + 0.5) * 100.0, (j + 0.5) * 100.0, 0.0, 1.27, 103.8, 10.0)
                return lat, lon
            for n, (i, j) in ((4, (3, 5)), (5, (4, 4))):
                lat, lon = centroid(i, j)
                set_item(plan, rows, n, lat=lat, lon=lon)
            code, out = self.run_check(plan, h, rows, "--map", m)
            self.assert_fails(code, out,
                              "item 4 (NAV_WAYPOINT): the leg to this item touches obstacle voxel(s) (3, 4, 3) (closed boxes)",
                              "item 5 (NAV_WAYPOINT): the leg to this item touches obstacle voxel(s) (3, 4, 3) (closed boxes)")

    def test_unreadable_waypoints(self):
        plan, _, rows = load_good()
        code, out = self.run_check(plan, "QGC WPL 999", rows)
        self.assertEqual(code, 2, out)
        self.assertIn("pymavlink mavwp", out)


if __name__ == "__main__":
    unittest.main()
