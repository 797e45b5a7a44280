#!/usr/bin/env python3
"""A pymavlink fake vehicle for testing `riskroute upload` on loopback.

MAVLink 2 only. Emulates the vehicle side of the mission protocol (mission, fence, rally:
upload, download, clear) with ArduPilot or PX4 conventions:

  ArduPilot  requests items with the legacy MISSION_REQUEST (40); seq 0 is home and is replaced
             by the vehicle's own home on read-back; a wrong seq gets ACK INVALID_SEQUENCE and the
             upload goes on, an item from another GCS DENIED; any item while it is not receiving
             that mission type gets ACK ERROR (GCS_Common.cpp handle_mission_item), so a re-sent
             last item after a lost ACCEPTED is answered ERROR; a download while receiving is
             DENIED; 8 s without an item cancels (ACK OPERATION_CANCELLED); more than
             --max-items gets NO_SPACE, and so does every COUNT in the first --boot-no-space-s
             seconds (what ArduCopter SITL did right after boot).
  PX4        requests with MISSION_REQUEST_INT; no home item; a wrong seq is ignored; 5 s without
             an item drops the transfer; a duplicate last item after completion is re-ACKed.

Both store every item through the autopilot's storage model (store_ardupilot / store_px4 below,
the same rules as riskroute's src/link/storage/{ardupilot,px4}.rs, taken from AP_Mission.cpp,
MissionItemProtocol_{Fence,Rally}.cpp and PX4's mavlink_mission.cpp): an item the autopilot
refuses is NACKed with its MAV_MISSION_RESULT and ends the upload; the read-back returns what the
autopilot returns (ArduPilot: non-INT frames, altitude in whole centimetres, NAV_WAYPOINT keeps
only its hold time, NAV_LAND param4 as +-1, rally altitude in whole metres; PX4: yaw through
radians and wrap_2pi, fence and rally frames GLOBAL_INT, NAV_TAKEOFF's pitch dropped).

Fault injection (seeded with --seed): --drop-in/--drop-out percent, --duplicate percent (outgoing
sent twice), --reorder percent (an outgoing message is held back and sent after the next one, or
after 50 ms), --delay-ms (every outgoing message), --silent (heartbeats only, never answers the
mission protocol), --no-heartbeat, --nack RESULT --nack-at SEQ (-1 = answer the COUNT),
--lose-final-acks N (the final ACCEPTED of the first N uploads is not sent), --silent-after-accept
(nothing answered once an upload was accepted), --boot-no-space-s S,
--require-signing KEYFILE (64 hex chars or a passphrase hashed with SHA-256, like MAVProxy),
--corrupt-readback SEQ (read-back of mission item SEQ differs, to test verification).

--chaos (seeded with --seed, rates scaled by --chaos-scale, single rates overridden with
--chaos-rates name=percent,...) turns it into an adversarial vehicle that mixes, per message:
loss both ways, duplication, delays that reorder, requests for a wrong seq and for seqs beyond
the count, early MISSION_ACK ACCEPTED before it has every item, ACKs (any result) for another
mission type, a second system (sysid --chaos-sysid, default sysid+1) that heartbeats right after
us and sends bogus mission messages to the GCS, the same from another component of our system,
and corrupted frames on the socket (random datagrams, bit-flipped copies of real frames, garbage
prepended to a real frame, truncated frames). It stays a *correct* vehicle in what it stores:
the store only ever holds an upload it completed, exactly as received, and its final ACCEPTED is
only sent with every item in hand (early ACKs are extra, never a state change). Counts of every
injected event are printed to stderr as JSON on exit ("fake_vehicle: {...}").

Every accepted upload (and clear) is written to --store FILE.json as
{"autopilot": ..., "mission": [items], "fence": [...], "rally": [...], "readback": {"mission":
[...], ...}} with the items exactly as received (x/y in degE7) and what the read-back returns. The process exits by itself after --lifetime seconds. When bound it
prints "READY <port>" on stdout (use --listen 127.0.0.1:0 for a free port).
"""
import argparse
import hashlib
import json
import math
import os
import random
import signal
import struct
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink

