"""The mission protocol (MISSION=0, FENCE=1, RALLY=2) of the real SITL, driven with raw pymavlink
as ground stations speak it: MISSION_ITEM_INT and the legacy MISSION_ITEM/MISSION_REQUEST, every
refusal with the old plan intact afterwards (download equal, MISSION_CURRENT ids unchanged), an
abandoned upload, an upload interrupted by another client, MISSION_SET_CURRENT, CLEAR_ALL(255),
persistence across a restart on the same --plans-dir, and flights: a raw mission (take-off,
waypoints, a camera item, DO_JUMP, pause/continue, loiter, DO_SET_HOME, land), a geofence breach,
a return to a rally point, and a new plan uploaded while the old one is flown (MISSION_START).

The clients connect with `udpout` to the vehicle's own port (14580+N, which answers every peer):
instances past 9 all send their API link to 14549 (as PX4), so that port is not unique per
instance. The connection speaks MAVLink 2 from its first frame (the mission messages' extension
fields: mission_type, opaque_id, MISSION_CURRENT's ids).

Every wait is bounded (wall clock); flight durations are simulated time (time_boot_ms).
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass, replace

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

from conftest import HOME_AMSL, HOME_LAT, HOME_LON, ne_offset, offset_latlon, restart_sitl, supports_plans_dir
from test_pymavlink import Vehicle, f32_bits

mavlink = mav2

SITL_INSTANCES = {"px4": 11}

pytestmark = pytest.mark.timeout(240)

NAN = float("nan")
MISSION, FENCE, RALLY, ALL = 0, 1, 2, 255
TYPE_NAME = {MISSION: "MISSION", FENCE: "FENCE", RALLY: "RALLY", ALL: "ALL"}
F_GLOBAL, F_MISSION, F_REL, F_GLOBAL_INT, F_REL_INT = 0, 2, 3, 5, 6
PX4_MAIN_AUTO, PX4_SUB_LOITER, PX4_SUB_MISSION, PX4_SUB_RTL = 4, 3, 4, 5
STATE_NO_MISSION, STATE_NOT_STARTED, STATE_ACTIVE, STATE_PAUSED, STATE_COMPLETE = 1, 2, 3, 4, 5
CAPACITY = {MISSION: 2000, FENCE: 1000, RALLY: 100}
ID_FIELD = {MISSION: "mission_id", FENCE: "fence_id", RALLY: "rally_points_id"}


def mission_result_name(r) -> str:
    e = mavlink.enums["MAV_MISSION_RESULT"].get(r)
    return f"{e.name}({r})" if e else str(r)


def force_mavlink2(conn):
    """Makes a fresh pymavlink connection speak MAVLink 2 (with the v2 dialect's extension
    fields) from its first frame, without switching the whole process's dialect."""
    conn.mav = mav2.MAVLink(conn, srcSystem=conn.source_system, srcComponent=conn.source_component)
    conn.mav.robust_parsing = conn.robust_parsing
    conn.WIRE_PROTOCOL_VERSION = "2.0"
    return conn


# pymavlink 2.4.50's dialects predate the opaque ids (MISSION_ACK.opaque_id, MISSION_COUNT.opaque_id,
# MISSION_CURRENT.mission_id/fence_id/rally_points_id): they are read from the frame's payload.
# Offsets follow MAVLink 2 wire order (base fields by size, then extensions as declared).
EXT_U32 = {
    "MISSION_ACK": {"opaque_id": 4},
    "MISSION_COUNT": {"opaque_id": 5},
    "MISSION_CURRENT": {"mission_id": 6, "fence_id": 10, "rally_points_id": 14},
}


def add_extension_ids(msg):
    fields = EXT_U32.get(msg.get_type())
    if not fields:
        return msg
    buf = msg.get_msgbuf()
    if buf[0] == 0xFD:
        payload = bytes(buf[10:10 + buf[1]])
    else:  # MAVLink 1 carries no extensions
        payload = b""
    payload = payload + bytes(32)
    for name, off in fields.items():
        if not hasattr(msg, name):
            setattr(msg, name, struct.unpack_from("<I", payload, off)[0])
    return msg


def same_f32(a: float, b: float) -> bool:
    return f32_bits(a) == f32_bits(b) or (math.isnan(a) and math.isnan(b))


@dataclass(frozen=True)
class Item:
    """One MISSION_ITEM_INT as uploaded (x/y are degE7 for positional frames)."""

    command: int
    frame: int = F_REL_INT
    p1: float = 0.0
    p2: float = 0.0
    p3: float = 0.0
    p4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    autocontinue: int = 1

    def diff(self, other: "Item", legacy: bool = False) -> str:
        """'' when `other` (downloaded) equals this one verbatim: frame, command, params, x, y, z.
        A legacy MISSION_ITEM carries x/y as float32 degrees: compared to 1e-5 degrees."""
        out = []
        for f in ("command", "frame"):
            if getattr(self, f) != getattr(other, f):
                out.append(f"{f} {getattr(other, f)} != {getattr(self, f)}")
        for f in ("p1", "p2", "p3", "p4", "z"):
            if not same_f32(getattr(self, f), getattr(other, f)):
                out.append(f"{f} {getattr(other, f)!r} != {getattr(self, f)!r}")
        for f in ("x", "y"):
            a, b = getattr(self, f), getattr(other, f)
            if legacy and self.frame in (F_GLOBAL, F_REL, F_GLOBAL_INT, F_REL_INT):
                if abs(a - b) > 100:  # 1e-5 deg
                    out.append(f"{f} {b} != {a} (legacy, 1e-5 deg)")
            elif a != b:
                out.append(f"{f} {b} != {a}")
        return ", ".join(out)


def pos(cmd, north, east, alt, frame=F_REL_INT, p1=0.0, p2=0.0, p3=0.0, p4=NAN) -> Item:
    lat, lon = offset_latlon(HOME_LAT, HOME_LON, north, east)
    return Item(cmd, frame, p1, p2, p3, p4, round(lat * 1e7), round(lon * 1e7), alt)


def wp(north, east, alt=5.0, **kw) -> Item:
    return pos(mavlink.MAV_CMD_NAV_WAYPOINT, north, east, alt, **kw)


def cmd_item(cmd, p1=0.0, p2=0.0, p3=0.0, p4=0.0) -> Item:
    return Item(cmd, F_MISSION, p1, p2, p3, p4, 0, 0, 0.0)


def plans_differ(want, got, legacy=False) -> str:
    if len(want) != len(got):
        return f"{len(got)} items downloaded, {len(want)} uploaded"
    out = [f"item {i}: {d}" for i, (a, b) in enumerate(zip(want, got)) if (d := a.diff(b, legacy))]
    return "; ".join(out)


# The plans the refusal tests start from (PX4 style: item 0 is flown).
BASE_MISSION = [
    pos(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 5.0),
    wp(10, 0, 5.0, p2=1.5),
    cmd_item(mavlink.MAV_CMD_DO_CHANGE_SPEED, 1, 3.0, -1, 0),
    wp(10, 10, HOME_AMSL + 5.0, frame=F_GLOBAL, p1=1.0, p4=90.0),
    pos(mavlink.MAV_CMD_NAV_LOITER_TIME, 0, 10, 5.0, frame=F_REL, p1=2.0),
    cmd_item(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH),
]
BASE_FENCE = [
    pos(mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 0, 0.0, frame=F_GLOBAL, p1=200.0, p4=0.0),
    pos(mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 100, 100, 0.0, frame=F_GLOBAL, p1=3, p4=0.0),
    pos(mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 120, 100, 0.0, frame=F_GLOBAL, p1=3, p4=0.0),
    pos(mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 120, 120, 0.0, frame=F_GLOBAL, p1=3, p4=0.0),
    pos(mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT, 5, 5, 10.0, frame=F_REL, p4=0.0),
]
BASE_RALLY = [pos(mavlink.MAV_CMD_NAV_RALLY_POINT, -20, 30, 10.0, frame=F_REL, p4=0.0)]


