"""Missions, geofence and rally points of the real SITL through the native MAVSDK 4.x binding:
plans round trip (mission, mission_raw, geofence plugin), a flown multi-waypoint mission with a
speed change, a loiter, a heading and return-to-launch after the mission, pause/resume and
set_current_mission_item in flight.

The ArduPilot personality is driven with mission_raw and an explicit home item 0: MAVSDK's
mission plugin maps its first MissionItem to MAVLink seq 0, which ArduPilot treats as home and
never flies. MAVSDK connects with `udpout://` to the vehicle's own port (14580+N, which answers
every peer): instances past 9 all send their API link to 14549 (as PX4 does).
"""

from __future__ import annotations

import math

import pytest

from mavsdk import Autopilot, ConnectionResult
from mavsdk.plugins.action import Action
from mavsdk.plugins.geofence import Circle, FenceType, Geofence, GeofenceData, Point, Polygon
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.mission_raw import MissionItem as RawItem
from mavsdk.plugins.mission_raw import MissionRaw
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

from conftest import HOME_AMSL, HOME_LAT, HOME_LON, offset_latlon
from test_mavsdk import Drone

# The mission flight checks headings to 15 degrees on every leg: mission logic on exact state.
# (On the sensor estimator, the default, the leg after WP2's turn starts up to 15 degrees off.)
SITL_GROUND_TRUTH = True
SITL_INSTANCES = {"px4": 9, "ardupilot": 10}

pytestmark = pytest.mark.timeout(240)

NAN = float("nan")
CMD_WAYPOINT, CMD_RTL, CMD_TAKEOFF, CMD_DELAY, CMD_SPEED = 16, 20, 22, 93, 178
CMD_IMAGE_START = 2000
FENCE_POLY_INC, FENCE_POLY_EXC, FENCE_CIRCLE_INC, FENCE_CIRCLE_EXC, RALLY_POINT = 5001, 5002, 5003, 5004, 5100


def ll(north, east):
    return offset_latlon(HOME_LAT, HOME_LON, north, east)


def raw(seq, command, frame, x=0, y=0, z=0.0, p1=0.0, p2=0.0, p3=0.0, p4=0.0, mission_type=0, current=None):
    return RawItem(seq, frame, command, (1 if seq == 0 else 0) if current is None else current, 1,
                   p1, p2, p3, p4, x, y, z, mission_type)


def raw_at(seq, command, frame, north, east, z, **kw):
    lat, lon = ll(north, east)
    return raw(seq, command, frame, round(lat * 1e7), round(lon * 1e7), z, **kw)


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-6 * max(1.0, abs(a))
    return a == b


