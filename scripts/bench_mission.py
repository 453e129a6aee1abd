#!/usr/bin/env python3
"""Mission protocol benchmark (pymavlink, not part of CI).

    target/pyenv/bin/python scripts/bench_mission.py                 # starts `autopilot sim --speed max --instance 15`
    target/pyenv/bin/python scripts/bench_mission.py --instance 3 --attach   # a SITL that is already running
    AUTOPILOT_BIN=/tmp/h2/target/release/autopilot SITL_BIN=/tmp/h2/target/release/sitl \\
        target/pyenv/bin/python scripts/bench_mission.py --items 500 --runs 5

Measures, with a pymavlink client on udpout to the vehicle's own port (127.0.0.1:14580+N):
  * connect -> "mission downloaded" on an empty vehicle: from the client's first frame (its
    HEARTBEAT) through the vehicle's HEARTBEAT to the end of REQUEST_LIST -> MISSION_COUNT(0)
    -> our MISSION_ACK, wall time; and the same with REQUEST_LIST as a fresh client's very
    first frame (no HEARTBEAT wait);
  * the upload of an N-item mission (MISSION_COUNT -> MISSION_REQUEST_INT/ITEM_INT x N ->
    MISSION_ACK ACCEPTED), wall time and items/s;
  * the download of that mission (REQUEST_LIST -> COUNT -> REQUEST_INT/ITEM_INT x N -> ACK).
Each prints a one-line summary (best and median of --runs). The client is lock-step (one item
in flight), as MAVSDK, QGroundControl and MAVProxy's uploads are; the vehicle's telemetry
streams are turned off after the connect measurement so that pymavlink parses only the transfer.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

ROOT = Path(__file__).resolve().parents[1]
HOME_LAT, HOME_LON = 47.397742, 8.545594


def start_sim(args, workdir: Path):
    autopilot = os.environ.get("AUTOPILOT_BIN", str(ROOT / "target/release/autopilot"))
    sitl = os.environ.get("SITL_BIN", str(ROOT / "target/release/sitl"))
    cmd = [autopilot, "sim", "--instance", str(args.instance), "--speed", args.speed, "--sitl-bin", sitl,
           "--plans-dir", str(workdir), "--params-save", str(workdir / "bench.params"), "--max-time", "100000"]
    out = open(workdir / "autopilot.stdout", "wb")
    proc = subprocess.Popen(cmd, cwd=str(workdir), stdin=subprocess.DEVNULL, stdout=out,
                            stderr=open(workdir / "autopilot.stderr", "wb"), start_new_session=True)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            sys.exit(f"autopilot sim exited: {(workdir / 'autopilot.stderr').read_text()[-2000:]}")
        if b"GCS links" in (workdir / "autopilot.stdout").read_bytes():
            return proc, cmd
        time.sleep(0.02)
    stop_sim(proc)
    sys.exit("autopilot sim did not start within 20 s")


def stop_sim(proc):
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)


class Client:
    def __init__(self, instance):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{14580 + instance}", source_system=250,
                                               source_component=190)
        c = self.conn
        c.mav = mav2.MAVLink(c, srcSystem=250, srcComponent=190)
        c.WIRE_PROTOCOL_VERSION = "2.0"
        self.mav = c.mav

    def recv(self, types, cond=lambda m: True, timeout=2.0):
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(type=types, blocking=True, timeout=left)
            if m is not None and m.get_srcSystem() == 1 and getattr(m, "target_system", 250) in (250, 0) and cond(m):
                return m


def connect_and_download_empty(instance):
    """Wall seconds from the first frame to 'mission downloaded' (COUNT 0 acked)."""
    cl = Client(instance)
    t0 = time.perf_counter()
    cl.mav.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    hb = cl.recv("HEARTBEAT", timeout=5)
    if hb is None:
        sys.exit("no HEARTBEAT from the vehicle")
    t_hb = time.perf_counter()
    cnt = None
    for _ in range(10):
        cl.mav.mission_request_list_send(1, 1, 0)
        cnt = cl.recv("MISSION_COUNT", lambda m: m.mission_type == 0, timeout=0.5)
        if cnt is not None:
            break
    if cnt is None:
        sys.exit("no MISSION_COUNT for REQUEST_LIST")
    if cnt.count != 0:
        sys.exit(f"the vehicle is not empty: MISSION_COUNT {cnt.count} (use a fresh SITL)")
    cl.mav.mission_ack_send(1, 1, mav2.MAV_MISSION_ACCEPTED, 0)
    t1 = time.perf_counter()
    return cl, t1 - t0, t_hb - t0


def download_empty_first_frame(instance):
    """Wall seconds from a fresh client's first frame, REQUEST_LIST itself (no HEARTBEAT wait),
    to MISSION_COUNT(0) acked: the vehicle answers a peer it has never heard of."""
    cl = Client(instance)
    t0 = time.perf_counter()
    for _ in range(10):
        cl.mav.mission_request_list_send(1, 1, 0)
        cnt = cl.recv("MISSION_COUNT", lambda m: m.mission_type == 0, timeout=0.5)
        if cnt is not None:
            cl.mav.mission_ack_send(1, 1, mav2.MAV_MISSION_ACCEPTED, 0)
            dt = time.perf_counter() - t0
            cl.conn.close()
            return dt, cnt.count
    sys.exit("no MISSION_COUNT for a first-frame REQUEST_LIST")


def quiet_streams(cl):
    for msg_id in (0, 1, 24, 30, 31, 32, 33, 74, 105, 147, 230, 242, 245, 250, 251, 42):
        cl.mav.command_long_send(1, 1, mav2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, -1, 0, 0, 0, 0, 0)
    time.sleep(0.3)
    while cl.conn.recv_match(blocking=False) is not None:
        pass


def items(n):
    out = []
    for i in range(n):
        a = 2 * math.pi * i / n
        lat = HOME_LAT + math.degrees(50 * math.cos(a) / 6378137.0)
        lon = HOME_LON + math.degrees(50 * math.sin(a) / (6378137.0 * math.cos(math.radians(HOME_LAT))))
        out.append((round(lat * 1e7), round(lon * 1e7), 10.0 + (i % 7)))
    return out


def upload(cl, plan):
    t0 = time.perf_counter()
    cl.mav.mission_count_send(1, 1, len(plan), 0)
    while True:
        m = cl.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], timeout=3)
        if m is None:
            sys.exit("upload stalled (no request or ack for 3 s)")
        if m.get_type() == "MISSION_ACK":
            if m.type != mav2.MAV_MISSION_ACCEPTED:
                sys.exit(f"upload refused: MISSION_ACK {m.type}")
            return time.perf_counter() - t0
        x, y, z = plan[m.seq]
        cl.mav.mission_item_int_send(1, 1, m.seq, 6, 16, 1 if m.seq == 0 else 0, 1, 0, 2.0, 0, float("nan"),
                                     x, y, z, 0)


def download(cl, n):
    t0 = time.perf_counter()
    cl.mav.mission_request_list_send(1, 1, 0)
    cnt = cl.recv("MISSION_COUNT", lambda m: m.mission_type == 0, timeout=3)
    if cnt is None or cnt.count != n:
        sys.exit(f"download: MISSION_COUNT {cnt and cnt.count}, expected {n}")
    for seq in range(n):
        for _ in range(5):
            cl.mav.mission_request_int_send(1, 1, seq, 0)
            it = cl.recv("MISSION_ITEM_INT", lambda m: m.seq == seq, timeout=0.5)
            if it is not None:
                break
        else:
            sys.exit(f"download: no item {seq}")
    cl.mav.mission_ack_send(1, 1, mav2.MAV_MISSION_ACCEPTED, 0)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instance", type=int, default=15)
    ap.add_argument("--attach", action="store_true", help="use a SITL already running on --instance")
    ap.add_argument("--speed", default="max")
    ap.add_argument("--items", type=int, default=500)
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    proc = None
    workdir = Path(tempfile.mkdtemp(prefix="bench_mission."))
    try:
        if not args.attach:
            proc, cmd = start_sim(args, workdir)
            print(f"started: {' '.join(cmd)}", flush=True)
        # Warm-up: a throwaway client waits for the vehicle to be stepping (a freshly started SITL
        # needs up to ~1 s before its first HEARTBEAT); the measured client is a fresh one.
        warm = Client(args.instance)
        warm.mav.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        if warm.recv("HEARTBEAT", timeout=10) is None:
            sys.exit("no HEARTBEAT from the vehicle within 10 s")
        warm.conn.close()
        cl, t_empty, t_hb = connect_and_download_empty(args.instance)
        print(f"connect -> mission downloaded (empty vehicle): {t_empty * 1e3:.2f} ms wall "
              f"(first HEARTBEAT back after {t_hb * 1e3:.2f} ms)", flush=True)
        firsts = [download_empty_first_frame(args.instance) for _ in range(args.runs)]
        dts = sorted(dt for dt, _ in firsts)
        print(f"first frame REQUEST_LIST -> COUNT({firsts[0][1]}) -> ACK, fresh client each: best {dts[0] * 1e3:.2f} ms, "
              f"median {statistics.median(dts) * 1e3:.2f} ms over {args.runs}", flush=True)
        quiet_streams(cl)
        plan = items(args.items)
        ups, downs = [], []
        for _ in range(args.runs):
            ups.append(upload(cl, plan))
            downs.append(download(cl, args.items))
        for name, ts in (("upload", ups), ("download", downs)):
            best, med = min(ts), statistics.median(ts)
            print(f"{name} of {args.items} items: best {best * 1e3:.1f} ms ({args.items / best:.0f} items/s), "
                  f"median {med * 1e3:.1f} ms ({args.items / med:.0f} items/s) over {args.runs} runs", flush=True)
    finally:
        if proc is not None:
            stop_sim(proc)
        shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()
