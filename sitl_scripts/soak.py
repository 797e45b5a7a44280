#!/usr/bin/env python3
"""Soak test: many seeded `riskroute upload`s against the adversarial fake vehicle on loopback.

    soak.py --runs 1000 --seed 1 [--parallel 2] [--time-budget 600] [--max-items 300] [--first I]
            [--autopilot ardupilot|px4] [--bin target/debug/riskroute] [--json runs.json]
            [--run-timeout 60]
    soak.py --combine part1.json part2.json ...   (one summary of parts run separately)

Run i draws (from seed S and i only) a random valid mission of 5..--max-items items near
1.27 N 103.8 E (takeoff first, waypoints with the odd DO_CHANGE_SPEED, LAND or RTL last,
altitudes <= the 120 m ceiling, relative or AMSL frame, an inclusion fence with 0-2 exclusions
that no leg crosses, 0-3 rally points), an autopilot (ArduPilot / PX4, or --autopilot), whether to upload the
fence / rally too, whether to pass --target-system, and a chaos scale; it then starts
`fake_vehicle.py --chaos` on a free 127.0.0.1 port and runs riskroute against it (both
processes bounded in time and always cleaned up).

Every run is classified:
  verified-identical      exit 0, "verified by read-back", and the vehicle's --store holds exactly
                          the wire items computed independently here (upload_roundtrip.expected_items)
  failed-with-cause       exit 10..17 with a one-line message on stderr
  VERIFIED-BUT-DIFFERENT  exit 0 and verified, but the store differs        (must be 0)
  failed-without-cause    any other exit code, or no message                (must be 0)
  hung                    riskroute still running after --run-timeout s     (must be 0)
  vehicle-error           the fake vehicle crashed (a harness bug)          (must be 0)

Prints a summary (outcomes, exit codes, normalised failure causes, chaos events injected, time)
and exits 1 if any run is in a "must be 0" class. --time-budget stops starting new runs after
that many seconds (the summary says how many ran).
"""
import argparse
import collections
import concurrent.futures
import json
import math
import os
import random
import re
import shutil
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import upload_roundtrip as rt  # noqa: E402

BAD = ("VERIFIED-BUT-DIFFERENT", "failed-without-cause", "hung", "vehicle-error")
OUTCOMES = ("verified-identical", "failed-with-cause") + BAD
# Loopback-tuned (see src/link/README.md): short item timeouts, a larger retry budget.
RISKROUTE_ARGS = ["--timeout-ms", "300", "--item-timeout-ms", "60", "--retries", "15",
                  "--heartbeat-timeout-ms", "3000"]

# Waypoints stay in this box; the inclusion fence is larger, exclusions sit between the two, so
# no leg (inside the convex box) can cross one.
BOX = (1.2700, 1.2800, 103.8000, 103.8100)
INCL = [(1.2650, 103.7950), (1.2850, 103.7950), (1.2850, 103.8150), (1.2650, 103.8150)]
EXCL = [
    [(1.2820, 103.8120), (1.2840, 103.8120), (1.2840, 103.8140)],
    [(1.2660, 103.7960), (1.2680, 103.7960), (1.2680, 103.7980), (1.2660, 103.7980)],
]


