"""Fault injection and the plant's SIM_* parameters through the real SITL.

* MAVSDK's failure plugin (MAV_CMD_INJECT_FAILURE, relayed by the autopilot to the plant) kills
  motor 1 in a 5 m hover, once with the new scheme (RATE_CTRL 2) and once with ECAA
  (RATE_CTRL 1). A quadrotor cannot hold attitude on three rotors without giving up yaw (this
  autopilot has no such mode), so the honest result asserted is that it comes down; the
  figures (time to the ground, tilt, yaw rate, drift) are printed.
* Refusals: SYS_FAILURE_EN 0 gives DENIED plus a STATUSTEXT (pymavlink: MAVSDK itself refuses
  with DISABLED before sending when it reads SYS_FAILURE_EN 0); an unsupported unit gives
  UNSUPPORTED; the GPS off stops the plant's HIL_GPS (GPS_RAW_INT reports no fix); a degraded
  motor (FAILURE_TYPE_WRONG) restored with FAILURE_TYPE_OK flies back to the hover point.
* SIM_I_SCALE_* = 1.5 by PARAM_SET in flight: the plant's truth report (`--truth`) shows the new
  inertia and the adaptive inertia estimate θ̂3 of the pitch axis (NAMED_VALUE_FLOAT EST_IYY)
  moves towards it.
* Determinism: a plan with the same PARAM_SETs at the same simulated times gives bit-identical
  truth logs at --speed 5 and --speed max.
"""

from __future__ import annotations

import math
import struct
import subprocess
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
from mavsdk.plugins.failure import Failure, FailureResult, FailureType, FailureUnit
from mavsdk.plugins.telemetry import Telemetry

from conftest import AUTOPILOT_BIN, SITL_BIN, start_sitl

# Instances of this module: 60-64.
MOTOR_INSTANCES = {2: 60, 1: 61}
REFUSAL_INSTANCE = 62
INERTIA_INSTANCE = 63
DETERMINISM_INSTANCE = 64

pytestmark = pytest.mark.timeout(300)

HOVER_ALT = 5.0
LAW_NAMES = {1: "ECAA", 2: "new scheme"}


