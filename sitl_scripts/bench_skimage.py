#!/usr/bin/env python3
"""scikit-image baseline for `cargo bench --bench plan`.

Loads a cost grid `.npy` of shape (nz, ny, nx) (+inf / NaN = obstacle, as riskroute writes it),
runs `skimage.graph.MCP_Geometric(costs, fully_connected=True, sampling=(l_z, l_xy, l_xy))` from
the start to the goal voxel and prints the times and the optimum it finds.

Cost model: MCP_Geometric charges an edge ½(c(u)+c(v))·|step| with |step| in metres from
`sampling`. That is riskroute's `exposure` objective at a cruise speed of 1 m/s, so the bench
compares the optimum exactly against riskroute's Dijkstra on that objective (and the times).
Obstacles: MCP ignores nodes of infinite (or negative) cost; NaN is mapped to +inf here.

Output, one `key value` per line: init_s, find_costs_s (median of --reps), total_s, cost,
path_voxels.
"""
import argparse
import statistics
import time

import numpy as np
from skimage.graph import MCP_Geometric


def triple(text):
    i, j, k = (int(x) for x in text.split(","))
    return i, j, k


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("npy")
    ap.add_argument("--start", type=triple, default=(0, 0, 0), help="i,j,k (east, north, up)")
    ap.add_argument("--goal", type=triple, default=None, help="i,j,k; default the far top corner")
    ap.add_argument("--lxy", type=float, default=1.0, help="horizontal cell size, m")
    ap.add_argument("--lz", type=float, default=1.0, help="layer thickness, m")
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()

    costs = np.load(a.npy).astype(np.float64)
    costs[np.isnan(costs)] = np.inf
    nz, ny, nx = costs.shape
    goal = a.goal or (nx - 1, ny - 1, nz - 1)
    start_zyx = (a.start[2], a.start[1], a.start[0])
    goal_zyx = (goal[2], goal[1], goal[0])

    inits, finds, totals = [], [], []
    for _ in range(a.reps):
        t0 = time.perf_counter()
        m = MCP_Geometric(costs, fully_connected=True, sampling=(a.lz, a.lxy, a.lxy))
        t1 = time.perf_counter()
        cum, _ = m.find_costs([start_zyx], [goal_zyx], find_all_ends=True)
        t2 = time.perf_counter()
        inits.append(t1 - t0)
        finds.append(t2 - t1)
        totals.append(t2 - t0)
    path = m.traceback(goal_zyx)
    print(f"init_s {statistics.median(inits):.6f}")
    print(f"find_costs_s {statistics.median(finds):.6f}")
    print(f"total_s {statistics.median(totals):.6f}")
    print(f"cost {float(cum[goal_zyx]):.17g}")
    print(f"path_voxels {len(path)}")


if __name__ == "__main__":
    main()
