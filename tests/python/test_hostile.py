"""Hostile input from a real client (pymavlink): valid messages with absurd values, a second
system that may not command, a closed or stalled stderr, and the data-link failsafe. Each test
is one of the reproductions of the hostile-input campaign against `autopilot sim --takeoff 5`,
and checks that the vehicle keeps flying (or takes the failsafe it was told to).
"""

from __future__ import annotations

import math
import os
import subprocess
import time

import pytest
from pymavlink import mavutil

from conftest import AUTOPILOT_BIN, SITL_BIN, SPEED, start_sitl

mavlink = mavutil.mavlink

pytestmark = pytest.mark.timeout(240)

TAKEOFF = 5.0
# SET_POSITION_TARGET type masks: position + yaw rate (yaw ignored), velocity only.
MASK_POSITION_YAW_RATE = 0x5F8
MASK_VELOCITY = 0xDC7
PX4_MAIN_OFFBOARD = 6
F32_MAX = 3.4028234663852886e38


class Client:
    """A pymavlink link to the API port of one SITL instance, as system `sysid`."""

    def __init__(self, port: int, sysid: int = 255, heartbeats: bool = True):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=sysid, source_component=190)
        self.heartbeats = heartbeats
        self.last = {}
        self.texts = []
        self.acks = []
        self._hb_at = 0.0
        self.sim_ms = 0

    def pump(self, timeout: float = 0.02):
        now = time.monotonic()
        if self.heartbeats and now - self._hb_at > 0.5:
            self._hb_at = now
            self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        m = self.conn.recv_match(blocking=True, timeout=timeout)
        if m is None or m.get_type() == "BAD_DATA" or m.get_srcSystem() != 1:
            return m
        t = m.get_type()
        self.last[t] = m
        if t == "STATUSTEXT":
            self.texts.append(m.text)
        elif t == "COMMAND_ACK":
            self.acks.append(m)
        tb = getattr(m, "time_boot_ms", None)
        if t in ("ATTITUDE", "LOCAL_POSITION_NED") and tb is not None:
            self.sim_ms = max(self.sim_ms, tb)
        return m

    def wait(self, what: str, predicate, timeout: float = 30.0, every=None):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if every is not None:
                every()
            self.pump()
            if predicate():
                return
        raise AssertionError(f"timed out after {timeout} s waiting for {what}; last texts {self.texts[-5:]}")

    def position(self):
        p = self.last.get("LOCAL_POSITION_NED")
        return (p.x, p.y, p.z) if p else None

    def hovering(self, z: float = TAKEOFF, tol: float = 0.3) -> bool:
        p = self.position()
        hb = self.last.get("HEARTBEAT")
        return p is not None and abs(-p[2] - z) < tol and hb is not None and hb.base_mode & 128

    def command(self, cmd: int, *params: float, timeout: float = 5.0):
        """Sends a COMMAND_LONG and returns its ack."""
        p = list(params) + [0.0] * (7 - len(params))
        before = len(self.acks)
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        self.wait(f"the ack of {cmd}", lambda: any(a.command == cmd for a in self.acks[before:]), timeout)
        return next(a for a in self.acks[before:] if a.command == cmd)

    def set_param(self, name: str, value: float):
        self.conn.mav.param_set_send(1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32)
        self.wait(
            f"PARAM_VALUE {name}",
            lambda: (v := self.last.get("PARAM_VALUE")) is not None and v.param_id == name,
        )

    def sim_seconds(self) -> float:
        return self.sim_ms / 1000.0


def fly_up(sitl) -> Client:
    c = Client(sitl.vehicle_port)
    c.wait("the take-off to 5 m", lambda: c.hovering(), timeout=60)
    return c