def write_params(path: Path, values: dict) -> Path:
    """A QGC .params file: INT32 for whole numbers of integer parameters, REAL32 otherwise."""
    ints = {"RATE_CTRL", "SYS_FAILURE_EN"}
    lines = [f"1\t1\t{k}\t{v}\t{6 if k in ints else 9}" for k, v in values.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


class Vehicle:
    """MAVSDK on the SITL's API port."""

    def __init__(self, sitl):
        self.sitl = sitl
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        # Instances past 9 share the API port 14549: talk to this vehicle's own port.
        url = f"udpout://127.0.0.1:{sitl.vehicle_port}"
        assert self.mavsdk.add_any_connection(url) == ConnectionResult.SUCCESS
        self.system = self.mavsdk.first_autopilot(20.0)
        assert self.system is not None, f"no autopilot on {url}"
        self.telemetry = Telemetry(self.system)
        self.failure = Failure(self.system)
        self.texts = []
        self.telemetry.subscribe_status_text(lambda st, _ud: self.texts.append(st.text))

    def close(self):
        self.mavsdk.destroy()

    def sim_s(self) -> float:
        return self.telemetry.attitude_euler().timestamp_us * 1e-6

    def alt(self) -> float:
        return self.telemetry.position().relative_altitude_m

    def wait_sim(self, seconds: float, poll=None):
        """Waits `seconds` of simulated time, calling `poll()` every few ms of wall time."""
        end = self.sim_s() + seconds
        while self.sim_s() < end:
            if poll is not None:
                poll()
            time.sleep(0.01)

    def hover(self, alt=HOVER_ALT):
        """Waits for the hover of `--takeoff` and 3 s of it."""
        deadline = time.monotonic() + 60
        while not abs(self.alt() - alt) < 0.1:
            assert time.monotonic() < deadline, f"no hover at {alt} m: {self.alt():.2f} m"
            time.sleep(0.05)
        self.wait_sim(5.0)
        assert abs(self.alt() - alt) < 0.3, self.alt()


def plant_says(sitl, text: str, timeout=10.0) -> bool:
    """Waits for the plant's stdout line (it shares the autopilot's stdout)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in sitl.stdout_path.read_text(errors="replace"):
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("law", [2, 1], ids=["new_scheme", "ecaa"])
def test_motor_one_off_in_a_hover(law, tmp_path):
    params = write_params(tmp_path / "failure.params", {"SYS_FAILURE_EN": 1, "RATE_CTRL": law})
    sitl = start_sitl(MOTOR_INSTANCES[law], "px4", tmp_path,
                      extra_args=("--params", str(params), "--takeoff", str(HOVER_ALT)))
    v = None
    try:
        v = Vehicle(sitl)
        v.hover()
        n0 = v.telemetry.position_velocity_ned().position
        t0 = v.sim_s()
        assert v.failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 1) == FailureResult.SUCCESS
        assert plant_says(sitl, "failure injected: motor 1 off"), sitl.tail()
        samples = []

        def sample():
            a = v.telemetry.attitude_euler()
            w = v.telemetry.attitude_angular_velocity_body()
            pv = v.telemetry.position_velocity_ned()
            p = pv.position
            samples.append((a.timestamp_us * 1e-6 - t0, -p.down_m, a.roll_deg, a.pitch_deg, w.yaw_rad_s,
                            math.hypot(p.north_m - n0.north_m, p.east_m - n0.east_m), pv.velocity.down_m_s))

        end = t0 + 15.0
        while v.sim_s() < end and not (samples and samples[-1][1] < 0.05 and samples[-1][0] > 1.0):
            sample()
            time.sleep(0.005)
        ground = next((s[0] for s in samples if s[1] < 0.3), None)
        up = [s for s in samples if s[1] >= 0.3]
        tilt = max(max(abs(s[2]), abs(s[3])) for s in up)
        yaw_rate = max(abs(s[4]) for s in up)
        drift = max(s[5] for s in samples)
        sink = max(s[6] for s in samples)
        final = samples[-1]
        print(f"\n[{LAW_NAMES[law]}] motor 1 off at 5 m: "
              f"{'ground at t+%.2f s' % ground if ground is not None else 'still up after 15 s'}, "
              f"lowest {min(s[1] for s in samples):.2f} m, max tilt {tilt:.0f} deg, max |yaw rate| "
              f"{yaw_rate:.1f} rad/s, drift {drift:.1f} m, fastest descent {sink:.1f} m/s, "
              f"at the end alt {final[1]:.2f} m; "
              f"STATUSTEXT: {v.texts}")
        assert any("Failure injected: motor 1 off" in t for t in v.texts), v.texts
        # Three rotors cannot hold this airframe level: it comes down.
        assert ground is not None, "the vehicle stayed up on three rotors"
        assert ground < 10.0
        # Restored afterwards: ACCEPTED and the plant says so.
        assert v.failure.inject(FailureUnit.SYSTEM_MOTOR, FailureType.OK, 1) == FailureResult.SUCCESS
        assert plant_says(sitl, "failure injected: motor 1 ok")
    finally:
        if v is not None:
            v.close()
        sitl.stop()


def connect(sitl):
    """pymavlink on this vehicle's own API port (instances past 9 share 14549), announced with a
    HEARTBEAT so that the vehicle answers it."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{sitl.vehicle_port}", source_system=250)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        if conn.wait_heartbeat(timeout=0.5) is not None:
            return conn
    raise AssertionError(f"no HEARTBEAT on udpout:127.0.0.1:{sitl.vehicle_port}")


def command(conn, cmd, *params, timeout=5.0):
    """COMMAND_LONG to the vehicle; its COMMAND_ACK result and the STATUSTEXTs seen meanwhile."""
    p = list(params) + [0.0] * (7 - len(params))
    texts = []
    conn.mav.command_long_send(1, 1, cmd, 0, *p)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type=["COMMAND_ACK", "STATUSTEXT"], blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT":
            texts.append(m.text)
        elif m.command == cmd:
            # The STATUSTEXT that explains a refusal comes with the ack; give it a moment.
            end = time.monotonic() + 0.3
            while time.monotonic() < end:
                t = conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.1)
                if t is not None:
                    texts.append(t.text)
            return m.result, texts
    raise AssertionError(f"no COMMAND_ACK for {cmd}")


