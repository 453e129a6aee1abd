"""The plant link under faults, from outside the processes:

* the impairment matrix: `sitl` and `autopilot run` with scripts/udp_impair.py between them
  (drop, duplicate, reorder, delay, all at once), a take-off to 3 m and a landing at
  --speed max; every run's truth log must be byte-identical to the unimpaired run's, with no
  "simulator restarted" and a soft touchdown;
* an impostor on the machine that heartbeats the plant and answers its steps with the rotors
  off gets nothing from the plant while the autopilot is alive, and the hover holds;
* kill -9 of `autopilot sim` takes its plant down with it (the port is free again and the next
  `autopilot sim` flies a fresh plant from the ground); kill -9 of the plant stops
  `autopilot sim`;
* scripts/kill9_loop.py: kill -9 during parameter and plan saves leaves complete files, and
  the temporary files of the interrupted save are gone after the next start.

The clients connect with `udpout` to the vehicle's own port (14580+N).
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from conftest import AUTOPILOT_BIN, ROOT, SITL_BIN, start_sitl

mavlink = mavutil.mavlink

SITL_INSTANCES = {
    "impair": 28, "impostor": 26, "kill_sim": 29, "kill_plant": 30, "kill9_loop": 31, "stale": 32, "takeover": 25,
}

pytestmark = pytest.mark.timeout(600)

PROXY = ROOT / "scripts" / "udp_impair.py"
KILL9_LOOP = ROOT / "scripts" / "kill9_loop.py"
SEED = "7"
FLIGHT_S = 12.0  # simulated
PLAN = """
[[step]]
time = 0.0
action = "arm"
[[step]]
time = 0.0
action = "takeoff"
altitude = 3.0
[[step]]
time = 5.0
action = "land"
"""
# (name, proxy arguments): the reproductions (5 % duplicates and 1 % of the plant's
# datagrams 60-120 ms late), then each impairment both ways, then all at once.
MATRIX = [
    ("dup 5% plant->ap", ["--dup", "0.05", "--direction", "to-client"]),
    ("delay 1% 60-120ms plant->ap", ["--delay", "0.01", "--delay-ms", "60-120", "--direction", "to-client"]),
    ("drop 5%", ["--drop", "0.05"]),
    ("dup 5%", ["--dup", "0.05"]),
    ("reorder 5%", ["--reorder", "0.05", "--reorder-hold-ms", "3"]),
    ("delay 1% 60-120ms", ["--delay", "0.01", "--delay-ms", "60-120"]),
    ("drop+dup+reorder 2%, delay 1%", ["--drop", "0.02", "--dup", "0.02", "--reorder", "0.02",
                                       "--reorder-hold-ms", "3", "--delay", "0.01"]),
]

T, Z, VZ = 0, 3, 6  # truth log columns


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def read_truth(path: Path):
    rows = []
    for line in path.read_text().splitlines()[1:]:
        if line:
            rows.append([float(f) for f in line.split(",")])
    return rows


def touchdown_speed(rows) -> float:
    """The largest descent speed below 0.2 m (m/s)."""
    return max((-r[VZ] for r in rows if r[Z] < 0.2 and r[T] > 1.0), default=0.0)


def fly_through_proxy(tmp: Path, name: str, proxy_args) -> dict:
    """One flight: sitl <- proxy (if any) <- autopilot run. Returns what the matrix reports."""
    instance = SITL_INSTANCES["impair"]
    plan = tmp / "plan.toml"
    plan.write_text(PLAN)
    stem = tmp / name.replace(" ", "_").replace("%", "pc").replace("/", "_").replace(">", "")
    truth = Path(f"{stem}.truth.csv")
    plant_port = 4560 + instance
    sitl = subprocess.Popen(
        [str(SITL_BIN), "--instance", str(instance), "--speed", "max", "--spin", "never", "--timeout-ms", "3",
         "--seed", SEED, "--max-time", str(FLIGHT_S), "--log", str(truth)],
        stdout=subprocess.DEVNULL, stderr=open(f"{stem}.sitl.err", "wb"),
    )
    proxy = None
    target = f"127.0.0.1:{plant_port}"
    if proxy_args is not None:
        port = free_udp_port()
        proxy = subprocess.Popen(
            [sys.executable, str(PROXY), "--listen", f"127.0.0.1:{port}", "--target", target, "--seed", "3",
             "--stats", f"{stem}.stats.json", *proxy_args],
            stdout=open(f"{stem}.proxy.out", "wb"), stderr=subprocess.STDOUT,
        )
        target = f"127.0.0.1:{port}"
        time.sleep(0.3)
    ap_err = Path(f"{stem}.ap.err")
    ap = subprocess.Popen(
        [str(AUTOPILOT_BIN), "run", "--instance", str(instance), "--sim", target, "--plan", str(plan),
         "--params-save", str(tmp / "params.params"), "--plans-dir", str(tmp)],
        stdout=subprocess.DEVNULL, stderr=open(ap_err, "wb"),
    )
    started = time.monotonic()
    try:
        sitl.wait(timeout=240)
    finally:
        wall = time.monotonic() - started
        for p in (ap, proxy):
            if p is not None:
                p.send_signal(signal.SIGTERM)
        for p in (ap, proxy):
            if p is not None:
                p.wait(timeout=10)
        if sitl.poll() is None:
            sitl.kill()
    err = ap_err.read_text()
    rows = read_truth(truth)
    return {
        "name": name,
        "truth": truth.read_bytes(),
        "rows": rows,
        "restarts": err.count("simulator restarted"),
        "touchdown": touchdown_speed(rows),
        "peak": max(r[Z] for r in rows),
        "wall": wall,
        "plant": Path(f"{stem}.sitl.err").read_text().strip().splitlines()[-1:],
        "autopilot": [l for l in err.splitlines() if "stopped;" in l][-1:],
    }


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    return fly_through_proxy(tmp_path_factory.mktemp("impair"), "unimpaired", None)


def test_the_unimpaired_flight_takes_off_and_lands_softly(baseline):
    rows = baseline["rows"]
    assert rows[-1][T] >= FLIGHT_S - 1e-3, "the flight ran its course"
    assert 2.8 < baseline["peak"] < 3.5, baseline["peak"]
    assert rows[-1][Z] < 0.01, "landed"
    assert baseline["touchdown"] < 1.0, baseline["touchdown"]
    assert baseline["restarts"] == 0


@pytest.mark.parametrize("name,args", MATRIX, ids=[m[0] for m in MATRIX])
def test_an_impaired_link_gives_the_same_flight_bit_for_bit(baseline, tmp_path, name, args):
    run = fly_through_proxy(tmp_path, name, args)
    identical = run["truth"] == baseline["truth"]
    print(
        f"\nimpairment matrix: {name}: {'bit-identical' if identical else 'DIFFERENT'}, "
        f"restarts {run['restarts']}, touchdown {run['touchdown']:.2f} m/s, peak {run['peak']:.3f} m, "
        f"wall {run['wall']:.1f} s; {run['plant']} {run['autopilot']}",
        flush=True,
    )
    assert run["restarts"] == 0, "a late or duplicated step was taken for a plant restart"
    assert run["touchdown"] < 1.0, f"touchdown at {run['touchdown']:.2f} m/s"
    assert identical, "the truth log differs from the unimpaired run's"


# ---------------------------------------------------------------------------------------------
# Clients of the vehicle
# ---------------------------------------------------------------------------------------------


class Client:
    """pymavlink on the vehicle's own API port, tracking the height and the STATUSTEXTs."""

    def __init__(self, instance: int):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{14580 + instance}", source_system=255)
        self.alt = None
        self.texts = []
        self.beat = 0.0

    def pump(self, timeout=0.05):
        # A heartbeat a second: the vehicle talks to whoever talks to it (and may not listen yet).
        if time.monotonic() - self.beat >= 1.0:
            self.beat = time.monotonic()
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is None or m.get_srcSystem() != 1:
            return m
        if m.get_type() == "GLOBAL_POSITION_INT":
            self.alt = m.relative_alt / 1000.0
        elif m.get_type() == "STATUSTEXT":
            self.texts.append(m.text)
        return m

    def wait(self, pred, timeout, what):
        deadline = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}: alt {self.alt}, texts {self.texts[-5:]}")
            self.pump()