def random_mission(r, n_items):
    amsl = r.random() < 0.2
    home_alt = round(r.uniform(5.0, 40.0), r.choice([0, 1, 3, 6]))
    base = home_alt if amsl else 0.0
    frame = 0 if amsl else 3

    def pos():
        return r.uniform(BOX[0], BOX[1]), r.uniform(BOX[2], BOX[3])

    def alt():
        # <= 119.4 before rounding, so that rounding (and base + x - base) stays under 120
        return base + round(r.uniform(2.0, 119.4), r.choice([0, 1, 2, 7]))

    lat, lon = pos()
    items = [dict(command=22, frame=frame, params=[0.0, 0.0, 0.0, None], lat_deg=lat,
                  lon_deg=lon, alt_m=alt(), autocontinue=True)]
    for i in range(n_items - 2):
        if r.random() < 0.05 and i != 0:
            items.append(dict(command=178, frame=2, params=[1.0, round(r.uniform(2, 15), 1), -1.0, 0.0],
                              lat_deg=0.0, lon_deg=0.0, alt_m=0.0, autocontinue=True))
            continue
        lat, lon = pos()
        items.append(dict(command=16, frame=frame,
                          params=[r.choice([0.0, round(r.uniform(0, 5), 2)]), 2.0, 0.0, None],
                          lat_deg=lat, lon_deg=lon, alt_m=alt(), autocontinue=True))
    if r.random() < 0.7:
        lat, lon = pos()
        items.append(dict(command=21, frame=frame, params=[0.0, 0.0, 0.0, None], lat_deg=lat,
                          lon_deg=lon, alt_m=base, autocontinue=True))
    else:
        items.append(dict(command=20, frame=2, params=[0.0, 0.0, 0.0, 0.0], lat_deg=0.0,
                          lon_deg=0.0, alt_m=0.0, autocontinue=True))
    fence = [dict(inclusion=True, vertices=[list(v) for v in INCL])]
    for poly in r.sample(EXCL, r.randrange(0, len(EXCL) + 1)):
        fence.append(dict(inclusion=False, vertices=[list(v) for v in poly]))
    rally = []
    for _ in range(r.randrange(0, 4)):
        lat, lon = pos()
        rally.append(dict(lat_deg=lat, lon_deg=lon, alt_m=round(r.uniform(10, 60), 2)))
    hlat, hlon = items[0]["lat_deg"], items[0]["lon_deg"]
    return dict(home=dict(lat_deg=hlat, lon_deg=hlon, alt_m=home_alt), items=items,
                frame="amsl" if amsl else "relative", ceiling_m=120.0, cruise_speed_mps=8.0,
                fence=fence, rally=rally)


def plan_run(seed, i, max_items, autopilot=None):
    """Everything about run i, from (seed, i) only (the autopilot drawn too, unless given)."""
    r = random.Random("riskroute-soak:%d:%d" % (seed, i))
    n = r.randint(5, max_items)
    drawn = r.choice(["ardupilot", "px4"])
    spec = dict(
        index=i,
        autopilot=autopilot or drawn,
        items=n,
        mission=random_mission(r, n),
        fence=r.random() < 0.3,
        rally=r.random() < 0.2,
        target_system=r.random() < 0.5,
        chaos_scale=r.choice([0.5, 1.0, 1.0, 2.0]),
        vehicle_seed=r.randrange(1 << 30),
    )
    if not spec["mission"]["rally"]:
        spec["rally"] = False
    return spec


def normalise(msg):
    """Failure message with numbers replaced, for grouping."""
    msg = re.sub(r"-?\d+(\.\d+)?", "N", msg)
    return msg[:160]


def parse_vehicle_stats(stderr):
    for line in (stderr or "").splitlines():
        if line.startswith("fake_vehicle: "):
            try:
                return json.loads(line[len("fake_vehicle: "):])
            except ValueError:
                return {}
    return {}


