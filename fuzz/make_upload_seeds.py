#!/usr/bin/env python3
"""Writes the seed inputs of the `upload` fuzz target into fuzz/seeds/upload/.

The byte layout is documented at the top of fuzz/fuzz_targets/upload.rs. Each seed is a short
transfer that reaches one of the interesting ends (success, NACK, protocol error, timeout,
cancel) so that libFuzzer starts from inputs that get deep into the machines.
"""
import os
import struct

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "seeds", "upload")

MISSION, FENCE, RALLY = 0, 1, 2
ARDUPILOT, PX4, GENERIC = 0, 1, 2


def header(download, ty, ap, n, timeout=1500, item=250, retries=5, ids=None, start=1000):
    b = bytes([int(download) | ty << 1 | ap << 3]) + struct.pack("<H", n)
    b += bytes([0]) + struct.pack("<H", timeout) + bytes([0]) + struct.pack("<H", item)
    b += bytes([retries])
    b += bytes([1]) + bytes(ids) if ids else bytes([0])
    return b + struct.pack("<I", start)


def op(kind, clock=0):
    return bytes([clock << 4 | kind])


HELP = op(10)          # what a helpful vehicle sends next
TICK_AT_DEADLINE = op(0, 4)
TARGET_TO_US = bytes([0])
OWN_TYPE = bytes([0])


def request(seq_sel=0, legacy=False, hdr=TARGET_TO_US, ty=OWN_TYPE):
    return op(2 if legacy else 1) + hdr + ty + bytes([seq_sel])


def ack(result, hdr=TARGET_TO_US, ty=OWN_TYPE):
    return op(3) + hdr + ty + bytes([result])


def item(legacy=False, seq_sel=0, bogus=0):
    return op(6 if legacy else 5) + TARGET_TO_US + OWN_TYPE + bytes([seq_sel, bogus])


SEEDS = {
    "up-mission-ardupilot-ok": header(False, MISSION, ARDUPILOT, 5) + HELP * 6,
    "up-fence-px4-noise-ok": header(False, FENCE, PX4, 4)
    + op(10, 1)
    + ack(0, ty=bytes([1]))                     # ACCEPTED for the mission type: ignored
    + op(1) + bytes([2, 2, 1]) + OWN_TYPE + bytes([0])  # request from system 2
    + TICK_AT_DEADLINE                          # item 0 re-sent
    + HELP * 3
    + request(1, legacy=True)                   # re-request of the previous item
    + op(7) + TARGET_TO_US + struct.pack("<H", 0)       # a HEARTBEAT
    + op(8) + TARGET_TO_US + struct.pack("<H", 44) + bytes([4, 3, 0, 255, 190])  # raw COUNT
    + HELP,
    "up-silent-vehicle": header(False, RALLY, GENERIC, 3, retries=2) + TICK_AT_DEADLINE * 4,
    "up-early-accepted": header(False, MISSION, PX4, 6) + HELP + HELP + ack(0),
    "up-nack-no-space": header(False, MISSION, ARDUPILOT, 8) + HELP + ack(4),
    "up-invalid-sequence-ardupilot": header(False, MISSION, ARDUPILOT, 3)
    + HELP + request(1) + ack(13) + HELP * 3,
    "up-cancel": header(False, FENCE, PX4, 10) + HELP * 4 + op(9),
    "up-zero-items": header(False, FENCE, PX4, 0) + HELP,
    "up-other-ids": header(False, MISSION, PX4, 3, ids=[200, 191, 5, 0]) + HELP * 4,
    "down-mission-ok": header(True, MISSION, PX4, 4) + HELP * 5,
    "down-rally-legacy-items": header(True, RALLY, ARDUPILOT, 3) + HELP
    + item(legacy=True) * 3,
    "down-out-of-order-and-ticks": header(True, MISSION, PX4, 5) + HELP
    + item(seq_sel=3, legacy=False) + TICK_AT_DEADLINE + HELP * 6,
    "down-nack": header(True, FENCE, PX4, 3) + HELP + HELP + ack(4),
    "down-empty": header(True, MISSION, ARDUPILOT, 0) + HELP,
}

os.makedirs(OUT, exist_ok=True)
for name, data in SEEDS.items():
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)
print("%d seeds in %s" % (len(SEEDS), OUT))
