"""Manual control of the real SITL: MAVSDK's manual_control plugin in PX4's POSCTL (sticks give
horizontal velocity up to MPC_VEL_MANUAL, climb rate, yaw rate; centred sticks hold position;
losing the stick stream holds, then follows NAV_RC_ACT), and pymavlink RC_CHANNELS_OVERRIDE in
the ArduPilot personality's LOITER.

MAVSDK sends one MANUAL_CONTROL per set_manual_control_input() call, so the test streams the
sticks from a thread at 20 Hz wall (10 Hz simulated at --speed 2), as a joystick would.
Distances and durations are measured in simulated time.
"""

from __future__ import annotations

import math
import threading
import time

import pytest

from mavsdk.plugins.manual_control import ManualControl
from mavsdk.plugins.telemetry import FlightMode

from test_mission_mavsdk import MissionDrone, angle_diff
from test_mission_pymavlink import Gcs, mavlink

SITL_INSTANCES = {"px4": 13, "ardupilot": 14}

pytestmark = pytest.mark.timeout(240)

STICK_PERIOD = 0.05  # s wall
VEL_MANUAL = 4.0  # m/s at full stick (MPC_VEL_MANUAL), so half stick is 2 m/s
Z_VEL_UP = 2.0  # m/s at full throttle (MPC_Z_VEL_MAX_UP)


class Sticks:
    """Streams MAVSDK manual control input from a thread until stopped."""

    def __init__(self, mc: ManualControl):
        self.mc = mc
        self.value = (0.0, 0.0, 0.5, 0.0)
        self.sent = 0
        self.errors = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        while not self._stop.is_set():
            try:
                self.mc.set_manual_control_input(*self.value)
                self.sent += 1
            except Exception as e:  # reported by the test, never silently
                self.errors.append(repr(e))
            time.sleep(STICK_PERIOD)

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2)


