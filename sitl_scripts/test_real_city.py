#!/usr/bin/env python3
"""A real OpenStreetMap extract (tests/data/pyrosm-test.osm.pbf, pyrosm 0.25.0's test file; OSM
data © OpenStreetMap contributors, ODbL, see tests/data/NOTICE): `riskroute plan --osm-pbf` from
two coordinates, then the pymavlink checker `check_plan.py` on the mission it wrote (issue 12).
The binary comes from $RISKROUTE_BIN (set by sitl_scripts/test.sh), else target/debug/riskroute."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BIN = os.environ.get("RISKROUTE_BIN", os.path.join(ROOT, "target", "debug", "riskroute"))
CHECK = os.path.join(HERE, "check_plan.py")
PBF = os.path.join(ROOT, "tests", "data", "pyrosm-test.osm.pbf")


def run(*args, timeout=300):
    return subprocess.run(list(args), capture_output=True, text=True, timeout=timeout)


class RealCity(unittest.TestCase):
    def plan_and_check(self, *flags):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            r = run(BIN, "plan", "--osm-pbf", PBF, "--from", "60.5225,26.935", "--to", "60.5375,26.965",
                    "--out", out, "--name", "m", *flags)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("grid chosen around the route", r.stdout)
            c = run(sys.executable, CHECK, os.path.join(out, "m.plan"), os.path.join(out, "m.waypoints"))
            self.assertEqual(c.returncode, 0, c.stdout + c.stderr)
            self.assertIn("OK", c.stdout)
            with open(os.path.join(out, "path.json")) as f:
                return json.load(f), c.stdout

    def test_land_from_coordinates(self):
        p, _ = self.plan_and_check()
        self.assertEqual(p["start_place"]["asked"], {"lat_deg": 60.5225, "lon_deg": 26.935})
        self.assertEqual(p["goal_place"]["asked"], {"lat_deg": 60.5375, "lon_deg": 26.965})

    def test_rtl_line_of_sight_amsl(self):
        self.plan_and_check("--end", "rtl", "--simplify", "line-of-sight", "--frame", "amsl", "--to-layer", "3")


if __name__ == "__main__":
    unittest.main()