def one_run(binary, spec, run_timeout, workroot):
    tmp = tempfile.mkdtemp(prefix="run%04d-" % spec["index"], dir=workroot)
    mj = os.path.join(tmp, "mission.json")
    store = os.path.join(tmp, "store.json")
    with open(mj, "w") as f:
        json.dump(spec["mission"], f)
    vargs = ["--autopilot", spec["autopilot"], "--chaos", "--seed", str(spec["vehicle_seed"]),
             "--chaos-scale", str(spec["chaos_scale"]), "--resend-ms", "100"]
    res = dict(index=spec["index"], autopilot=spec["autopilot"], items=spec["items"],
               fence=spec["fence"], rally=spec["rally"], target_system=spec["target_system"],
               chaos_scale=spec["chaos_scale"])
    t0 = time.monotonic()
    try:
        with rt.FakeVehicle(vargs, store=store, lifetime=run_timeout + 15) as v:
            args = ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--mission-json", mj]
            args += ["--fence"] if spec["fence"] else []
            args += ["--rally"] if spec["rally"] else []
            args += ["--target-system", "1"] if spec["target_system"] else []
            try:
                rc, out, err, _ = rt.run_riskroute(binary, args + RISKROUTE_ARGS, timeout=run_timeout)
            except rt.subprocess.TimeoutExpired:
                rc, out, err = None, "", "killed after %d s" % run_timeout
        vstderr = getattr(v, "stderr", "")
    except RuntimeError as e:  # vehicle did not start
        res.update(outcome="vehicle-error", rc=None, message=str(e)[:300], seconds=0.0)
        return res
    res["seconds"] = round(time.monotonic() - t0, 3)
    res["rc"] = rc
    res["vehicle"] = parse_vehicle_stats(vstderr)
    lines = [l for l in err.strip().splitlines() if l.strip()]
    res["message"] = lines[-1] if lines else ""
    if "Traceback" in vstderr:
        res.update(outcome="vehicle-error", message=vstderr.strip().splitlines()[-1])
    elif rc is None:
        res["outcome"] = "hung"
    elif rc == 0:
        stored = {}
        if os.path.exists(store):
            with open(store) as f:
                stored = json.load(f)
        types = ["mission"] + (["fence"] if spec["fence"] else []) + (["rally"] if spec["rally"] else [])
        diffs = rt.compare(rt.expected_items(spec["mission"], spec["autopilot"]), stored, types)
        if "verified by read-back" not in out:
            res.update(outcome="failed-without-cause", message="exit 0 but not verified: " + out.strip())
        elif diffs:
            res.update(outcome="VERIFIED-BUT-DIFFERENT", message="; ".join(diffs[:5]))
        else:
            # ArduPilot answered ERROR instead of ACCEPTED after the last item (its ACCEPTED
            # lost) and the read-back settled it.
            res.update(outcome="verified-identical", message="",
                       unclear_end="instead of ACCEPTED" in out)
    elif 10 <= rc <= 17 and res["message"]:
        res["outcome"] = "failed-with-cause"
    else:
        res["outcome"] = "failed-without-cause"
    if res["outcome"] not in BAD:
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        res["kept"] = tmp
    return res


def soak(runs, seed, parallel=2, binary=None, time_budget=None, max_items=300, run_timeout=60,
         progress=None, first=0, autopilot=None):
    """Runs runs first..runs-1 of the soak; returns (results, seconds)."""
    binary = rt.find_bin(binary)
    workroot = tempfile.mkdtemp(prefix="rr-soak-")
    t0 = time.monotonic()
    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=parallel) as ex:
        pending = set()
        i = first
        while i < runs or pending:
            while i < runs and len(pending) < parallel and (
                    time_budget is None or time.monotonic() - t0 < time_budget):
                spec = plan_run(seed, i, max_items, autopilot)
                pending.add(ex.submit(one_run, binary, spec, run_timeout, workroot))
                i += 1
            if not pending:
                break
            done, pending = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for f in done:
                results.append(f.result())
                if progress:
                    progress(results[-1], len(results))
    results.sort(key=lambda r: r["index"])
    if not any(r["outcome"] in BAD for r in results):
        shutil.rmtree(workroot, ignore_errors=True)
    return results, time.monotonic() - t0