def hil_sensor_times(data: bytes, parser) -> list:
    out = []
    try:
        msgs = parser.parse_buffer(data) or []
    except Exception:
        return out
    for m in msgs:
        if m.get_type() == "HIL_SENSOR":
            out.append(m.time_usec)
    return out


def test_an_impostor_gets_nothing_from_the_plant_and_the_hover_holds(tmp_path):
    instance = SITL_INSTANCES["impostor"]
    sitl = start_sitl(instance, "px4", tmp_path, extra_args=["--takeoff", "5"])
    try:
        c = Client(instance)
        c.wait(lambda: c.alt is not None and abs(c.alt - 5.0) < 0.1, 90, "the hover at 5 m")
        # The impostor: heartbeats the plant, and answers every step it is sent with the
        # rotors off (armed, zero commands), for 2 s of wall time.
        imp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        imp.bind(("127.0.0.1", 0))
        imp.setblocking(False)
        mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        parser = mavlink.MAVLink(None)
        plant = ("127.0.0.1", 4560 + instance)
        lowest, received = c.alt, 0
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            imp.sendto(mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 4).pack(mav),
                       plant)
            try:
                while True:
                    data, _ = imp.recvfrom(4096)
                    received += 1
                    for t in hil_sensor_times(data, parser):
                        off = mav.hil_actuator_controls_encode(t, [0.0] * 16, 128, 1)
                        imp.sendto(off.pack(mav), plant)
            except BlockingIOError:
                pass
            c.pump(0.01)
            lowest = min(lowest, c.alt)
        # And a while after.
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            c.pump()
            lowest = min(lowest, c.alt)
        sitl.assert_alive()
        assert received == 0, f"the plant sent the impostor {received} datagrams"
        assert lowest > 4.8, f"the vehicle dropped to {lowest:.2f} m"
        assert abs(c.alt - 5.0) < 0.1, c.alt
    finally:
        sitl.stop()
    assert "the link belongs to" in sitl.stderr_path.read_text(), "the plant reported the impostor"