class Gcs(Vehicle):
    """test_pymavlink's Vehicle (telemetry, commands, waits) on a udpout connection to the
    vehicle's own port, plus the mission protocol client side."""

    def __init__(self, sitl, source_system=255, source_component=190):  # noqa: D107 (same state as Vehicle)
        self.sitl = sitl
        self.personality = sitl.personality
        self.conn = force_mavlink2(mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{sitl.vehicle_port}", source_system=source_system, source_component=source_component))
        self.sysid, self.compid = source_system, source_component
        self.last = {}
        self.hb = None
        self.sim_ms = 0
        self.statustext = []
        self.landed_states = []
        self.tick = None
        self.home = (HOME_LAT, HOME_LON, HOME_AMSL)
        self.deviations = []
        # mission state seen
        self.st_log = []  # (wall s, text)
        self.currents = []  # (sim ms, MISSION_CURRENT)
        self.reached = []  # (sim ms, seq)
        self.mine = []  # mission-protocol messages addressed to this client, oldest first
        self._hb_sent = 0.0
        self.heartbeat()

    def heartbeat(self):
        self._hb_sent = time.monotonic()
        self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def pump(self, timeout: float = 0.02):
        if time.monotonic() - self._hb_sent > 1.0:
            self.heartbeat()
        msg = super().pump(timeout)
        if msg is None or msg.get_srcSystem() != 1:
            return msg
        t = msg.get_type()
        add_extension_ids(msg)
        if t == "STATUSTEXT":
            self.st_log.append((time.monotonic(), msg.text))
        elif t == "MISSION_CURRENT":
            self.currents.append((self.sim_ms, msg))
        elif t == "MISSION_ITEM_REACHED":
            self.reached.append((self.sim_ms, msg.seq))
        elif t in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_COUNT",
                   "MISSION_ITEM_INT", "MISSION_ITEM"):
            if msg.target_system == self.sysid:
                self.mine.append(msg)
        return msg

    def connect(self):
        self.wait(lambda: self.hb is not None, 20,
                  f"a HEARTBEAT from sysid 1 on udpout:127.0.0.1:{self.sitl.vehicle_port}")
        self.conn.target_system, self.conn.target_component = 1, 1
        streams = ("GLOBAL_POSITION_INT", "ATTITUDE", "SYS_STATUS", "EXTENDED_SYS_STATE", "MISSION_CURRENT")
        self.wait(lambda: all(s in self.last for s in streams), 15,
                  lambda: f"the telemetry streams (missing: {[s for s in streams if s not in self.last]})")
        return self

    def close(self):
        self.conn.close()

    # ---- mission protocol --------------------------------------------------------------------
    def take(self, types, cond=lambda m: True, timeout=2.0):
        """The next mission-protocol message addressed to this client of one of `types`."""
        deadline = time.monotonic() + timeout
        while True:
            for i, m in enumerate(self.mine):
                if m.get_type() in types and cond(m):
                    del self.mine[i]
                    return m
            if time.monotonic() > deadline:
                return None
            self.sitl.assert_alive()
            self.pump()

    def drain(self):
        self.mine.clear()

    def send_item(self, seq, it: Item, mission_type, legacy=False, current=None):
        cur = (1 if seq == 0 else 0) if current is None else current
        if legacy:
            positional = it.frame in (F_GLOBAL, F_REL, F_GLOBAL_INT, F_REL_INT)
            x = it.x * 1e-7 if positional and not math.isnan(it.x) else float(it.x)
            y = it.y * 1e-7 if positional else float(it.y)
            self.conn.mav.mission_item_send(1, 1, seq, it.frame, it.command, cur, it.autocontinue,
                                            it.p1, it.p2, it.p3, it.p4, x, y, it.z, mission_type)
        else:
            self.conn.mav.mission_item_int_send(1, 1, seq, it.frame, it.command, cur, it.autocontinue,
                                                it.p1, it.p2, it.p3, it.p4, it.x, it.y, it.z, mission_type)

    def upload(self, items, mission_type=MISSION, legacy=False, count=None, answer=None, timeout=15.0):
        """MISSION_COUNT, then answers every request addressed to us until the MISSION_ACK.
        `answer(seq) -> (seq, Item) | None` overrides what is sent for a request (None: send nothing).
        Returns (ack or None, [requested seqs])."""
        self.drain()
        n = len(items) if count is None else count
        self.conn.mav.mission_count_send(1, 1, n, mission_type)
        requests = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = self.take(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                          lambda m: m.mission_type == mission_type, timeout=deadline - time.monotonic())
            if m is None:
                break
            if m.get_type() == "MISSION_ACK":
                return m, requests
            requests.append(m.seq)
            reply = (m.seq, items[m.seq] if m.seq < len(items) else None) if answer is None else answer(m.seq)
            if reply is not None and reply[1] is not None:
                self.send_item(reply[0], reply[1], mission_type, legacy)
        return None, requests

    def upload_ok(self, items, mission_type=MISSION, legacy=False):
        ack, reqs = self.upload(items, mission_type, legacy)
        what = f"upload of {len(items)} {TYPE_NAME[mission_type]} items{' (legacy MISSION_ITEM)' if legacy else ''}"
        assert ack is not None, f"no MISSION_ACK for the {what}; requests {reqs}; {self.describe()}"
        assert ack.type == mavlink.MAV_MISSION_ACCEPTED, (
            f"{what}: MISSION_ACK {mission_result_name(ack.type)}; requests {reqs}; statustext {self.statustext[-3:]}")
        assert ack.mission_type == mission_type, f"{what}: MISSION_ACK mission_type {ack.mission_type}"
        assert reqs == list(range(len(items))), f"{what}: the vehicle requested {reqs}"
        assert ack.opaque_id != 0, f"{what}: MISSION_ACK opaque_id 0 (the contract: the plan's id, not 0)"
        return ack

    def download(self, mission_type=MISSION, legacy=False, timeout=10.0):
        """REQUEST_LIST -> COUNT -> REQUEST(_INT) per item -> ITEM(_INT) -> our ACK.
        Returns ([Item], MISSION_COUNT)."""
        self.drain()
        what = f"download of {TYPE_NAME[mission_type]}{' (legacy MISSION_REQUEST)' if legacy else ''}"
        cnt = None
        for _ in range(3):
            self.conn.mav.mission_request_list_send(1, 1, mission_type)
            cnt = self.take(("MISSION_COUNT",), lambda m: m.mission_type == mission_type, 1.5)
            if cnt is not None:
                break
        assert cnt is not None, f"{what}: no MISSION_COUNT for MISSION_REQUEST_LIST; {self.describe()}"
        items = []
        want_type = "MISSION_ITEM" if legacy else "MISSION_ITEM_INT"
        for seq in range(cnt.count):
            got = None
            for _ in range(4):
                if legacy:
                    self.conn.mav.mission_request_send(1, 1, seq, mission_type)
                else:
                    self.conn.mav.mission_request_int_send(1, 1, seq, mission_type)
                got = self.take(("MISSION_ITEM", "MISSION_ITEM_INT"),
                                lambda m: m.seq == seq and m.mission_type == mission_type, 1.0)
                if got is not None:
                    break
            assert got is not None, f"{what}: no item {seq} of {cnt.count}; {self.describe()}"
            assert got.get_type() == want_type, f"{what}: request for {seq} answered with {got.get_type()}"
            if legacy:
                positional = got.frame in (F_GLOBAL, F_REL, F_GLOBAL_INT, F_REL_INT)
                x = round(got.x * 1e7) if positional else int(got.x)
                y = round(got.y * 1e7) if positional else int(got.y)
            else:
                x, y = got.x, got.y
            items.append(Item(got.command, got.frame, got.param1, got.param2, got.param3, got.param4,
                              x, y, got.z, got.autocontinue))
        self.conn.mav.mission_ack_send(1, 1, mavlink.MAV_MISSION_ACCEPTED, mission_type)
        return items, cnt

    def clear(self, mission_type):
        self.drain()
        for _ in range(3):
            self.conn.mav.mission_clear_all_send(1, 1, mission_type)
            ack = self.take(("MISSION_ACK",), timeout=1.5)
            if ack is not None:
                return ack
        raise AssertionError(f"no MISSION_ACK for MISSION_CLEAR_ALL({mission_type}); {self.describe()}")

    def next_current(self, cond=lambda m: True, timeout=4.0, what=""):
        n0 = len(self.currents)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for _, m in self.currents[n0:]:
                if cond(m):
                    return m
            n0 = len(self.currents)
            self.sitl.assert_alive()
            self.pump()
        raise AssertionError(f"no MISSION_CURRENT {what} within {timeout} s; last {self.last.get('MISSION_CURRENT')}")

    def statustext_since(self, t0):
        return [t for (w, t) in self.st_log if w >= t0]

    # ---- flying ------------------------------------------------------------------------------
    def set_param(self, name: str, value: float, int_param=False):
        if int_param:
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]  # PX4: int bytewise
            ptype = mavlink.MAV_PARAM_TYPE_INT32
        else:
            wire, ptype = float(value), mavlink.MAV_PARAM_TYPE_REAL32
        for _ in range(3):
            self.conn.mav.param_set_send(1, 1, name.encode(), wire, ptype)
            echo = self.wait_msg("PARAM_VALUE", lambda m: m.param_id == name, 2.0, fail=False)
            if echo is not None:
                assert f32_bits(echo.param_value) == f32_bits(wire), f"PARAM_SET {name}={value}: echo {echo.param_value!r}"
                return
        raise AssertionError(f"no PARAM_VALUE echo for PARAM_SET {name}")

    def arm_and_takeoff(self, alt):
        self.wait(lambda: self.last.get("SYS_STATUS") is not None and
                  self.last["SYS_STATUS"].onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK,
                  15, "pre-arm checks passing")
        self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        self.wait(self.armed, 5, "armed")
        self.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, self.home[2] + alt)
        self.wait_steady(lambda: abs(self.rel_alt() - alt) < 0.5 and self.speed() < 0.3, 1.0, 60,
                         f"hovering at {alt} m after the take-off")

    def heading_deg(self) -> float:
        return math.degrees(self.last["ATTITUDE"].yaw) % 360.0

    def goto(self, north, east, alt):
        lat, lon = offset_latlon(self.home[0], self.home[1], north, east)
        self.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL, -1,
                         mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, NAN,
                         round(lat * 1e7), round(lon * 1e7), self.home[2] + alt)


