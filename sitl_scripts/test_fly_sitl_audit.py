"""The flown-track audit of fly_sitl.py on the recorded ArduCopter SITL flight of the default
mission (tests/data/sitl-tracks/paper-6km/): the real flight passes; a track mutated to break
each rule fails that check with the right reason. No SITL needed."""
import copy
import math
import os
import subprocess
import sys
import tempfile
import unittest

import pymap3d

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import fly_sitl  # noqa: E402

DATA = os.path.join(HERE, "..", "tests", "data", "sitl-tracks", "paper-6km")


def load():
    plan = fly_sitl.read_plan(os.path.join(DATA, "flown.plan"))
    samples = fly_sitl.read_track(os.path.join(DATA, "track.csv"))
    reached = fly_sitl.read_json(os.path.join(DATA, "reached.json"))
    risk, obstacles = fly_sitl.load_grid(DATA)
    estimate = fly_sitl.load_estimate(DATA)
    return plan, samples, reached, risk, obstacles, estimate


def by_name(checks):
    return {c.name: c for c in checks}


class RecordedFlight(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.plan, cls.samples, cls.reached, cls.risk, cls.obstacles, cls.estimate = load()

    def run_audit(self, samples=None, reached=None, estimate="same"):
        return by_name(fly_sitl.audit(
            self.samples if samples is None else samples,
            self.reached if reached is None else reached,
            self.plan, self.risk, self.obstacles,
            self.estimate if estimate == "same" else estimate))

    def test_the_recorded_flight_passes_every_check(self):
        checks = self.run_audit()
        self.assertEqual(set(checks), {"ceiling", "obstacles", "waypoints", "landing", "flight time"})
        for c in checks.values():
            self.assertIs(c.ok, True, c)
        self.assertIn("all 38 takeoff/waypoint items reached", checks["waypoints"].detail)
        self.assertIn("ceiling 120 m", checks["ceiling"].detail)

    def test_airborne_time_of_the_recorded_flight(self):
        up, down = fly_sitl.airborne_interval(self.samples, self.reached[-1]["time_boot_ms"])
        # Lift-off just after 76 s of boot, touchdown at 1160 s (README of the track).
        self.assertAlmostEqual(up, 76.2, delta=0.2)
        self.assertAlmostEqual(down, 1160.4, delta=0.2)
        self.assertAlmostEqual(down - up, 1084.1, delta=0.3)

    def test_one_sample_above_the_ceiling_fails(self):
        s = copy.deepcopy(self.samples)
        s[5000]["relative_alt_mm"] = 121_500
        c = self.run_audit(samples=s)["ceiling"]
        self.assertIs(c.ok, False)
        self.assertIn("121.50 m above home", c.detail)
        self.assertIn("above the 120 m ceiling by 1.50 m", c.detail)

    def test_one_sample_inside_an_obstacle_voxel_fails(self):
        # Any obstacle voxel: move one sample to its centroid.
        o, r = self.obstacles, self.risk
        i, j, k = next((i, j, k) for k in range(o.nz) for j in range(o.ny) for i in range(o.nx)
                       if o.at(i, j, k))
        org = r["origin"]
        lat, lon, _ = pymap3d.enu2geodetic((i + 0.5) * r["l_xy_m"], (j + 0.5) * r["l_xy_m"], 0.0,
                                           org["lat_deg"], org["lon_deg"], org["ground_alt_m_amsl"])
        s = copy.deepcopy(self.samples)
        s[3000].update(lat_e7=round(lat * 1e7), lon_e7=round(lon * 1e7),
                       relative_alt_mm=round((k + 0.5) * r["l_z_m"] * 1000))
        c = self.run_audit(samples=s)["obstacles"]
        self.assertIs(c.ok, False)
        self.assertIn("1 samples inside obstacle voxels", c.detail)
        self.assertIn(f"in voxel ({i}, {j}, {k})", c.detail)
        # The other checks do not notice (the sample stays under the ceiling).
        self.assertIs(self.run_audit(samples=s)["ceiling"].ok, True)

    def test_a_waypoint_never_reached_fails(self):
        reached = [r for r in self.reached if r["seq"] != 17]
        c = self.run_audit(reached=reached)["waypoints"]
        self.assertIs(c.ok, False)
        self.assertIn("1 of 38 items never reported reached: seq [17]", c.detail)

    def test_landing_away_from_the_goal_fails(self):
        # Shift the last 30 s of the track 20 m east.
        s = copy.deepcopy(self.samples)
        lat0 = s[-1]["lat_e7"] / 1e7
        dlon = 20.0 / (111_320.0 * math.cos(math.radians(lat0)))
        for x in s[-300:]:
            x["lon_e7"] += round(dlon * 1e7)
        c = self.run_audit(samples=s)["landing"]
        self.assertIs(c.ok, False)
        self.assertRegex(c.detail, r"ended 20\.\d m from the NAV_LAND point")
        # Still in the air at the end of the track: also a failure.
        s = copy.deepcopy(self.samples)
        for x in s[-300:]:
            x["relative_alt_mm"] = 8000
        c = self.run_audit(samples=s)["landing"]
        self.assertIs(c.ok, False)
        self.assertIn("8.0 m above home", c.detail)

    def test_flight_time_against_the_estimate(self):
        # The old pure-cruise estimate (885 s) is 18 % short: outside the 10 % tolerance.
        c = self.run_audit(estimate=885.3)["flight time"]
        self.assertIs(c.ok, False)
        self.assertIn("-18.3 %", c.detail)
        c = self.run_audit(estimate=None)["flight time"]
        self.assertIsNone(c.ok)
        self.assertIn("no estimate", c.detail)
        # The estimate riskroute wrote for this mission (path.json beside it) is within 1 %.
        self.assertAlmostEqual(self.estimate, 1084.1, delta=0.01 * 1084.1)

    def test_no_grid_means_not_checked_not_passed(self):
        checks = by_name(fly_sitl.audit(self.samples, self.reached, self.plan, None, None, self.estimate))
        self.assertIsNone(checks["obstacles"].ok)
        terrain = dict(self.risk, city=dict(self.risk["city"], terrain=True))
        checks = by_name(fly_sitl.audit(self.samples, self.reached, self.plan, terrain, self.obstacles,
                                        self.estimate))
        self.assertIsNone(checks["obstacles"].ok)
        self.assertIn("terrain", checks["obstacles"].detail)


class Inputs(unittest.TestCase):
    def test_npy_reader_matches_the_risk_json_grid(self):
        risk, obs = fly_sitl.load_grid(DATA)
        self.assertEqual((obs.nz, obs.ny, obs.nx), (risk["nz"], risk["ny"], risk["nx"]))
        self.assertEqual(sum(1 for b in obs.data if b), risk["obstacle_voxels"])

    def test_broken_inputs_are_named(self):
        with tempfile.TemporaryDirectory() as d:
            bad = os.path.join(d, "obstacles.npy")
            with open(bad, "wb") as f:
                f.write(b"not numpy")
            with self.assertRaisesRegex(fly_sitl.InputError, "not a .npy file"):
                fly_sitl.read_obstacles(bad)
            csvp = os.path.join(d, "t.csv")
            with open(csvp, "w") as f:
                f.write("time_boot_ms,lat_e7\n1,2\n")
            with self.assertRaisesRegex(fly_sitl.InputError, "expected columns"):
                fly_sitl.read_track(csvp)

    def test_without_ardupilot_sitl_it_says_so_and_exits_2(self):
        env = {k: v for k, v in os.environ.items() if k != "ARDUPILOT_SITL"}
        r = subprocess.run([sys.executable, os.path.join(HERE, "fly_sitl.py"),
                            os.path.join(DATA, "flown.plan")], env=env, capture_output=True, text=True,
                           timeout=60)
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("ARDUPILOT_SITL is not set", r.stderr)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)

    def test_audit_only_on_the_recorded_flight(self):
        r = subprocess.run([sys.executable, os.path.join(HERE, "fly_sitl.py"), os.path.join(DATA, "flown.plan"),
                            "--audit-only", os.path.join(DATA, "track.csv")], capture_output=True, text=True,
                           timeout=60)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertEqual(r.stdout.count("PASS"), 5, r.stdout)


if __name__ == "__main__":
    unittest.main()