def set_param(conn, name: str, value: float, kind=mavutil.mavlink.MAV_PARAM_TYPE_REAL32) -> float:
    conn.mav.param_set_send(1, 1, name.encode(), value, kind)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        m = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if m is not None and m.param_id == name:
            return m.param_value
    raise AssertionError(f"no PARAM_VALUE for {name}")


def gps_fix(conn) -> int:
    m = conn.recv_match(type="GPS_RAW_INT", blocking=True, timeout=5)
    assert m is not None
    return m.fix_type


def wait_gps_fix(conn, want: bool, timeout=20.0) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        fix = gps_fix(conn)
        if (fix >= 3) == want:
            return fix
    raise AssertionError(f"GPS_RAW_INT fix never became {'3D' if want else 'none'}")


def test_refusals_gps_off_and_a_degraded_motor_restored(tmp_path):
    sitl = start_sitl(REFUSAL_INSTANCE, "px4", tmp_path, extra_args=("--takeoff", str(HOVER_ALT)))
    conn = connect(sitl)
    try:
        inject = mavutil.mavlink.MAV_CMD_INJECT_FAILURE
        motor, gps, baro = (mavutil.mavlink.FAILURE_UNIT_SYSTEM_MOTOR, mavutil.mavlink.FAILURE_UNIT_SENSOR_GPS,
                            mavutil.mavlink.FAILURE_UNIT_SENSOR_BARO)
        off, ok, wrong = (mavutil.mavlink.FAILURE_TYPE_OFF, mavutil.mavlink.FAILURE_TYPE_OK,
                          mavutil.mavlink.FAILURE_TYPE_WRONG)
        # Disabled by default: DENIED and why, nothing reaches the plant.
        result, texts = command(conn, inject, motor, off, 1)
        assert result == mavutil.mavlink.MAV_RESULT_DENIED, (result, texts)
        assert any("SYS_FAILURE_EN" in t for t in texts), texts
        assert not plant_says(sitl, "failure injected", timeout=0.5)
        # REAL32 for an INT32 parameter is cast (pymavlink style); the echo is PX4-bytewise.
        assert set_param(conn, "SYS_FAILURE_EN", 1) != 0
        # What the plant cannot do: UNSUPPORTED (decided by the plant, relayed).
        result, texts = command(conn, inject, baro, off, 0)
        assert result == mavutil.mavlink.MAV_RESULT_UNSUPPORTED, (result, texts)
        assert plant_says(sitl, "failure baro off not supported")
        result, _ = command(conn, inject, motor, off, 7)
        assert result == mavutil.mavlink.MAV_RESULT_UNSUPPORTED
        # A unit the dialect does not know: UNSUPPORTED at once.
        result, texts = command(conn, inject, 55, off, 0)
        assert result == mavutil.mavlink.MAV_RESULT_UNSUPPORTED, (result, texts)
        # GPS off: the plant's HIL_GPS stops, GPS_RAW_INT reports no fix; back with OK.
        assert wait_gps_fix(conn, True) >= 3
        result, texts = command(conn, inject, gps, off, 0)
        assert result == mavutil.mavlink.MAV_RESULT_ACCEPTED, (result, texts)
        assert any("Failure injected: gps off" in t for t in texts), texts
        assert plant_says(sitl, "failure injected: gps off")
        assert wait_gps_fix(conn, False) == mavutil.mavlink.GPS_FIX_TYPE_NO_FIX
        result, texts = command(conn, inject, gps, ok, 0)
        assert result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        assert any("Failure cleared: gps ok" in t for t in texts), texts
        assert wait_gps_fix(conn, True) >= 3
        # Motor 2 at half thrust, then restored: back at the hover point.
        wait_alt(conn, HOVER_ALT, 0.1)
        result, texts = command(conn, inject, motor, wrong, 2)
        assert result == mavutil.mavlink.MAV_RESULT_ACCEPTED, (result, texts)
        assert plant_says(sitl, "failure injected: motor 2 wrong")
        degraded = track(conn, 3.0)
        result, _ = command(conn, inject, motor, ok, 2)
        assert result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        assert plant_says(sitl, "failure injected: motor 2 ok")
        recovered = track(conn, 8.0)
        print(f"\nmotor 2 at 50 %: altitude {min(a for a, _ in degraded):.2f}..{max(a for a, _ in degraded):.2f} m, "
              f"max tilt {max(t for _, t in degraded):.1f} deg; restored: final altitude {recovered[-1][0]:.2f} m")
        assert abs(recovered[-1][0] - HOVER_ALT) < 0.3, recovered[-5:]
    finally:
        conn.close()
        sitl.stop()