def test_absurd_targets_are_refused_and_the_hover_is_kept(tmp_path):
    sitl = start_sitl(40, "px4", tmp_path, extra_args=("--takeoff", str(TAKEOFF)))
    try:
        c = fly_up(sitl)
        # DO_CHANGE_SPEED 1e38 and DO_REPOSITION to lat/lon 1e38: DENIED with a reason.
        ack = c.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, 1e38, -1)
        assert ack.result == mavlink.MAV_RESULT_DENIED
        ack = c.command(mavlink.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, 1e38, 1e38, 10)
        assert ack.result == mavlink.MAV_RESULT_DENIED
        # A latitude of 214.7° and a local target 1e38 m away: refused with a STATUSTEXT.
        c.conn.mav.set_position_target_global_int_send(
            0, 1, 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0x9F8, 2_147_000_000, 85_455_940, 5, 0, 0, 0, 0, 0, 0, 0, 0
        )
        c.wait("the latitude refusal", lambda: any("lat 214.7" in t for t in c.texts))
        for _ in range(5):
            c.conn.mav.set_position_target_local_ned_send(
                0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 0x9F8, 1e38, 1e38, -1e38, 0, 0, 0, 0, 0, 0, 0, 0
            )
            c.pump()
        c.wait("the distance refusal", lambda: any("from home" in t for t in c.texts))
        # A velocity of 1e38 in offboard is flown at MPC_XY_VEL_MAX, not at 1e38.
        fast = lambda: c.conn.mav.set_position_target_local_ned_send(  # noqa: E731
            0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, MASK_VELOCITY, 0, 0, 0, 1e38, 0, 0, 0, 0, 0, 0, 0
        )
        fast()
        assert c.command(mavlink.MAV_CMD_DO_SET_MODE, 1, PX4_MAIN_OFFBOARD, 0).result == mavlink.MAV_RESULT_ACCEPTED
        t0 = c.sim_seconds()
        peak = 0.0
        last = [0.0]

        def stream():
            if time.monotonic() - last[0] > 0.05:
                last[0] = time.monotonic()
                fast()

        def speed_check():
            nonlocal peak
            p = c.last.get("LOCAL_POSITION_NED")
            if p is not None:
                peak = max(peak, math.hypot(p.vx, p.vy))
            return c.sim_seconds() - t0 > 4.0

        c.wait("4 s of offboard at a clamped speed", speed_check, every=stream)
        assert peak < 13.0, f"peak speed {peak:.1f} m/s above MPC_XY_VEL_MAX 12"
        assert peak > 5.0, f"the velocity set point was not flown: peak {peak:.1f} m/s"
        # Back to a hold: the vehicle brakes and holds where it is.
        assert c.command(mavlink.MAV_CMD_NAV_LOITER_UNLIM).result == mavlink.MAV_RESULT_ACCEPTED
        att = c.last["ATTITUDE"]
        assert abs(att.roll) < 0.7 and abs(att.pitch) < 0.7
        sitl.assert_alive()
    finally:
        sitl.stop()


def test_a_system_that_may_not_command_cannot_disarm_in_flight(tmp_path):
    sitl = start_sitl(41, "px4", tmp_path, extra_args=("--takeoff", str(TAKEOFF)))
    try:
        gcs = fly_up(sitl)
        gcs.set_param("SYSID_ENFORCE", 1)
        intruder = Client(sitl.vehicle_port, sysid=123, heartbeats=False)
        ack = intruder.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)
        assert ack.result == mavlink.MAV_RESULT_DENIED
        assert any("SYSID_ENFORCE" in t for t in intruder.texts) or intruder.wait(
            "the refusal text", lambda: any("SYSID_ENFORCE" in t for t in intruder.texts)
        ) is None
        # The refusal text went to the intruder only.
        for _ in range(20):
            gcs.pump()
        assert not any("123" in t for t in gcs.texts), gcs.texts
        gcs.wait("still armed and at 5 m", lambda: gcs.hovering())
        # The listed ground station still commands.
        assert gcs.command(mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, 3, -1).result == mavlink.MAV_RESULT_ACCEPTED
    finally:
        sitl.stop()


def test_preflight_storage_is_rejected_in_flight_and_nan_is_no_action(tmp_path):
    sitl = start_sitl(42, "px4", tmp_path, extra_args=("--takeoff", str(TAKEOFF)))
    try:
        c = fly_up(sitl)
        ack = c.command(mavlink.MAV_CMD_PREFLIGHT_STORAGE, 1)
        assert ack.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
        assert c.command(mavlink.MAV_CMD_PREFLIGHT_STORAGE, math.nan).result == mavlink.MAV_RESULT_ACCEPTED
        assert not (sitl.plans_dir / f"params-{sitl.instance}.params").exists()
    finally:
        sitl.stop()


def test_losing_the_ground_station_returns_with_nav_dll_act(tmp_path):
    sitl = start_sitl(43, "px4", tmp_path, extra_args=("--takeoff", str(TAKEOFF)))
    try:
        c = fly_up(sitl)
        c.set_param("NAV_DLL_ACT", 2)
        c.set_param("COM_DL_LOSS_T", 5)
        c.heartbeats = False
        lost_at = time.monotonic()
        c.wait("the link-loss failsafe", lambda: any("Data link lost: returning" in t for t in c.texts), timeout=30)
        waited = time.monotonic() - lost_at
        assert waited > 4.0, f"declared lost after {waited:.1f} s of wall time (COM_DL_LOSS_T 5 s)"
        c.wait("RTL in the heartbeat", lambda: c.last["HEARTBEAT"].custom_mode == (4 << 16 | 5 << 24))
        assert c.last["HEARTBEAT"].system_status == mavlink.MAV_STATE_CRITICAL
        c.heartbeats = True
        c.wait("the link regained", lambda: any("regained" in t for t in c.texts))
    finally:
        sitl.stop()


