#!/usr/bin/env python3
"""End-to-end tests of `riskroute upload`/`download` against fake_vehicle.py on loopback.

    python3 -m venv /tmp/venv-link && /tmp/venv-link/bin/pip install -r sitl_scripts/requirements.txt
    cargo build
    RISKROUTE_BIN=target/debug/riskroute /tmp/venv-link/bin/python -m unittest sitl_scripts/test_upload.py -v

Every test binds 127.0.0.1 on a free port, is bounded in time, and kills its vehicle process.
"""
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import soak  # noqa: E402
import upload_roundtrip as rt  # noqa: E402

BIN = rt.find_bin()
FAST = ["--timeout-ms", "300", "--item-timeout-ms", "60", "--heartbeat-timeout-ms", "3000"]


def free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@unittest.skipUnless(os.path.exists(BIN), "riskroute binary not built (cargo build)")
class UploadE2E(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="rr-e2e-")

    def roundtrip_ok(self, autopilot, vehicle_args=(), riskroute_args=(), n=20, fence=True, rally=True):
        m = rt.sample_mission(n)
        rc, out, err, dt, stored, diffs = rt.roundtrip(
            BIN, m, autopilot, vehicle_args, riskroute_args, fence, rally, workdir=self.tmp)
        self.assertEqual(rc, 0, "exit %d\n%s\n%s" % (rc, out, err))
        self.assertEqual(diffs, [])
        self.assertIn("verified", out)
        return dt

    def test_lossless_both_autopilots(self):
        for ap in ("ardupilot", "px4"):
            with self.subTest(ap=ap):
                self.roundtrip_ok(ap, n=50)

    def test_lossy_10_percent_with_duplicates_and_reordering(self):
        for ap in ("ardupilot", "px4"):
            for seed in (1, 2):
                with self.subTest(ap=ap, seed=seed):
                    self.roundtrip_ok(
                        ap,
                        ["--seed", str(seed), "--drop-in", "10", "--drop-out", "10",
                         "--duplicate", "10", "--reorder", "10", "--resend-ms", "150"],
                        FAST + ["--retries", "10"])

    def test_lossy_30_percent_with_duplicates_and_reordering(self):
        for ap in ("ardupilot", "px4"):
            for seed in (3, 4):
                with self.subTest(ap=ap, seed=seed):
                    self.roundtrip_ok(
                        ap,
                        ["--seed", str(seed), "--drop-in", "30", "--drop-out", "30",
                         "--duplicate", "10", "--reorder", "10", "--resend-ms", "150"],
                        FAST + ["--retries", "25"], n=15)

    def default_plan(self):
        """`riskroute plan --out` on the default scenario (once per test class)."""
        cls = type(self)
        if getattr(cls, "_plan", None) is None:
            out = os.path.join(tempfile.mkdtemp(prefix="rr-e2e-plan-"), "out")
            rc, _, err, _ = rt.run_riskroute(BIN, ["plan", "--out", out], timeout=300)
            self.assertEqual(rc, 0, err)
            cls._plan = os.path.join(out, "paper-6km.plan")
        return cls._plan

    def test_default_plan_verified_upload_ardupilot_and_px4(self):
        # Issue 11: a real ArduCopter 4.7 stores the default plan and reads it back its own way
        # (NaN param4 -> 0, acceptance radius dropped, NAV_LAND param4 -> 1); fake_vehicle.py
        # stores through the same model, and the verified upload must pass.
        plan = self.default_plan()
        for ap in ("ardupilot", "px4"):
            with self.subTest(ap=ap), rt.FakeVehicle(["--autopilot", ap]) as v:
                rc, out, err, _ = rt.run_riskroute(
                    BIN, ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--plan", plan,
                          "--fence"] + FAST)
                self.assertEqual(rc, 0, "exit %d\n%s\n%s" % (rc, out, err))
                self.assertIn("verified by read-back", out)

    def test_fake_vehicle_reads_back_what_the_rust_model_predicts(self):
        # fake_vehicle.py implements the storage models in Python; `upload --strict-readback`
        # requires every field of its read-back (kept or not) to be what the Rust model
        # (src/link/storage) predicts, item by item. The default plan, then random missions
        # with every command riskroute sends (DO_CHANGE_SPEED, RTL, LAND, AMSL frames, fence,
        # rally with fractional altitudes).
        plan = self.default_plan()
        for ap in ("ardupilot", "px4"):
            with self.subTest(ap=ap, mission="default plan"), rt.FakeVehicle(["--autopilot", ap]) as v:
                rc, out, err, _ = rt.run_riskroute(
                    BIN, ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--plan", plan,
                          "--fence", "--strict-readback"] + FAST)
                self.assertEqual(rc, 0, "exit %d\n%s\n%s" % (rc, out, err))
            for i in range(6):
                m = soak.random_mission(random.Random("strict:%s:%d" % (ap, i)), 12)
                for r in m["rally"]:
                    r["alt_m"] += 0.37
                rally = bool(m["rally"])
                with self.subTest(ap=ap, mission=i):
                    rc, out, err, _, _, diffs = rt.roundtrip(
                        BIN, m, ap, [], FAST + ["--strict-readback"], True, rally, workdir=self.tmp)
                    self.assertEqual((rc, diffs), (0, []), "exit %d\n%s\n%s" % (rc, out, err))

    def test_dropped_acceptance_radius_is_a_warning_naming_wpnav_radius(self):
        plan = self.default_plan()
        with rt.FakeVehicle(["--autopilot", "ardupilot"]) as v:
            rc, out, err, _ = rt.run_riskroute(
                BIN, ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--plan", plan] + FAST)
        self.assertEqual(rc, 0, err)
        self.assertIn("warning: ArduPilot: NAV_WAYPOINT param2", err)
        self.assertIn("WPNAV_RADIUS", err)
        with rt.FakeVehicle(["--autopilot", "px4"]) as v:
            rc, out, err, _ = rt.run_riskroute(
                BIN, ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--plan", plan] + FAST)
        self.assertEqual(rc, 0, err)
        self.assertNotIn("warning", err)

    def test_default_plan_at_10_percent_loss_with_default_settings(self):
        # Issue 11: 10 % loss each way, default timeouts and retries, ArduPilot re-requesting
        # every second as it does; the Rust seeded test covers 24 runs, this one two.
        plan = self.default_plan()
        for seed in (1, 2):
            with self.subTest(seed=seed), rt.FakeVehicle(
                    ["--autopilot", "ardupilot", "--seed", str(seed), "--drop-in", "10",
                     "--drop-out", "10"]) as v:
                rc, out, err, _ = rt.run_riskroute(
                    BIN, ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--plan", plan,
                          "--heartbeat-timeout-ms", "3000"])
                self.assertEqual(rc, 0, "exit %d\n%s\n%s" % (rc, out, err))
                self.assertIn("verified by read-back", out)

    def test_lost_final_ack_is_settled_by_the_read_back(self):
        # ArduPilot answers our re-sent last item with MAV_MISSION_ERROR (GCS_Common.cpp):
        # verified by read-back it is a success; without verification exit 17.
        m = rt.sample_mission(10)
        rc, out, err, _, _, diffs = rt.roundtrip(
            BIN, m, "ardupilot", ["--lose-final-acks", "1"], FAST, workdir=self.tmp)
        self.assertEqual((rc, diffs), (0, []), err)
        self.assertIn("MAV_MISSION_ERROR instead of ACCEPTED", out)
        self.assertIn("read-back verified", out)
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, m, "ardupilot", ["--lose-final-acks", "1"], FAST + ["--no-verify"],
            workdir=self.tmp)
        self.assertEqual(rc, 17, err)
        self.assertIn("probably stored, not verified", err)

    def test_read_back_failure_after_accepted(self):
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, rt.sample_mission(10), "px4", ["--silent-after-accept"], FAST, workdir=self.tmp)
        self.assertEqual(rc, 16, err)
        self.assertIn("mission read-back failed", err)
        self.assertIn("on the vehicle, ACCEPTED, but unverified", err)

    def test_no_space_right_after_boot_is_retried(self):
        # ArduCopter SITL answered NO_SPACE within ~1 s of boot, accepted 2 s later.
        m = rt.sample_mission(39)
        rc, out, err, _, _, diffs = rt.roundtrip(
            BIN, m, "ardupilot", ["--boot-no-space-s", "1.0"], FAST, workdir=self.tmp)
        self.assertEqual((rc, diffs), (0, []), err)
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, m, "ardupilot", ["--boot-no-space-s", "30"], FAST + ["--no-space-retry-ms", "0"],
            workdir=self.tmp)
        self.assertEqual(rc, 12, err)
        self.assertIn("MAV_MISSION_NO_SPACE", err)

    def test_silent_vehicle_times_out_within_bound(self):
        # Bound: heartbeat (<= 1 s) + (retries + 1) * timeout_ms = 1 + 3 * 0.3 s.
        m = rt.sample_mission(5)
        rc, out, err, dt, _, _ = rt.roundtrip(
            BIN, m, "px4", ["--silent"], ["--timeout-ms", "300", "--retries", "2"], workdir=self.tmp)
        self.assertEqual(rc, 11, err)
        self.assertLess(dt, 1.0 + 0.9 + 1.5)
        self.assertIn("timeout", err)

    def test_no_heartbeat(self):
        m = rt.sample_mission(5)
        rc, out, err, dt, _, _ = rt.roundtrip(
            BIN, m, "px4", ["--no-heartbeat"], ["--heartbeat-timeout-ms", "800"], workdir=self.tmp)
        self.assertEqual(rc, 10, err)
        self.assertLess(dt, 0.8 + 1.5)
        self.assertIn("HEARTBEAT", err)

    def test_nack_exits_with_its_name(self):
        cases = [("NO_SPACE", "-1"), ("UNSUPPORTED_FRAME", "3"), ("DENIED", "0")]
        for name, at in cases:
            with self.subTest(nack=name):
                rc, out, err, _, _, _ = rt.roundtrip(
                    BIN, rt.sample_mission(8), "px4", ["--nack", name, "--nack-at", at], FAST,
                    workdir=self.tmp)
                self.assertEqual(rc, 12, err)
                self.assertIn("MAV_MISSION_" + name, err)
                self.assertEqual(len(err.strip().splitlines()), 1, err)

    def test_too_many_items_is_no_space(self):
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, rt.sample_mission(30), "ardupilot", ["--max-items", "10"], FAST, workdir=self.tmp)
        self.assertEqual(rc, 12, err)
        self.assertIn("NO_SPACE", err)

    def test_verification_mismatch(self):
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, rt.sample_mission(8), "px4", ["--corrupt-readback", "4"], FAST, workdir=self.tmp)
        self.assertEqual(rc, 13, err)
        self.assertIn("item 4", err)

    def test_terrain_frame_refused_for_px4(self):
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, rt.sample_mission(5, frame=10), "px4", [], FAST, workdir=self.tmp)
        self.assertEqual(rc, 2, err)
        self.assertIn("PX4", err)
        # ... and accepted by ArduPilot (frame 11 on the wire, 10 on read-back).
        rc, out, err, _, stored, diffs = rt.roundtrip(
            BIN, rt.sample_mission(5, frame=10), "ardupilot", [], FAST, workdir=self.tmp)
        self.assertEqual((rc, diffs), (0, []), err)

    def test_signing(self):
        key = os.path.join(self.tmp, "key.txt")
        with open(key, "w") as f:
            f.write("correct horse battery staple\n")
        wrong = os.path.join(self.tmp, "wrong.txt")
        with open(wrong, "w") as f:
            f.write("00" * 32 + "\n")
        m = rt.sample_mission(10)
        rc, out, err, _, stored, diffs = rt.roundtrip(
            BIN, m, "ardupilot", ["--require-signing", key], FAST + ["--signing-key", key],
            fence=True, rally=True, workdir=self.tmp)
        self.assertEqual((rc, diffs), (0, []), err)
        # Unsigned GCS: the vehicle drops everything we send; its heartbeats arrive signed, so
        # the timeout says that it probably requires --signing-key.
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, m, "ardupilot", ["--require-signing", key], FAST + ["--retries", "1"],
            workdir=self.tmp)
        self.assertEqual(rc, 11, err)
        self.assertIn("the vehicle signs its messages", err)
        self.assertIn("probably requires --signing-key", err)
        # Wrong key: we reject the vehicle's heartbeats.
        rc, out, err, _, _, _ = rt.roundtrip(
            BIN, m, "ardupilot", ["--require-signing", key],
            ["--signing-key", wrong, "--heartbeat-timeout-ms", "1500"], workdir=self.tmp)
        self.assertEqual(rc, 10, err)

    def test_udpin_and_download(self):
        port = free_udp_port()
        mj = os.path.join(self.tmp, "m.json")
        out_json = os.path.join(self.tmp, "back.json")
        m = rt.sample_mission(12)
        with open(mj, "w") as f:
            json.dump(m, f)
        with rt.FakeVehicle(["--autopilot", "px4"], listen=False,
                            connect="udpout:127.0.0.1:%d" % port):
            rc, out, err, _ = rt.run_riskroute(
                BIN, ["upload", "--connect", "udpin:127.0.0.1:%d" % port, "--mission-json", mj,
                      "--fence", "--rally", "--clear"] + FAST)
            self.assertEqual(rc, 0, err)
            rc, out, err, _ = rt.run_riskroute(
                BIN, ["download", "--connect", "udpin:127.0.0.1:%d" % port, "--out", out_json] + FAST)
            self.assertEqual(rc, 0, err)
            out_plan = os.path.join(self.tmp, "back.plan")
            rc, out, err, _ = rt.run_riskroute(
                BIN, ["download", "--connect", "udpin:127.0.0.1:%d" % port, "--out", out_plan] + FAST)
            self.assertEqual(rc, 0, err)
        # The downloaded .plan uploads again (read by export::plan_file) and verifies.
        with rt.FakeVehicle(["--autopilot", "px4"]) as v:
            rc, out, err, _ = rt.run_riskroute(
                BIN, ["upload", "--connect", "udpout:127.0.0.1:%d" % v.port, "--plan", out_plan,
                      "--fence", "--rally"] + FAST)
            self.assertEqual(rc, 0, err)
            self.assertIn("verified", out)
        with open(out_json) as f:
            back = json.load(f)
        self.assertEqual(len(back["items"]), len(m["items"]))
        self.assertEqual(len(back["fence"]), 2)
        self.assertEqual(len(back["rally"]), 1)
        for a, b in zip(back["items"], m["items"]):
            self.assertEqual(a["command"], b["command"])
            self.assertAlmostEqual(a["lat_deg"], b["lat_deg"], places=7)
            self.assertAlmostEqual(a["alt_m"], b["alt_m"], places=2)

    def test_unsafe_mission_is_refused_without_io(self):
        # The safety checker runs before anything is sent: a ceiling violation is exit 4.
        bad = os.path.join(self.tmp, "bad.json")
        m = rt.sample_mission(5)
        m["items"][2]["alt_m"] = 500.0  # above the ceiling
        with open(bad, "w") as f:
            json.dump(m, f)
        t0 = time.monotonic()
        rc, out, err, _ = rt.run_riskroute(BIN, ["upload", "--connect", "udpout:127.0.0.1:9", "--mission-json", bad])
        self.assertEqual(rc, 4, err)
        self.assertIn("ceiling", err)
        self.assertLess(time.monotonic() - t0, 2.0)

    def test_bad_input_exits_2_without_io(self):
        t0 = time.monotonic()
        bad = os.path.join(self.tmp, "junk.plan")
        with open(bad, "w") as f:
            f.write("{not a plan")
        rc, out, err, _ = rt.run_riskroute(BIN, ["upload", "--connect", "udpout:127.0.0.1:9", "--plan", bad])
        self.assertEqual(rc, 2, err)
        self.assertIn("junk.plan", err)
        self.assertLess(time.monotonic() - t0, 2.0)


if __name__ == "__main__":
    unittest.main()
