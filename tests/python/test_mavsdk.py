"""End-to-end flight of the real SITL with the native MAVSDK 4.x Python binding (`mavsdk` on
PyPI, synchronous API): connect, download every parameter, set a gain, arm, take off to 5 m,
goto_location 20 m away, 5 s of offboard velocity, return to launch, land, disarm.

MAVSDK >= 4 has no ``System()`` + ``connect()`` (that was the gRPC wrapper, now ``mavsdk-grpc``):
the binding is ``Mavsdk(Configuration)`` + ``add_any_connection("udpin://127.0.0.1:PORT")`` +
``first_autopilot(timeout)``. Every MAVSDK call raises on a non-success result.
Durations of the flight are measured in simulated time (ATTITUDE.time_boot_ms via
``telemetry.attitude_euler().timestamp_us``).
"""

from __future__ import annotations

import math
import time

import pytest
from pymavlink import mavutil

from mavsdk import Autopilot, ComponentType, Configuration, ConnectionResult, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.offboard import Offboard, VelocityNedYaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

from conftest import HOME_AMSL, HOME_LAT, HOME_LON, ne_offset, offset_latlon

SITL_INSTANCES = {"px4": 3, "ardupilot": 4}

pytestmark = pytest.mark.timeout(300)

TAKEOFF_ALT = 5.0
GOTO_NORTH, GOTO_EAST = 12.0, 16.0  # 20 m from home
OFFBOARD_SPEED = 2.0
OFFBOARD_TIME = 5.0
POLL = 0.02  # s wall between telemetry polls

REQUIRED_PARAMS = ("RATE_CTRL", "AC_K1_P", "ECAA_G3_Q", "MIS_TAKEOFF_ALT", "RTL_RETURN_ALT")


