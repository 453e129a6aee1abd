#!/usr/bin/env python3
"""The hostile-input campaign's fuzzer: random bytes and random *valid* MAVLink 2 frames
(every message of the common dialect, each field random: NaN, infinities, 1e38, random
integers and enums) sent to the ground-station ports of a running SITL.

    autopilot sim --instance 3 --takeoff 5 &
    target/pyenv/bin/python scripts/fuzz_gcs.py --instance 3 --count 300000

Then it checks that the autopilot still answers (PING, PARAM_REQUEST_READ) and reports what
it sent per port and kind, and how the vehicle moved meanwhile (LOCAL_POSITION_NED before and
after: a hover under fuzz from a system that may not command must not move; with --sysid 255
and SYSID_ENFORCE 0 the fuzz may legitimately fly the vehicle). Exit status 1 when the
autopilot stopped answering. Needs pymavlink (the test venv has it).
"""

from __future__ import annotations

import argparse
import math
import random
import socket
import struct
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

SPECIAL_FLOATS = [math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e38, 0.0, 1.0, -1.0, 21196.0]


def random_value(rng: random.Random, fmt: str, length: int):
    """A random value for one field of pymavlink's struct format character `fmt`."""
    if fmt == "c":  # char arrays are strings in pymavlink
        return bytes(rng.randrange(32, 127) for _ in range(rng.randrange(0, length + 1)))
    def one():
        if fmt in "fd":
            return rng.choice(SPECIAL_FLOATS) if rng.random() < 0.5 else rng.uniform(-1e6, 1e6)
        bits = struct.calcsize(fmt) * 8
        signed = fmt.islower()
        lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
        return rng.choice([lo, hi, 0, 1]) if rng.random() < 0.3 else rng.randint(lo, hi)
    return [one() for _ in range(length)] if length > 1 else one()


def random_message(rng: random.Random, classes, target_ours: bool):
    cls = rng.choice(classes)
    values = []
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    for name, fmt in zip(cls.fieldnames, cls.fieldtypes):
        length = lengths.get(name, 0)
        f = {"float": "f", "double": "d", "char": "c", "int8_t": "b", "uint8_t": "B", "int16_t": "h",
             "uint16_t": "H", "int32_t": "i", "uint32_t": "I", "int64_t": "q", "uint64_t": "Q",
             "uint8_t_mavlink_version": "B"}[fmt]  # fmt: skip
        v = random_value(rng, f, max(length, 1))
        if target_ours and name in ("target_system", "target") and not isinstance(v, list):
            v = 1
        if target_ours and name == "target_component" and not isinstance(v, list):
            v = rng.choice([0, 1])
        values.append(v)
    return cls(*values)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instance", type=int, default=3)
    ap.add_argument("--count", type=int, default=100_000, help="datagrams to send")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--sysid", type=int, default=77, help="system id of the fuzzed frames")
    ap.add_argument("--rate", type=float, default=20_000, help="datagrams per second at most")
    ap.add_argument(
        "--enforce",
        action="store_true",
        help="first set SYSID_ENFORCE 1 as system 255: then nothing of the fuzz may move the vehicle",
    )
    ap.add_argument(
        "--setup-signing",
        action="store_true",
        help="also fuzz SETUP_SIGNING (while signing is off anyone may set a key, as on PX4 and ArduPilot, "
        "and a random key locks every other client out: a finding of its own, not fuzzed by default)",
    )
    args = ap.parse_args()
    rng = random.Random(args.seed)
    ports = [18570 + args.instance, 14580 + args.instance]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.2)
    mav = mavlink.MAVLink(None, srcSystem=args.sysid, srcComponent=190)
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    classes = [c for c in mavlink.mavlink_map.values() if args.setup_signing or c.id != mavlink.MAVLINK_MSG_ID_SETUP_SIGNING]

    def probe():
        """The vehicle's position and whether it answers a PING."""
        pos, answered = None, False
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        for attempt in range(20):
            sock.sendto(gcs.ping_encode(attempt, 4242, 0, 0).pack(gcs), ("127.0.0.1", ports[1]))
            deadline = time.monotonic() + 0.2
            while time.monotonic() < deadline:
                try:
                    data = sock.recv(65536)
                except socket.timeout:
                    break
                for m in parser.parse_buffer(data) or []:
                    if m.get_type() == "PING" and m.seq == 4242:
                        answered = True
                    elif m.get_type() == "LOCAL_POSITION_NED":
                        pos = (m.x, m.y, m.z)
            if answered and pos is not None:
                break
        return pos, answered

    if args.enforce:
        for _ in range(3):
            sock.sendto(gcs.param_set_encode(1, 1, b"SYSID_ENFORCE", 1, mavlink.MAV_PARAM_TYPE_REAL32).pack(gcs), ("127.0.0.1", ports[1]))
            time.sleep(0.1)
    before, alive = probe()
    if not alive:
        print(f"no answer from instance {args.instance} before the fuzz: is `autopilot sim --instance {args.instance}` running?")
        return 1
    kinds = {"random bytes": 0, "valid frame": 0, "valid frame for us": 0}
    sent = {p: 0 for p in ports}
    start = time.monotonic()
    for i in range(args.count):
        port = ports[i % 2]
        r = rng.random()
        if r < 0.3:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
            kinds["random bytes"] += 1
        else:
            ours = r < 0.8
            try:
                data = random_message(rng, classes, ours).pack(mav)
            except (struct.error, TypeError, ValueError, OverflowError):
                continue
            kinds["valid frame for us" if ours else "valid frame"] += 1
        sock.sendto(data, ("127.0.0.1", port))
        sent[port] += 1
        if i % 200 == 0:
            ahead = i / args.rate - (time.monotonic() - start)
            if ahead > 0:
                time.sleep(ahead)
    elapsed = time.monotonic() - start
    after, alive = probe()
    print(f"sent {sum(sent.values())} datagrams in {elapsed:.1f} s from system {args.sysid}, seed {args.seed}")
    for p, n in sent.items():
        print(f"  port {p}: {n}")
    for k, n in kinds.items():
        print(f"  {k}: {n}")
    moved = math.dist(before, after) if before and after else float("nan")
    print(f"autopilot answers: {alive}; position before {before}, after {after} (moved {moved:.3f} m)")
    if args.enforce and not moved < 0.2:  # a hover settles to within a few cm
        print("the vehicle moved under SYSID_ENFORCE")
        return 1
    return 0 if alive else 1


if __name__ == "__main__":
    sys.exit(main())
