#!/usr/bin/env python3
"""Regenerate tests/data/small.osm.pbf, the tiny OSM fixture of riskroute's `.osm.pbf` import.

Only needed to regenerate the committed fixture; the tests read the .pbf, not this script.

    python3 -m venv /tmp/osmvenv && /tmp/osmvenv/bin/pip install osmium
    /tmp/osmvenv/bin/python tests/data/make_small_pbf.py tests/data/small.osm.pbf

Content (around lat 1.275 N, lon 103.805 E, inside the 6 km grid whose SW corner is 1.27 N
103.80 E):
- buildings: way 101 `height=25`; way 102 `building:height="12 m"`; way 103 `building:levels=4`
  and `amenity=school` (also an amenity, at the way centroid); way 104 `building=yes` only (default
  height); relation 201 `type=multipolygon building=yes height=18` with outer way 105 and inner
  way 106 (untagged member ways); way 107 a building 20 km east (outside the grid: clipped);
  way 108 `building=yes height=tall` (unparsable height: falls back to the default);
- amenities: node 1 `amenity=hospital`, node 2 `shop=supermarket`, and way 103;
- roads: way 301 `highway=primary`, way 302 `highway=residential`, way 303 `highway=footway`
  (must be excluded); way 304 `highway=service area=yes` (an area, excluded).
"""
import sys

import osmium
from osmium.osm.mutable import Node, Relation, Way

LAT0, LON0 = 1.275, 103.805
D = 0.0001  # ~11 m


def main(path):
    nodes = []
    ways = []
    rels = []
    nid = [1000]

    def node(lon, lat, tags=None, id_=None):
        if id_ is None:
            nid[0] += 1
            id_ = nid[0]
        nodes.append(Node(id=id_, location=(lon, lat), tags=tags or {}))
        return id_

    def square(lon, lat, d):
        ids = [node(lon, lat), node(lon + d, lat), node(lon + d, lat + d), node(lon, lat + d)]
        return ids + [ids[0]]

    node(LON0 + 0.002, LAT0 + 0.002, {"amenity": "hospital", "name": "General"}, id_=1)
    node(LON0 - 0.002, LAT0 + 0.001, {"shop": "supermarket"}, id_=2)
    node(LON0, LAT0 - 0.003, {"highway": "crossing"}, id_=3)  # a tagged node with no role

    ways.append(Way(id=101, nodes=square(LON0, LAT0, 2 * D), tags={"building": "yes", "height": "25"}))
    ways.append(Way(id=102, nodes=square(LON0 + 5 * D, LAT0, 2 * D), tags={"building": "office", "building:height": "12 m"}))
    ways.append(Way(id=103, nodes=square(LON0 + 10 * D, LAT0, 3 * D), tags={"building": "school", "building:levels": "4", "amenity": "school"}))
    ways.append(Way(id=104, nodes=square(LON0 + 15 * D, LAT0, 2 * D), tags={"building": "yes"}))
    ways.append(Way(id=105, nodes=square(LON0, LAT0 + 10 * D, 6 * D), tags={}))
    ways.append(Way(id=106, nodes=square(LON0 + 2 * D, LAT0 + 12 * D, 2 * D), tags={}))
    ways.append(Way(id=107, nodes=square(LON0 + 0.2, LAT0, 2 * D), tags={"building": "yes", "height": "30"}))
    ways.append(Way(id=108, nodes=square(LON0 + 20 * D, LAT0, 2 * D), tags={"building": "yes", "height": "tall"}))

    road = [node(LON0 - 0.01, LAT0 - 0.001), node(LON0, LAT0 - 0.001), node(LON0 + 0.01, LAT0 - 0.001)]
    ways.append(Way(id=301, nodes=road, tags={"highway": "primary", "name": "Main"}))
    res = [node(LON0 + 0.003, LAT0 - 0.004), node(LON0 + 0.003, LAT0 + 0.004)]
    ways.append(Way(id=302, nodes=res, tags={"highway": "residential"}))
    foot = [node(LON0 - 0.003, LAT0 - 0.004), node(LON0 - 0.003, LAT0 + 0.004)]
    ways.append(Way(id=303, nodes=foot, tags={"highway": "footway"}))
    ways.append(Way(id=304, nodes=square(LON0 - 20 * D, LAT0, 3 * D), tags={"highway": "service", "area": "yes"}))

    rels.append(Relation(id=201, members=[("w", 105, "outer"), ("w", 106, "inner")],
                         tags={"type": "multipolygon", "building": "yes", "height": "18"}))

    w = osmium.SimpleWriter(path)
    try:
        for n in sorted(nodes, key=lambda n: n.id):
            w.add_node(n)
        for x in ways:
            w.add_way(x)
        for r in rels:
            w.add_relation(r)
    finally:
        w.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "small.osm.pbf")