def summary(results, seconds, runs_requested, seed, parallel):
    out = []
    n = len(results)
    wall = ("in %.1f s, %.2f s per run wall" % (seconds, seconds / max(n, 1))
            if seconds is not None else "(wall time not recorded in every part)")
    out.append("soak: %d of %d runs (seed %s, %s in parallel) %s, %.2f s per upload" % (
        n, runs_requested, seed, parallel, wall,
        sum(r.get("seconds", 0) for r in results) / max(n, 1)))
    c = collections.Counter(r["outcome"] for r in results)
    out.append("")
    out.append("%-24s %6s" % ("outcome", "runs"))
    for o in OUTCOMES:
        out.append("%-24s %6d%s" % (o, c.get(o, 0), "   (must be 0)" if o in BAD else ""))
    out.append("")
    out.append("%-10s %6s" % ("exit code", "runs"))
    for rc, k in sorted(collections.Counter(r["rc"] for r in results).items(),
                        key=lambda kv: (kv[0] is None, kv[0] if kv[0] is not None else 0)):
        out.append("%-10s %6d" % ("killed" if rc is None else rc, k))
    by_ap = collections.Counter((r["autopilot"], r["outcome"]) for r in results)
    out.append("")
    out.append("per autopilot: " + ", ".join("%s %s %d" % (ap, o, k) for (ap, o), k in sorted(by_ap.items())))
    ok = [r for r in results if r["outcome"] == "verified-identical"]
    if ok:
        items = sorted(r["items"] for r in ok)
        out.append("verified uploads: %d-%d mission items (median %d), %d with fence, %d with rally"
                   % (items[0], items[-1], items[len(items) // 2], sum(r["fence"] for r in ok),
                      sum(r["rally"] for r in ok)))
        out.append("verified after an unclear end (MAV_MISSION_ERROR instead of ACCEPTED, settled by "
                   "the read-back): %d" % sum(bool(r.get("unclear_end")) for r in ok))
    causes = collections.Counter((r["rc"], normalise(r["message"])) for r in results
                                 if r["outcome"] != "verified-identical")
    if causes:
        out.append("")
        out.append("failure causes (numbers replaced by N):")
        for (rc, msg), k in causes.most_common(25):
            out.append("  %5d  exit %-4s %s" % (k, rc, msg))
    chaos = collections.Counter()
    for r in results:
        for k, v in r.get("vehicle", {}).items():
            if isinstance(v, int):
                chaos[k] += v
    if chaos:
        out.append("")
        out.append("vehicle totals: " + ", ".join("%s %d" % kv for kv in sorted(chaos.items())))
    bad = [r for r in results if r["outcome"] in BAD]
    for r in bad[:20]:
        out.append("BAD run %d (%s): %s %s" % (r["index"], r["outcome"], r["message"], r.get("kept", "")))
    return "\n".join(out)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=int, default=100)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--first", type=int, default=0, metavar="I",
                   help="start at run I (to continue an interrupted soak: runs I..RUNS-1)")
    p.add_argument("--parallel", type=int, default=2)
    p.add_argument("--time-budget", type=float, default=None, metavar="S",
                   help="start no new run after S seconds")
    p.add_argument("--max-items", type=int, default=300)
    p.add_argument("--autopilot", choices=["ardupilot", "px4"], default=None,
                   help="every run against this mode (default: drawn per run)")
    p.add_argument("--run-timeout", type=float, default=60)
    p.add_argument("--bin")
    p.add_argument("--json", metavar="FILE", help="write every run's result")
    p.add_argument("-v", "--verbose", action="store_true", help="one line per run")
    p.add_argument("--combine", nargs="+", metavar="JSON",
                   help="print one summary of parts written by --json, run nothing")
    a = p.parse_args()
    if a.combine:
        results, secs, meta = [], 0.0, {}
        for path in a.combine:
            with open(path) as f:
                doc = json.load(f)
            if isinstance(doc, list):  # written before --json recorded the wall time
                doc = dict(results=doc, seconds=None)
            results += doc["results"]
            secs = None if secs is None or doc["seconds"] is None else secs + doc["seconds"]
            meta = doc
        results.sort(key=lambda r: r["index"])
        print(summary(results, secs, len(results), meta.get("seed", "?"), meta.get("parallel", "?")))
        return 1 if any(r["outcome"] in BAD for r in results) else 0
    if not (5 <= a.max_items <= 300) or a.runs < 1 or not (1 <= a.parallel <= 8):
        p.error("--max-items in [5, 300], --runs >= 1, --parallel in [1, 8]")

    def progress(r, k):
        if a.verbose:
            print("%4d run %4d %-9s %3d items %-22s exit %-4s %5.1f s %s" % (
                k, r["index"], r["autopilot"], r["items"], r["outcome"], r["rc"],
                r.get("seconds", 0), r["message"][:80]), flush=True)
        elif k % 50 == 0:
            print("... %d runs" % k, file=sys.stderr, flush=True)

    results, secs = soak(a.runs, a.seed, a.parallel, a.bin, a.time_budget, a.max_items,
                         a.run_timeout, progress, a.first, a.autopilot)
    print(summary(results, secs, a.runs - a.first, a.seed, a.parallel))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(seed=a.seed, parallel=a.parallel, first=a.first, runs=a.runs,
                           seconds=round(secs, 1), results=results), f, indent=1)
    return 1 if any(r["outcome"] in BAD for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
