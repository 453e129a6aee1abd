"""End-to-end flight of the real SITL with pymavlink, as typical pymavlink scripts drive PX4 and
ArduCopter: connect, download every parameter, set a gain, arm, take off to 5 m, go to a point
20 m away, fly offboard/guided velocity set points for 5 s, return to launch, land, disarm.

Every wait is bounded (wall clock) and says what it waited for; durations of the flight itself
are measured in simulated time (the telemetry's time_boot_ms).
"""

from __future__ import annotations

import math
import struct
import time

import pytest
from pymavlink import mavutil

from conftest import HOME_AMSL, HOME_LAT, HOME_LON, ne_offset, offset_latlon

mavlink = mavutil.mavlink

# One instance per personality, distinct from test_mavsdk.py's, so the modules can run in parallel.
SITL_INSTANCES = {"px4": 1, "ardupilot": 2}

pytestmark = pytest.mark.timeout(300)

TAKEOFF_ALT = 5.0  # m above home
GOTO_NORTH, GOTO_EAST = 12.0, 16.0  # 20 m from home
OFFBOARD_SPEED = 2.0  # m/s north
OFFBOARD_TIME = 5.0  # s of simulated time
SETPOINT_PERIOD = 0.05  # s wall: 20 Hz wall = 10 Hz simulated at --speed 2

# SET_POSITION_TARGET_* type_mask bits (POSITION_TARGET_TYPEMASK).
IGNORE_POS = 0b111
IGNORE_VEL = 0b111 << 3
IGNORE_ACC = 0b111 << 6
IGNORE_YAW = 1 << 10
IGNORE_YAW_RATE = 1 << 11
MASK_VELOCITY = IGNORE_POS | IGNORE_ACC | IGNORE_YAW | IGNORE_YAW_RATE  # 3527, ArduPilot docs' velocity mask
MASK_POSITION = IGNORE_VEL | IGNORE_ACC | IGNORE_YAW | IGNORE_YAW_RATE  # 3576

PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD = 4, 6
PX4_SUB_TAKEOFF, PX4_SUB_LOITER, PX4_SUB_RTL, PX4_SUB_LAND = 2, 3, 5, 6
APM_GUIDED, APM_LOITER, APM_RTL, APM_LAND = 4, 5, 6, 9

LANDED = {
    mavlink.MAV_LANDED_STATE_UNDEFINED: "UNDEFINED",
    mavlink.MAV_LANDED_STATE_ON_GROUND: "ON_GROUND",
    mavlink.MAV_LANDED_STATE_IN_AIR: "IN_AIR",
    mavlink.MAV_LANDED_STATE_TAKEOFF: "TAKEOFF",
    mavlink.MAV_LANDED_STATE_LANDING: "LANDING",
}

REQUIRED_PARAMS = ("RATE_CTRL", "AC_K1_P", "ECAA_G3_Q", "MIS_TAKEOFF_ALT", "RTL_RETURN_ALT")


def result_name(r: int) -> str:
    e = mavlink.enums["MAV_RESULT"].get(r)
    return e.name if e else str(r)


def cmd_name(c: int) -> str:
    e = mavlink.enums["MAV_CMD"].get(c)
    return e.name if e else str(c)


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def f32_bits(x: float) -> int:
    return struct.unpack("<I", struct.pack("<f", x))[0]


