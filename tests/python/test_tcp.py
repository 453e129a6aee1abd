"""The TCP server link (ArduPilot SITL's convention: 127.0.0.1:5760 + 10·instance), driven by
pymavlink's `tcp:` connection as MAVProxy (`--master tcp:...`) uses it: two clients at once,
each gets heartbeats and telemetry, the parameter download completes, commands are
acknowledged to the client that sent them, and a take-off flown over TCP reaches its height.
"""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

mavlink = mavutil.mavlink

SITL_INSTANCES = {"px4": 5, "ardupilot": 6}
TCP_BASE_PORT = 5760

pytestmark = pytest.mark.timeout(180)


def connect(instance: int):
    m = mavutil.mavlink_connection(
        f"tcp:127.0.0.1:{TCP_BASE_PORT + 10 * instance}", source_system=255, source_component=190, autoreconnect=False
    )
    hb = m.wait_heartbeat(timeout=10)
    assert hb is not None, "no HEARTBEAT over TCP within 10 s"
    assert m.target_system == 1
    return m


def wait(m, mtype, cond=lambda msg: True, timeout=10.0, what=""):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = m.recv_match(type=mtype, blocking=True, timeout=0.5)
        if msg is not None and cond(msg):
            return msg
    pytest.fail(f"no {mtype} {what} within {timeout} s over TCP")


def command(m, cmd, *params):
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(1, 1, cmd, 0, *p)
    ack = wait(m, "COMMAND_ACK", lambda a: a.command == cmd, timeout=3, what=f"for command {cmd}")
    return ack.result


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_two_tcp_clients_download_parameters_and_fly(sitl):
    a = connect(sitl.instance)
    b = connect(sitl.instance)
    try:
        # Both clients stream telemetry.
        for m in (a, b):
            wait(m, "ATTITUDE", what="(telemetry)")
        # A full parameter download over TCP: every index once, in a few seconds.
        a.mav.param_request_list_send(1, 1)
        seen, count = set(), None
        deadline = time.monotonic() + 10
        while (count is None or len(seen) < count) and time.monotonic() < deadline:
            p = a.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
            if p is not None:
                seen.add(p.param_index)
                count = p.param_count
        assert count and len(seen) == count, f"{len(seen)} of {count} parameters over TCP"
        # A refusal is the protocol's own answer, to the asker: DENIED before arming.
        assert command(b, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, 3.0) == mavlink.MAV_RESULT_DENIED
        # Arm and take off to 3 m over TCP; the height is reached.
        wait(a, "SYS_STATUS", lambda s: s.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK)
        assert command(a, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
        assert command(a, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), 0, 0, 3.0) == mavlink.MAV_RESULT_ACCEPTED
        wait(
            b,
            "GLOBAL_POSITION_INT",
            lambda g: abs(g.relative_alt / 1000.0 - 3.0) < 0.3,
            timeout=60,
            what="at 3 m (seen by the other TCP client)",
        )
    finally:
        a.close()
        b.close()
