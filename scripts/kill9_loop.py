#!/usr/bin/env python3
"""kill -9 of `autopilot sim` in the middle of parameter and plan saves, in a loop.

Each iteration starts `autopilot sim` (disarmed, its own --plans-dir and --params-save), checks
that no temporary file of an interrupted save is left (they are removed at start), connects a
pymavlink client, keeps the vehicle saving for a random time (MAV_CMD_PREFLIGHT_STORAGE
"save" without waiting for the acks, and mission uploads, each saved atomically), then kills
it with SIGKILL and checks:

* its plant (`sitl`) is gone within 3 s (parent-death signal) and the plant port is free;
* the parameter file and the mission file are complete (every line well formed, all the
  parameters, a whole plan);
* temporary files of the interrupted save may be left now: they must be gone after the next
  start.

    target/pyenv/bin/python scripts/kill9_loop.py --instance 31 --iterations 50

Needs target/release/autopilot and target/release/sitl. Exit status 0 when every check held;
one summary line on stdout either way.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[1]
HOME_LAT, HOME_LON = 47.397742, 8.545594
MAV_CMD_PREFLIGHT_STORAGE = 245
MISSION_ITEMS = 12
SAVES_PER_ROUND = 4
START_TIMEOUT_S = 20.0
PLANT_GONE_S = 3.0
TEMP_RE = re.compile(r"^\..*\.tmp\.\d+(\.\d+)?$")


def temporaries(d: Path) -> list:
    return sorted(p.name for p in d.iterdir() if TEMP_RE.match(p.name))


def children(pid: int) -> list:
    """Pids whose parent is `pid` (from /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        # pid (comm) state ppid ...: comm may hold spaces, so split after the last ')'.
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[1]) == pid:
            out.append(int(entry))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def port_free(port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def start(args, workdir: Path, run: int) -> subprocess.Popen:
    out = open(workdir / f"run-{run}.stdout", "wb")
    err = open(workdir / f"run-{run}.stderr", "wb")
    cmd = [
        str(args.autopilot), "sim", "--instance", str(args.instance), "--speed", "2",
        "--sitl-bin", str(args.sitl), "--max-time", "600",
        "--plans-dir", str(workdir), "--params-save", str(workdir / f"params-{args.instance}.params"),
    ]
    proc = subprocess.Popen(cmd, cwd=workdir, stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                            start_new_session=True)
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"autopilot sim exited with {proc.returncode}: "
                               f"{(workdir / f'run-{run}.stderr').read_text()[-2000:]}")
        if b"GCS links" in (workdir / f"run-{run}.stdout").read_bytes():
            return proc
        time.sleep(0.05)
    proc.kill()
    raise RuntimeError("autopilot sim did not start")


def item(conn, seq: int, n: int):
    lat = int((HOME_LAT + 1e-5 * seq) * 1e7)
    conn.mav.mission_item_int_send(1, 1, seq, 6, 16, 0, 1, 0, 0, 0, float("nan"), lat,
                                   int(HOME_LON * 1e7), 10.0 + seq, 0)


def busy_saving(conn, seconds: float, rng: random.Random):
    """Saves as fast as the vehicle takes them for `seconds`: PREFLIGHT_STORAGE without
    waiting for the acks, and mission uploads (answered item by item)."""
    end = time.monotonic() + seconds
    n = MISSION_ITEMS + rng.randrange(0, 8)
    conn.mav.mission_count_send(1, 1, n, 0)
    while time.monotonic() < end:
        # A few at a time, so that the writer always has the next save queued.
        for _ in range(SAVES_PER_ROUND):
            conn.mav.command_long_send(1, 1, MAV_CMD_PREFLIGHT_STORAGE, 0, 1, 0, 0, 0, 0, 0, 0)
        m = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], blocking=True,
                            timeout=0.002)
        if m is None:
            continue
        if m.get_type() == "MISSION_ACK":
            n = MISSION_ITEMS + rng.randrange(0, 8)
            conn.mav.mission_count_send(1, 1, n, 0)
        elif m.seq < n:
            item(conn, m.seq, n)
    # The kill follows within a few milliseconds of a save request: while it is being written
    # (a save takes about a millisecond on a local disk) as often as not.
    conn.mav.command_long_send(1, 1, MAV_CMD_PREFLIGHT_STORAGE, 0, 1, 0, 0, 0, 0, 0, 0)
    time.sleep(rng.uniform(0.0, 0.004))


