#!/usr/bin/env python3
"""A small chaos soak in the test suite (issue 7): seeded uploads against `fake_vehicle.py --chaos`.

    RISKROUTE_BIN=target/debug/riskroute /tmp/venv-chaos/bin/python -m unittest sitl_scripts/test_chaos.py -v

Asserts: no upload is reported verified while the vehicle stored something else, every failure
exits 10..17 with a message, nothing hangs, the vehicle never crashes; and that the chaos really
happened (every kind of injected event occurred) and some uploads still got through.
The full soak is `sitl_scripts/soak.py --runs 1000` (see docs/SOAK.md).
"""
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import soak  # noqa: E402
import upload_roundtrip as rt  # noqa: E402

BIN = rt.find_bin()
RUNS = int(os.environ.get("CHAOS_RUNS", "40"))


@unittest.skipUnless(os.path.exists(BIN), "riskroute binary not built (cargo build)")
class ChaosSoak(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # Smaller missions than the full soak (5..120 items) keep this under ~60 s on 2 cores.
        cls.results, cls.seconds = soak.soak(RUNS, seed=7, parallel=2, binary=BIN,
                                             time_budget=75, max_items=120, run_timeout=45)
        print("\n" + soak.summary(cls.results, cls.seconds, RUNS, 7, 2), file=sys.stderr)

    def test_ran_enough(self):
        self.assertGreaterEqual(len(self.results), min(RUNS, 20))

    def test_no_verified_but_different(self):
        bad = [r for r in self.results if r["outcome"] == "VERIFIED-BUT-DIFFERENT"]
        self.assertEqual(bad, [])

    def test_every_failure_has_a_cause(self):
        for r in self.results:
            with self.subTest(run=r["index"]):
                self.assertIn(r["outcome"], ("verified-identical", "failed-with-cause"), r)
                if r["outcome"] == "failed-with-cause":
                    self.assertIn(r["rc"], range(10, 18), r)
                    self.assertTrue(r["message"].strip(), r)

    def test_some_uploads_survive_the_chaos(self):
        ok = sum(r["outcome"] == "verified-identical" for r in self.results)
        self.assertGreater(ok, len(self.results) // 4, soak.summary(self.results, self.seconds, RUNS, 7, 2))

    def test_every_kind_of_chaos_happened(self):
        totals = {}
        for r in self.results:
            for k, v in r.get("vehicle", {}).items():
                totals[k] = totals.get(k, 0) + v
        for k in ("drop_in", "drop_out", "duplicate", "delay", "wrong_seq", "beyond",
                  "other_type_ack", "second_sys", "other_comp", "garbage", "bitflip",
                  "prefix", "truncate"):
            self.assertGreater(totals.get("chaos_" + k, 0), 0, k)


if __name__ == "__main__":
    unittest.main()
