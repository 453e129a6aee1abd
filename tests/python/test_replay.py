"""`autopilot replay`: a flight driven by a ground station, flown again from its ULog alone.

The flight takes off from its command line, then a pymavlink client changes a parameter,
repositions the vehicle 15 m north, sends a command the autopilot does not know, scales the
plant's pitch inertia (SIM_I_SCALE_Y) and halves motor 1's thrust for a moment
(MAV_CMD_INJECT_FAILURE), at moments set by wall-clock timing (so nothing but the journal in the log can tell the replay when they
came). The replay must produce a bit-identical log and the same per-step CSV, and the flight it
replays must really have been changed by the client (the vehicle ends at the reposition target,
which the command line alone never flies to).
"""

from __future__ import annotations

import math
import re
import subprocess
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from conftest import AUTOPILOT_BIN, HOME_AMSL, HOME_LAT, HOME_LON, SITL_BIN, offset_latlon

pytestmark = pytest.mark.timeout(240)

FLIGHT_INSTANCE = 70
REPLAY_INSTANCE = 71
SHORT_INSTANCE = 72
TAKEOFF = 5.0
NORTH = 15.0
MAX_TIME = 40.0
UNKNOWN_COMMAND = 31999
mav = mavutil.mavlink


def sim_args(instance: int, tmp: Path, speed: str, max_time: float, params: Path) -> list:
    plans = tmp / f"plans-{instance}"
    plans.mkdir(exist_ok=True)
    return [
        str(AUTOPILOT_BIN), "sim", "--instance", str(instance), "--speed", speed, "--sitl-bin", str(SITL_BIN),
        "--max-time", str(max_time), "--plans-dir", str(plans), "--params-save", str(plans / "saved.params"),
        "--params", str(params), "--takeoff", str(TAKEOFF), "--log", str(tmp / f"flight-{instance}.csv"),
        "--log-dir", str(tmp / f"logs-{instance}"),
    ]  # fmt: skip


def params_file(tmp: Path, sdlog_mode: int) -> Path:
    p = tmp / f"sdlog{sdlog_mode}.params"
    p.write_text(f"1\t1\tSDLOG_MODE\t{sdlog_mode}\t6\n1\t1\tSYS_FAILURE_EN\t1\t6\n")
    return p


def the_log(tmp: Path, instance: int) -> Path:
    logs = sorted((tmp / f"logs-{instance}").glob("log/*/*.ulg"))
    assert len(logs) == 1, f"expected one ULog, found {logs}"
    return logs[0]


def recv(conn, kind: str, timeout: float, proc, where=lambda m: True):
    """The next `kind` message that satisfies `where`, heartbeating as a GCS while waiting."""
    deadline = time.monotonic() + timeout
    beat = 0.0
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"autopilot sim exited with {proc.returncode}"
        if time.monotonic() - beat > 0.5:
            conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            beat = time.monotonic()
        m = conn.recv_match(type=kind, blocking=True, timeout=0.1)
        if m is not None and where(m):
            return m
    raise AssertionError(f"no {kind} within {timeout} s")