def check_params(path: Path, expected: int) -> str | None:
    """None when the parameter file is whole: every line `1 1 NAME VALUE TYPE`, `expected` of them."""
    if not path.exists():
        return None
    lines = [l for l in path.read_text().splitlines() if l and not l.startswith("#")]
    bad = [l for l in lines if len(l.split("\t")) != 5]
    if bad:
        return f"{path.name}: malformed line {bad[0]!r}"
    if expected and len(lines) != expected:
        return f"{path.name}: {len(lines)} parameters, expected {expected}"
    return None


def check_plan(path: Path) -> str | None:
    """None when the mission file is a whole QGC WPL 110 plan of one of the uploaded sizes."""
    if not path.exists():
        return None
    lines = path.read_text().splitlines()
    if not lines or lines[0] != "QGC WPL 110":
        return f"{path.name}: no QGC WPL 110 header"
    bad = [l for l in lines[1:] if len(l.split("\t")) != 12]
    if bad:
        return f"{path.name}: malformed line {bad[0]!r}"
    if not MISSION_ITEMS <= len(lines) - 1 <= MISSION_ITEMS + 8:
        return f"{path.name}: {len(lines) - 1} items"
    return None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--instance", type=int, default=31)
    p.add_argument("--iterations", type=int, default=20)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--autopilot", type=Path, default=ROOT / "target" / "release" / "autopilot")
    p.add_argument("--sitl", type=Path, default=ROOT / "target" / "release" / "sitl")
    p.add_argument("--workdir", type=Path, help="keep the files here (default: a temporary directory)")
    args = p.parse_args(argv)
    rng = random.Random(args.seed)
    workdir = (args.workdir or Path(tempfile.mkdtemp(prefix="kill9-"))).resolve()
    workdir.mkdir(parents=True, exist_ok=True)
    params = workdir / f"params-{args.instance}.params"
    mission = workdir / f"mission-{args.instance}.waypoints"
    failures, left_by_kill, removed, param_count = [], 0, 0, 0
    for run in range(args.iterations + 1):
        before = temporaries(workdir)
        proc = start(args, workdir, run)
        after = temporaries(workdir)
        if after:
            failures.append(f"run {run}: temporary files after start: {after}")
        removed += len(before) - len(after)
        if run == args.iterations:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=10)
            break
        plant = children(proc.pid)
        conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{14580 + args.instance}", source_system=255)
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        if conn.wait_heartbeat(timeout=10) is None:
            failures.append(f"run {run}: no heartbeat")
        busy_saving(conn, rng.uniform(0.05, 0.6), rng)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        conn.close()
        deadline = time.monotonic() + PLANT_GONE_S
        while any(alive(c) for c in plant) and time.monotonic() < deadline:
            time.sleep(0.02)
        if any(alive(c) for c in plant):
            failures.append(f"run {run}: the plant {plant} outlived its autopilot")
            for c in plant:
                os.kill(c, signal.SIGKILL)
        if not port_free(4560 + args.instance):
            failures.append(f"run {run}: the plant port {4560 + args.instance} is still taken")
        left_by_kill += len(temporaries(workdir))
        if param_count == 0 and params.exists():
            param_count = len([l for l in params.read_text().splitlines() if l and not l.startswith("#")])
        for why in (check_params(params, param_count), check_plan(mission)):
            if why:
                failures.append(f"run {run}: {why}")
    if not params.exists() or not mission.exists():
        failures.append(f"nothing was saved: no {params.name} or {mission.name}")
    print(
        f"kill9_loop: {args.iterations} kills during saves; {param_count} parameters per file; "
        f"temporary files left by the kills: {left_by_kill}, removed at the next start: {removed}; "
        f"failures: {len(failures)}" + ("".join(f"\n  {f}" for f in failures)),
        flush=True,
    )
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
