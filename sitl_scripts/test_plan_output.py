#!/usr/bin/env python3
"""End to end: `riskroute plan` on the embedded default scenario (and variants), then the pymavlink
checker `check_plan.py` on what it wrote. The binary comes from $RISKROUTE_BIN (set by
sitl_scripts/test.sh), else target/debug/riskroute."""
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BIN = os.environ.get("RISKROUTE_BIN", os.path.join(ROOT, "target", "debug", "riskroute"))
CHECK = os.path.join(HERE, "check_plan.py")


def run(*args, timeout=120):
    return subprocess.run(list(args), capture_output=True, text=True, timeout=timeout)


class PlanThenCheck(unittest.TestCase):
    def plan_and_check(self, *flags, check_flags=()):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            r = run(BIN, "plan", "--out", out, "--name", "m", *flags)
            self.assertEqual(r.returncode, 0, r.stderr)
            c = run(sys.executable, CHECK, os.path.join(out, "m.plan"), os.path.join(out, "m.waypoints"),
                    "--map", out, *check_flags)
            self.assertEqual(c.returncode, 0, c.stdout + c.stderr)
            self.assertIn("OK", c.stdout)
            return c.stdout

    def test_default(self):
        self.plan_and_check()

    def test_line_of_sight_rtl_amsl_speed(self):
        # --change-speed is accepted and ignored (DO_CHANGE_SPEED is the default). Out to the far
        # corner and back is about 30 min: beyond the Phantom 4's usable 22.4 min (28 min less 20 %
        # reserve), refused unless allowed.
        out = self.plan_and_check("--simplify", "line-of-sight", "--end", "rtl", "--frame", "amsl", "--change-speed",
                                  "--allow-beyond-endurance")
        self.assertIn("legs clear of", out)

    def test_collinear_without_change_speed(self):
        self.plan_and_check("--simplify", "collinear", "--no-change-speed", check_flags=["--no-change-speed"])

    def test_no_simplification_astar(self):
        self.plan_and_check("--simplify", "none", "--planner", "astar")

    def test_lower_ceiling_is_enforced_by_the_checker(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            r = run(BIN, "plan", "--out", out, "--name", "m")
            self.assertEqual(r.returncode, 0, r.stderr)
            c = run(sys.executable, CHECK, os.path.join(out, "m.plan"), os.path.join(out, "m.waypoints"), "--ceiling", "60")
            self.assertNotEqual(c.returncode, 0)
            self.assertIn("ceiling", c.stdout + c.stderr)


if __name__ == "__main__":
    unittest.main()


class PlanThenUpload(unittest.TestCase):
    """`plan --upload`: plan, write, upload mission + fence to the fake vehicle, verify."""

    def test_plan_upload_to_fake_vehicle(self):
        with tempfile.TemporaryDirectory() as d:
            store = os.path.join(d, "store.json")
            veh = subprocess.Popen(
                [sys.executable, os.path.join(HERE, "fake_vehicle.py"), "--listen", "127.0.0.1:0",
                 "--autopilot", "px4", "--lifetime", "30", "--store", store],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                line = veh.stdout.readline()
                self.assertTrue(line.startswith("READY"), line)
                port = line.split()[1]
                r = run(BIN, "plan", "--out", os.path.join(d, "out"), "--name", "m",
                        "--upload", f"udpout:127.0.0.1:{port}", timeout=60)
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertIn("verified by read-back", r.stdout)
                import json
                with open(store) as f:
                    stored = json.load(f)
                with open(os.path.join(d, "out", "m.plan")) as f:
                    plan = json.load(f)
                self.assertEqual(len(stored["mission"]), len(plan["mission"]["items"]))
                self.assertEqual([i["command"] for i in stored["mission"]],
                                 [i["command"] for i in plan["mission"]["items"]])
                self.assertGreaterEqual(len(stored["fence"]), 4)
            finally:
                veh.kill()
                veh.wait(timeout=10)