TYPES = {0: "mission", 1: "fence", 2: "rally"}
RESULTS = {
    "ACCEPTED": 0, "ERROR": 1, "UNSUPPORTED_FRAME": 2, "UNSUPPORTED": 3, "NO_SPACE": 4,
    "INVALID": 5, "INVALID_PARAM1": 6, "INVALID_PARAM2": 7, "INVALID_PARAM3": 8,
    "INVALID_PARAM4": 9, "INVALID_PARAM5_X": 10, "INVALID_PARAM6_Y": 11, "INVALID_PARAM7": 12,
    "INVALID_SEQUENCE": 13, "DENIED": 14, "OPERATION_CANCELLED": 15,
}


# Chaos rates, percent. "per out" = per outgoing protocol message, "per item" = per accepted
# (non-final) item, "per in" = per incoming mission message.
CHAOS_RATES = {
    "drop_in": 5.0,         # per in: incoming message ignored
    "drop_out": 5.0,        # per out: not sent
    "duplicate": 5.0,       # per out: sent twice
    "delay": 10.0,          # per out: held back 1-40 ms (later messages overtake it)
    "wrong_seq": 3.0,       # per out request: an extra request for another seq < count
    "beyond": 2.0,          # per out request: an extra request for seq >= count (or 65535)
    "early_ack": 0.25,      # per item: ACK ACCEPTED although items are still missing
    "other_type_ack": 3.0,  # per in: ACK (any result) for another mission type
    "second_sys": 3.0,      # per in: bogus mission message from the second system
    "other_comp": 2.0,      # per in: bogus mission message from another component of ours
    "garbage": 2.0,         # per out: a random datagram
    "bitflip": 2.0,         # per out: the frame sent with one bit flipped (so: lost)
    "prefix": 2.0,          # per out: random bytes prepended to the frame in one datagram
    "truncate": 1.0,        # per out: only a prefix of the frame is sent (so: lost)
}


# ---- storage models (keep in step with src/link/storage/{ardupilot,px4}.rs) ----

def f32(v):
    """v rounded to a 32-bit float, like every float field of a MAVLink message."""
    return struct.unpack("<f", struct.pack("<f", v))[0]


class Refused(Exception):
    """The autopilot refuses the item with MAV_MISSION_RESULT `result`."""

    def __init__(self, result, why):
        super().__init__(why)
        self.result = result


F32_EPSILON = 2.0 ** -23
FENCE_POLY = (5001, 5002)
FENCE_CIRCLE = (5003, 5004)


def trunc_to(v, top):
    """C's float -> uint16_t / uint8_t for the values a GCS sends (truncation, clamped)."""
    return float(max(0, min(top, math.trunc(v))))


def ap_sanity_check_params(it):
    """AP_Mission::sanity_check_params: NaN only in param4 of WAYPOINT/LAND/TAKEOFF/VTOL_TAKEOFF
    (and param3 of VTOL_LAND); infinity never."""
    nan_ok = {16: (3,), 21: (3,), 22: (3,), 84: (3,), 85: (2, 3)}.get(it["command"], ())
    for k, p in enumerate(it["params"]):
        if math.isinf(p) or (math.isnan(p) and k not in nan_ok):
            raise Refused(RESULTS["INVALID_PARAM1"] + k, "sanity_check_params param%d" % (k + 1))


def ap_check_lat_lng(it):
    if abs(it["x"]) > 900000000:
        raise Refused(RESULTS["INVALID_PARAM5_X"], "check_lat")
    if abs(it["y"]) > 1800000000:
        raise Refused(RESULTS["INVALID_PARAM6_Y"], "check_lng")