def hold_for(d, seconds, check=None):
    """Waits `seconds` simulated, calling check() on each poll; returns the wall time used."""
    t0 = d.sim_s()
    w0 = time.monotonic()

    def done():
        if check is not None:
            check()
        return d.sim_s() - t0 >= seconds

    d.wait(done, seconds / 2 * 3 + 10, f"{seconds} s simulated")
    return time.monotonic() - w0


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_mavsdk_position_control(sitl):
    d = MissionDrone(sitl, "px4")
    sticks = None
    try:
        d.connect()
        t = d.telemetry
        mc = ManualControl(d.system)
        d.set_params(floats=(("MPC_VEL_MANUAL", VEL_MANUAL), ("MPC_Z_VEL_MAX_UP", Z_VEL_UP), ("MPC_TKO_SPEED", 2.0)),
                     ints=(("NAV_RC_ACT", 2),))
        d.do(d.action.set_takeoff_altitude, 5.0)
        d.do(d.action.arm)
        d.wait(t.armed, 5, "armed")
        d.do(d.action.takeoff)
        d.wait_steady(lambda: abs(d.rel_alt() - 5.0) < 0.5 and d.speed() < 0.3, 1.0, 60, "hovering at 5 m")
        yaw0 = d.heading()
        assert angle_diff(yaw0, 0.0) < 5.0, f"heading {yaw0:.1f} deg at the start, expected north (0)"
        step = lambda s: print(f"[px4] {s}; {d.describe()}", flush=True)

        sticks = Sticks(mc).start()
        d.wait(lambda: sticks.sent >= 5, 5, "stick input flowing")
        d.do(mc.start_position_control)
        d.wait(lambda: t.flight_mode() == FlightMode.POSCTL, 5, "flight mode POSCTL after start_position_control()")
        failures = []

        # Centred sticks hold position (5 s simulated).
        n0, e0 = d.ne()
        a0 = d.rel_alt()
        drift = [0.0, 0.0]

        def track_drift():
            n, e = d.ne()
            drift[0] = max(drift[0], math.hypot(n - n0, e - e0))
            drift[1] = max(drift[1], abs(d.rel_alt() - a0))

        hold_for(d, 5.0, track_drift)
        if drift[0] > 0.5 or drift[1] > 0.5:
            failures.append(f"centred sticks: drifted {drift[0]:.2f} m horizontally, {drift[1]:.2f} m vertically in 5 s")
        step("centred hold")

        def leg(value, seconds, what):
            n0, e0 = d.ne()
            a0 = d.rel_alt()
            y0 = d.heading()
            sticks.value = value
            vel = []
            t0 = d.sim_s()

            def sample():
                if d.sim_s() - t0 > seconds - 1.0:
                    v = t.velocity_ned()
                    vel.append((v.north_m_s, v.east_m_s, -v.down_m_s))

            hold_for(d, seconds, sample)
            sticks.value = (0.0, 0.0, 0.5, 0.0)
            n, e = d.ne()
            out = (n - n0, e - e0, d.rel_alt() - a0, (d.heading() - y0 + 180) % 360 - 180,
                   [sum(c) / max(1, len(vel)) for c in zip(*vel)] if vel else [0, 0, 0])
            step(f"{what}: dN={out[0]:.2f} dE={out[1]:.2f} dAlt={out[2]:.2f} dYaw={out[3]:.1f} "
                 f"v_last_s={[round(x, 2) for x in out[4]]}")
            d.wait_steady(lambda: d.speed() < 0.1, 1.0, 20, f"stopped after {what}")
            return out

        dn, de, da, _, v = leg((0.5, 0.0, 0.5, 0.0), 4.0, "forward stick x=0.5")
        if dn < 4.0 or abs(de) > 1.0 or abs(v[0] - VEL_MANUAL / 2) > 0.5:
            failures.append(f"forward stick (x=0.5, heading north) for 4 s: moved {dn:.2f} N {de:.2f} E, "
                            f"north velocity {v[0]:.2f} m/s, expected ~{VEL_MANUAL / 2} m/s north")
        dn, de, da, _, v = leg((0.0, 0.5, 0.5, 0.0), 4.0, "right stick y=0.5")
        if de < 4.0 or abs(dn) > 1.0 or abs(v[1] - VEL_MANUAL / 2) > 0.5:
            failures.append(f"right stick (y=0.5) for 4 s: moved {dn:.2f} N {de:.2f} E, "
                            f"east velocity {v[1]:.2f} m/s, expected ~{VEL_MANUAL / 2} m/s east")
        dn, de, da, _, v = leg((0.0, 0.0, 0.75, 0.0), 3.0, "throttle z=0.75")
        if da < 1.5 or math.hypot(dn, de) > 0.7:
            failures.append(f"throttle z=0.75 for 3 s: climbed {da:.2f} m (moved {math.hypot(dn, de):.2f} m), "
                            f"expected ~{Z_VEL_UP / 2 * 3:.1f} m")
        dn, de, da, dyaw, _ = leg((0.0, 0.0, 0.5, 0.3), 2.0, "yaw stick r=0.3")
        if dyaw < 30.0 or math.hypot(dn, de) > 0.7 or abs(da) > 0.5:
            failures.append(f"yaw stick r=0.3 for 2 s: heading changed {dyaw:.1f} deg (moved {math.hypot(dn, de):.2f} m, "
                            f"{da:.2f} m vertically), expected a clockwise turn")

        # Stick loss: hold, then NAV_RC_ACT (2 = return).
        sticks.stop()
        w_lost = time.monotonic()
        d.wait_steady(lambda: d.speed() < 0.3, 0.5, 10, "holding after the sticks stopped")
        try:
            d.wait(lambda: t.flight_mode() == FlightMode.RETURN_TO_LAUNCH, 20,
                   "RETURN_TO_LAUNCH (NAV_RC_ACT 2) after losing the sticks")
            step(f"stick loss -> RTL after {time.monotonic() - w_lost:.1f} s wall")
        except AssertionError as e:
            failures.append(str(e))
        assert not sticks.errors, f"set_manual_control_input raised: {sticks.errors[:3]}"
        assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures)
    finally:
        if sticks is not None:
            sticks.stop()
        d.close()