def test_a_stopped_offboard_stream_is_announced_and_leaves_offboard(tmp_path):
    sitl = start_sitl(44, "px4", tmp_path, extra_args=("--takeoff", str(TAKEOFF)))
    try:
        c = fly_up(sitl)
        p = c.position()
        hold = lambda: c.conn.mav.set_position_target_local_ned_send(  # noqa: E731
            0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, 0x9F8, p[0], p[1], p[2], 0, 0, 0, 0, 0, 0, 0, 0
        )
        hold()
        assert c.command(mavlink.MAV_CMD_DO_SET_MODE, 1, PX4_MAIN_OFFBOARD, 0).result == mavlink.MAV_RESULT_ACCEPTED
        c.wait("offboard", lambda: c.last["HEARTBEAT"].custom_mode == PX4_MAIN_OFFBOARD << 16, every=hold)
        c.wait("the offboard-loss failsafe", lambda: any("Offboard lost" in t for t in c.texts), timeout=20)
        c.wait("out of offboard", lambda: c.last["HEARTBEAT"].custom_mode != PX4_MAIN_OFFBOARD << 16)
    finally:
        sitl.stop()


def test_wild_yaw_rate_set_points_leave_yaw_control_intact(tmp_path):
    sitl = start_sitl(45, "px4", tmp_path, extra_args=("--takeoff", str(TAKEOFF)))
    try:
        c = fly_up(sitl)
        p = c.position()
        rate = [F32_MAX]
        last = [0.0]

        def stream():
            if time.monotonic() - last[0] > 0.05:
                last[0] = time.monotonic()
                c.conn.mav.set_position_target_local_ned_send(
                    0, 1, 1, mavlink.MAV_FRAME_LOCAL_NED, MASK_POSITION_YAW_RATE, p[0], p[1], p[2], 0, 0, 0, 0, 0, 0, 0,
                    rate[0],
                )

        stream()
        assert c.command(mavlink.MAV_CMD_DO_SET_MODE, 1, PX4_MAIN_OFFBOARD, 0).result == mavlink.MAV_RESULT_ACCEPTED
        for wild, seconds in ((F32_MAX, 1.0), (100.0, 2.0), (1.0, 3.0)):
            rate[0] = wild
            t0 = c.sim_seconds()
            c.wait(f"{seconds} s at yaw rate {wild}", lambda: c.sim_seconds() - t0 > seconds, every=stream)
            rate[0] = 0.0
            t0 = c.sim_seconds()
            c.wait("5 s at yaw rate 0", lambda: c.sim_seconds() - t0 > 5.0, every=stream)
            att = c.last["ATTITUDE"]
            assert abs(att.yawspeed) < 0.1, f"after yaw rate {wild}: r = {att.yawspeed:.2f} rad/s"
            assert abs(att.roll) < 0.1 and abs(att.pitch) < 0.1, (att.roll, att.pitch)
            q = c.position()
            assert math.dist(q, p) < 0.5, f"after yaw rate {wild}: {q} vs {p}"
    finally:
        sitl.stop()


def _sim_args(instance: int, tmp_path) -> list:
    plans = tmp_path / "plans"
    plans.mkdir(exist_ok=True)
    return [
        str(AUTOPILOT_BIN), "sim", "--instance", str(instance), "--speed", SPEED, "--sitl-bin", str(SITL_BIN),
        "--max-time", "300", "--plans-dir", str(plans), "--params-save", str(plans / "p.params"),
        "--takeoff", str(TAKEOFF),
    ]  # fmt: skip


@pytest.mark.parametrize("stderr_kind", ["closed", "stalled"])
def test_a_closed_or_stalled_stderr_changes_nothing_in_flight(tmp_path, stderr_kind):
    """`autopilot sim ... 2>&1 | head -n 2` (stdout and stderr closed after two lines), and a
    stderr nobody reads (the pipe fills after 64 KB): refusals in flight keep being answered
    and simulated time keeps going."""
    instance = 46 if stderr_kind == "closed" else 47
    read_end, write_end = os.pipe()
    proc = subprocess.Popen(
        _sim_args(instance, tmp_path), stdin=subprocess.DEVNULL, stdout=write_end, stderr=write_end,
        start_new_session=True,
    )  # fmt: skip
    os.close(write_end)
    try:
        if stderr_kind == "closed":
            # As `head -n 2`: read two lines, then close the pipe.
            with os.fdopen(read_end, "rb") as r:
                r.readline()
                r.readline()
        c = Client(14580 + instance)
        c.wait("the take-off to 5 m", lambda: c.hovering(), timeout=60)
        t0 = c.sim_seconds()
        # 1500 refused commands: about 100 KB of log lines, past any pipe buffer.
        for i in range(1500):
            c.conn.mav.command_long_send(1, 1, 31_000 + i % 100, 0, 0, 0, 0, 0, 0, 0, 0)
            if i % 10 == 9:
                # Paced like a busy script, so that our own socket buffer drops nothing.
                c.wait(f"ack {i}", lambda: len(c.acks) > i - 10, timeout=10)
        c.wait("1500 acks", lambda: len(c.acks) >= 1500, timeout=60)
        c.wait("simulated time to go on", lambda: c.sim_seconds() > t0 + 10, timeout=60)
        assert proc.poll() is None, f"autopilot sim exited with {proc.returncode}"
        assert c.hovering(), c.position()
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, 9)
        if stderr_kind == "stalled":
            os.close(read_end)