def angle_diff(a, b) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


@pytest.fixture
def gcs(sitl):
    g = Gcs(sitl).connect()
    try:
        yield g
    finally:
        g.close()


# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_protocol_round_trips(sitl, gcs):
    g = gcs
    failures = []

    # Capabilities.
    g.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    av = g.wait_msg("AUTOPILOT_VERSION", timeout=5, what="after REQUEST_MESSAGE(148)")
    for bit in ("MISSION_INT", "MISSION_FENCE", "MISSION_RALLY"):
        flag = getattr(mavlink, f"MAV_PROTOCOL_CAPABILITY_{bit}")
        if not av.capabilities & flag:
            failures.append(f"AUTOPILOT_VERSION.capabilities {av.capabilities:#x} lacks {bit} ({flag:#x})")

    # Empty vehicle: COUNT 0 for each type, MISSION_CURRENT says no mission.
    for mt in (MISSION, FENCE, RALLY):
        items, cnt = g.download(mt)
        assert items == [] and cnt.count == 0, f"fresh vehicle: {TYPE_NAME[mt]} has {cnt.count} items"
    mc = g.next_current(what="on a fresh vehicle")
    if (mc.total, mc.mission_state) != (65535, STATE_NO_MISSION):
        failures.append(f"fresh vehicle: MISSION_CURRENT total {mc.total} state {mc.mission_state}, "
                        f"expected 65535 / NO_MISSION(1)")

    # MISSION_ITEM_INT upload, download both ways.
    ack = g.upload_ok(BASE_MISSION)
    items, cnt = g.download(MISSION)
    assert not plans_differ(BASE_MISSION, items), f"MISSION_ITEM_INT round trip: {plans_differ(BASE_MISSION, items)}"
    if cnt.opaque_id != ack.opaque_id:
        failures.append(f"MISSION_COUNT.opaque_id {cnt.opaque_id} != upload ACK opaque_id {ack.opaque_id}")
    legacy, _ = g.download(MISSION, legacy=True)
    if d := plans_differ(BASE_MISSION, legacy, legacy=True):
        failures.append(f"legacy MISSION_REQUEST -> MISSION_ITEM download: {d}")
    mc = g.next_current(lambda m: m.total == len(BASE_MISSION), what=f"with total {len(BASE_MISSION)}")
    if mc.mission_id != ack.opaque_id:
        failures.append(f"MISSION_CURRENT.mission_id {mc.mission_id} != upload ACK opaque_id {ack.opaque_id}")
    if mc.mission_state != STATE_NOT_STARTED or mc.mission_mode != 0:
        failures.append(f"uploaded, on the ground: mission_state {mc.mission_state} mission_mode {mc.mission_mode}, "
                        f"expected NOT_STARTED(2) / 0")

    # Legacy MISSION_ITEM upload of a second plan, downloaded with ITEM_INT.
    plan2 = [pos(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 4.0, frame=F_REL), wp(-8, 6, 4.0, frame=F_REL, p2=2.0),
             pos(mavlink.MAV_CMD_NAV_LAND, -8, 6, 0.0, frame=F_GLOBAL, p4=0.0)]
    ack2 = g.upload_ok(plan2, legacy=True)
    items, _ = g.download(MISSION)
    if d := plans_differ(plan2, items, legacy=True):
        failures.append(f"legacy MISSION_ITEM upload, ITEM_INT download: {d}")
    if ack2.opaque_id == ack.opaque_id:
        failures.append(f"two different plans have the same opaque_id {ack.opaque_id}")

    # Fence and rally round trips.
    fack = g.upload_ok(BASE_FENCE, FENCE)
    items, fcnt = g.download(FENCE)
    assert not plans_differ(BASE_FENCE, items), f"fence round trip: {plans_differ(BASE_FENCE, items)}"
    rack = g.upload_ok(BASE_RALLY, RALLY)
    items, rcnt = g.download(RALLY)
    assert not plans_differ(BASE_RALLY, items), f"rally round trip: {plans_differ(BASE_RALLY, items)}"
    mc = g.next_current(lambda m: m.fence_id != 0 and m.rally_points_id != 0, what="with fence and rally ids")
    if (mc.fence_id, mc.rally_points_id) != (fack.opaque_id, rack.opaque_id):
        failures.append(f"MISSION_CURRENT fence_id/rally_points_id {mc.fence_id}/{mc.rally_points_id} != "
                        f"upload ACK opaque_ids {fack.opaque_id}/{rack.opaque_id}")
    if (fcnt.opaque_id, rcnt.opaque_id) != (fack.opaque_id, rack.opaque_id):
        failures.append(f"MISSION_COUNT opaque_ids fence/rally {fcnt.opaque_id}/{rcnt.opaque_id} != "
                        f"ACK {fack.opaque_id}/{rack.opaque_id}")

    # MISSION_CURRENT at >= 1 Hz simulated.
    g.upload_ok(BASE_MISSION)
    t0 = g.sim_ms
    n0 = len(g.currents)
    g.wait(lambda: g.sim_ms - t0 >= 4000, 10, "4 s of simulated time")
    stamps = [t for (t, _) in g.currents[n0:]]
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    if len(stamps) < 4 or (gaps and max(gaps) > 1100):
        failures.append(f"MISSION_CURRENT not at >= 1 Hz simulated: {len(stamps)} in 4 s, gaps {gaps} ms")

    # MISSION_SET_CURRENT and DO_SET_MISSION_CURRENT on the ground.
    g.conn.mav.mission_set_current_send(1, 1, 3)
    try:
        g.next_current(lambda m: m.seq == 3, 3, "with seq 3 after MISSION_SET_CURRENT(3)")
    except AssertionError as e:
        failures.append(str(e))
    g.command_long(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, 1)
    try:
        g.next_current(lambda m: m.seq == 1, 3, "with seq 1 after DO_SET_MISSION_CURRENT(1)")
    except AssertionError as e:
        failures.append(str(e))
    t_st = time.monotonic()
    g.conn.mav.mission_set_current_send(1, 1, 50)
    g.wait(lambda: g.statustext_since(t_st), 3, "a STATUSTEXT for MISSION_SET_CURRENT(50) (out of range)")
    mc = g.next_current(what="after the out-of-range MISSION_SET_CURRENT")
    mc = g.next_current(what="after the out-of-range MISSION_SET_CURRENT")
    if mc.seq != 1:
        failures.append(f"MISSION_SET_CURRENT(50) of 6 items moved the current item to {mc.seq}")
    t_st = time.monotonic()
    g.command_long(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, 50, expect=mavlink.MAV_RESULT_DENIED)
    g.wait(lambda: g.statustext_since(t_st), 3, "a STATUSTEXT for DO_SET_MISSION_CURRENT(50)")

    # MISSION_CLEAR_ALL(255) clears all three.
    ack = g.clear(ALL)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED, f"MISSION_CLEAR_ALL(255): {mission_result_name(ack.type)}"
    for mt in (MISSION, FENCE, RALLY):
        items, cnt = g.download(mt)
        if cnt.count != 0:
            failures.append(f"after MISSION_CLEAR_ALL(255) the {TYPE_NAME[mt]} plan still has {cnt.count} items")
    mc = g.next_current(what="after CLEAR_ALL")
    if (mc.total, mc.mission_state) != (65535, STATE_NO_MISSION):
        failures.append(f"after CLEAR_ALL: MISSION_CURRENT total {mc.total} state {mc.mission_state}, "
                        f"expected 65535 / NO_MISSION(1)")
    if (mc.mission_id, mc.fence_id, mc.rally_points_id) != (0, 0, 0):
        failures.append(f"after CLEAR_ALL: MISSION_CURRENT ids {mc.mission_id}/{mc.fence_id}/{mc.rally_points_id}, "
                        f"the MAVLink spec says 0 when no plan is loaded")
    # MISSION_CLEAR_ALL of one type leaves the others.
    g.upload_ok(BASE_MISSION)
    g.upload_ok(BASE_RALLY, RALLY)
    ack = g.clear(MISSION)
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED and ack.mission_type == MISSION, (
        f"MISSION_CLEAR_ALL(0): {mission_result_name(ack.type)} mission_type {ack.mission_type}")
    if g.download(MISSION)[1].count != 0 or g.download(RALLY)[1].count != 1:
        failures.append("MISSION_CLEAR_ALL(MISSION) did not clear only the mission")
    assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures)