def sim_ms(conn) -> int:
    m = conn.recv_match(type="ATTITUDE", blocking=True, timeout=5)
    assert m is not None
    return m.time_boot_ms


def track(conn, seconds: float):
    """(altitude, tilt in degrees) from LOCAL_POSITION_NED and ATTITUDE for `seconds` of sim time."""
    out = []
    end = sim_ms(conn) + seconds * 1000
    tilt = 0.0
    while True:
        m = conn.recv_match(type=["ATTITUDE", "LOCAL_POSITION_NED"], blocking=True, timeout=5)
        assert m is not None
        if m.get_type() == "ATTITUDE":
            tilt = math.degrees(max(abs(m.roll), abs(m.pitch)))
            if m.time_boot_ms >= end:
                return out
        else:
            out.append((-m.z, tilt))


def wait_alt(conn, alt: float, tol: float, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=5)
        if m is not None and abs(-m.z - alt) < tol:
            return
    raise AssertionError(f"never within {tol} m of {alt} m")


def est_iyy(conn) -> float:
    while True:
        m = conn.recv_match(type="NAMED_VALUE_FLOAT", blocking=True, timeout=5)
        assert m is not None, "no EST_IYY"
        if m.name == "EST_IYY":
            return m.value


def read_truth(path: Path):
    rows = [line.split(",") for line in path.read_text().splitlines()[1:]]
    return [[float(x) for x in r] for r in rows]


MOVES = """
[[step]]
time = 0.0
action = "arm"
[[step]]
time = 0.0
action = "takeoff"
altitude = 5.0
""" + "".join(
    f'[[step]]\ntime = {t}\naction = "goto"\nposition = [{x}, 0.0, 5.0]\n'
    for t, x in ((16.0, 3.0), (22.0, -3.0), (28.0, 3.0), (34.0, -3.0), (40.0, 0.0))
)


def check_the_flight_log(logs, t_set: float) -> None:
    """The ULog shows the change: the parameter write, the true inertia and θ̂3 moving to it."""
    from pyulog import ULog

    (path,) = logs.glob("log/*/*.ulg")
    log = ULog(str(path))
    changes = [(t * 1e-6, v) for t, name, v in log.changed_parameters if name == "SIM_I_SCALE_Y"]
    assert changes and changes[-1][1] == pytest.approx(1.5) and abs(changes[-1][0] - t_set) < 1.0, changes
    truth = log.get_dataset("sim_truth").data
    t_truth = truth["timestamp"] * 1e-6
    iy = truth["inertia[1]"]
    assert iy[t_truth < t_set - 0.5][-1] == f32(0.16) and iy[-1] == f32(0.24)
    est = log.get_dataset("adaptive_rate_control").data
    t_est, theta3_q = est["timestamp"] * 1e-6, est["theta3[1]"]
    at_set, end = theta3_q[t_est <= t_set][-1], theta3_q[-1]
    print(f"ULog: theta3_q {at_set:.4f} at the change -> {end:.4f} at the end")
    assert end > at_set and abs(end - 0.24) < abs(at_set - 0.24)