def store_ardupilot(it, mtype):
    """What ArduCopter returns on read-back for item `it` of list `mtype` (AP_Mission.cpp
    mavlink_int_to_mission_cmd / mission_cmd_to_mavlink_int; MissionItemProtocol_Fence.cpp;
    MissionItemProtocol_Rally.cpp). Raises Refused."""
    r = dict(it)
    r["params"] = [0.0, 0.0, 0.0, 0.0]
    r["current"] = 0
    if mtype == 1:
        if it["frame"] not in (0, 3, 5, 6, 10, 11):
            raise Refused(RESULTS["UNSUPPORTED_FRAME"], "fence frame")
        p1 = it["params"][0]
        if not math.isfinite(p1):
            raise Refused(RESULTS["INVALID_PARAM1"], "fence param1 not finite")
        if it["command"] in FENCE_POLY:
            if not 0.0 <= p1 <= 255.0:
                raise Refused(RESULTS["INVALID_PARAM1"], "vertex count")
            r["params"][0] = float(math.trunc(p1))
        elif it["command"] in FENCE_CIRCLE:
            r["params"][0] = p1
        elif it["command"] != 5000:
            raise Refused(RESULTS["UNSUPPORTED"], "fence command")
        r.update(frame=0, autocontinue=0, z=0.0)
        return r
    if mtype == 2:
        if it["command"] != 5100:
            raise Refused(RESULTS["UNSUPPORTED"], "rally command")
        if it["frame"] not in (3, 6):
            raise Refused(RESULTS["UNSUPPORTED_FRAME"], "rally frame")
        ap_check_lat_lng(it)
        if not -32768.0 <= it["z"] <= 32767.0:
            raise Refused(RESULTS["INVALID_PARAM7"], "rally altitude")
        r.update(frame=3, autocontinue=0, z=float(math.trunc(it["z"])))
        return r
    r["autocontinue"] = 1
    if it["seq"] == 0:  # read_cmd_from_storage(0): the vehicle's own home (filled in by caller)
        r["frame"] = 0
        return r
    ap_sanity_check_params(it)
    p, c = it["params"], it["command"]
    if c in (16, 22):
        r["params"][0] = trunc_to(p[0], 65535)
    elif c == 21:
        r["params"][0] = trunc_to(p[0], 65535)
        r["params"][3] = -1.0 if p[3] <= -F32_EPSILON else 1.0
    elif c == 20:
        pass
    elif c == 178:
        r["params"][:3] = [trunc_to(p[0], 255), p[1], p[2]]
    else:
        return dict(it)  # not modelled: kept as sent
    if c in (20, 178):  # not stored_in_location: zero-initialised frame / x / y / z
        r.update(frame=0, x=0, y=0, z=0.0)
        return r
    ap_check_lat_lng(it)
    z = it["z"]
    if math.isnan(z) or abs(z) >= 83000.0:
        raise Refused(RESULTS["INVALID_PARAM7"], "altitude")
    frame = {0: 0, 2: 0, 5: 0, 3: 3, 6: 3, 10: 10, 11: 10}.get(it["frame"])
    if frame is None:
        raise Refused(RESULTS["UNSUPPORTED_FRAME"], "frame %d" % it["frame"])
    alt_cm = int(f32(z * 100.0))  # int32_t alt = packet.z * 100.0f (truncated)
    r["z"] = f32(float(alt_cm) * f32(0.01)) if frame == 10 else f32(alt_cm / 100.0)
    r["frame"] = frame
    return r


def px4_yaw_deg(deg):
    """math::degrees(wrap_2pi(math::radians(deg))) in float, as PX4 stores a yaw."""
    if math.isnan(deg):
        return deg
    pi = f32(math.pi)
    rad = f32(deg * f32(pi / 180.0))
    two_pi = f32(2.0 * pi)
    if not 0.0 <= rad < two_pi:
        rad = f32(rad - f32(two_pi * math.floor(f32(rad * f32(1.0 / two_pi)))))
    return f32(rad * f32(180.0 / pi))


def store_px4(it, mtype):
    """What PX4 returns on read-back (mavlink_mission.cpp parse_mavlink_mission_item /
    format_mavlink_mission_item, int mode). Raises Refused."""
    r = dict(it)
    r["current"] = 0
    c, p = it["command"], it["params"]
    if mtype == 0 and it["frame"] == 2:
        if c in (20, 178):
            r["x"], r["y"] = int(f32(it["x"])), int(f32(it["y"]))
            return r
        return dict(it)  # not modelled
    if it["frame"] not in (0, 3, 5, 6):
        raise Refused(RESULTS["UNSUPPORTED_FRAME"], "frame %d" % it["frame"])
    r["frame"] = 6 if it["frame"] in (3, 6) else 5
    back = [0.0, 0.0, 0.0, 0.0]
    if mtype == 0 and c == 16:
        back = [p[0], p[1], 0.0, px4_yaw_deg(p[3])]
    elif mtype == 0 and c == 21:
        back = [0.0, trunc_to(p[1], 255), 0.0, px4_yaw_deg(p[3])]
    elif mtype == 0 and c == 22:
        back = [0.0, 0.0, 0.0, px4_yaw_deg(p[3])]
    elif mtype == 1 and c in FENCE_POLY:
        back[0] = float(max(0, min(65535, int(f32(p[0] + 0.5)))))
        r["frame"] = 5
    elif mtype == 1 and c in FENCE_CIRCLE:
        back[0] = p[0]
        r["frame"] = 5
    elif (mtype == 1 and c == 5000) or (mtype == 2 and c == 5100):
        r["frame"] = 5
    elif mtype == 0:
        return dict(it)  # not modelled
    else:
        raise Refused(RESULTS["UNSUPPORTED"], "command %d" % c)
    r["params"] = back
    return r


