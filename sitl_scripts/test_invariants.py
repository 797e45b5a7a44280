#!/usr/bin/env python3
"""Safety invariants, end to end and independently of the Rust checker (issue 7, item 2):
`riskroute plan` on small random synthetic scenarios (random grid size, seed, building count,
origin/destination, frame, end, simplification, risk increase, DO_CHANGE_SPEED or not), then the
pymavlink checker `check_plan.py` (with the written obstacle map: no leg touches an obstacle voxel's
closed box) and `riskroute check` on every mission written. A refusal is allowed, but only as a clean error:
exit 3 (no path) or 4 (safety refusal), one line on stderr, and no output folder left behind.

The binary comes from $RISKROUTE_BIN (set by sitl_scripts/test.sh), else target/debug/riskroute.
Set RISKROUTE_INVARIANT_RUNS to run more than the default 8 random scenarios."""
import os
import random
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BIN = os.environ.get("RISKROUTE_BIN", os.path.join(ROOT, "target", "debug", "riskroute"))
CHECK = os.path.join(HERE, "check_plan.py")
RUNS = int(os.environ.get("RISKROUTE_INVARIANT_RUNS", "8"))

SCENARIO = """name = "inv"
[grid]
origin = {{ lat = {lat}, lon = {lon}, alt_m = {alt} }}
x_m = {x}
y_m = {y}
l_xy_m = 100.0
l_z_m = 30.0
ceiling_m = {ceiling}
[route]
from = {{ voxel = [{fi}, {fj}, {fk}] }}
to = {{ voxel = [{ti}, {tj}, {tk}] }}
[city]
source = "synthetic"
[city.synthetic]
seed = {seed}
buildings = {buildings}
amenities = {amenities}
amenity_centres = 2
arterial_spacing_m = 400.0
"""


def run(*args, timeout=120):
    return subprocess.run(list(args), capture_output=True, text=True, timeout=timeout)


def random_case(rng):
    nx, ny = rng.randint(10, 20), rng.randint(10, 20)
    ceiling = rng.choice([90.0, 120.0])
    nz = int(ceiling // 30)
    fields = dict(
        lat=round(rng.uniform(-60, 60), 4), lon=round(rng.uniform(-170, 170), 4),
        alt=round(rng.uniform(0, 500), 1), x=nx * 100.0, y=ny * 100.0, ceiling=ceiling,
        fi=rng.randrange(nx), fj=rng.randrange(ny), fk=rng.randrange(nz),
        ti=rng.randrange(nx), tj=rng.randrange(ny), tk=rng.randrange(nz),
        seed=rng.randrange(2**32), buildings=rng.randint(0, 150), amenities=rng.randint(0, 6),
    )
    flags = ["--frame", rng.choice(["relative", "terrain", "amsl"]),
             "--end", rng.choice(["land", "rtl"]),
             "--simplify", rng.choice(["none", "collinear", "line-of-sight"]),
             "--max-risk-increase", rng.choice(["0", "10", "50"])]
    if rng.random() < 0.5:
        flags.append("--no-change-speed")
    return SCENARIO.format(**fields), flags


class RandomMissionsAreSafe(unittest.TestCase):
    def test_random_synthetic_scenarios(self):
        rng = random.Random(20240607)
        written = 0
        for n in range(RUNS):
            text, flags = random_case(rng)
            with self.subTest(run=n, flags=flags), tempfile.TemporaryDirectory() as d:
                scen = os.path.join(d, "inv.toml")
                with open(scen, "w") as f:
                    f.write(text)
                out = os.path.join(d, "out")
                r = run(BIN, "plan", "--scenario", scen, "--out", out, "--name", "m", *flags)
                if r.returncode != 0:
                    self.assertIn(r.returncode, (3, 4), f"{text}\n{flags}\n{r.stderr}")
                    self.assertEqual(len([l for l in r.stderr.splitlines() if l.strip()]), 1, r.stderr)
                    self.assertFalse(os.path.exists(out), "output folder left behind on failure")
                    continue
                written += 1
                plan, wps = os.path.join(out, "m.plan"), os.path.join(out, "m.waypoints")
                extra = ["--no-change-speed"] if "--no-change-speed" in flags else []
                c = run(sys.executable, CHECK, plan, wps, "--map", out, *extra)
                self.assertEqual(c.returncode, 0, f"{text}\n{flags}\n{c.stdout}{c.stderr}")
                k = run(BIN, "check", plan)
                self.assertEqual(k.returncode, 0, k.stderr)
        print(f"\n  {written} of {RUNS} random scenarios gave a mission; all passed check_plan.py",
              file=sys.stderr)
        # Endpoint columns are kept free of buildings, so most random scenarios do fly.
        self.assertGreaterEqual(written, RUNS // 2, f"only {written} of {RUNS} scenarios gave a mission")


if __name__ == "__main__":
    unittest.main()
