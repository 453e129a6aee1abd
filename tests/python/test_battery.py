"""The simulated battery and the battery failsafe, seen from a ground station (pymavlink):

* a full 4S 5000 mAh pack in hover: BATTERY_STATUS and SYS_STATUS carry the plant's voltage
  (sagging under the hover current), current, consumed charge and remaining charge, and a
  flight time of a quarter of an hour;
* a nearly empty pack (`--sitl-arg=--battery-start=0.16`, 2500 mAh) with COM_LOW_BAT_ACT = 3:
  the low level is announced, the critical level returns (PX4 AUTO.RTL) with HEARTBEAT
  system_status CRITICAL, the emergency level lands where the vehicle is (AUTO.LAND) with
  system_status EMERGENCY, each announced once by STATUSTEXT and shown in
  BATTERY_STATUS.charge_state; the vehicle lands and disarms before the pack is empty.

The clients connect with `udpout` to the vehicle's own port (14580+N).
"""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil

from conftest import start_sitl

mavlink = mavutil.mavlink

SITL_INSTANCES = {"full": 33, "failsafe": 27}

pytestmark = pytest.mark.timeout(300)

PX4_MAIN_AUTO, PX4_SUB_RTL, PX4_SUB_LAND = 4, 5, 6
CHARGE = {1: "OK", 2: "LOW", 3: "CRITICAL", 4: "EMERGENCY"}