# ---------------------------------------------------------------------------------------------
# kill -9
# ---------------------------------------------------------------------------------------------


def children(pid: int) -> list:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def port_free(port: int) -> bool:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def wait_for(pred, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def test_kill9_of_autopilot_sim_takes_its_plant_with_it(tmp_path):
    instance = SITL_INSTANCES["kill_sim"]
    sitl = start_sitl(instance, "px4", tmp_path, extra_args=["--takeoff", "5"])
    plant = children(sitl.proc.pid)
    assert len(plant) == 1, f"one plant process: {plant}"
    c = Client(instance)
    c.wait(lambda: c.alt is not None and c.alt > 2.0, 60, "the climb")
    os.kill(sitl.proc.pid, signal.SIGKILL)
    sitl.proc.wait(timeout=10)
    assert wait_for(lambda: not alive(plant[0]), 3.0), "the plant outlived its autopilot"
    assert port_free(4560 + instance), "the plant port is still taken"
    # The next autopilot sim flies a fresh plant, from the ground.
    again = start_sitl(instance, "px4", tmp_path, extra_args=["--takeoff", "5"])
    try:
        c = Client(instance)
        c.wait(lambda: c.alt is not None, 30, "telemetry")
        assert c.alt < 0.5, f"the new autopilot flies a plant already at {c.alt:.2f} m"
        c.wait(lambda: abs(c.alt - 5.0) < 0.1, 90, "the hover of the new flight")
        again.assert_alive()
    finally:
        again.stop()
    out = again.stdout_path.read_text()
    assert "sitl: listening on 127.0.0.1:" in out, out


def test_a_restarted_autopilot_gets_the_plant_once_the_old_one_is_dead(tmp_path):
    """`sitl` alone and `autopilot run`: kill -9 of the autopilot mid-air, and a new one takes
    the plant over once the plant's peer timeout has passed (it starts disarmed: what the old
    one was flying is not carried over)."""
    instance = SITL_INSTANCES["takeover"]
    err = tmp_path / "sitl.err"
    plant = subprocess.Popen(
        [str(SITL_BIN), "--instance", str(instance), "--speed", "2", "--peer-timeout-ms", "1000", "--max-time", "300"],
        stdout=subprocess.DEVNULL, stderr=open(err, "wb"),
    )
    aps = []
    try:
        def autopilot(*extra):
            p = subprocess.Popen(
                [str(AUTOPILOT_BIN), "run", "--instance", str(instance), "--params-save", str(tmp_path / "p.params"),
                 "--plans-dir", str(tmp_path), *extra],
                stdout=subprocess.DEVNULL, stderr=open(tmp_path / f"ap{len(aps)}.err", "wb"),
            )
            aps.append(p)
            return p

        first = autopilot("--takeoff", "5")
        c = Client(instance)
        c.wait(lambda: c.alt is not None and abs(c.alt - 5.0) < 0.1, 60, "the hover at 5 m")
        first.kill()
        first.wait(timeout=10)
        second = autopilot()
        c = Client(instance)
        # It takes over after the plant's 1 s peer timeout (plus up to a second to its next
        # heartbeat) and gets the plant's steps: its telemetry has a state.
        c.wait(lambda: c.alt is not None, 20, "telemetry of the new autopilot")
        c.wait(lambda: "new peer" in err.read_text(), 10, "the takeover")
        assert second.poll() is None
        time.sleep(3.0)
        plant.send_signal(signal.SIGTERM)
        plant.wait(timeout=10)
    finally:
        for p in [plant, *aps]:
            if p.poll() is None:
                p.kill()
    text = err.read_text()
    assert "takeovers=1" in text, text
    assert "intruder=" in text


def test_autopilot_sim_stops_when_its_plant_is_killed(tmp_path):
    instance = SITL_INSTANCES["kill_plant"]
    sitl = start_sitl(instance, "px4", tmp_path, extra_args=["--takeoff", "5"])
    try:
        plant = children(sitl.proc.pid)
        assert len(plant) == 1, plant
        time.sleep(1.0)
        os.kill(plant[0], signal.SIGKILL)
        assert wait_for(lambda: sitl.proc.poll() is not None, 5.0), "autopilot sim kept running without its plant"
    finally:
        sitl.stop()
    assert "the plant process has exited" in sitl.stderr_path.read_text()


def test_stale_temporaries_are_removed_at_start_and_live_ones_kept(tmp_path):
    instance = SITL_INSTANCES["stale"]
    plans = tmp_path / f"plans-{instance}"
    plans.mkdir()
    dead = plans / f".params-{instance}.params.tmp.2147483632.0"  # no such pid
    dead_plan = plans / f".mission-{instance}.waypoints.tmp.2147483632.5"
    live = plans / f".params-{instance}.params.tmp.{os.getpid()}.0"  # this test is alive
    for f in (dead, dead_plan, live):
        f.write_text("half a file")
    sitl = start_sitl(instance, "px4", tmp_path, plans_dir=plans)
    try:
        assert not dead.exists() and not dead_plan.exists()
        assert live.exists(), "a temporary file of a live writer was removed"
    finally:
        sitl.stop()
    out = sitl.stdout_path.read_text()
    assert out.count("left by a writer stopped mid-save") == 2, out


def test_kill9_during_saves_leaves_complete_files_and_no_temporaries(tmp_path):
    instance = SITL_INSTANCES["kill9_loop"]
    r = subprocess.run(
        [sys.executable, str(KILL9_LOOP), "--instance", str(instance), "--iterations", "8",
         "--autopilot", str(AUTOPILOT_BIN), "--sitl", str(SITL_BIN), "--workdir", str(tmp_path)],
        capture_output=True, text=True, timeout=400,
    )
    print(r.stdout, r.stderr[-2000:])
    assert r.returncode == 0, r.stdout + r.stderr[-2000:]
    assert "failures: 0" in r.stdout
