"""The sensor estimator (EST_SOURCE 0, the default) through the real SITL with pymavlink.

* EST_SOURCE cannot change while armed: PARAM_VALUE with the old value and a STATUSTEXT.
* GPS off in a 5 m hover (MAV_CMD_INJECT_FAILURE): the hover goes on by dead reckoning, then
  (EKF2_NOAID_TOUT, 5 s) the position is declared lost: STATUSTEXT, HEARTBEAT CRITICAL, and the
  vehicle lands in place and disarms.
"""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from conftest import start_sitl
from test_failure import command, connect, set_param, wait_alt

# Instances of this module: 110-114.
GPS_LOSS_INSTANCE = 110

pytestmark = pytest.mark.timeout(300)


def test_est_source_is_fixed_while_armed_and_gps_loss_lands(tmp_path):
    sitl = start_sitl(GPS_LOSS_INSTANCE, "px4", tmp_path, extra_args=("--takeoff", "5"))
    conn = connect(sitl)
    try:
        wait_alt(conn, 5.0, 0.1)
        # Settled in the hover (the climb overshoots a little): 12 s of simulated time.
        while True:
            m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=5)
            assert m is not None
            if m.time_boot_ms >= 12_000:
                break
        # Armed: refused, the old value echoed (an accepted 1 would echo PX4-bytewise, not 0).
        assert set_param(conn, "EST_SOURCE", 1, mavutil.mavlink.MAV_PARAM_TYPE_INT32) == 0
        assert set_param(conn, "SYS_FAILURE_EN", 1) != 0
        result, texts = command(conn, mavutil.mavlink.MAV_CMD_INJECT_FAILURE, mavutil.mavlink.FAILURE_UNIT_SENSOR_GPS,
                                mavutil.mavlink.FAILURE_TYPE_OFF, 0)
        assert result == mavutil.mavlink.MAV_RESULT_ACCEPTED, (result, texts)
        lost, critical, landed, lowest = False, False, False, 99.0
        reckoning = []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not landed:
            m = conn.recv_match(type=["STATUSTEXT", "HEARTBEAT", "LOCAL_POSITION_NED"], blocking=True, timeout=1)
            if m is None:
                continue
            kind = m.get_type()
            if kind == "LOCAL_POSITION_NED":
                lowest = min(lowest, -m.z)
                if not lost:
                    reckoning.append((m.time_boot_ms, -m.z, m.x, m.y))
            elif kind == "STATUSTEXT":
                texts.append(m.text)
                lost |= "Position estimate lost" in m.text
            elif kind == "HEARTBEAT" and m.get_srcSystem() == 1 and m.type != mavutil.mavlink.MAV_TYPE_GCS:
                armed = m.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
                critical |= bool(armed) and m.system_status == mavutil.mavlink.MAV_STATE_CRITICAL
                landed = lost and not armed
        drift = max(max(abs(z - 5.0), abs(x - reckoning[0][2]), abs(y - reckoning[0][3])) for _, z, x, y in reckoning)
        print(f"\ndead reckoning: {len(reckoning)} samples, largest excursion of the estimate {drift:.3f} m")
        # Dead reckoning: the hover held until the position was declared lost.
        assert drift < 0.2, reckoning
        print(f"\nGPS off at 5 m: STATUSTEXT {texts}, lowest {lowest:.2f} m, critical {critical}")
        assert any("Position estimate lost (no GPS): landing" in t for t in texts), texts
        assert critical, "HEARTBEAT CRITICAL during the failsafe"
        assert landed and lowest < 0.2, f"landed: {landed}, lowest {lowest}"
    finally:
        sitl.stop()