def raw_diff(want, got) -> str:
    """Field-by-field difference of two mission_raw item lists ('' if equal; `current` ignored)."""
    if len(want) != len(got):
        return f"{len(got)} items back, {len(want)} sent: {[(i.command, i.frame) for i in got]}"
    out = []
    for a, b in zip(want, got):
        for f in ("seq", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z", "mission_type"):
            if not same(getattr(a, f), getattr(b, f)):
                out.append(f"item {a.seq} {f}: {getattr(b, f)!r} != {getattr(a, f)!r}")
    return "; ".join(out)


def angle_diff(a, b) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


class MissionDrone(Drone):
    def connect(self):
        url = f"udpout://127.0.0.1:{self.sitl.vehicle_port}"
        r = self.mavsdk.add_any_connection(url)
        assert r == ConnectionResult.SUCCESS, f"add_any_connection({url}): {r.name}"
        self.system = self.mavsdk.first_autopilot(20.0)
        assert self.system is not None, f"no autopilot on {url} within 20 s"
        self.telemetry = Telemetry(self.system)
        self.action = Action(self.system)
        self.param = Param(self.system)
        self.mission = Mission(self.system)
        self.raw = MissionRaw(self.system)
        self.geofence = Geofence(self.system)
        self.statustext = []
        self.telemetry.subscribe_status_text(lambda st, _ud: self.statustext.append(st.text))
        want = Autopilot.PX4 if self.personality == "px4" else Autopilot.ARDUPILOT
        assert self.system.autopilot_type() == want, f"MAVSDK sees {self.system.autopilot_type().name}"
        self.wait(lambda: self.sim_s() > 0 and not math.isnan(self.telemetry.position().latitude_deg), 15,
                  "ATTITUDE and GLOBAL_POSITION_INT")
        self.wait(lambda: self.telemetry.health().is_armable, 20, "health is_armable")
        return self

    def heading(self) -> float:
        return self.telemetry.attitude_euler().yaw_deg % 360.0

    def hspeed(self) -> float:
        v = self.telemetry.velocity_ned()
        return math.hypot(v.north_m_s, v.east_m_s)

    def set_params(self, floats=(), ints=()):
        for name, v in floats:
            self.do(self.param.set_param_float, name, v)
        for name, v in ints:
            self.do(self.param.set_param_int, name, v)


@pytest.fixture
def drone(sitl):
    d = MissionDrone(sitl, sitl.personality)
    try:
        yield d.connect()
    finally:
        d.close()


# ------------------------------------------------------------------------------------------------
def px4_plan():
    a, b, c = ll(12, 0), ll(12, 12), ll(0, 12)
    return [
        MissionItem(a[0], a[1], 6.0, 3.0, False, NAN, NAN, MissionItem.CameraAction.NONE, NAN, 1.0, NAN, NAN, NAN,
                    MissionItem.VehicleAction.NONE),
        MissionItem(b[0], b[1], 6.0, NAN, False, NAN, NAN, MissionItem.CameraAction.NONE, 3.0, 1.0, 1.0, 270.0, NAN,
                    MissionItem.VehicleAction.NONE),
        MissionItem(c[0], c[1], 6.0, NAN, False, NAN, NAN, MissionItem.CameraAction.NONE, NAN, 1.0, 2.0, NAN, NAN,
                    MissionItem.VehicleAction.NONE),
    ]


def mission_item_diff(want, got) -> str:
    out = []
    if len(want) != len(got):
        return f"{len(got)} MissionItems back, {len(want)} sent"
    for i, (a, b) in enumerate(zip(want, got)):
        for f in ("latitude_deg", "longitude_deg"):
            if abs(getattr(a, f) - getattr(b, f)) > 1.5e-7:
                out.append(f"item {i} {f}: {getattr(b, f)} != {getattr(a, f)}")
        for f in ("relative_altitude_m", "speed_m_s", "loiter_time_s", "yaw_deg", "gimbal_pitch_deg", "gimbal_yaw_deg"):
            if not same(float(getattr(a, f)), float(getattr(b, f))):
                out.append(f"item {i} {f}: {getattr(b, f)!r} != {getattr(a, f)!r}")
        want_acc = a.acceptance_radius_m if not math.isnan(a.acceptance_radius_m) else 1.0  # MAVSDK's default
        if not same(float(want_acc), float(b.acceptance_radius_m)):
            out.append(f"item {i} acceptance_radius_m: {b.acceptance_radius_m} != {want_acc}")
        for f in ("is_fly_through", "camera_action", "vehicle_action"):
            if getattr(a, f) != getattr(b, f):
                out.append(f"item {i} {f}: {getattr(b, f)!r} != {getattr(a, f)!r}")
    return "; ".join(out)


def fence_items(mission_type=1):
    lat0, lon0 = ll(-50, -50)
    pts = [ll(-50, -50), ll(60, -50), ll(60, 60), ll(-50, 60)]
    items = [raw(i, FENCE_POLY_INC, 0, round(p[0] * 1e7), round(p[1] * 1e7), 0.0, p1=4.0, mission_type=mission_type)
             for i, p in enumerate(pts)]
    items.append(raw_at(4, FENCE_CIRCLE_EXC, 0, 30, 30, 0.0, p1=5.0, mission_type=mission_type))
    items.append(raw_at(5, 5000, 3, 2, 2, 8.0, mission_type=mission_type))  # return point
    return items


def rally_items():
    return [raw_at(0, RALLY_POINT, 3, 20, -10, 10.0, mission_type=2),
            raw_at(1, RALLY_POINT, 3, -15, 25, 12.0, mission_type=2)]


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_plans_round_trip(sitl, drone):
    d = drone
    px4 = sitl.personality == "px4"
    if px4:
        # Mission plugin: upload, download, compare (RTL after the mission comes back as the flag).
        plan = px4_plan()
        d.do(d.mission.set_return_to_launch_after_mission, True)
        d.do(d.mission.upload_mission, MissionPlan(plan))
        d.do(d.mission.set_return_to_launch_after_mission, False)
        got = d.do(d.mission.download_mission).mission_items
        assert not mission_item_diff(plan, got), f"mission plugin round trip: {mission_item_diff(plan, got)}"
        assert d.mission.get_return_to_launch_after_mission() is True, "RTL-after-mission not restored by the download"
        items = d.do(d.raw.download_mission)
        # MAVSDK 4 sends its waypoints in MAV_FRAME_GLOBAL_RELATIVE_ALT (the *_INT frames are deprecated);
        # the verbatim frame check of every frame is test_mission_pymavlink's.
        cmds = [(i.command, i.frame) for i in items]
        want = [(CMD_WAYPOINT, 3), (CMD_SPEED, 2), (CMD_WAYPOINT, 3), (CMD_DELAY, 2), (CMD_WAYPOINT, 3), (CMD_RTL, 2)]
        assert [(c, 3 if f in (3, 6) else f) for c, f in cmds] == want, f"MAVLink items of the MAVSDK plan: {cmds}, expected {want}"
        # A camera item (IMAGE_START_CAPTURE) is accepted.
        cam = px4_plan()
        cam[0].camera_action = MissionItem.CameraAction.TAKE_PHOTO
        d.do(d.mission.upload_mission, MissionPlan(cam))
        got = d.do(d.mission.download_mission).mission_items
        assert got and got[0].camera_action == MissionItem.CameraAction.TAKE_PHOTO, "camera item lost"
        # clear_mission, then the download is empty.
        d.do(d.mission.clear_mission)
        assert d.do(d.mission.download_mission).mission_items == [], "mission not empty after clear_mission"
        assert d.do(d.raw.download_mission) == [], "mission_raw download not empty after clear_mission"
    else:
        # ArduPilot: item 0 is home, explicit.
        items = [
            raw(0, CMD_WAYPOINT, 0, round(HOME_LAT * 1e7), round(HOME_LON * 1e7), HOME_AMSL),
            raw_at(1, CMD_TAKEOFF, 3, 0, 0, 5.0),
            raw_at(2, CMD_WAYPOINT, 3, 12, 0, 5.0, p2=1.0),
            raw_at(3, CMD_WAYPOINT, 6, 12, 12, 5.0, p1=1.0, p2=1.0),
            raw(4, CMD_SPEED, 2, p1=1.0, p2=3.0, p3=-1.0),
            raw(5, CMD_RTL, 2),
        ]
        d.do(d.raw.upload_mission, items)
        got = d.do(d.raw.download_mission)
        assert not raw_diff(items, got), f"mission_raw round trip (ArduPilot): {raw_diff(items, got)}"
        d.do(d.raw.clear_mission)  # MAVSDK clears ArduPilot by uploading a lone home item
        got = d.do(d.raw.download_mission)
        assert len(got) <= 1 and all(i.command == CMD_WAYPOINT for i in got), f"after clear: {got}"
    # mission_raw geofence and rally points (both personalities).
    fence = fence_items()
    d.do(d.raw.upload_geofence, fence)
    got = d.do(d.raw.download_geofence)
    assert not raw_diff(fence, got), f"geofence round trip: {raw_diff(fence, got)}"
    rally = rally_items()
    d.do(d.raw.upload_rally_points, rally)
    got = d.do(d.raw.download_rallypoints)
    assert not raw_diff(rally, got), f"rally round trip: {raw_diff(rally, got)}"
    # The geofence plugin: a polygon inclusion and a circle exclusion.
    pts = [Point(*ll(-40, -40)), Point(*ll(40, -40)), Point(*ll(40, 40)), Point(*ll(-40, 40)), Point(*ll(-45, 0))]
    circle = Circle(Point(*ll(10, 10)), 6.0, FenceType.EXCLUSION)
    d.do(d.geofence.upload_geofence, GeofenceData([Polygon(pts, FenceType.INCLUSION)], [circle]))
    got = d.do(d.raw.download_geofence)
    cmds = [(i.command, round(i.param1, 3)) for i in got]
    assert cmds == [(FENCE_POLY_INC, 5.0)] * 5 + [(FENCE_CIRCLE_EXC, 6.0)], f"geofence plugin upload came back as {cmds}"
    for p, i in zip(pts, got):
        assert (i.x, i.y) == (round(p.latitude_deg * 1e7), round(p.longitude_deg * 1e7)), f"vertex {i.seq}: {i}"
    back = d.do(d.geofence.download_geofence)
    assert len(back.polygons) == 1 and len(back.polygons[0].points) == 5 and back.polygons[0].fence_type == FenceType.INCLUSION, (
        f"geofence plugin download: {back}")
    assert len(back.circles) == 1 and abs(back.circles[0].radius - 6.0) < 1e-6 and back.circles[0].fence_type == FenceType.EXCLUSION, (
        f"geofence plugin download circles: {[str(c) for c in back.circles]}")
    d.do(d.geofence.clear_geofence)
    assert d.do(d.raw.download_geofence) == [], "geofence not empty after clear_geofence"


# ------------------------------------------------------------------------------------------------
class Recorder:
    """Polls telemetry while waiting: closest approach per target, samples for later checks."""

    def __init__(self, d, targets, progress):
        self.d, self.targets, self.progress = d, targets, progress
        self.closest = {k: math.inf for k in targets}
        self.samples = []  # (sim s, n, e, rel_alt, heading, hspeed, progress current)

    def __call__(self):
        d = self.d
        n, e = d.ne()
        cur = self.progress()
        self.samples.append((d.sim_s(), n, e, d.rel_alt(), d.heading(), d.hspeed(), cur))
        for k, (tn, te) in self.targets.items():
            self.closest[k] = min(self.closest[k], math.hypot(n - tn, e - te))

    def wait(self, pred, timeout, what):
        def p():
            self()
            return pred()
        return self.d.wait(p, timeout, what)


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_mission_flight(sitl, drone):
    d = drone
    t = d.telemetry
    if sitl.personality == "px4":
        fly_px4_mission(d, t)
    else:
        fly_ardupilot_mission(d, t)


def fly_px4_mission(d, t):
    d.set_params(floats=(("RTL_RETURN_ALT", 6.0), ("MPC_LAND_SPEED", 1.0), ("MPC_TKO_SPEED", 2.0)))
    plan = px4_plan()
    d.do(d.mission.set_return_to_launch_after_mission, True)
    d.do(d.mission.upload_mission, MissionPlan(plan))
    progress = []
    d.mission.subscribe_mission_progress(lambda p, _ud: progress.append((p.current, p.total)))
    targets = {"WP1": (12, 0), "WP2": (12, 12), "WP3": (0, 12)}
    rec = Recorder(d, targets, lambda: d.mission.mission_progress().current)
    d.do(d.action.arm)
    d.wait(t.armed, 5, "armed")
    d.do(d.mission.start_mission)  # armed on the ground: the vehicle takes off first
    rec.wait(lambda: t.flight_mode() == FlightMode.MISSION, 5, "flight mode MISSION")
    rec.wait(lambda: d.mission.is_mission_finished(), 120, "is_mission_finished()")
    rec.wait(lambda: not t.armed() and t.landed_state() == LandedState.ON_GROUND, 90,
             "landed (RTL after the mission) and disarmed")
    failures = []
    currents = [c for c, _ in progress]
    dedup = [c for i, c in enumerate(currents) if i == 0 or currents[i - 1] != c]
    totals = {tot for _, tot in progress}
    if dedup != [0, 1, 2, 3] or totals != {3}:
        failures.append(f"mission_progress currents {dedup} totals {sorted(totals)}, expected 0,1,2,3 of 3")
    if not d.mission.is_mission_finished():
        failures.append("is_mission_finished() False at the end")
    radius = {"WP1": 1.0, "WP2": 1.0, "WP3": 2.0}
    for k, r in radius.items():
        if rec.closest[k] > r:
            failures.append(f"{k} {targets[k]} passed {rec.closest[k]:.2f} m off, acceptance radius {r} m")
    s = rec.samples
    leg1 = [sp for (_, n, e, alt, h, sp, c) in s if c == 0 and alt > 5.0]
    leg2 = [sp for (_, n, e, alt, h, sp, c) in s if c == 1 and math.hypot(n - 12, e) > 1.5 and math.hypot(n - 12, e - 12) > 1.5]
    if not leg1 or max(leg1) < 3.5:
        failures.append(f"leg to WP1 at cruise: peak {max(leg1, default=0):.2f} m/s, expected > 3.5 (MPC_XY_CRUISE 5)")
    if not leg2 or max(leg2) > 3.3 or max(leg2) < 2.5:
        failures.append(f"leg to WP2 after speed_m_s 3: peak {max(leg2, default=0):.2f} m/s, expected 3 (2.5..3.3)")
    at2 = [(ts, h) for (ts, n, e, alt, h, sp, c) in s if c == 1 and math.hypot(n - 12, e - 12) < 1.5 and sp < 0.5]
    dwell = at2[-1][0] - at2[0][0] if at2 else 0.0
    if dwell < 2.9:
        failures.append(f"stayed {dwell:.2f} s simulated at WP2, loiter_time_s 3")
    late = [h for (ts, h) in at2 if at2 and ts > at2[-1][0] - 1.0]
    if not late or max(angle_diff(h, 270.0) for h in late) > 15.0:
        failures.append(f"heading at WP2 (yaw_deg 270) {[round(h) for h in late[:5]]}")
    leg3 = [h for (_, n, e, alt, h, sp, c) in s if c == 2 and 3.0 < n < 9.0 and abs(e - 12) < 1.5 and sp > 1.0]
    if not leg3 or max(angle_diff(h, 180.0) for h in leg3) > 15.0:
        failures.append(f"heading on the leg to WP3 (yaw NaN: face the waypoint, 180): {[round(h) for h in leg3[:8]]}")
    if d.dist_to(0, 0) > 1.0 or d.rel_alt() > 0.3:
        failures.append(f"landed {d.dist_to(0, 0):.2f} m from home, {d.rel_alt():.2f} m up")
    print(f"progress {dedup}; closest {rec.closest}; statustext {d.statustext}", flush=True)
    assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures) + f"\n{d.describe()}"