def param_count_of(sitl) -> int:
    """PARAM_VALUE.param_count as the autopilot reports it, asked on the side by pymavlink
    (PARAM_REQUEST_READ index 0 to the vehicle's own API port; it answers every peer)."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{sitl.vehicle_port}", source_system=254)
    try:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            conn.mav.param_request_read_send(1, 1, b"", 0)
            m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
            if m is not None and m.get_srcSystem() == 1:
                return m.param_count
        raise AssertionError(f"no PARAM_VALUE for PARAM_REQUEST_READ(index 0) sent to 127.0.0.1:{sitl.vehicle_port}")
    finally:
        conn.close()


class Drone:
    def __init__(self, sitl, personality):
        self.sitl = sitl
        self.personality = personality
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self.system = None
        self.deviations = []
        self.statustext = []
        self.home = (HOME_LAT, HOME_LON, HOME_AMSL)

    def connect(self):
        url = f"udpin://127.0.0.1:{self.sitl.api_port}"
        r = self.mavsdk.add_any_connection(url)
        assert r == ConnectionResult.SUCCESS, f"add_any_connection({url}): {r.name}"
        self.system = self.mavsdk.first_autopilot(20.0)
        assert self.system is not None, f"no autopilot on {url} within 20 s"
        self.telemetry = Telemetry(self.system)
        self.action = Action(self.system)
        self.param = Param(self.system)
        self.offboard = Offboard(self.system)
        self.statustext = []
        self.telemetry.subscribe_status_text(lambda st, _ud: self.statustext.append(st.text))

    def expect(self, ok: bool, what: str):
        """A check that does not stop the flight (mode reporting): collected, asserted at the end."""
        if not ok:
            msg = f"{what}; {self.describe()}"
            print(f"[{self.personality}] DEVIATION: {msg}", flush=True)
            self.deviations.append(msg)

    def do(self, call, *args):
        """A MAVSDK call; its exception (it raises on any non-success) gets the vehicle state."""
        try:
            return call(*args)
        except Exception as e:
            raise AssertionError(f"[{self.personality}] {call.__name__}{args} raised {e!r}; {self.describe()}") from e

    def close(self):
        self.mavsdk.destroy()

    # ---- state ----------------------------------------------------------------------------
    def sim_s(self) -> float:
        return self.telemetry.attitude_euler().timestamp_us * 1e-6

    def ne(self):
        p = self.telemetry.position()
        return ne_offset(self.home[0], self.home[1], p.latitude_deg, p.longitude_deg)

    def rel_alt(self) -> float:
        return self.telemetry.position().relative_altitude_m

    def speed(self) -> float:
        v = self.telemetry.velocity_ned()
        return math.sqrt(v.north_m_s**2 + v.east_m_s**2 + v.down_m_s**2)

    def dist_to(self, north, east) -> float:
        n, e = self.ne()
        return math.hypot(n - north, e - east)

    def describe(self) -> str:
        t = self.telemetry
        try:
            n, e = self.ne()
            p = t.position()
            v = t.velocity_ned()
            return (
                f"sim t={self.sim_s():.2f}s mode={t.flight_mode().name} armed={t.armed()} "
                f"in_air={t.in_air()} landed={t.landed_state().name} N={n:.2f} E={e:.2f} "
                f"rel_alt={p.relative_altitude_m:.2f} v=({v.north_m_s:.2f},{v.east_m_s:.2f},{v.down_m_s:.2f})"
                + (f" statustext={self.statustext[-5:]}" if self.statustext else "")
            )
        except Exception as ex:  # describing must never hide the real failure
            return f"<telemetry unavailable: {ex!r}>"

    def wait(self, pred, timeout: float, what):
        deadline = time.monotonic() + timeout
        while True:
            r = pred()
            if r:
                return r
            if time.monotonic() > deadline:
                what = what() if callable(what) else what
                raise AssertionError(f"[{self.personality}] timed out after {timeout:.0f} s waiting for {what}; {self.describe()}")
            self.sitl.assert_alive()
            time.sleep(POLL)

    def wait_steady(self, pred, hold_s: float, timeout: float, what: str):
        since = [None]

        def steady():
            now = self.sim_s()
            if pred():
                if since[0] is None:
                    since[0] = now
                return now - since[0] >= hold_s
            since[0] = None
            return False

        return self.wait(steady, timeout, f"{what} (held for {hold_s} s simulated)")


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_mavsdk_flight(sitl):
    personality = sitl.personality
    px4 = personality == "px4"
    d = Drone(sitl, personality)
    try:
        fly(d, sitl, px4)
    finally:
        d.close()


def fly(d: Drone, sitl, px4: bool):
    personality = d.personality
    step = lambda s: print(f"[{personality}] {s}; {d.describe()}", flush=True)

    # ---- connect ---------------------------------------------------------------------------
    d.connect()
    want = Autopilot.PX4 if px4 else Autopilot.ARDUPILOT
    assert d.system.autopilot_type() == want, f"MAVSDK sees autopilot {d.system.autopilot_type().name}, expected {want.name}"
    assert d.system.is_connected()
    t = d.telemetry
    d.wait(lambda: d.sim_s() > 0, 10, "ATTITUDE (simulated time)")
    d.wait(lambda: not math.isnan(t.position().latitude_deg), 10, "GLOBAL_POSITION_INT")

    def health_ok():
        h = t.health()
        return (h.is_global_position_ok and h.is_home_position_ok and h.is_local_position_ok
                and h.is_gyrometer_calibration_ok and h.is_accelerometer_calibration_ok and h.is_armable)

    d.wait(health_ok, 20, lambda: f"health ok ({vars(t.health())})")
    home = t.home()
    assert abs(home.latitude_deg - HOME_LAT) < 1e-6 and abs(home.longitude_deg - HOME_LON) < 1e-6, (
        f"home {home.latitude_deg}, {home.longitude_deg} is not PX4's default"
    )
    assert abs(home.absolute_altitude_m - HOME_AMSL) < 1.0, f"home altitude {home.absolute_altitude_m}"
    d.home = (home.latitude_deg, home.longitude_deg, home.absolute_altitude_m)
    assert t.armed() is False, "armed at start"
    assert d.dist_to(0, 0) < 0.5 and abs(d.rel_alt()) < 0.3, "vehicle not on the ground at home"
    d.wait(lambda: t.landed_state() == LandedState.ON_GROUND, 10, "landed_state ON_GROUND")
    assert not t.in_air()
    gps = t.gps_info()
    assert gps.num_satellites > 0 and gps.fix_type.value >= 3, f"gps_info {vars(gps)}"
    step("connected, healthy")

    # ---- every parameter -------------------------------------------------------------------
    count = param_count_of(sitl)
    allp = d.do(d.param.get_all_params)
    ints = {p.name: p.value for p in allp.int_params}
    floats = {p.name: p.value for p in allp.float_params}
    n = len(ints) + len(floats) + len(allp.custom_params)
    assert n == count, (
        f"get_all_params returned {n} parameters ({len(ints)} int, {len(floats)} float), "
        f"PARAM_VALUE.param_count is {count}"
    )
    for name in REQUIRED_PARAMS:
        assert name in ints or name in floats, f"parameter {name} missing"
    assert ints.get("RATE_CTRL") == 1, f"RATE_CTRL decoded as {ints.get('RATE_CTRL')!r} (int encoding for {personality})"
    assert floats.get("AC_K1_P") == 25.0, f"AC_K1_P default {floats.get('AC_K1_P')!r}"
    step(f"{n} parameters downloaded (param_count {count})")

    d.do(d.param.set_param_float, "AC_K1_P", 30.0)
    back = d.param.get_param_float("AC_K1_P")
    assert back == 30.0, f"AC_K1_P reads back {back!r}"
    step("AC_K1_P set to 30.0 and read back")

    # ---- arm and take off -------------------------------------------------------------------
    d.do(d.action.set_takeoff_altitude, TAKEOFF_ALT)
    assert d.action.get_takeoff_altitude() == TAKEOFF_ALT
    if px4:  # MAVSDK-PX4 stores it in MIS_TAKEOFF_ALT and sends NAV_TAKEOFF with NaN
        assert d.param.get_param_float("MIS_TAKEOFF_ALT") == TAKEOFF_ALT
    d.do(d.action.arm)
    d.wait(t.armed, 5, "telemetry.armed() after arm()")
    d.do(d.action.takeoff)
    d.wait(t.in_air, 15, "telemetry.in_air() after takeoff()")
    d.wait_steady(lambda: abs(d.rel_alt() - TAKEOFF_ALT) < 0.5 and d.speed() < 0.3, 1.0, 60,
                  f"relative_altitude_m {TAKEOFF_ALT} +- 0.5")
    assert d.dist_to(0, 0) < 1.0, f"take-off drifted {d.dist_to(0, 0):.2f} m"
    d.wait(lambda: t.landed_state() == LandedState.IN_AIR, 5, "landed_state IN_AIR")
    # PX4: AUTO.TAKEOFF then AUTO.LOITER (Hold); ArduCopter: GUIDED, which MAVSDK decodes as Offboard.
    want_mode = FlightMode.HOLD if px4 else FlightMode.OFFBOARD
    try:
        d.wait(lambda: t.flight_mode() == want_mode, 10, f"flight mode {want_mode.name} after the take-off")
    except AssertionError as e:
        d.expect(False, str(e))
    pv = t.position_velocity_ned()
    assert abs(-pv.position.down_m - TAKEOFF_ALT) < 0.5, f"position_velocity_ned down {pv.position.down_m}"
    step("at take-off altitude")

    # ---- goto 20 m away ------------------------------------------------------------------------
    lat, lon = offset_latlon(d.home[0], d.home[1], GOTO_NORTH, GOTO_EAST)
    yaw = t.attitude_euler().yaw_deg
    d.do(d.action.goto_location, lat, lon, d.home[2] + TAKEOFF_ALT, yaw)
    d.wait(lambda: d.dist_to(GOTO_NORTH, GOTO_EAST) < 15.0, 20, "the vehicle moving towards the goto point")
    d.wait_steady(lambda: d.dist_to(GOTO_NORTH, GOTO_EAST) < 1.0 and d.speed() < 0.3
                  and abs(d.rel_alt() - TAKEOFF_ALT) < 0.5, 1.0, 60,
                  f"position within 1 m of the goto point ({GOTO_NORTH} N, {GOTO_EAST} E) at {TAKEOFF_ALT} m")
    pv = t.position_velocity_ned()
    assert math.hypot(pv.position.north_m - GOTO_NORTH, pv.position.east_m - GOTO_EAST) < 1.0, (
        f"position_velocity_ned ({pv.position.north_m:.2f}, {pv.position.east_m:.2f}) not within 1 m of the goto point"
    )
    d.expect(t.flight_mode() == want_mode, f"flight mode {t.flight_mode().name} after goto_location, expected {want_mode.name}")
    step(f"at the goto point, {d.dist_to(GOTO_NORTH, GOTO_EAST):.2f} m off")

    # ---- offboard velocity, 5 s north at 2 m/s ----------------------------------------------
    yaw = t.attitude_euler().yaw_deg
    d.offboard.set_velocity_ned(VelocityNedYaw(OFFBOARD_SPEED, 0.0, 0.0, yaw))
    d.do(d.offboard.start)
    t0 = d.sim_s()
    p0 = t.position_velocity_ned().position
    samples = []  # (sim s, PositionVelocityNed)
    bad_modes = set()

    def window_done():
        now = d.sim_s()
        if not samples or samples[-1][0] != now:
            samples.append((now, t.position_velocity_ned()))
        m = t.flight_mode()
        if m != FlightMode.OFFBOARD:
            bad_modes.add(m.name)
        return now - t0 >= OFFBOARD_TIME

    d.wait(window_done, OFFBOARD_TIME / 2 * 3 + 10, f"{OFFBOARD_TIME} s of simulated offboard flight")
    active = d.offboard.is_active()
    p1 = samples[-1][1].position
    d.do(d.offboard.stop)
    dx, dy = p1.north_m - p0.north_m, p1.east_m - p0.east_m
    late = [pv for (s, pv) in samples if s - t0 >= OFFBOARD_TIME - 2]
    vn_mean = sum(pv.velocity.north_m_s for pv in late) / max(1, len(late))
    ve_max = max((abs(pv.velocity.east_m_s) for pv in late), default=float("nan"))
    z_err = max(abs(-pv.position.down_m - TAKEOFF_ALT) for (_, pv) in samples)
    step(f"offboard window: dx={dx:.2f} dy={dy:.2f} vn_mean(last 2 s)={vn_mean:.2f} |ve|max={ve_max:.2f} z_err={z_err:.2f}")
    assert active, "offboard.is_active() False at the end of the window (MAVSDK stopped streaming)"
    assert not bad_modes, f"flight mode left OFFBOARD during the window: {sorted(bad_modes)}"
    assert abs(dx - OFFBOARD_SPEED * OFFBOARD_TIME) <= 2.0, f"moved {dx:.2f} m north, expected 10 +- 2 m"
    assert abs(dy) < 1.0, f"drifted {dy:.2f} m east"
    assert len(late) >= 5, f"only {len(late)} samples in the last 2 s"
    assert abs(vn_mean - OFFBOARD_SPEED) < 0.3, f"mean north velocity {vn_mean:.2f} m/s"
    assert ve_max < 0.5, f"east velocity up to {ve_max:.2f} m/s"
    assert z_err < 1.0, f"altitude off by {z_err:.2f} m in the window"
    d.wait_steady(lambda: d.speed() < 0.3, 1.0, 30, "the vehicle stopping after offboard.stop()")
    if px4:
        d.expect(t.flight_mode() == FlightMode.HOLD, f"flight mode {t.flight_mode().name} after offboard.stop()")
    step("offboard ok")

    # ---- return to launch, land, disarm ------------------------------------------------------
    d.do(d.action.return_to_launch)
    d.wait(lambda: t.flight_mode() == FlightMode.RETURN_TO_LAUNCH or not t.armed(), 5, "flight mode RETURN_TO_LAUNCH")
    d.wait(lambda: d.dist_to(0, 0) < 1.0, 90, "the vehicle within 1 m of home horizontally")
    alt_home = d.rel_alt()
    step("over home")
    try:  # RTL lands at home by itself; only if it hovers there, land()
        d.wait(lambda: d.rel_alt() < alt_home - 1.0 or not t.armed()
               or t.landed_state() in (LandedState.LANDING, LandedState.ON_GROUND), 30, "RTL descending")
    except AssertionError:
        step("RTL hovers over home: land()")
        d.do(d.action.land)
    max_off = [0.0]

    def landed():
        max_off[0] = max(max_off[0], d.dist_to(0, 0))
        return not t.armed() and t.landed_state() == LandedState.ON_GROUND and not t.in_air()

    d.wait(landed, 90, "landed and disarmed (armed() False, landed_state ON_GROUND)")
    assert d.rel_alt() < 0.3, f"disarmed {d.rel_alt():.2f} m above home"
    assert d.dist_to(0, 0) < 1.0, f"landed {d.dist_to(0, 0):.2f} m from home"
    assert max_off[0] < 1.0, f"drifted up to {max_off[0]:.2f} m from home during the descent"
    step("landed and disarmed")
    assert not d.deviations, f"{len(d.deviations)} deviation(s) during an otherwise complete flight:\n" + "\n".join(d.deviations)