def fly_with_a_client(tmp: Path) -> Path:
    args = sim_args(FLIGHT_INSTANCE, tmp, "4", MAX_TIME, params_file(tmp, 2))
    out = open(tmp / "flight.stdout", "wb")
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{14580 + FLIGHT_INSTANCE}", source_system=255)
    try:
        recv(conn, "HEARTBEAT", 20, proc, lambda m: m.get_srcSystem() == 1)
        recv(conn, "LOCAL_POSITION_NED", 60, proc, lambda m: m.z < -(TAKEOFF - 0.3))
        conn.mav.param_set_send(1, 1, b"MPC_XY_CRUISE", 3.0, mav.MAV_PARAM_TYPE_REAL32)
        recv(conn, "PARAM_VALUE", 5, proc, lambda m: m.param_id == "MPC_XY_CRUISE" and abs(m.param_value - 3.0) < 1e-6)
        lat, lon = offset_latlon(HOME_LAT, HOME_LON, NORTH, 0.0)
        conn.mav.command_int_send(1, 1, mav.MAV_FRAME_GLOBAL, mav.MAV_CMD_DO_REPOSITION, 0, 0, -1,
                                  mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, float("nan"),
                                  round(lat * 1e7), round(lon * 1e7), HOME_AMSL + TAKEOFF)  # fmt: skip
        ack = recv(conn, "COMMAND_ACK", 5, proc, lambda m: m.command == mav.MAV_CMD_DO_REPOSITION)
        assert ack.result == mav.MAV_RESULT_ACCEPTED
        conn.mav.command_long_send(1, 1, UNKNOWN_COMMAND, 0, 0, 0, 0, 0, 0, 0, 0)
        ack = recv(conn, "COMMAND_ACK", 5, proc, lambda m: m.command == UNKNOWN_COMMAND)
        assert ack.result == mav.MAV_RESULT_UNSUPPORTED
        # The paper's uncertainty and a fault, changed while flying: inertia x1.5 on the pitch
        # axis, motor 1 at half thrust for a moment.
        conn.mav.param_set_send(1, 1, b"SIM_I_SCALE_Y", 1.5, mav.MAV_PARAM_TYPE_REAL32)
        recv(conn, "PARAM_VALUE", 5, proc, lambda m: m.param_id == "SIM_I_SCALE_Y" and abs(m.param_value - 1.5) < 1e-6)
        for failure in (mav.FAILURE_TYPE_WRONG, mav.FAILURE_TYPE_OK):
            conn.mav.command_long_send(1, 1, mav.MAV_CMD_INJECT_FAILURE, 0,
                                       mav.FAILURE_UNIT_SYSTEM_MOTOR, failure, 1, 0, 0, 0, 0)  # fmt: skip
            ack = recv(conn, "COMMAND_ACK", 5, proc, lambda m: m.command == mav.MAV_CMD_INJECT_FAILURE)
            assert ack.result == mav.MAV_RESULT_ACCEPTED, ack
            time.sleep(0.25)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        out.close()
    assert proc.returncode == 0, (tmp / "flight.stdout").read_text()
    return the_log(tmp, FLIGHT_INSTANCE)


def last_row(csv: Path) -> dict:
    lines = csv.read_text().splitlines()
    return dict(zip(lines[0].split(","), map(float, lines[-1].split(","))))


def test_a_flight_driven_by_a_ground_station_replays_bit_identically(tmp_path):
    log = fly_with_a_client(tmp_path)
    flown = tmp_path / f"flight-{FLIGHT_INSTANCE}.csv"
    end = last_row(flown)
    # The client's reposition (paper frame: x north) decided where the flight ended.
    assert math.hypot(end["x"] - NORTH, end["y"]) < 0.5 and abs(end["z"] - TAKEOFF) < 0.3, end

    out = tmp_path / "replay"
    r = subprocess.run(
        [str(AUTOPILOT_BIN), "replay", str(log), "--out", str(out), "--instance", str(REPLAY_INSTANCE)],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert "bit-identical" in r.stdout, r.stdout
    inputs = int(re.search(r"replay: (\d+) journal inputs", r.stdout).group(1))
    assert inputs >= 7, r.stdout  # heartbeats, two parameters, the reposition, three commands
    assert (out / "replay.csv").read_bytes() == flown.read_bytes()

    # The same log, drawn: the figures of a real flight, its mode and plant changes marked.
    figures = tmp_path / "figures"
    r = subprocess.run([str(AUTOPILOT_BIN), "plot", str(log), "--out", str(figures)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    for name in ("attitude", "rates", "torques", "motors", "theta1", "theta2", "theta3", "position", "path_top"):
        (png,) = figures.glob(f"*_{name}.png")
        (svg,) = figures.glob(f"*_{name}.svg")
        assert png.stat().st_size > 20_000, png
    theta3 = (figures / svg.name.replace("path_top", "theta3")).read_text()
    assert "AUTO_LOITER" in theta3 and "SIM_I_SCALE_Y = 1.5" in theta3


def test_a_log_that_does_not_start_at_boot_is_refused(tmp_path):
    args = sim_args(SHORT_INSTANCE, tmp_path, "max", 3.0, params_file(tmp_path, 0))
    r = subprocess.run(args, capture_output=True, timeout=120)
    assert r.returncode == 0, r.stderr
    replay = subprocess.run(
        [str(AUTOPILOT_BIN), "replay", str(the_log(tmp_path, SHORT_INSTANCE)), "--out", str(tmp_path / "r")],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert replay.returncode != 0
    assert "SDLOG_MODE 0" in replay.stderr and "from boot" in replay.stderr, replay.stderr