def fly_ardupilot_mission(d, t):
    items = [
        raw(0, CMD_WAYPOINT, 0, round(HOME_LAT * 1e7), round(HOME_LON * 1e7), HOME_AMSL),
        raw_at(1, CMD_TAKEOFF, 3, 0, 0, 5.0),
        raw_at(2, CMD_WAYPOINT, 3, 12, 0, 5.0, p2=1.0),
        raw_at(3, CMD_WAYPOINT, 6, 12, 12, 5.0, p1=1.0, p2=1.0),
        raw(4, CMD_RTL, 2),
    ]
    d.do(d.raw.upload_mission, items)
    progress = []
    d.raw.subscribe_mission_progress(lambda p, _ud: progress.append((p.current, p.total)))
    targets = {"WP2": (12, 0), "WP3": (12, 12)}
    rec = Recorder(d, targets, lambda: d.raw.mission_progress().current)
    d.do(d.action.set_takeoff_altitude, 5.0)
    d.do(d.action.arm)
    d.wait(t.armed, 5, "armed")
    d.do(d.action.takeoff)
    d.wait_steady(lambda: abs(d.rel_alt() - 5.0) < 0.5 and d.speed() < 0.3, 1.0, 60, "hovering at 5 m")
    n0 = len(progress)
    d.do(d.raw.start_mission)  # AUTO (3) in the air starts the mission at item 1
    rec.wait(lambda: t.flight_mode() == FlightMode.MISSION, 5, "flight mode MISSION (AUTO)")
    rec.wait(lambda: not t.armed() and t.landed_state() == LandedState.ON_GROUND, 120,
             "the mission flown, RTL, landed and disarmed")
    failures = []
    for k in targets:
        if rec.closest[k] > 1.0:
            failures.append(f"{k} {targets[k]} passed {rec.closest[k]:.2f} m off (p2 1.0)")
    flown = [c for c, _ in progress[n0:]]
    if 0 in flown:
        failures.append(f"mission_raw progress went to 0 (home) in flight: {flown}")
    if not {2, 3, 4} <= set(flown):
        failures.append(f"mission_raw progress {flown}, expected 2, 3, 4 among them")
    if not d.raw.is_mission_finished():
        failures.append("mission_raw.is_mission_finished() False after the RTL landing")
    if d.dist_to(0, 0) > 1.0:
        failures.append(f"landed {d.dist_to(0, 0):.2f} m from home")
    assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures) + f"\n{d.describe()}"


# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_pause_resume_and_set_current(sitl, drone):
    d = drone
    t = d.telemetry
    d.set_params(floats=(("MPC_TKO_SPEED", 2.0),))
    pts = {0: (8, 0), 1: (20, 0), 2: (20, 10), 3: (10, 10)}
    plan = []
    for k in range(4):
        lat, lon = ll(*pts[k])
        plan.append(MissionItem(lat, lon, 5.0, NAN, False, NAN, NAN, MissionItem.CameraAction.NONE, NAN, 1.0, NAN,
                                NAN, NAN, MissionItem.VehicleAction.NONE))
    d.do(d.mission.set_return_to_launch_after_mission, False)
    d.do(d.mission.upload_mission, MissionPlan(plan))
    cur = lambda: d.mission.mission_progress().current
    rec = Recorder(d, {f"WP{k}": p for k, p in pts.items()}, cur)
    d.do(d.action.arm)
    d.wait(t.armed, 5, "armed")
    d.do(d.mission.start_mission)
    rec.wait(lambda: cur() == 1 and d.dist_to(*pts[0]) > 1.2 and d.rel_alt() > 4.0, 60, "on the leg WP0 -> WP1")
    # Pause: HOLD, stops, stays.
    d.do(d.mission.pause_mission)
    rec.wait(lambda: t.flight_mode() == FlightMode.HOLD, 5, "HOLD after pause_mission()")
    d.wait_steady(lambda: d.speed() < 0.3, 0.5, 20, "stopped after pause_mission()")
    n0, e0 = d.ne()
    t0 = d.sim_s()
    drift = [0.0]

    def paused():
        n, e = d.ne()
        drift[0] = max(drift[0], math.hypot(n - n0, e - e0))
        return d.sim_s() - t0 >= 3.0

    d.wait(paused, 10, "3 s simulated paused")
    assert drift[0] < 0.5, f"drifted {drift[0]:.2f} m while paused"
    assert cur() == 1, f"mission progress {cur()} while paused on the way to WP1"
    assert d.dist_to(*pts[1]) > 2.0, "paused, but at WP1 already"
    # Resume: continues to WP1.
    d.do(d.mission.start_mission)
    rec.wait(lambda: t.flight_mode() == FlightMode.MISSION, 5, "MISSION after start_mission()")
    rec.wait(lambda: cur() == 2 and d.dist_to(*pts[1]) > 3.0, 60, "WP1 reached, 3 m on towards WP2")
    assert rec.closest["WP1"] <= 1.0, f"WP1 passed {rec.closest['WP1']:.2f} m off after the resume"
    # Jump to WP3: it flies there, not to WP2.
    rec.closest["WP2"] = math.inf
    d.do(d.mission.set_current_mission_item, 3)
    rec.wait(lambda: cur() == 3 or d.mission.is_mission_finished(), 5, "progress 3 after set_current_mission_item(3)")
    rec.wait(lambda: d.mission.is_mission_finished(), 60, "is_mission_finished() after WP3")
    d.wait_steady(lambda: d.speed() < 0.3, 1.0, 30, "holding after the mission")
    failures = []
    if rec.closest["WP3"] > 1.0:
        failures.append(f"WP3 passed {rec.closest['WP3']:.2f} m off")
    if rec.closest["WP2"] < 3.0:
        failures.append(f"came within {rec.closest['WP2']:.2f} m of WP2 after set_current_mission_item(3)")
    if t.flight_mode() != FlightMode.HOLD:
        failures.append(f"flight mode {t.flight_mode().name} after the mission, expected HOLD (AUTO.LOITER)")
    if d.dist_to(*pts[3]) > 1.5 or abs(d.rel_alt() - 5.0) > 0.8:
        failures.append(f"holding {d.dist_to(*pts[3]):.2f} m from WP3 at {d.rel_alt():.2f} m")
    p = d.mission.mission_progress()
    if (p.current, p.total) != (4, 4):
        failures.append(f"mission_progress at the end {p.current}/{p.total}, expected 4/4")
    assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures) + f"\n{d.describe()}"