class Gcs:
    """pymavlink on the vehicle's API port: the latest of each message, every STATUSTEXT, and
    every distinct (system_status, mode, charge_state) seen, in order."""

    def __init__(self, sitl):
        self.sitl = sitl
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{14580 + sitl.instance}", source_system=255)
        self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        self.last = {}
        self.texts = []
        self.states = []

    def pump(self):
        m = self.conn.recv_match(blocking=True, timeout=0.05)
        if m is None or m.get_srcSystem() != 1 or m.get_type() == "BAD_DATA":
            return
        t = m.get_type()
        self.last[t] = m
        if t == "STATUSTEXT":
            self.texts.append(m.text)
        if t in ("HEARTBEAT", "BATTERY_STATUS") and "HEARTBEAT" in self.last and "BATTERY_STATUS" in self.last:
            hb, b = self.last["HEARTBEAT"], self.last["BATTERY_STATUS"]
            s = (hb.system_status, (hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF, b.charge_state)
            if not self.states or self.states[-1] != s:
                self.states.append(s)

    def wait(self, pred, timeout, what):
        deadline = time.monotonic() + timeout
        while True:
            try:
                if pred():
                    return
            except KeyError:
                pass  # a message not seen yet
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}; {self.describe()}")
            self.sitl.assert_alive()
            self.pump()

    def alt(self) -> float:
        return self.last["GLOBAL_POSITION_INT"].relative_alt / 1000.0

    def armed(self) -> bool:
        return bool(self.last["HEARTBEAT"].base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    def describe(self) -> str:
        b, s = self.last.get("BATTERY_STATUS"), self.last.get("SYS_STATUS")
        parts = [f"texts {self.texts[-6:]}", f"states {self.states[-6:]}"]
        if b is not None:
            parts.append(f"battery {b.battery_remaining} % {b.current_battery / 100:.1f} A cells {b.voltages[:4]} "
                         f"charge {CHARGE.get(b.charge_state, b.charge_state)}")
        if s is not None:
            parts.append(f"sys_status {s.voltage_battery} mV {s.current_battery} cA {s.battery_remaining} %")
        if "GLOBAL_POSITION_INT" in self.last:
            parts.append(f"alt {self.alt():.2f} m")
        return "; ".join(parts)


@pytest.fixture
def gcs_of(tmp_path):
    started = []

    def start(name, extra):
        s = start_sitl(SITL_INSTANCES[name], "px4", tmp_path, extra_args=extra)
        started.append(s)
        return Gcs(s)

    yield start
    for s in started:
        s.stop()


def test_a_full_pack_hovers_on_a_realistic_current_and_sags(gcs_of):
    g = gcs_of("full", ["--takeoff", "5"])
    g.wait(lambda: g.last["BATTERY_STATUS"], 30, "BATTERY_STATUS")
    b = g.last["BATTERY_STATUS"]
    assert b.voltages[4:] == [65535] * 6, "a 4S pack"
    g.wait(lambda: abs(g.alt() - 5.0) < 0.1, 90, "the hover at 5 m")
    g.wait(lambda: g.last["BATTERY_STATUS"].current_consumed >= 5, 60, "some charge consumed")
    b, s = g.last["BATTERY_STATUS"], g.last["SYS_STATUS"]
    current = b.current_battery / 100.0
    volts = sum(b.voltages[:4]) / 1000.0
    print(f"\nhover: {current:.1f} A at {volts:.2f} V, {b.current_consumed} mAh, "
          f"{b.battery_remaining} %, {b.time_remaining / 60:.1f} min left; {g.describe()}")
    assert 12.0 < current < 22.0, f"hover current {current} A"
    assert 15.5 < volts < 16.8, f"voltage {volts} V sags under load below the full 16.8 V"
    assert b.battery_remaining in (98, 99, 100)
    assert 12 * 60 < b.time_remaining < 20 * 60, b.time_remaining
    assert CHARGE[b.charge_state] == "OK"
    # SYS_STATUS carries the same values.
    assert abs(s.voltage_battery / 1000.0 - volts) < 0.1
    assert abs(s.current_battery / 100.0 - current) < 2.0
    assert s.battery_remaining == b.battery_remaining
    assert g.last["HEARTBEAT"].system_status == mavlink.MAV_STATE_ACTIVE


def test_a_draining_pack_warns_returns_and_lands(gcs_of, tmp_path):
    params = tmp_path / "battery.params"
    params.write_text("1\t1\tCOM_LOW_BAT_ACT\t3\t6\n")
    g = gcs_of("failsafe", ["--takeoff", "5", "--params", str(params),
                            "--sitl-arg=--battery-capacity=2500", "--sitl-arg=--battery-start=0.16"])
    g.wait(lambda: any("Low battery level" in t for t in g.texts), 60, "the low-battery warning")
    g.wait(lambda: any("Critical battery level" in t for t in g.texts), 120, "the critical level")
    g.wait(lambda: g.last["HEARTBEAT"].system_status == mavlink.MAV_STATE_CRITICAL, 10, "system_status CRITICAL")
    g.wait(lambda: ((g.last["HEARTBEAT"].custom_mode >> 16) & 0xFF, (g.last["HEARTBEAT"].custom_mode >> 24) & 0xFF)
           == (PX4_MAIN_AUTO, PX4_SUB_RTL), 10, "AUTO.RTL")
    g.wait(lambda: any("Emergency battery level" in t for t in g.texts), 120, "the emergency level")
    g.wait(lambda: g.last["HEARTBEAT"].system_status == mavlink.MAV_STATE_EMERGENCY, 10, "system_status EMERGENCY")
    g.wait(lambda: not g.armed() and g.alt() < 0.2, 120, "landed and disarmed")
    b = g.last["BATTERY_STATUS"]
    print(f"\nfailsafe: {g.texts}\nstates (system_status, main, sub, charge_state): {g.states}\n{g.describe()}")
    assert b.battery_remaining > 0, "landed before the pack ran empty"
    low = [t for t in g.texts if "battery level" in t]
    assert len(low) == 3, f"each level announced once: {low}"
    assert "return advised" in low[0] and "returning" in low[1] and "landing" in low[2], low
    # The charge state went OK/LOW -> CRITICAL -> EMERGENCY, with the vehicle's state.
    charges = [CHARGE.get(s[3]) for s in g.states]
    for a, b_ in (("LOW", "CRITICAL"), ("CRITICAL", "EMERGENCY")):
        assert a in charges and b_ in charges and charges.index(a) < charges.index(b_), charges
    assert (mavlink.MAV_STATE_CRITICAL, PX4_MAIN_AUTO, PX4_SUB_RTL, 3) in g.states, g.states
    assert any(s[0] == mavlink.MAV_STATE_EMERGENCY and (s[1], s[2]) == (PX4_MAIN_AUTO, PX4_SUB_LAND) and s[3] == 4
               for s in g.states), g.states
    s = g.last["SYS_STATUS"]
    assert not s.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_SENSOR_BATTERY, "the battery is unhealthy"
