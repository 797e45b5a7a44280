#!/usr/bin/env python3
"""The committed geodesy reference is reproducible: regenerate it with pymap3d into a temp file
and compare with tests/data/geodesy_ref.csv (1e-6 m / 1e-11 degrees, so a pymap3d or numpy
update that changes the last printed digit does not fail the test, but a real change does)."""
import csv
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import gen_geodesy_ref  # noqa: E402

COMMITTED = os.path.join(HERE, "..", "tests", "data", "geodesy_ref.csv")


def load(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


class GeodesyReference(unittest.TestCase):
    def test_regenerated_matches_committed(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "ref.csv")
            gen_geodesy_ref.write(out)
            new, old = load(out), load(COMMITTED)
        self.assertEqual(new[0], old[0])
        self.assertEqual(len(new), len(old))
        cols = new[0]
        for rn, ro in zip(new[1:], old[1:]):
            self.assertEqual(rn[0], ro[0])
            for c, a, b in zip(cols[1:], rn[1:], ro[1:]):
                tol = 1e-11 if c in ("lat", "lon", "lat0", "lon0") else 1e-6
                self.assertAlmostEqual(float(a), float(b), delta=tol, msg=f"{rn[0]} {c}")

    def test_reference_is_self_consistent(self):
        import pymap3d

        for r in load(COMMITTED)[1:]:
            v = [float(x) for x in r[1:]]
            lat0, lon0, alt0, e, n, u, lat, lon, alt = v[:9]
            e2, n2, u2 = pymap3d.geodetic2enu(lat, lon, alt, lat0, lon0, alt0)
            self.assertAlmostEqual(e2, e, delta=1e-6)
            self.assertAlmostEqual(n2, n, delta=1e-6)
            self.assertAlmostEqual(u2, u, delta=1e-6)


if __name__ == "__main__":
    unittest.main()
