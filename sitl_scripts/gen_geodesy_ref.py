#!/usr/bin/env python3
"""Generate tests/data/geodesy_ref.csv: WGS84 ENU <-> geodetic <-> ECEF reference values from
pymap3d, an implementation independent of riskroute's, for the Rust test in src/geo_ref_test.rs.

Usage: gen_geodesy_ref.py [OUT.csv]   (default: tests/data/geodesy_ref.csv next to this repo)

Every row: an origin (lat0, lon0, alt0), a local ENU offset (e, n, u) from it, and the point's
geodetic position (lat, lon, alt) and ECEF (x, y, z), all from pymap3d on the WGS84 ellipsoid.
Floats are written with repr() (shortest round-tripping form), so the file is deterministic.
"""
import csv
import math
import os
import sys

import pymap3d

ORIGINS = [
    ("singapore", 1.27, 103.8, 0.0),
    ("tromso_70N", 69.65, 18.96, 12.0),
    ("svalbard_78N", 78.22, 15.65, 35.0),
    ("sydney_34S", -33.87, 151.21, 40.0),
    ("ushuaia_55S", -54.8, -68.3, 5.0),
    ("denver_high", 39.74, -104.99, 1609.0),
    ("dateline", -16.5, 179.99, 0.0),
]

# Offsets (east, north, up) in metres, 0-10 km from the origin.
OFFSETS = [
    (0.0, 0.0, 0.0),
    (50.0, 50.0, 15.0),
    (6000.0, 6000.0, 105.0),
    (-10000.0, 0.0, 120.0),
    (0.0, 10000.0, 45.0),
    (7071.0, -7071.0, 75.0),
    (-3000.0, -9500.0, 0.0),
]

COLUMNS = ["origin", "lat0", "lon0", "alt0", "e", "n", "u", "lat", "lon", "alt", "x", "y", "z"]


def rows():
    for name, lat0, lon0, alt0 in ORIGINS:
        for e, n, u in OFFSETS:
            lat, lon, alt = pymap3d.enu2geodetic(e, n, u, lat0, lon0, alt0, deg=True)
            x, y, z = pymap3d.geodetic2ecef(lat, lon, alt, deg=True)
            yield [name, lat0, lon0, alt0, e, n, u, float(lat), float(lon), float(alt), float(x), float(y), float(z)]


def write(path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in rows():
            w.writerow([r[0]] + [repr(float(v)) for v in r[1:]])


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    out = argv[1] if len(argv) > 1 else os.path.join(here, "..", "tests", "data", "geodesy_ref.csv")
    write(out)
    print(f"wrote {out} (pymap3d {pymap3d.__version__})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