def load_key(path):
    text = open(path).read().strip()
    if len(text) == 64 and all(c in "0123456789abcdefABCDEF" for c in text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode()).digest()


class Vehicle:
    def __init__(self, a):
        self.a = a
        self.ap = a.autopilot == "ardupilot"
        self.rng = random.Random(a.seed)
        if a.listen:
            addr = "udpin:" + a.listen
        else:
            addr = a.connect
        self.conn = mavutil.mavlink_connection(
            addr, source_system=a.sysid, source_component=a.compid, dialect="common")
        self.conn.mav.robust_parsing = True
        if a.require_signing:
            self.conn.setup_signing(load_key(a.require_signing), sign_outgoing=True,
                                    allow_unsigned_callback=None, link_id=0)
        self.resend = (a.resend_ms if a.resend_ms is not None else (1000 if self.ap else 250)) / 1000.0
        self.stored = {0: [], 1: [], 2: []}  # exactly as received
        self.back = {0: [], 1: [], 2: []}  # what the read-back returns (the storage model)
        self.store_model = store_ardupilot if self.ap else store_px4
        self.started = time.monotonic()
        self.lost_acks = 0
        self.rx = None  # dict(type, count, items, back, partner, last_req, last_progress)
        self.last_done = None
        self.out = []  # (release_time, msg)
        self.held = None  # (held_since, msg) for reordering
        self.home = (473977000, 85456000, 490.0)
        self.stats = {"in": 0, "dropped_in": 0, "out": 0, "dropped_out": 0, "bad": 0,
                      "accepted_uploads": 0}
        self.chaos = None
        if a.chaos:
            self.chaos = {k: v * a.chaos_scale for k, v in CHAOS_RATES.items()}
            for kv in filter(None, (a.chaos_rates or "").split(",")):
                k, v = kv.split("=")
                if k not in CHAOS_RATES:
                    raise SystemExit("unknown chaos rate %r (known: %s)" % (k, ", ".join(CHAOS_RATES)))
                self.chaos[k] = float(v)
            for k in CHAOS_RATES:
                self.stats["chaos_" + k] = 0
            sysid2 = a.chaos_sysid if a.chaos_sysid is not None else (a.sysid % 250) + 1
            # Encoders that share our socket but claim another system / component.
            self.mav2 = mavlink.MAVLink(self.conn, srcSystem=sysid2, srcComponent=1)
            self.mav2.robust_parsing = True
            self.mavc = mavlink.MAVLink(self.conn, srcSystem=a.sysid, srcComponent=(a.compid % 250) + 5)

    # ---- chaos ----
    def roll(self, name):
        """True with the chaos rate `name` (never without --chaos); counts the event."""
        if self.chaos is None or self.rng.uniform(0, 100) >= self.chaos[name]:
            return False
        self.stats["chaos_" + name] += 1
        return True

    def bogus_mission_message(self, target):
        """A random mission-protocol message addressed to `target` (the GCS)."""
        r = self.rng
        ts, tc = target
        mtype = r.choice([0, 1, 2, 255])
        k = r.randrange(6)
        if k == 0:
            return mavlink.MAVLink_mission_request_int_message(ts, tc, r.randrange(0, 400), mtype)
        if k == 1:
            return mavlink.MAVLink_mission_request_message(ts, tc, r.randrange(0, 400), mtype)
        if k == 2:
            return mavlink.MAVLink_mission_ack_message(ts, tc, r.choice([0, 0, r.randrange(16)]), mtype)
        if k == 3:
            return mavlink.MAVLink_mission_count_message(ts, tc, r.randrange(0, 400), mtype)
        if k == 4:
            return mavlink.MAVLink_mission_item_int_message(
                ts, tc, r.randrange(0, 400), 6, 16, 0, 1, 0, 0, 0, 0,
                r.randrange(-900000000, 900000000), r.randrange(-1800000000, 1800000000),
                r.uniform(0, 500), mtype)
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, mavlink.MAV_STATE_ACTIVE, 3)

    def chaos_on_incoming(self, src, mtype):
        """Adversarial extras triggered by an incoming mission message from `src`."""
        if self.roll("other_type_ack"):
            other = self.rng.choice([t for t in (0, 1, 2) if t != mtype])
            self.send(mavlink.MAVLink_mission_ack_message(
                src[0], src[1], self.rng.choice([0, self.rng.randrange(16)]), other))
        if self.roll("second_sys"):
            self.write_as(self.mav2, self.bogus_mission_message(src))
        if self.roll("other_comp"):
            self.write_as(self.mavc, self.bogus_mission_message(src))

    def write_as(self, encoder, msg):
        try:
            encoder.send(msg)
        except OSError:
            pass

    def write_raw(self, buf):
        try:
            self.conn.write(bytes(buf))
        except OSError:
            pass

    def garbage(self):
        r = self.rng
        n = r.randrange(1, 300)
        buf = bytearray(r.getrandbits(8) for _ in range(n))
        if r.random() < 0.5:
            buf[0] = 0xFD  # looks like the start of a MAVLink 2 frame
            if n > 1 and r.random() < 0.5:
                buf[1] = 255  # ... that claims a long payload
        return buf

    # ---- output with faults ----
    def send(self, msg):
        a = self.a
        copies = 2 if self.rng.uniform(0, 100) < a.duplicate else 1
        if self.roll("duplicate"):
            copies += 1
        for _ in range(copies):
            if self.rng.uniform(0, 100) < a.drop_out:
                self.stats["dropped_out"] += 1
                continue
            if self.roll("drop_out"):
                self.stats["dropped_out"] += 1
                continue
            delay = a.delay_ms / 1000.0
            if self.roll("delay"):
                delay += self.rng.uniform(0.001, 0.040)
            self.out.append((time.monotonic() + delay, msg))

    def flush(self):
        now = time.monotonic()
        due = [m for (t, m) in self.out if t <= now]
        self.out = [(t, m) for (t, m) in self.out if t > now]
        for m in due:
            if self.held is None and self.rng.uniform(0, 100) < self.a.reorder:
                self.held = (now, m)
                continue
            self._write(m)
            if self.held is not None:
                self._write(self.held[1])
                self.held = None
        if self.held is not None and now - self.held[0] > 0.05:
            self._write(self.held[1])
            self.held = None

    def _write(self, m):
        self.stats["out"] += 1
        if self.chaos is not None:
            if self.roll("garbage"):
                self.write_raw(self.garbage())
            damage = [k for k in ("bitflip", "prefix", "truncate") if self.roll(k)]
            if damage:
                buf = bytearray(m.pack(self.conn.mav))
                self.conn.mav.seq = (self.conn.mav.seq + 1) % 256
                if "bitflip" in damage:
                    bit = self.rng.randrange(8, len(buf) * 8)  # not in the magic byte
                    buf[bit // 8] ^= 1 << (bit % 8)
                if "truncate" in damage:
                    buf = buf[:self.rng.randrange(1, len(buf))]
                if "prefix" in damage:
                    buf = self.garbage() + buf
                self.write_raw(buf)
                return
        try:
            self.conn.mav.send(m)
        except OSError:
            pass  # no peer yet (udpin before the first packet)

    # ---- helpers ----
    def ack(self, to, mtype, result):
        self.send(mavlink.MAVLink_mission_ack_message(to[0], to[1], result, mtype))

    def request(self, to, mtype, seq):
        rx = self.rx
        if rx is not None:
            if self.roll("wrong_seq"):
                self._request(to, mtype, self.rng.randrange(rx["count"]))
            if self.roll("beyond"):
                self._request(to, mtype, self.rng.choice(
                    [rx["count"], rx["count"] + self.rng.randrange(1, 10), 65535]))
        self._request(to, mtype, seq)

    def _request(self, to, mtype, seq):
        if self.ap:
            self.send(mavlink.MAVLink_mission_request_message(to[0], to[1], seq, mtype))
        else:
            self.send(mavlink.MAVLink_mission_request_int_message(to[0], to[1], seq, mtype))

    def save(self):
        if not self.a.store:
            return
        doc = {"autopilot": self.a.autopilot, "readback": {}}
        for t, name in TYPES.items():
            doc[name] = self.stored[t]
            doc["readback"][name] = self.back[t]
        tmp = self.a.store + ".tmp"
        with open(tmp, "w") as f:
            json.dump(doc, f, indent=1)
        os.replace(tmp, self.a.store)

    def readback(self, mtype, it):
        r = dict(it)
        if mtype == 0 and r["seq"] == self.a.corrupt_readback:
            r["y"] += 1
        return r

    def receiving(self, mtype):
        return self.rx is not None and self.rx["type"] == mtype

    # ---- protocol ----
    def on_count(self, src, m):
        mtype = m.mission_type
        if self.rx and self.rx["partner"] != src:
            self.ack(src, mtype, 14 if self.ap else 1)
            return
        if self.a.nack and self.a.nack_at < 0:
            self.ack(src, mtype, RESULTS[self.a.nack])
            return
        booting = time.monotonic() - self.started < self.a.boot_no_space_s
        if m.count > self.a.max_items or booting:
            self.rx = None
            self.ack(src, mtype, 4)
            return
        if m.count == 0:
            self.rx = None
            self.stored[mtype] = []
            self.back[mtype] = []
            self.save()
            self.ack(src, mtype, 0)
            return
        now = time.monotonic()
        self.last_done = None
        self.rx = dict(type=mtype, count=m.count, items=[], back=[], partner=src, last_req=now,
                       last_progress=now)
        self.request(src, mtype, 0)

    def on_item(self, src, m, is_int):
        mtype = m.mission_type
        if is_int:
            x, y = m.x, m.y
        elif m.frame in (0, 3, 5, 6, 10, 11):
            x, y = int(round(m.x * 1e7)), int(round(m.y * 1e7))
        else:
            x, y = int(m.x), int(m.y)
        it = dict(seq=m.seq, frame=m.frame, command=m.command, current=m.current,
                  autocontinue=m.autocontinue,
                  params=[m.param1, m.param2, m.param3, m.param4], x=x, y=y, z=m.z)
        rx = self.rx
        if not self.receiving(mtype):
            if self.ap:
                # GCS_MAVLINK::handle_mission_item: if (!prot->receiving) ... MAV_MISSION_ERROR
                self.ack(src, mtype, RESULTS["ERROR"])
                return
            ld = self.last_done
            if ld and ld[0] == mtype and m.seq + 1 == ld[1] and ld[2] == src:
                self.ack(src, mtype, 0)
            return
        expected = len(rx["items"])
        if m.seq != expected:
            if self.ap:
                self.ack(src, mtype, 13)
            return
        if rx["partner"] != src:
            if self.ap:
                self.ack(src, mtype, RESULTS["DENIED"])
            return
        if self.a.nack and self.a.nack_at == m.seq:
            self.rx = None
            self.ack(src, mtype, RESULTS[self.a.nack])
            return
        try:
            back = self.store_model(it, mtype)
        except Refused as e:
            self.stats["refused"] = self.stats.get("refused", 0) + 1
            self.rx = None
            self.ack(src, mtype, e.result)
            return
        if self.ap and mtype == 0 and m.seq == 0:
            back["x"], back["y"], back["z"] = self.home
        rx["items"].append(it)
        rx["back"].append(back)
        now = time.monotonic()
        rx["last_progress"] = rx["last_req"] = now
        if len(rx["items"]) == rx["count"]:
            # The final ACCEPTED below is only ever sent with every item in hand.
            assert [i["seq"] for i in rx["items"]] == list(range(rx["count"]))
            self.stats["accepted_uploads"] += 1
            self.stored[mtype] = rx["items"]
            self.back[mtype] = rx["back"]
            self.rx = None
            self.last_done = (mtype, m.seq + 1, src)
            self.save()
            if self.lost_acks < self.a.lose_final_acks:
                self.lost_acks += 1  # the final ACCEPTED is lost on the way to the GCS
                return
            self.ack(src, mtype, 0)
            return
        if self.roll("early_ack"):
            self.ack(src, mtype, 0)  # adversarial: "accepted" with items still missing
        self.request(src, mtype, len(rx["items"]))

    def on_request(self, src, m, is_int):
        mtype = m.mission_type
        if self.ap and self.receiving(mtype):
            self.ack(src, mtype, RESULTS["DENIED"])  # MissionItemProtocol: no read while receiving
            return
        items = self.back.get(mtype, [])
        if m.seq >= len(items):
            self.ack(src, mtype, 13)
            return
        r = self.readback(mtype, items[m.seq])
        p = r["params"]
        if is_int:
            self.send(mavlink.MAVLink_mission_item_int_message(
                src[0], src[1], r["seq"], r["frame"], r["command"], r["current"],
                r["autocontinue"], p[0], p[1], p[2], p[3], r["x"], r["y"], r["z"], mtype))
        else:
            self.send(mavlink.MAVLink_mission_item_message(
                src[0], src[1], r["seq"], r["frame"], r["command"], r["current"],
                r["autocontinue"], p[0], p[1], p[2], p[3], r["x"] / 1e7, r["y"] / 1e7, r["z"],
                mtype))

    def handle(self, m):
        t = m.get_type()
        if t == "BAD_DATA":
            self.stats["bad"] += 1
            return
        self.stats["in"] += 1
        if self.rng.uniform(0, 100) < self.a.drop_in or (
                t.startswith("MISSION_") and self.roll("drop_in")):
            self.stats["dropped_in"] += 1
            return
        src = (m.get_srcSystem(), m.get_srcComponent())
        if self.chaos is not None and t.startswith("MISSION_"):
            self.chaos_on_incoming(src, getattr(m, "mission_type", 0))
        if t == "COMMAND_LONG" and m.target_system == self.a.sysid:
            if m.command == 520 or (m.command == 512 and int(m.param1) == 148):
                self.send(mavlink.MAVLink_command_ack_message(m.command, 0))
                caps = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
                        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                        | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                        | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
                self.send(mavlink.MAVLink_autopilot_version_message(
                    caps, 0x04050000, 0, 0, 0, b"\0" * 8, b"\0" * 8, b"\0" * 8, 0, 0, 1))
            return
        if self.a.silent or (self.a.silent_after_accept and self.stats["accepted_uploads"]):
            return
        if not t.startswith("MISSION_") or getattr(m, "target_system", self.a.sysid) not in (0, self.a.sysid):
            return
        if t == "MISSION_COUNT":
            self.on_count(src, m)
        elif t == "MISSION_ITEM_INT":
            self.on_item(src, m, True)
        elif t == "MISSION_ITEM":
            self.on_item(src, m, False)
        elif t == "MISSION_REQUEST_LIST":
            if self.ap and self.receiving(m.mission_type):
                self.ack(src, m.mission_type, RESULTS["DENIED"])
                return
            n = len(self.back.get(m.mission_type, []))
            self.send(mavlink.MAVLink_mission_count_message(src[0], src[1], n, m.mission_type))
        elif t == "MISSION_REQUEST_INT":
            self.on_request(src, m, True)
        elif t == "MISSION_REQUEST":
            self.on_request(src, m, False)
        elif t == "MISSION_CLEAR_ALL":
            if m.mission_type == 255:
                self.stored = {0: [], 1: [], 2: []}
                self.back = {0: [], 1: [], 2: []}
            else:
                self.stored[m.mission_type] = []
                self.back[m.mission_type] = []
            self.save()
            self.ack(src, m.mission_type, 0)
        elif t == "MISSION_ACK":
            if m.type == 15:
                self.rx = None

    def timers(self):
        rx = self.rx
        if rx is None:
            return
        now = time.monotonic()
        limit = 8.0 if self.ap else 5.0
        if now - rx["last_progress"] >= limit:
            self.rx = None
            if self.ap:
                self.ack(rx["partner"], rx["type"], 15)
            return
        if now - rx["last_req"] >= self.resend:
            rx["last_req"] = now
            self.request(rx["partner"], rx["type"], len(rx["items"]))

    def run(self):
        a = self.a
        if a.listen:
            port = self.conn.port.getsockname()[1]
            print("READY %d" % port, flush=True)
        else:
            print("READY", flush=True)
        signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
        end = time.monotonic() + a.lifetime
        try:
            self.loop(end)
        finally:
            self.flush()
            sys.stderr.write("fake_vehicle: %s\n" % json.dumps(self.stats))
            sys.stderr.flush()

    def loop(self, end):
        a = self.a
        next_hb = 0.0
        autopilot = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA if self.ap else mavlink.MAV_AUTOPILOT_PX4
        had_peer = False
        while time.monotonic() < end:
            now = time.monotonic()
            # udpin: the heartbeat sent before the first packet reaches nobody; send one as soon
            # as we know the peer instead of up to 1 s later.
            peer = bool(getattr(self.conn, "clients", True))
            if peer and not had_peer:
                had_peer, next_hb = True, 0.0
            if now >= next_hb and not a.no_heartbeat:
                next_hb = now + 1.0
                # heartbeats bypass the fault injection so that the GCS can find us
                hb = mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_QUADROTOR, autopilot, 0, 0, mavlink.MAV_STATE_STANDBY, 3)
                try:
                    self.conn.mav.send(hb)
                except OSError:
                    pass
                if self.chaos is not None:
                    # A second vehicle, always right after ours (so that a GCS that takes the
                    # first autopilot HEARTBEAT still finds us first).
                    self.write_as(self.mav2, hb)
            m = self.conn.recv_match(blocking=True, timeout=0.002)
            while m is not None:
                self.handle(m)
                m = self.conn.recv_match(blocking=False)
            self.timers()
            self.flush()


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--listen", help="HOST:PORT to bind (udpin); port 0 picks a free one")
    g.add_argument("--connect", help="pymavlink address, e.g. udpout:127.0.0.1:14550")
    p.add_argument("--autopilot", choices=["ardupilot", "px4"], default="ardupilot")
    p.add_argument("--sysid", type=int, default=1)
    p.add_argument("--compid", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--drop-in", type=float, default=0.0, help="percent of incoming dropped")
    p.add_argument("--drop-out", type=float, default=0.0, help="percent of outgoing dropped")
    p.add_argument("--duplicate", type=float, default=0.0, help="percent of outgoing sent twice")
    p.add_argument("--reorder", type=float, default=0.0, help="percent of outgoing held back")
    p.add_argument("--delay-ms", type=float, default=0.0)
    p.add_argument("--resend-ms", type=float, default=None,
                   help="re-request period (default ArduPilot 1000, PX4 250)")
    p.add_argument("--silent", action="store_true")
    p.add_argument("--no-heartbeat", action="store_true")
    p.add_argument("--nack", choices=sorted(RESULTS), default=None)
    p.add_argument("--nack-at", type=int, default=-1)
    p.add_argument("--require-signing", metavar="KEYFILE")
    p.add_argument("--max-items", type=int, default=700)
    p.add_argument("--lose-final-acks", type=int, default=0, metavar="N",
                   help="drop the final ACCEPTED of the first N uploads")
    p.add_argument("--silent-after-accept", action="store_true",
                   help="answer nothing once an upload was accepted (the read-back fails)")
    p.add_argument("--boot-no-space-s", type=float, default=0.0, metavar="S",
                   help="answer every MISSION_COUNT with NO_SPACE for S seconds after start")
    p.add_argument("--corrupt-readback", type=int, default=-1, metavar="SEQ",
                   help="report mission item SEQ with its longitude off by 1e-7 deg")
    p.add_argument("--chaos", action="store_true", help="adversarial vehicle (see above)")
    p.add_argument("--chaos-scale", type=float, default=1.0, help="multiply every chaos rate")
    p.add_argument("--chaos-rates", metavar="NAME=PCT,...",
                   help="override chaos rates: " + ", ".join("%s=%g" % kv for kv in CHAOS_RATES.items()))
    p.add_argument("--chaos-sysid", type=int, default=None, help="the second system's id")
    p.add_argument("--store", metavar="FILE.json")
    p.add_argument("--lifetime", type=float, default=60.0)
    a = p.parse_args()
    if a.lifetime <= 0 or a.lifetime > 3600:
        p.error("--lifetime must be in (0, 3600]")
    Vehicle(a).run()


if __name__ == "__main__":
    main()