def test_inertia_scale_set_in_flight_reaches_the_plant_and_the_estimate(tmp_path):
    """New scheme (RATE_CTRL 2). The plan flies 3 m steps north and south from t = 16 s (they
    excite the pitch axis, so that θ̂3 has something to learn from); the test sets
    SIM_I_SCALE_X/Y/Z = 1.5 by PARAM_SET in the hover before them."""
    truth, plan = tmp_path / "truth.csv", tmp_path / "moves.toml"
    plan.write_text(MOVES)
    params = write_params(tmp_path / "inertia.params", {"RATE_CTRL": 2})
    logs = tmp_path / "logs"
    sitl = start_sitl(INERTIA_INSTANCE, "px4", tmp_path,
                      extra_args=("--params", str(params), "--plan", str(plan), "--truth", str(truth),
                                  "--log-dir", str(logs)))
    conn = connect(sitl)
    try:
        wait_alt(conn, HOVER_ALT, 0.1)
        while sim_ms(conn) < 10_000:
            pass
        before = est_iyy(conn)
        t_set = sim_ms(conn) * 1e-3
        for axis in "XYZ":
            assert set_param(conn, f"SIM_I_SCALE_{axis}", 1.5) == pytest.approx(1.5)
        assert plant_says(sitl, "SIM_I_SCALE_Y = 1.5")
        estimates = []
        while sim_ms(conn) < 46_000:
            estimates.append(est_iyy(conn))
        after = estimates[-1]
        sitl.stop()
        rows = read_truth(truth)
        iy_before = [r[2] for r in rows if r[0] < t_set - 0.5]
        iy_after = [r[2] for r in rows if r[0] > t_set + 2.0]
        print(f"\ntrue Iy {iy_before[-1]:.3f} -> {iy_after[-1]:.3f} kg m^2 (SIM_I_SCALE 1.5 at t = {t_set:.1f} s); "
              f"estimate theta3_q {before:.4f} -> {after:.4f} (range {min(estimates):.4f}..{max(estimates):.4f})")
        assert iy_before[-1] == f32(0.16)
        assert all(i == f32(0.24) for i in iy_after)
        # Towards the new inertia: up from where it was, closer to 0.24 than before.
        assert after > before
        assert abs(after - 0.24) < abs(before - 0.24)
        check_the_flight_log(logs, t_set)
    finally:
        conn.close()
        sitl.stop()


PLAN = """
[[step]]
time = 0.0
action = "arm"
[[step]]
time = 0.0
action = "takeoff"
altitude = 5.0
[[step]]
time = 6.0
action = "param"
name = "SIM_I_SCALE_Y"
value = 1.5
[[step]]
time = 6.5
action = "param"
name = "SIM_W2_SCALE"
value = 1.5
[[step]]
time = 7.0
action = "param"
name = "SIM_WIND_SPD"
value = 4.0
[[step]]
time = 7.0
action = "param"
name = "SIM_WIND_TURB"
value = 2.0
[[step]]
time = 8.0
action = "param"
name = "SIM_MASS_SCALE"
value = 1.2
[[step]]
time = 9.0
action = "goto"
position = [2.0, 0.0, 5.0]
"""


def test_the_same_parameter_changes_give_bit_identical_truth_logs_at_two_speeds(tmp_path):
    plan = tmp_path / "plan.toml"
    plan.write_text(PLAN)
    logs = []
    for speed in ("5", "max"):
        truth, plant = tmp_path / f"truth-{speed}.csv", tmp_path / f"plant-{speed}.csv"
        run = subprocess.run(
            [str(AUTOPILOT_BIN), "sim", "--instance", str(DETERMINISM_INSTANCE), "--speed", speed, "--sitl-bin",
             str(SITL_BIN), "--max-time", "12", "--plan", str(plan), "--truth", str(truth), "--plant-log", str(plant),
             "--params-save", str(tmp_path / "p.params")],
            cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr[-2000:]
        logs.append((truth.read_bytes(), plant.read_bytes()))
    assert logs[0][0] == logs[1][0], "truth logs differ between --speed 5 and --speed max"
    assert logs[0][1] == logs[1][1], "plant logs differ"
    rows = read_truth(tmp_path / "truth-max.csv")
    assert len(rows) >= 11_999
    assert rows[0][1:] == [f32(0.16), f32(0.16), f32(0.32), 0.0, 0.0, 0.0]
    late = [r for r in rows if r[0] > 9.0]
    assert all(r[2] == f32(0.24) for r in late) and any(r[5] != 0.0 for r in late)


def f32(x: float) -> float:
    """`x` rounded to f32, as the truth report carries it."""
    return struct.unpack("f", struct.pack("f", x))[0]