class Vehicle:
    """A pymavlink connection plus the latest telemetry of the vehicle (sysid 1, compid 1)."""

    def __init__(self, sitl, personality: str):
        self.sitl = sitl
        self.personality = personality
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{sitl.api_port}")
        self.last = {}  # message type -> latest message from the autopilot
        self.hb = None
        self.sim_ms = 0  # latest time_boot_ms seen (simulated time)
        self.statustext = []
        self.landed_states = []  # sequence of distinct EXTENDED_SYS_STATE.landed_state values
        self.tick = None  # called on every pump (set point streaming)
        self.home = (HOME_LAT, HOME_LON, HOME_AMSL)
        self.deviations = []  # failed checks that do not stop the flight (reported at the end)

    def expect(self, ok: bool, what: str):
        """A check that does not stop the flight (mode reporting): collected, asserted at the end."""
        if not ok:
            msg = f"{what}; {self.describe()}"
            print(f"[{self.personality}] DEVIATION: {msg}", flush=True)
            self.deviations.append(msg)

    # ---- receiving ----------------------------------------------------------------------
    def pump(self, timeout: float = 0.02):
        if self.tick is not None:
            self.tick()
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is None:
            return None
        t = msg.get_type()
        if t == "BAD_DATA":
            return None
        if msg.get_srcSystem() != 1 or msg.get_srcComponent() != 1:
            return msg
        self.last[t] = msg
        if t == "HEARTBEAT":
            self.hb = msg
        elif t == "STATUSTEXT":
            self.statustext.append(msg.text)
        elif t == "EXTENDED_SYS_STATE":
            if not self.landed_states or self.landed_states[-1] != msg.landed_state:
                self.landed_states.append(msg.landed_state)
        tb = getattr(msg, "time_boot_ms", None)
        if t in ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE") and tb is not None:
            self.sim_ms = max(self.sim_ms, tb)
        return msg

    def describe(self) -> str:
        parts = [f"sim t={self.sim_ms / 1000:.2f}s"]
        if self.hb is not None:
            parts.append(
                f"mode={self.conn.flightmode} custom_mode={self.hb.custom_mode:#x} "
                f"armed={bool(self.hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)}"
            )
        g = self.last.get("GLOBAL_POSITION_INT")
        if g is not None:
            n, e = self.ne()
            parts.append(f"N={n:.2f} E={e:.2f} rel_alt={g.relative_alt / 1000:.2f} v=({g.vx/100:.2f},{g.vy/100:.2f},{g.vz/100:.2f})")
        lp = self.last.get("LOCAL_POSITION_NED")
        if lp is not None:
            parts.append(f"local=({lp.x:.2f},{lp.y:.2f},{lp.z:.2f})")
        parts.append("landed_states=" + ",".join(LANDED.get(s, str(s)) for s in self.landed_states[-6:]))
        if self.statustext:
            parts.append(f"statustext={self.statustext[-5:]}")
        return "; ".join(parts)

    def wait(self, pred, timeout: float, what: str):
        """Pumps messages until pred() is truthy; fails after `timeout` wall seconds."""
        deadline = time.monotonic() + timeout
        while True:
            r = pred()
            if r:
                return r
            if time.monotonic() > deadline:
                what = what() if callable(what) else what
                raise AssertionError(f"[{self.personality}] timed out after {timeout:.0f} s waiting for {what}; {self.describe()}")
            self.sitl.assert_alive()
            self.pump()

    def wait_msg(self, mtype: str, cond=lambda m: True, timeout: float = 5.0, what: str = "", fail: bool = True):
        """The next message of `mtype` from the autopilot that satisfies cond."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.sitl.assert_alive()
            m = self.pump()
            if m is not None and m.get_type() == mtype and m.get_srcSystem() == 1 and cond(m):
                return m
        if fail:
            raise AssertionError(
                f"[{self.personality}] no {mtype} {what} within {timeout:.0f} s; {self.describe()}"
            )
        return None

    def wait_steady(self, pred, hold_s: float, timeout: float, what: str):
        """Waits until pred() has been true continuously for hold_s of simulated time."""
        since = [None]

        def steady():
            if pred():
                if since[0] is None:
                    since[0] = self.sim_ms
                return self.sim_ms - since[0] >= hold_s * 1000
            since[0] = None
            return False

        return self.wait(steady, timeout, f"{what} (held for {hold_s} s simulated)")

    # ---- state ----------------------------------------------------------------------------
    def armed(self) -> bool:
        return self.hb is not None and bool(self.hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    def in_mode(self, px4=None, apm=None) -> bool:
        """px4 = (main, sub) or main; apm = copter mode number."""
        if self.hb is None:
            return False
        cm = self.hb.custom_mode
        if self.personality == "px4":
            main, sub = (cm >> 16) & 0xFF, (cm >> 24) & 0xFF
            if isinstance(px4, tuple):
                return (main, sub) == px4
            return main == px4
        return cm == apm

    def ne(self):
        g = self.last["GLOBAL_POSITION_INT"]
        return ne_offset(self.home[0], self.home[1], g.lat * 1e-7, g.lon * 1e-7)

    def rel_alt(self) -> float:
        return self.last["GLOBAL_POSITION_INT"].relative_alt / 1000.0

    def speed(self) -> float:
        g = self.last["GLOBAL_POSITION_INT"]
        return math.sqrt(g.vx**2 + g.vy**2 + g.vz**2) / 100.0

    def dist_to(self, north: float, east: float) -> float:
        n, e = self.ne()
        return math.hypot(n - north, e - east)

    def landed_state(self):
        m = self.last.get("EXTENDED_SYS_STATE")
        return None if m is None else m.landed_state

    # ---- sending ---------------------------------------------------------------------------
    @property
    def ts(self):
        return self.conn.target_system

    @property
    def tc(self):
        return self.conn.target_component

    def _await_ack(self, cmd: int, timeout: float):
        ack = self.wait_msg("COMMAND_ACK", lambda m: m.command == cmd, timeout, fail=False)
        while ack is not None and ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
            ack = self.wait_msg("COMMAND_ACK", lambda m: m.command == cmd, 5.0, fail=False)
        return ack

    def command_long(self, cmd: int, *params, expect=mavlink.MAV_RESULT_ACCEPTED, send=None):
        p = list(params) + [0.0] * (7 - len(params))
        for attempt in range(4):  # like a GCS: resend (confirmation + 1) on a missing ack
            if send is not None:
                send()
            else:
                self.conn.mav.command_long_send(self.ts, self.tc, cmd, attempt, *p)
            ack = self._await_ack(cmd, 1.0)
            if ack is not None:
                assert ack.result == expect, (
                    f"[{self.personality}] COMMAND_ACK {cmd_name(cmd)} params={p}: "
                    f"{result_name(ack.result)}, expected {result_name(expect)}; {self.describe()}"
                )
                return ack
        raise AssertionError(f"[{self.personality}] no COMMAND_ACK for {cmd_name(cmd)} after 4 tries; {self.describe()}")

    def command_int(self, cmd: int, frame: int, p1, p2, p3, p4, x: int, y: int, z: float):
        for _ in range(4):
            self.conn.mav.command_int_send(self.ts, self.tc, frame, cmd, 0, 0, p1, p2, p3, p4, x, y, z)
            ack = self._await_ack(cmd, 1.0)
            if ack is not None:
                assert ack.result == mavlink.MAV_RESULT_ACCEPTED, (
                    f"[{self.personality}] COMMAND_ACK {cmd_name(cmd)} (COMMAND_INT frame {frame}): "
                    f"{result_name(ack.result)}; {self.describe()}"
                )
                return ack
        raise AssertionError(f"[{self.personality}] no COMMAND_ACK for COMMAND_INT {cmd_name(cmd)}; {self.describe()}")

    def set_mode(self, name: str, px4=None, apm=None):
        """mavutil's set_mode(name) (DO_SET_MODE with the identity's numbers), its ACK, the heartbeat."""
        mapping = self.conn.mode_mapping()
        assert mapping is not None and name in mapping, (
            f"[{self.personality}] pymavlink has no mode {name!r} for this heartbeat: {sorted(mapping or [])}"
        )
        self.command_long(mavlink.MAV_CMD_DO_SET_MODE, send=lambda: self.conn.set_mode(name))
        self.wait(lambda: self.in_mode(px4, apm), 5.0, f"heartbeat in mode {name}")


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_pymavlink_flight(sitl):
    personality = sitl.personality
    v = Vehicle(sitl, personality)
    px4 = personality == "px4"
    step = lambda s: print(f"[{personality}] t_sim={v.sim_ms / 1000:7.2f}s {s}", flush=True)

    # ---- connect ---------------------------------------------------------------------------
    hb = v.conn.wait_heartbeat(timeout=20)
    assert hb is not None, f"no HEARTBEAT on udpin:127.0.0.1:{sitl.api_port} within 20 s"
    v.wait(lambda: v.hb is not None, 5, "a HEARTBEAT from sysid 1 compid 1")
    hb = v.hb
    assert v.conn.target_system == 1, f"pymavlink locked on sysid {v.conn.target_system}"
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR, f"HEARTBEAT.type {hb.type}"
    want_ap = mavlink.MAV_AUTOPILOT_PX4 if px4 else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.autopilot == want_ap, f"HEARTBEAT.autopilot {hb.autopilot}, expected {want_ap} for {personality}"
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, f"base_mode {hb.base_mode:#x} lacks CUSTOM_MODE_ENABLED"
    assert not v.armed(), "vehicle armed at start"
    v.wait(lambda: v.conn.mavlink20(), 5, "pymavlink switching to MAVLink 2")
    step(f"connected: flightmode {v.conn.flightmode}")

    # ---- telemetry on the ground -----------------------------------------------------------
    streams = ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "GPS_RAW_INT", "SYS_STATUS",
               "VFR_HUD", "EXTENDED_SYS_STATE")
    v.wait(lambda: all(s in v.last for s in streams), 15,
           lambda: f"the default telemetry streams (missing: {[s for s in streams if s not in v.last]})")
    gps = v.last["GPS_RAW_INT"]
    assert gps.fix_type >= 3 and gps.lat != 0, f"GPS_RAW_INT fix_type {gps.fix_type} lat {gps.lat}"
    g = v.last["GLOBAL_POSITION_INT"]
    n, e = v.ne()
    assert math.hypot(n, e) < 0.5, f"vehicle not at PX4's default home: {n:.2f} m N, {e:.2f} m E"
    assert abs(g.relative_alt) < 300, f"relative_alt {g.relative_alt} mm on the ground"
    assert abs(g.alt / 1000 - HOME_AMSL) < 1.0, f"GLOBAL_POSITION_INT.alt {g.alt / 1000} m, home is {HOME_AMSL} m AMSL"
    v.wait(lambda: v.landed_state() == mavlink.MAV_LANDED_STATE_ON_GROUND, 5, "landed_state ON_GROUND")
    # HOME_POSITION on request (MAV_CMD_REQUEST_MESSAGE).
    v.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    home = v.wait_msg("HOME_POSITION", timeout=5, what="after REQUEST_MESSAGE(242)")
    assert abs(home.latitude * 1e-7 - HOME_LAT) < 1e-6 and abs(home.longitude * 1e-7 - HOME_LON) < 1e-6, (
        f"HOME_POSITION {home.latitude} {home.longitude}"
    )
    assert abs(home.altitude / 1000 - HOME_AMSL) < 1.0, f"HOME_POSITION altitude {home.altitude} mm"
    v.home = (home.latitude * 1e-7, home.longitude * 1e-7, home.altitude / 1000)
    step("telemetry ok")

    # ---- every parameter -------------------------------------------------------------------
    params = {}  # index -> PARAM_VALUE
    counts = set()
    v.conn.mav.param_request_list_send(v.ts, v.tc)
    deadline = time.monotonic() + 40
    rerequests = 0
    last_new = time.monotonic()
    while True:
        m = v.pump()
        if m is not None and m.get_type() == "PARAM_VALUE" and m.param_index != 65535:
            counts.add(m.param_count)
            if m.param_index not in params:
                last_new = time.monotonic()
            params[m.param_index] = m
        if counts and len(params) >= max(counts):
            break
        assert time.monotonic() < deadline, (
            f"param download incomplete after 40 s: {len(params)} of {sorted(counts)} "
            f"({rerequests} re-requests); {v.describe()}"
        )
        if time.monotonic() - last_new > 2.0:
            # What a GCS does: re-request the missing indices one by one.
            assert counts, "no PARAM_VALUE at all after PARAM_REQUEST_LIST"
            missing = [i for i in range(max(counts)) if i not in params][:10]
            for i in missing:
                v.conn.mav.param_request_read_send(v.ts, v.tc, b"", i)
            rerequests += len(missing)
            last_new = time.monotonic()
    assert len(counts) == 1, f"param_count not constant: {sorted(counts)}"
    count = counts.pop()
    assert sorted(params) == list(range(count)), (
        f"indices received {sorted(params)[:5]}... not 0..{count - 1}: missing "
        f"{[i for i in range(count) if i not in params]}, extra {[i for i in params if i >= count]}"
    )
    names = {m.param_id: m for m in params.values()}
    assert len(names) == count, f"{count} indices but {len(names)} distinct names"
    for name in REQUIRED_PARAMS:
        assert name in names, f"parameter {name} missing from {sorted(names)}"
    assert 50 <= count <= 500, f"param_count {count}"
    rc = names["RATE_CTRL"]
    assert rc.param_type == mavlink.MAV_PARAM_TYPE_INT32, f"RATE_CTRL type {rc.param_type}"
    if px4:  # PX4 identity: int params bytewise in the float field
        assert f32_bits(rc.param_value) == 1, f"RATE_CTRL=1 not bytewise-encoded: {rc.param_value!r}"
    else:  # ArduPilot: C cast
        assert rc.param_value == 1.0, f"RATE_CTRL=1 not cast-encoded: {rc.param_value!r}"
    k1 = names["AC_K1_P"]
    assert k1.param_type == mavlink.MAV_PARAM_TYPE_REAL32 and k1.param_value == 25.0, (
        f"AC_K1_P default {k1.param_value} type {k1.param_type}"
    )
    step(f"{count} parameters downloaded ({rerequests} re-requested)")

    # ---- set a gain and read it back --------------------------------------------------------
    v.conn.mav.param_set_send(v.ts, v.tc, b"AC_K1_P", 30.0, mavlink.MAV_PARAM_TYPE_REAL32)
    echo = v.wait_msg("PARAM_VALUE", lambda m: m.param_id == "AC_K1_P", 5, "echo of PARAM_SET AC_K1_P")
    assert f32_bits(echo.param_value) == f32_bits(30.0), f"PARAM_SET echo {echo.param_value!r}, expected 30.0 exactly"
    assert echo.param_type == mavlink.MAV_PARAM_TYPE_REAL32, f"echo type {echo.param_type}"
    assert echo.param_index == k1.param_index and echo.param_count == count, (
        f"echo index/count {echo.param_index}/{echo.param_count}, listed {k1.param_index}/{count}"
    )
    v.conn.mav.param_request_read_send(v.ts, v.tc, b"AC_K1_P", -1)
    back = v.wait_msg("PARAM_VALUE", lambda m: m.param_id == "AC_K1_P", 5, "reply to PARAM_REQUEST_READ AC_K1_P")
    assert f32_bits(back.param_value) == f32_bits(30.0), f"AC_K1_P reads back {back.param_value!r}"
    v.conn.mav.param_request_read_send(v.ts, v.tc, b"", k1.param_index)
    back = v.wait_msg("PARAM_VALUE", lambda m: m.param_index == k1.param_index, 5, "reply to PARAM_REQUEST_READ by index")
    assert back.param_id == "AC_K1_P" and back.param_value == 30.0, f"by index: {back.param_id}={back.param_value}"
    step("AC_K1_P set to 30.0 and read back")

    # ---- arm and take off -------------------------------------------------------------------
    if not px4:  # ArduCopter takes off in GUIDED
        v.set_mode("GUIDED", apm=APM_GUIDED)
    v.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    v.wait(v.armed, 5, "HEARTBEAT armed flag after COMPONENT_ARM_DISARM")
    step("armed")
    if px4:  # PX4 semantics: param7 AMSL, NaN = unset
        nan = float("nan")
        v.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, v.home[2] + TAKEOFF_ALT)
    else:  # ArduCopter semantics: param7 relative altitude, unused params 0
        v.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, TAKEOFF_ALT)
    v.wait(lambda: v.landed_state() in (mavlink.MAV_LANDED_STATE_TAKEOFF, mavlink.MAV_LANDED_STATE_IN_AIR), 10,
           "landed_state TAKEOFF or IN_AIR")
    v.wait_steady(lambda: abs(v.rel_alt() - TAKEOFF_ALT) < 0.5 and v.speed() < 0.3, 1.0, 60,
                  f"relative altitude {TAKEOFF_ALT} +- 0.5 m")
    n, e = v.ne()
    assert math.hypot(n, e) < 1.0, f"take-off drifted {n:.2f} m N {e:.2f} m E"
    v.wait(lambda: v.landed_state() == mavlink.MAV_LANDED_STATE_IN_AIR, 5, "landed_state IN_AIR at altitude")
    if px4:
        try:
            v.wait(lambda: v.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_LOITER)), 10, "AUTO.LOITER after the take-off")
        except AssertionError as e:
            v.expect(False, str(e))
    else:
        v.expect(v.in_mode(apm=APM_GUIDED), "mode left GUIDED after the take-off (ArduCopter stays in GUIDED)")
    lp = v.last["LOCAL_POSITION_NED"]
    assert abs(-lp.z - TAKEOFF_ALT) < 0.5, f"LOCAL_POSITION_NED.z {lp.z} at {v.rel_alt():.2f} m relative"
    assert v.armed()
    step(f"at {v.rel_alt():.2f} m")

    # ---- go to a point 20 m away ------------------------------------------------------------
    lat, lon = offset_latlon(v.home[0], v.home[1], GOTO_NORTH, GOTO_EAST)
    if px4:  # MAVSDK/QGC-style reposition: COMMAND_INT, MAV_FRAME_GLOBAL (AMSL), change-mode flag
        v.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL, -1,
                      mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, float("nan"),
                      round(lat * 1e7), round(lon * 1e7), v.home[2] + TAKEOFF_ALT)
    else:  # ArduCopter GUIDED: one position target, relative altitude (as dronekit's simple_goto)
        v.conn.mav.set_position_target_global_int_send(
            0, v.ts, v.tc, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MASK_POSITION,
            round(lat * 1e7), round(lon * 1e7), TAKEOFF_ALT, 0, 0, 0, 0, 0, 0, 0, 0)
    v.wait(lambda: v.dist_to(GOTO_NORTH, GOTO_EAST) < 15.0, 20, "the vehicle moving towards the goto point")
    v.wait_steady(lambda: v.dist_to(GOTO_NORTH, GOTO_EAST) < 1.0 and v.speed() < 0.3
                  and abs(v.rel_alt() - TAKEOFF_ALT) < 0.5, 1.0, 60,
                  f"position within 1 m of the goto point {GOTO_NORTH} N {GOTO_EAST} E at {TAKEOFF_ALT} m")
    lp = v.last["LOCAL_POSITION_NED"]
    assert math.hypot(lp.x - GOTO_NORTH, lp.y - GOTO_EAST) < 1.0, (
        f"LOCAL_POSITION_NED ({lp.x:.2f},{lp.y:.2f}) not within 1 m of ({GOTO_NORTH},{GOTO_EAST})"
    )
    if px4:
        v.expect(v.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_LOITER)), "not in AUTO.LOITER after DO_REPOSITION")
    else:
        v.expect(v.in_mode(apm=APM_GUIDED), "not in GUIDED after the GUIDED position target")
    step(f"at the goto point, {v.dist_to(GOTO_NORTH, GOTO_EAST):.2f} m off")

    # ---- offboard / guided velocity for 5 s -------------------------------------------------
    last_sent = [0.0]
    sent = [0]

    def stream():
        now = time.monotonic()
        if now - last_sent[0] >= SETPOINT_PERIOD:
            last_sent[0] = now
            sent[0] += 1
            v.conn.mav.set_position_target_local_ned_send(
                0, v.ts, v.tc, mavlink.MAV_FRAME_LOCAL_NED, MASK_VELOCITY,
                0, 0, 0, OFFBOARD_SPEED, 0, 0, 0, 0, 0, 0, 0)

    if px4:
        v.tick = stream  # PX4 wants set points flowing before it accepts OFFBOARD
        v.wait(lambda: sent[0] >= 10, 5, "10 set points sent")
        v.set_mode("OFFBOARD", px4=PX4_MAIN_OFFBOARD)
    else:
        v.set_mode("GUIDED", apm=APM_GUIDED)
        v.tick = stream
    t0 = v.sim_ms
    lp0 = v.last["LOCAL_POSITION_NED"]
    samples = []
    modes_ok = [True]

    def window_done():
        m = v.last["LOCAL_POSITION_NED"]
        if not samples or samples[-1].time_boot_ms != m.time_boot_ms:
            samples.append(m)
        if not v.in_mode(px4=PX4_MAIN_OFFBOARD, apm=APM_GUIDED):
            modes_ok[0] = False
        return m.time_boot_ms - t0 >= OFFBOARD_TIME * 1000

    v.wait(window_done, OFFBOARD_TIME / 2 * 3 + 10, f"{OFFBOARD_TIME} s of simulated time of velocity set points")
    lp1 = samples[-1]
    if px4:
        v.set_mode("LOITER", px4=(PX4_MAIN_AUTO, PX4_SUB_LOITER))
    else:
        v.set_mode("LOITER", apm=APM_LOITER)
    v.tick = None
    dx, dy = lp1.x - lp0.x, lp1.y - lp0.y
    late = [s for s in samples if s.time_boot_ms - t0 >= (OFFBOARD_TIME - 2) * 1000]
    vx_mean = sum(s.vx for s in late) / max(1, len(late))
    vy_max = max((abs(s.vy) for s in late), default=float("nan"))
    z_err = max(abs(-s.z - TAKEOFF_ALT) for s in samples)
    step(f"velocity window: dx={dx:.2f} dy={dy:.2f} vx_mean(last 2 s)={vx_mean:.2f} |vy|max={vy_max:.2f} "
         f"z_err={z_err:.2f}, {sent[0]} set points, {len(samples)} samples")
    assert modes_ok[0], f"the vehicle left OFFBOARD/GUIDED during the velocity window; {v.describe()}"
    assert abs(dx - OFFBOARD_SPEED * OFFBOARD_TIME) <= 2.0, (
        f"moved {dx:.2f} m north in {OFFBOARD_TIME} s at {OFFBOARD_SPEED} m/s, expected 10 +- 2 m"
    )
    assert abs(dy) < 1.0, f"drifted {dy:.2f} m east during the northward velocity window"
    assert len(late) >= 5, f"only {len(late)} LOCAL_POSITION_NED samples in the last 2 s"
    assert abs(vx_mean - OFFBOARD_SPEED) < 0.3, f"mean north velocity {vx_mean:.2f} m/s, expected {OFFBOARD_SPEED}"
    assert vy_max < 0.5, f"east velocity up to {vy_max:.2f} m/s"
    assert z_err < 1.0, f"altitude off by {z_err:.2f} m during the velocity window"
    v.wait_steady(lambda: v.speed() < 0.3, 1.0, 30, "the vehicle stopping in LOITER after the velocity window")
    step("velocity window ok, holding")

    # ---- return to launch and land ------------------------------------------------------------
    v.command_long(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    v.wait(lambda: v.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_RTL), apm=APM_RTL)
           or not v.armed(), 5, "heartbeat in RTL mode")
    v.wait(lambda: v.dist_to(0, 0) < 1.0, 90, "the vehicle within 1 m of home horizontally")
    alt_home = v.rel_alt()
    step(f"over home at {alt_home:.2f} m")
    landing = v.wait_msg(  # RTL lands by itself (PX4 and ArduCopter); otherwise command LAND
        "GLOBAL_POSITION_INT",
        lambda m: m.relative_alt / 1000 < alt_home - 1.0 or not v.armed()
        or v.landed_state() in (mavlink.MAV_LANDED_STATE_LANDING, mavlink.MAV_LANDED_STATE_ON_GROUND),
        timeout=30, fail=False)
    if landing is None:
        step("RTL hovers over home: commanding NAV_LAND")
        v.command_long(mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, float("nan"), 0, 0, 0)
    max_off = [0.0]

    def landed_and_disarmed():
        max_off[0] = max(max_off[0], v.dist_to(0, 0))
        return (not v.armed() and v.landed_state() == mavlink.MAV_LANDED_STATE_ON_GROUND)

    v.wait(landed_and_disarmed, 90, "landing at home and disarming (armed flag clear, landed_state ON_GROUND)")
    v.wait_msg("HEARTBEAT", lambda m: m.get_srcComponent() == 1, 5, "after disarm")
    assert not v.armed(), "armed flag back after disarm"
    assert v.rel_alt() < 0.3, f"disarmed at {v.rel_alt():.2f} m above home"
    assert v.dist_to(0, 0) < 1.0, f"landed {v.dist_to(0, 0):.2f} m from home"
    assert max_off[0] < 1.0, f"drifted up to {max_off[0]:.2f} m from home during the descent"
    assert mavlink.MAV_LANDED_STATE_IN_AIR in v.landed_states, f"landed states {v.landed_states}"
    step(f"landed {v.dist_to(0, 0):.2f} m from home and disarmed; landed states "
         + ",".join(LANDED.get(s, str(s)) for s in v.landed_states))
    assert not v.deviations, f"{len(v.deviations)} deviation(s) during an otherwise complete flight:\n" + "\n".join(v.deviations)
    v.conn.close()