# ------------------------------------------------------------------------------------------------
APM_GUIDED, APM_LOITER = 4, 5


@pytest.mark.parametrize("sitl", ["ardupilot"], indirect=True)
def test_rc_override_loiter(sitl):
    g = Gcs(sitl).connect()
    try:
        g.set_param("MPC_VEL_MANUAL", VEL_MANUAL)
        g.set_param("MPC_Z_VEL_MAX_UP", Z_VEL_UP)
        g.set_param("MPC_TKO_SPEED", 2.0)
        g.set_mode("GUIDED", apm=APM_GUIDED)
        g.wait(lambda: g.last["SYS_STATUS"].onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK,
               15, "pre-arm checks")
        g.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        g.wait(g.armed, 5, "armed")
        g.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0)
        g.wait_steady(lambda: abs(g.rel_alt() - 5.0) < 0.5 and g.speed() < 0.3, 1.0, 60, "hovering at 5 m")
        assert angle_diff(g.heading_deg(), 0.0) < 5.0, f"heading {g.heading_deg():.1f} at the start"
        rc = [1500, 1500, 1500, 1500]
        last = [0.0]

        def stream():
            if time.monotonic() - last[0] >= STICK_PERIOD:
                last[0] = time.monotonic()
                g.conn.mav.rc_channels_override_send(1, 1, *rc, 65535, 65535, 65535, 65535)

        g.tick = stream
        w0 = time.monotonic()
        g.wait(lambda: time.monotonic() - w0 > 0.5, 3, "0.5 s of centred RC override")
        g.set_mode("LOITER", apm=APM_LOITER)
        failures = []

        def leg(ch, pwm, seconds, what):
            n0, e0 = g.ne()
            a0 = g.rel_alt()
            rc[ch] = pwm
            t0 = g.sim_ms
            g.wait(lambda: g.sim_ms - t0 >= seconds * 1000, seconds / 2 * 3 + 10, f"{seconds} s of {what}")
            rc[ch] = 1500
            n, e = g.ne()
            out = (n - n0, e - e0, g.rel_alt() - a0)
            print(f"[ardupilot] {what}: dN={out[0]:.2f} dE={out[1]:.2f} dAlt={out[2]:.2f}", flush=True)
            g.wait_steady(lambda: g.speed() < 0.1, 1.0, 20, f"stopped after {what}")
            return out

        # Centred: holds.
        n0, e0 = g.ne()
        t0 = g.sim_ms
        drift = [0.0]

        def held():
            drift[0] = max(drift[0], g.dist_to(n0, e0))
            return g.sim_ms - t0 >= 3000

        g.wait(held, 15, "3 s centred in LOITER")
        if drift[0] > 0.5:
            failures.append(f"centred RC override in LOITER: drifted {drift[0]:.2f} m in 3 s")
        dn, de, da = leg(1, 1300, 3.0, "pitch stick forward (ch2 1300)")
        if dn < 2.5 or abs(de) > 1.0:
            failures.append(f"pitch forward (ch2 1300 = 40 % of {VEL_MANUAL} m/s) for 3 s: {dn:.2f} N {de:.2f} E")
        dn, de, da = leg(0, 1700, 3.0, "roll stick right (ch1 1700)")
        if de < 2.5 or abs(dn) > 1.0:
            failures.append(f"roll right (ch1 1700) for 3 s: {dn:.2f} N {de:.2f} E")
        dn, de, da = leg(2, 1750, 3.0, "throttle up (ch3 1750)")
        if da < 1.5 or math.hypot(dn, de) > 0.7:
            failures.append(f"throttle up (ch3 1750 = half climb rate, {Z_VEL_UP / 2} m/s) for 3 s: climbed {da:.2f} m")
        if not g.in_mode(apm=APM_LOITER):
            failures.append(f"left LOITER during the RC override: custom_mode {g.hb.custom_mode}")
        assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures) + f"\n{g.describe()}"
    finally:
        g.tick = None
        g.close()