# ------------------------------------------------------------------------------------------------
def _ids(g):
    mc = g.next_current(what="(ids)")
    return {MISSION: mc.mission_id, FENCE: mc.fence_id, RALLY: mc.rally_points_id}


def _refusal(g, failures, name, mission_type, want, items=None, count=None, answer=None, legacy=False):
    """Uploads something the vehicle must refuse with `want`; checks the STATUSTEXT and that the
    old plan (download, MISSION_CURRENT id) is intact."""
    before, _ = g.download(mission_type)
    ids_before = _ids(g)
    t0 = time.monotonic()
    ack, reqs = g.upload(items or [], mission_type, legacy=legacy, count=count, answer=answer, timeout=8)
    if ack is None:
        failures.append(f"{name}: no MISSION_ACK (requests {reqs})")
        return
    if ack.type != want or ack.mission_type != mission_type:
        failures.append(f"{name}: MISSION_ACK {mission_result_name(ack.type)} mission_type {ack.mission_type}, "
                        f"expected {mission_result_name(want)} / {mission_type} (requests {reqs})")
    try:
        g.wait(lambda: g.statustext_since(t0), 3, "a STATUSTEXT")
    except AssertionError:
        failures.append(f"{name}: no STATUSTEXT with the refusal")
    after, _ = g.download(mission_type)
    if d := plans_differ(before, after):
        failures.append(f"{name}: the old {TYPE_NAME[mission_type]} plan changed: {d}")
    ids_after = _ids(g)
    if ids_after != ids_before:
        failures.append(f"{name}: MISSION_CURRENT ids {ids_before} -> {ids_after}")
    print(f"refusal {name}: {mission_result_name(ack.type)}, statustext {g.statustext_since(t0)[:2]}", flush=True)


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_refusals_keep_the_old_plan(sitl, gcs):
    g = gcs
    g.upload_ok(BASE_MISSION)
    g.upload_ok(BASE_FENCE, FENCE)
    g.upload_ok(BASE_RALLY, RALLY)
    f = []
    R = mavlink
    bad = list(BASE_MISSION)

    def with_item(i, it):
        p = list(bad)
        p[i] = it
        return p

    _refusal(g, f, "frame LOCAL_NED", MISSION, R.MAV_MISSION_UNSUPPORTED_FRAME,
             with_item(1, replace(BASE_MISSION[1], frame=mavlink.MAV_FRAME_LOCAL_NED)))
    _refusal(g, f, "frame GLOBAL_TERRAIN_ALT_INT", MISSION, R.MAV_MISSION_UNSUPPORTED_FRAME,
             with_item(3, replace(BASE_MISSION[3], frame=mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)))
    _refusal(g, f, "NAV_SPLINE_WAYPOINT", MISSION, R.MAV_MISSION_UNSUPPORTED,
             with_item(1, replace(BASE_MISSION[1], command=mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT)))
    _refusal(g, f, "NAV_LOITER_TURNS", MISSION, R.MAV_MISSION_UNSUPPORTED,
             with_item(4, replace(BASE_MISSION[4], command=mavlink.MAV_CMD_NAV_LOITER_TURNS)))
    for mt in (MISSION, FENCE, RALLY):
        _refusal(g, f, f"{TYPE_NAME[mt]} count {CAPACITY[mt] + 1}", mt, R.MAV_MISSION_NO_SPACE,
                 count=CAPACITY[mt] + 1, answer=lambda s: None)
    _refusal(g, f, "latitude 91 deg", MISSION, R.MAV_MISSION_INVALID_PARAM5_X,
             with_item(1, replace(BASE_MISSION[1], x=910000000)))
    _refusal(g, f, "latitude NaN (legacy MISSION_ITEM)", MISSION, R.MAV_MISSION_INVALID_PARAM5_X,
             with_item(1, replace(BASE_MISSION[1], x=NAN)), legacy=True)
    _refusal(g, f, "longitude 181 deg", MISSION, R.MAV_MISSION_INVALID_PARAM6_Y,
             with_item(1, replace(BASE_MISSION[1], y=1810000000)))
    _refusal(g, f, "altitude NaN", MISSION, R.MAV_MISSION_INVALID_PARAM7,
             with_item(3, replace(BASE_MISSION[3], z=NAN)))
    _refusal(g, f, "item seq skipping ahead", MISSION, R.MAV_MISSION_INVALID_SEQUENCE, bad,
             answer=lambda s: (s + 1 if s == 2 else s, bad[s + 1 if s == 2 else s]))
    _refusal(g, f, "DO_JUMP past the end", MISSION, R.MAV_MISSION_INVALID_PARAM1,
             with_item(2, cmd_item(mavlink.MAV_CMD_DO_JUMP, 6, 1)))
    _refusal(g, f, "DO_JUMP to itself", MISSION, R.MAV_MISSION_INVALID_PARAM1,
             with_item(2, cmd_item(mavlink.MAV_CMD_DO_JUMP, 2, 1)))
    v = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    _refusal(g, f, "fence polygon of 3 vertices saying 4", FENCE, R.MAV_MISSION_INVALID,
             [pos(v, 0, 0, 0, F_GLOBAL, 4, p4=0.0), pos(v, 30, 0, 0, F_GLOBAL, 4, p4=0.0),
              pos(v, 30, 30, 0, F_GLOBAL, 4, p4=0.0)])
    # The vertex's own count (param1) is below 3: that parameter is invalid.
    _refusal(g, f, "fence polygon of 2 vertices", FENCE, R.MAV_MISSION_INVALID_PARAM1,
             [pos(v, 0, 0, 0, F_GLOBAL, 2, p4=0.0), pos(v, 30, 0, 0, F_GLOBAL, 2, p4=0.0)])

    # A repeated earlier seq is tolerated: re-requested next seq, upload accepted.
    sent = []

    def dup(s):
        sent.append(s)
        return (0, BASE_MISSION[0]) if (s == 1 and sent.count(1) == 1) else (s, BASE_MISSION[s])

    plan = BASE_MISSION
    ack, reqs = g.upload(plan, answer=dup)
    if ack is None or ack.type != mavlink.MAV_MISSION_ACCEPTED:
        f.append(f"a repeated item 0 instead of 1: {ack and mission_result_name(ack.type)}, requests {reqs}")
    elif reqs[:3] != [0, 1, 1]:
        f.append(f"a repeated item 0 instead of 1: requests {reqs}, expected 0, 1, then 1 again")
    assert not f, f"{len(f)} refusal mismatch(es):\n" + "\n".join(f)


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_abandoned_and_interrupted_uploads(sitl, gcs):
    g = gcs
    g.upload_ok(BASE_MISSION)
    before, _ = g.download()
    ids = _ids(g)
    failures = []

    # Abandoned after 2 items: re-requests every 250 ms wall, OPERATION_CANCELLED after 5 s.
    new = [wp(5, 5), wp(6, 6), wp(7, 7), wp(8, 8)]
    g.drain()
    g.conn.mav.mission_count_send(1, 1, len(new), MISSION)
    for s in (0, 1):
        r = g.take(("MISSION_REQUEST_INT",), lambda m: m.seq == s, 2)
        assert r is not None, f"abandoned upload: no MISSION_REQUEST_INT({s})"
        g.send_item(s, new[s], MISSION)
    t_last = time.monotonic()
    rerequests = []
    ack = None
    while time.monotonic() - t_last < 8:
        m = g.take(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "MISSION_ACK":
            ack = m
            break
        rerequests.append((time.monotonic(), m.seq))
    waited = time.monotonic() - t_last
    assert ack is not None, f"abandoned upload: no MISSION_ACK within 8 s; re-requests {len(rerequests)}"
    if ack.type != mavlink.MAV_MISSION_OPERATION_CANCELLED:
        failures.append(f"abandoned upload: MISSION_ACK {mission_result_name(ack.type)}, expected OPERATION_CANCELLED(15)")
    if not 4.5 <= waited <= 6.5:
        failures.append(f"abandoned upload: cancelled after {waited:.2f} s wall of silence, contract 5 s")
    seqs = {s for _, s in rerequests}
    gaps = sorted(b[0] - a[0] for a, b in zip(rerequests, rerequests[1:]))
    median = gaps[len(gaps) // 2] if gaps else float("nan")
    if seqs != {2} or not (0.15 <= median <= 0.4) or len(rerequests) < 10:
        failures.append(f"abandoned upload: {len(rerequests)} re-requests of {sorted(seqs)}, median gap {median:.3f} s "
                        f"(contract: seq 2 every 250 ms wall)")
    try:
        g.wait(lambda: g.statustext_since(t_last), 2, "")
    except AssertionError:
        failures.append("abandoned upload: no STATUSTEXT with the OPERATION_CANCELLED")
    after, _ = g.download()
    if d := plans_differ(before, after):
        failures.append(f"abandoned upload changed the plan: {d}")
    if _ids(g) != ids:
        failures.append("abandoned upload changed the MISSION_CURRENT ids")

    # Another client's MISSION_COUNT while one upload is in progress: DENIED to it, ours goes on.
    other = Gcs(sitl, source_system=200, source_component=190).connect()
    try:
        plan = [pos(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 3.0), wp(3, 4, 3.0), pos(mavlink.MAV_CMD_NAV_LAND, 3, 4, 0.0)]
        g.drain()
        g.conn.mav.mission_count_send(1, 1, len(plan), MISSION)
        r = g.take(("MISSION_REQUEST_INT",), lambda m: m.seq == 0, 2)
        assert r is not None, "interrupted upload: no MISSION_REQUEST_INT(0)"
        other.drain()
        other.conn.mav.mission_count_send(1, 1, 2, MISSION)
        oack = other.take(("MISSION_ACK", "MISSION_REQUEST_INT", "MISSION_REQUEST"), timeout=3)
        if oack is None or oack.get_type() != "MISSION_ACK" or oack.type != mavlink.MAV_MISSION_DENIED:
            failures.append(f"second client's MISSION_COUNT during an upload: got "
                            f"{oack and oack.get_type()} {oack and getattr(oack, 'type', getattr(oack, 'seq', ''))}, "
                            f"expected MISSION_ACK DENIED(14) addressed to sysid 200")
        # The first upload goes on where it stands (request 0 received).
        g.send_item(0, plan[0], MISSION)
        reqs = [0]
        while True:
            m = g.take(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout=3)
            if m is None or m.get_type() == "MISSION_ACK":
                ack = m
                break
            reqs.append(m.seq)
            g.send_item(m.seq, plan[m.seq], MISSION)
        if ack is None or ack.type != mavlink.MAV_MISSION_ACCEPTED:
            failures.append(f"the first upload after the other client was denied: "
                            f"{ack and mission_result_name(ack.type)}, requests {reqs}")
        else:
            items, _ = g.download()
            if d := plans_differ(plan, items):
                failures.append(f"the first client's plan after the interruption: {d}")
    finally:
        other.close()
    assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures)


# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_plans_persist_across_restart(sitl):
    assert supports_plans_dir(), "autopilot sim has no --plans-dir option"
    g = Gcs(sitl).connect()
    try:
        ids = [g.upload_ok(BASE_MISSION).opaque_id, g.upload_ok(BASE_FENCE, FENCE).opaque_id,
               g.upload_ok(BASE_RALLY, RALLY).opaque_id]
        g.wait(lambda: all((sitl.plans_dir / f"{k}-{sitl.instance}.waypoints").exists()
                           for k in ("mission", "fence", "rally")), 5,
               lambda: f"mission/fence/rally-{sitl.instance}.waypoints in {sitl.plans_dir}: "
                       f"{sorted(p.name for p in sitl.plans_dir.iterdir())}")
    finally:
        g.close()
    for k, n in (("mission", len(BASE_MISSION)), ("fence", len(BASE_FENCE)), ("rally", len(BASE_RALLY))):
        lines = (sitl.plans_dir / f"{k}-{sitl.instance}.waypoints").read_text().splitlines()
        assert lines and lines[0].strip() == "QGC WPL 110", f"{k} file starts with {lines[:1]}"
        assert len([ln for ln in lines[1:] if ln.strip()]) >= n, f"{k} file has {len(lines) - 1} item lines for {n} items"
    leftovers = [p.name for p in sitl.plans_dir.iterdir() if p.name.endswith((".tmp", "~")) or ".tmp" in p.name]
    assert not leftovers, f"temporary files left in the plans dir: {leftovers}"

    s2 = restart_sitl(sitl)
    try:
        g = Gcs(s2).connect()
        try:
            for mt, plan in ((MISSION, BASE_MISSION), (FENCE, BASE_FENCE), (RALLY, BASE_RALLY)):
                items, cnt = g.download(mt)
                assert not plans_differ(plan, items), f"{TYPE_NAME[mt]} after the restart: {plans_differ(plan, items)}"
            mc = g.next_current(lambda m: m.total == len(BASE_MISSION), what="with the persisted mission")
            got = [mc.mission_id, mc.fence_id, mc.rally_points_id]
            if got != ids:  # PX4's ids are CRCs of the plans, the same after a reboot; not a contract item
                print(f"NOTE: MISSION_CURRENT ids {got} after the restart, {ids} before", flush=True)
            assert all(i != 0 for i in got), f"MISSION_CURRENT ids after the restart: {got}"
        finally:
            g.close()
    finally:
        s2.stop()


# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_raw_mission_flight(sitl, gcs):
    """take-off, A, camera item, B, DO_JUMP back to A once, loiter 2 s at B, DO_SET_HOME, land at C;
    paused for 2 s on the first leg A->B."""
    g = gcs
    A, B, C = (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)
    ALT = 5.0
    plan = [
        pos(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, ALT),                       # 0
        wp(*A, ALT, p2=1.0),                                               # 1
        cmd_item(mavlink.MAV_CMD_IMAGE_START_CAPTURE, 0, 0, 1, 0),         # 2
        wp(*B, ALT, p2=1.0),                                               # 3
        cmd_item(mavlink.MAV_CMD_DO_JUMP, 1, 1),                           # 4
        pos(mavlink.MAV_CMD_NAV_LOITER_TIME, *B, ALT, p1=2.0),             # 5
        cmd_item(mavlink.MAV_CMD_DO_SET_HOME, 1),                          # 6
        pos(mavlink.MAV_CMD_NAV_LAND, *C, 0.0),                            # 7
    ]
    for name, val in (("NAV_ACC_RAD", 2.0), ("MPC_TKO_SPEED", 2.0), ("MPC_LAND_SPEED", 1.0)):
        g.set_param(name, val)
    ack = g.upload_ok(plan)
    g.wait(lambda: g.last["SYS_STATUS"].onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK,
           15, "pre-arm checks passing")
    g.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.wait(g.armed, 5, "armed")
    t_start = time.monotonic()
    g.command_long(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_MAIN_AUTO, PX4_SUB_MISSION)
    g.wait(lambda: g.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_MISSION)), 5, "AUTO.MISSION in the heartbeat")
    mc = g.next_current(lambda m: m.mission_state == STATE_ACTIVE, 5, "ACTIVE after AUTO.MISSION")
    assert mc.mission_mode == 1, f"MISSION_CURRENT.mission_mode {mc.mission_mode} in AUTO.MISSION"
    assert mc.mission_id == ack.opaque_id, f"mission_id {mc.mission_id} in flight, ACK said {ack.opaque_id}"

    track = []  # (sim ms, n, e, alt, heading, seq, speed)

    def sample():
        if "GLOBAL_POSITION_INT" not in g.last or "ATTITUDE" not in g.last:
            return
        n, e = g.ne()
        cur = g.last["MISSION_CURRENT"].seq if "MISSION_CURRENT" in g.last else -1
        track.append((g.sim_ms, n, e, g.rel_alt(), g.heading_deg(), cur, g.speed()))

    def reached_seqs():
        return [s for _, s in g.reached]

    def until(pred, timeout, what):
        def p():
            sample()
            return pred()
        return g.wait(p, timeout, what)

    # Take-off then A.
    until(lambda: 1 in reached_seqs(), 60, "MISSION_ITEM_REACHED(1) (A)")
    assert g.rel_alt() > ALT - 1.0, f"reached A at {g.rel_alt():.2f} m"
    # Pause on the leg A->B, 3 m past A.
    until(lambda: g.dist_to(*A) > 3.0, 20, "3 m past A towards B")
    g.command_long(mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 0)
    mc = g.next_current(lambda m: m.mission_state == STATE_PAUSED, 3, "PAUSED after DO_PAUSE_CONTINUE(0)")
    g.wait_steady(lambda: g.speed() < 0.3, 0.5, 20, "stopped after the pause")
    n0, e0 = g.ne()
    t0 = g.sim_ms
    a0, h0 = g.rel_alt(), g.heading_deg()
    drift = [0.0, 0.0, 0.0]  # horizontal, vertical, heading

    def held():
        n, e = g.ne()
        drift[0] = max(drift[0], math.hypot(n - n0, e - e0))
        drift[1] = max(drift[1], abs(g.rel_alt() - a0))
        drift[2] = max(drift[2], angle_diff(g.heading_deg(), h0))
        return g.sim_ms - t0 >= 2000

    g.wait(held, 10, "2 s simulated of pause")
    failures = []
    if not (drift[0] < 0.5 and drift[1] < 0.3 and drift[2] < 10.0):
        failures.append(f"while paused (DO_PAUSE_CONTINUE 0) for 2 s: drifted {drift[0]:.2f} m horizontally, "
                        f"{drift[1]:.2f} m vertically, heading {drift[2]:.1f} deg from {h0:.1f}")
    assert g.last["MISSION_CURRENT"].seq in (2, 3), f"current item {g.last['MISSION_CURRENT'].seq} while paused"
    g.command_long(mavlink.MAV_CMD_DO_PAUSE_CONTINUE, 1)
    g.next_current(lambda m: m.mission_state == STATE_ACTIVE, 3, "ACTIVE after DO_PAUSE_CONTINUE(1)")
    camera_text = [t for t in g.statustext_since(t_start) if any(
        k in t.lower() for k in ("camera", "image", "2000", "skip", "not flown", "ignored", "unsupported"))]

    # B, then A again (DO_JUMP), B again, loiter, home, land at C.
    until(lambda: reached_seqs().count(3) >= 2, 90, "B reached twice (DO_JUMP once)")
    until(lambda: 5 in reached_seqs(), 30, "the loiter at B done (MISSION_ITEM_REACHED 5)")
    until(lambda: not g.armed() and g.landed_state() == mavlink.MAV_LANDED_STATE_ON_GROUND, 90,
          "landed at C and disarmed")
    nav = [s for s in reached_seqs() if s in (0, 1, 3, 5, 7)]
    if nav != [0, 1, 3, 1, 3, 5, 7]:
        failures.append(f"MISSION_ITEM_REACHED nav seqs {nav} (all {reached_seqs()}), expected 0,1,3,1,3,5,7")
    # Closest approaches of each pass over A and B (split at the far point of the other).
    def passes(target):
        out, cur, near = [], None, False
        for (_, n, e, *_rest) in track:
            d = math.hypot(n - target[0], e - target[1])
            if d < 4.0:
                cur = d if cur is None else min(cur, d)
                near = True
            elif near and d > 6.0:
                out.append(cur)
                cur, near = None, False
        if cur is not None:
            out.append(cur)
        return out
    pa, pb = passes(A), passes(B)
    if len(pa) != 2 or any(d > 1.0 for d in pa):
        failures.append(f"passes over A (closest, m): {pa}, expected 2 within 1.0 m")
    if len(pb) < 2 or any(d > 1.0 for d in pb):
        failures.append(f"passes over B (closest, m): {pb}, expected 2 within 1.0 m")
    # Heading on the first leg A->B (yaw NaN, MPC_YAW_MODE 0: face the waypoint = east, 90 deg).
    # Only the first pass, after the continue: the pause 3 m past A (about 3 m/s) brakes to a stop
    # about 3 m further on, and the leg resumes from there. (On the second pass, after the
    # DO_JUMP from B back to A, the vehicle turns 180 degrees at 45 deg/s while it flies, and is
    # mid-turn mid-leg.)
    first = next(i for i, row in enumerate(track) if row[5] == 3)
    end = next((i for i in range(first, len(track)) if track[i][5] != 3), len(track))
    mid = [h for (_, n, e, alt, h, seq, sp) in track[first:end]
           if abs(n - 10) < 1.5 and 7.0 < e < 9.5 and sp > 1.0]
    if not mid or max(angle_diff(h, 90.0) for h in mid) > 15.0:
        failures.append(f"heading mid-leg A->B: {[round(h) for h in mid[:8]]}, expected 90 +- 15 deg")
    # The loiter at B lasted >= 2 s simulated.
    at_b = [t for (t, n, e, alt, h, seq, sp) in track if seq == 5 and math.hypot(n - B[0], e - B[1]) < 1.5]
    if not at_b or (at_b[-1] - at_b[0]) < 1900:
        failures.append(f"loiter at B (item 5) lasted {((at_b[-1] - at_b[0]) / 1000 if at_b else 0):.2f} s simulated, expected 2 s")
    if not camera_text:
        failures.append(f"no STATUSTEXT about the skipped IMAGE_START_CAPTURE item (statustext: {g.statustext_since(t_start)})")
    # DO_SET_HOME(1) at B: HOME_POSITION moved to B.
    g.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    home = g.wait_msg("HOME_POSITION", timeout=3, what="after REQUEST_MESSAGE(242)", fail=False)
    if home is None:
        failures.append("no HOME_POSITION for REQUEST_MESSAGE(242)")
    else:
        hn, he = ne_offset(HOME_LAT, HOME_LON, home.latitude * 1e-7, home.longitude * 1e-7)
        if math.hypot(hn - B[0], he - B[1]) > 1.5:
            failures.append(f"HOME_POSITION after DO_SET_HOME(1) at B: {hn:.2f} N {he:.2f} E, expected B {B}")
    # Landed at C.
    n, e = ne_offset(HOME_LAT, HOME_LON, g.last["GLOBAL_POSITION_INT"].lat * 1e-7, g.last["GLOBAL_POSITION_INT"].lon * 1e-7)
    if math.hypot(n - C[0], e - C[1]) > 1.0:
        failures.append(f"landed at {n:.2f} N {e:.2f} E, NAV_LAND was at C {C}")
    try:
        g.next_current(lambda m: m.mission_state == STATE_COMPLETE, 4, "COMPLETE after the landing")
    except AssertionError as ex:
        failures.append(str(ex))
    print(f"reached {reached_seqs()}; passes A {pa} B {pb}; statustext {g.statustext_since(t_start)}", flush=True)
    if failures:
        for (t, n, e, alt, h, seq, sp) in track[::5]:
            print(f"  t={t / 1000:6.2f} N={n:6.2f} E={e:6.2f} alt={alt:5.2f} hdg={h:5.1f} seq={seq} v={sp:.2f}")
    assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures) + f"\n{g.describe()}"


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_geofence_breach_holds(sitl, gcs):
    g = gcs
    sys_status = lambda: g.last["SYS_STATUS"]
    GF = mavlink.MAV_SYS_STATUS_GEOFENCE
    g.upload_ok([pos(mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 0, 0.0, frame=F_GLOBAL, p1=100.0, p4=0.0)], FENCE)
    failures = []
    try:
        g.wait(lambda: sys_status().onboard_control_sensors_present & GF and sys_status().onboard_control_sensors_enabled & GF
               and sys_status().onboard_control_sensors_health & GF, 5,
               lambda: f"SYS_STATUS geofence bit (0x100000) present, enabled and healthy with a fence uploaded (present "
                       f"{sys_status().onboard_control_sensors_present:#x} enabled {sys_status().onboard_control_sensors_enabled:#x} "
                       f"health {sys_status().onboard_control_sensors_health:#x})")
    except AssertionError as e:
        failures.append(str(e))
    g.set_param("GF_ACTION", 2, int_param=True)
    g.set_param("GF_MAX_HOR_DIST", 15.0)
    g.arm_and_takeoff(5.0)
    t0 = time.monotonic()
    g.goto(40.0, 0.0, 5.0)
    far = [0.0]
    unhealthy = [False]

    def watch():
        far[0] = max(far[0], g.dist_to(0, 0))
        st = sys_status()
        if st.onboard_control_sensors_present & GF and not st.onboard_control_sensors_health & GF:
            unhealthy[0] = True
        return any("geofence" in t.lower() for t in g.statustext_since(t0))

    g.wait(watch, 30, "a STATUSTEXT containing 'Geofence'")
    g.wait_steady(lambda: (watch(), g.speed() < 0.3)[1], 1.0, 30, "the vehicle holding after the breach")
    d = g.dist_to(0, 0)
    if not (10.0 < d < 19.0) or far[0] > 19.0:
        failures.append(f"holds {d:.2f} m from home (max {far[0]:.2f} m), GF_MAX_HOR_DIST 15")
    if not g.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_LOITER)):
        failures.append(f"mode after the breach with GF_ACTION 2: custom_mode {g.hb.custom_mode:#x}, expected AUTO.LOITER")
    if not unhealthy[0]:
        failures.append("SYS_STATUS geofence bit never present-and-unhealthy during the breach")
    print(f"breach: held at {d:.2f} m (max {far[0]:.2f}); statustext {g.statustext_since(t0)}", flush=True)
    assert not failures, "\n".join(failures) + f"\n{g.describe()}"


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_rtl_lands_at_the_rally_point(sitl, gcs):
    g = gcs
    R = (0.0, 15.0)
    g.upload_ok([pos(mavlink.MAV_CMD_NAV_RALLY_POINT, *R, 5.0, frame=F_REL, p4=0.0)], RALLY)
    for name, val in (("RTL_RETURN_ALT", 7.0), ("MPC_LAND_SPEED", 1.5)):
        g.set_param(name, val)
    g.arm_and_takeoff(4.0)
    g.command_long(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    g.wait(lambda: g.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_RTL)), 5, "AUTO.RTL")
    transit = []  # altitudes on the way, 3..12 m from home

    def landed():
        if 3.0 < g.dist_to(0, 0) < 12.0:
            transit.append(g.rel_alt())
        return not g.armed() and g.landed_state() == mavlink.MAV_LANDED_STATE_ON_GROUND

    g.wait(landed, 90, "landed and disarmed after RTL")
    d = g.dist_to(*R)
    assert d < 1.5, f"RTL landed {d:.2f} m from the rally point {R} ({g.dist_to(0, 0):.2f} m from home); {g.describe()}"
    assert transit and min(transit) > 6.2 and max(transit) < 7.8, (
        f"RTL to the rally point at {min(transit, default=0):.2f}..{max(transit, default=0):.2f} m, RTL_RETURN_ALT 7")


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_upload_while_flying_switches_plans(sitl, gcs):
    """MAV_CMD_MISSION_START from the ground (take-off first), then a new plan uploaded on the way
    to the old plan's waypoint: accepted, and the vehicle flies the new plan (its waypoint, then
    NAV_LOITER_UNLIM there), never reaching the old one."""
    g = gcs
    OLD, NEW = (25.0, 0.0), (5.0, 12.0)
    for name, val in (("NAV_ACC_RAD", 2.0), ("MPC_TKO_SPEED", 2.0)):
        g.set_param(name, val)
    old_ack = g.upload_ok([wp(*OLD, 5.0, p2=1.0), pos(mavlink.MAV_CMD_NAV_LAND, *OLD, 0.0)])
    g.wait(lambda: g.last["SYS_STATUS"].onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK,
           15, "pre-arm checks passing")
    g.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.wait(g.armed, 5, "armed")
    g.command_long(mavlink.MAV_CMD_MISSION_START, 0, 0)
    g.wait(lambda: g.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_MISSION)), 5, "AUTO.MISSION after MAV_CMD_MISSION_START")
    g.wait(lambda: g.rel_alt() > 4.0 and g.dist_to(0, 0) > 3.0, 40, "taken off and on the way to the old waypoint")
    new_plan = [wp(*NEW, 6.0, p2=1.0), pos(mavlink.MAV_CMD_NAV_LOITER_UNLIM, *NEW, 6.0)]
    new_ack = g.upload_ok(new_plan)
    assert new_ack.opaque_id != old_ack.opaque_id, "the new plan has the old plan's opaque_id"
    mc = g.next_current(lambda m: m.mission_id == new_ack.opaque_id, 3, "with the new plan's mission_id")
    failures = []
    if mc.total != len(new_plan) or mc.seq >= len(new_plan):
        failures.append(f"after the upload in flight: MISSION_CURRENT seq {mc.seq} total {mc.total}")
    closest_old = [math.inf]

    def at_new():
        closest_old[0] = min(closest_old[0], g.dist_to(*OLD))
        return g.dist_to(*NEW) < 1.0 and abs(g.rel_alt() - 6.0) < 0.8 and g.speed() < 0.3

    g.wait_steady(at_new, 2.0, 60, f"holding at the new plan's waypoint {NEW} at 6 m (NAV_LOITER_UNLIM)")
    if closest_old[0] < 10.0:
        failures.append(f"came within {closest_old[0]:.2f} m of the old plan's waypoint {OLD} after the switch")
    mc = g.next_current(what="at the loiter")
    if (mc.seq, mc.mission_state, mc.mission_mode) != (1, STATE_ACTIVE, 1):
        failures.append(f"loitering (NAV_LOITER_UNLIM): MISSION_CURRENT seq {mc.seq} state {mc.mission_state} "
                        f"mode {mc.mission_mode}, expected 1 / ACTIVE(3) / 1")
    if not g.in_mode(px4=(PX4_MAIN_AUTO, PX4_SUB_MISSION)):
        failures.append(f"left AUTO.MISSION during NAV_LOITER_UNLIM: custom_mode {g.hb.custom_mode:#x}")
    assert not failures, "\n".join(failures) + f"\n{g.describe()}"


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_geofence_circle_inclusion_breach_lands(sitl, gcs):
    """A circle inclusion zone (5003, 12 m around home) with GF_ACTION 5: a goto 30 m east
    breaches it, the vehicle lands (and disarms) just outside, with the STATUSTEXT."""
    g = gcs
    GF = mavlink.MAV_SYS_STATUS_GEOFENCE
    g.upload_ok([pos(mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 0, 0.0, frame=F_GLOBAL, p1=12.0, p4=0.0)], FENCE)
    g.set_param("GF_ACTION", 5, int_param=True)
    g.set_param("MPC_LAND_SPEED", 1.5)
    g.arm_and_takeoff(4.0)
    st = g.last["SYS_STATUS"]
    assert st.onboard_control_sensors_present & GF and st.onboard_control_sensors_health & GF, (
        f"SYS_STATUS geofence bit inside the fence: present {st.onboard_control_sensors_present:#x} "
        f"health {st.onboard_control_sensors_health:#x}")
    t0 = time.monotonic()
    g.goto(0.0, 30.0, 4.0)
    far = [0.0]
    unhealthy = [False]

    def watch():
        far[0] = max(far[0], g.dist_to(0, 0))
        s = g.last["SYS_STATUS"]
        if s.onboard_control_sensors_present & GF and not s.onboard_control_sensors_health & GF:
            unhealthy[0] = True
        return any("geofence" in t.lower() for t in g.statustext_since(t0))

    g.wait(watch, 30, "a STATUSTEXT containing 'Geofence'")
    g.wait(lambda: (watch(), not g.armed() and g.landed_state() == mavlink.MAV_LANDED_STATE_ON_GROUND)[1], 60,
           "landed and disarmed after the breach (GF_ACTION 5)")
    d = g.dist_to(0, 0)
    failures = []
    if not (10.0 < d < 17.0) or far[0] > 17.0:
        failures.append(f"landed {d:.2f} m from home (max {far[0]:.2f} m), inclusion circle 12 m")
    if not unhealthy[0]:
        failures.append("SYS_STATUS geofence bit never unhealthy during the breach")
    print(f"circle breach: landed at {d:.2f} m (max {far[0]:.2f}); statustext {g.statustext_since(t0)}", flush=True)
    assert not failures, "\n".join(failures) + f"\n{g.describe()}"
