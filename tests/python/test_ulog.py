"""Flight logs (ULog, PX4's format) read by pyulog, the reader PX4's own tools use.

A pymavlink client flies `autopilot sim --takeoff 5` (armed and climbing from t = 0), sends
sticks, changes a parameter in flight, lands and waits for the disarm. Then the log that the
flight wrote (`<log-dir>/log/<date>/<time>.ulg`, SDLOG_MODE 0: from arming to disarm) must
* open with pyulog.ULog and the `ulog_info` / `ulog2csv` tools;
* hold every topic of the contract with its field names, timestamps strictly increasing;
* hold every parameter in its header and the in-flight change as a changed parameter;
* hold every STATUSTEXT the client received among its logged messages, with the severity
  as its level;
* agree with the step CSV (`--log`, the paper's NWU/FLU frames) at the same timestamps, and
  with the telemetry the client received (LOCAL_POSITION_NED, ATTITUDE, ATTITUDE_QUATERNION
  at a time_boot_ms), to the bit of the f32 both carry.
A second test flies the same flight at two speeds without a client: the data sections are
byte for byte the same.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from conftest import AUTOPILOT_BIN, SITL_BIN, start_sitl
from test_mission_pymavlink import Gcs, mavlink

SITL_INSTANCES = {"flight": 50, "fast": 51, "slow": 52}

pytestmark = pytest.mark.timeout(240)

TAKEOFF = 5.0
K1_P = 30.0  # AC_K1_P set in flight (default 25)

# The contract's topics and fields (arrays flattened as pyulog names them: q[0]..q[3]).
TOPICS = {
    "vehicle_attitude": ["timestamp", "timestamp_sample", "q[0]", "q[1]", "q[2]", "q[3]"],
    "vehicle_attitude_setpoint": ["timestamp", "roll_body", "pitch_body", "yaw_body", "q_d[0]", "q_d[1]", "q_d[2]",
                                  "q_d[3]", "thrust_body[0]", "thrust_body[1]", "thrust_body[2]"],
    "vehicle_angular_velocity": ["timestamp", "timestamp_sample", "xyz[0]", "xyz[1]", "xyz[2]"],
    "vehicle_rates_setpoint": ["timestamp", "roll", "pitch", "yaw", "thrust_body[0]", "thrust_body[1]",
                               "thrust_body[2]"],
    "vehicle_local_position": ["timestamp", "x", "y", "z", "vx", "vy", "vz", "heading", "ref_lat", "ref_lon",
                               "ref_alt"],
    "vehicle_local_position_setpoint": ["timestamp", "x", "y", "z", "yaw", "vx", "vy", "vz"],
    "vehicle_torque_setpoint": ["timestamp", "xyz[0]", "xyz[1]", "xyz[2]"],
    "vehicle_thrust_setpoint": ["timestamp", "xyz[0]", "xyz[1]", "xyz[2]"],
    "actuator_motors": ["timestamp", "control[0]", "control[1]", "control[2]", "control[3]"],
    "battery_status": ["timestamp", "voltage_v", "current_a", "discharged_mah", "remaining", "warning"],
    "vehicle_status": ["timestamp", "nav_state", "arming_state", "failsafe"],
    "manual_control_setpoint": ["timestamp", "roll", "pitch", "yaw", "throttle"],
    "adaptive_rate_control": ["timestamp", "rate_law", "guard_tripped"]
    + [f"{v}[{i}]" for v in ("nu2_error", "theta1", "theta2", "theta3", "k_hat") for i in range(3)],
}


class LogGcs(Gcs):
    """The mission tests' pymavlink client, keeping every sample of the streams compared."""

    KEPT = ("LOCAL_POSITION_NED", "ATTITUDE", "ATTITUDE_QUATERNION")

    def __init__(self, sitl):
        super().__init__(sitl)
        self.samples = {t: [] for t in self.KEPT}
        self.texts = []  # (severity, text)

    def pump(self, timeout: float = 0.02):
        msg = super().pump(timeout)
        if msg is not None and msg.get_srcSystem() == 1:
            t = msg.get_type()
            if t in self.KEPT:
                self.samples[t].append(msg)
            elif t == "STATUSTEXT":
                self.texts.append((msg.severity, msg.text))
        return msg


def log_files(log_dir: Path) -> list:
    return sorted((log_dir / "log").glob("*/*.ulg"))


def f32(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).astype(np.float32)


def quaternion_ned_frd(phi, theta, psi):
    """hil::frames::quaternion_ned_frd: the paper's Euler angles → [w, x, y, z] of R_NED_FRD."""
    r, p, y = phi, -theta, -psi
    sr, cr = np.sin(0.5 * r), np.cos(0.5 * r)
    sp, cp = np.sin(0.5 * p), np.cos(0.5 * p)
    sy, cy = np.sin(0.5 * y), np.cos(0.5 * y)
    q = np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                  cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])
    return np.where(q[0] < 0, -q, q)


def euler_of(q):
    """Roll, pitch, yaw of a [w, x, y, z] quaternion (ZYX)."""
    w, x, y, z = (np.asarray(c, dtype=np.float64) for c in q)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def at(ts: np.ndarray, times) -> np.ndarray:
    """Indices into sorted `ts` of each of `times` (all must be present)."""
    idx = np.searchsorted(ts, times)
    assert np.all(idx < len(ts)) and np.array_equal(ts[idx], times), "timestamps missing"
    return idx


def run_tool(name: str, *args) -> str:
    """A pyulog command-line tool, installed beside this Python."""
    tool = Path(sys.executable).parent / name
    r = subprocess.run([str(tool), *map(str, args)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"{name} {args}: exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    return r.stdout


def fly(sitl) -> LogGcs:
    """Take-off (the --takeoff plan), sticks, a parameter change, land, disarm."""
    g = LogGcs(sitl).connect()
    g.wait(lambda: g.rel_alt() > TAKEOFF - 0.3, 60, "the take-off to 5 m")
    for _ in range(5):  # centred sticks in AUTO.LOITER: kept, not flown
        g.conn.mav.manual_control_send(1, 0, 0, 500, 0, 0)
        g.pump(0.05)
    g.conn.mav.param_set_send(1, 1, b"AC_K1_P", K1_P, mavlink.MAV_PARAM_TYPE_REAL32)
    pv = g.wait_msg("PARAM_VALUE", lambda m: m.param_id == "AC_K1_P" and m.param_value == K1_P, 5.0)
    g.param_count = pv.param_count
    # A refused value: PARAM_VALUE with the old value and a STATUSTEXT saying why.
    g.conn.mav.param_set_send(1, 1, b"AC_K1_P", -1.0, mavlink.MAV_PARAM_TYPE_REAL32)
    g.wait(lambda: any("AC_K1_P" in text for _, text in g.texts), 5.0, "the refusal's STATUSTEXT")
    g.wait(lambda: g.sim_ms > 0 and len(g.samples["ATTITUDE"]) > 20, 10, "attitude telemetry")
    g.command_long(mavlink.MAV_CMD_NAV_LAND)
    g.wait(lambda: g.hb is not None and not g.armed(), 90, "the landing's disarm")
    # A little longer: the log closes one step after the disarm, with its last STATUSTEXTs.
    t_end = time.monotonic() + 0.5
    while time.monotonic() < t_end:
        g.pump()
    return g


def check_csv(u: ULog, csv_path: Path):
    """The ULog topics against the step CSV (paper frames) at every logged timestamp."""
    names = csv_path.read_text().splitlines()[0].split(",")
    rows = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    c = {n: rows[:, i] for i, n in enumerate(names)}
    t_us = np.round(c["t"] * 1e6).astype(np.int64)
    d = {x.name: x.data for x in u.data_list}

    lp = d["vehicle_local_position"]
    i = at(t_us, lp["timestamp"].astype(np.int64))
    for field, col, sign in (("x", "x", 1), ("y", "y", -1), ("z", "z", -1), ("vx", "vx", 1), ("vy", "vy", -1),
                             ("vz", "vz", -1)):
        assert np.array_equal(lp[field], f32(sign * c[col][i])), f"vehicle_local_position.{field} vs CSV {col}"

    av = d["vehicle_angular_velocity"]
    i = at(t_us, av["timestamp"].astype(np.int64))
    for k, (col, sign) in enumerate((("p", 1), ("q", -1), ("r", -1))):
        assert np.array_equal(av[f"xyz[{k}]"], f32(sign * c[col][i])), f"vehicle_angular_velocity.xyz[{k}]"

    va = d["vehicle_attitude"]
    i = at(t_us, va["timestamp"].astype(np.int64))
    q = quaternion_ned_frd(c["phi"][i], c["theta"][i], c["psi"][i])
    for k in range(4):
        assert np.max(np.abs(va[f"q[{k}]"] - q[k])) < 1e-6, f"vehicle_attitude.q[{k}]"

    ts = d["vehicle_torque_setpoint"]
    i = at(t_us, ts["timestamp"].astype(np.int64))
    for k, (col, sign) in enumerate((("tau_p", 1), ("tau_q", -1), ("tau_r", -1))):
        assert np.array_equal(ts[f"xyz[{k}]"], f32(sign * c[col][i])), f"vehicle_torque_setpoint.xyz[{k}]"

    th = d["vehicle_thrust_setpoint"]
    i = at(t_us, th["timestamp"].astype(np.int64))
    assert np.array_equal(th["xyz[2]"], f32(-c["thrust"][i])), "vehicle_thrust_setpoint.xyz[2] = -thrust"

    rs = d["vehicle_rates_setpoint"]
    i = at(t_us, rs["timestamp"].astype(np.int64))
    for field, col, sign in (("roll", "p_d", 1), ("pitch", "q_d", -1), ("yaw", "r_d", -1)):
        assert np.array_equal(rs[field], f32(sign * c[col][i])), f"vehicle_rates_setpoint.{field}"

    ar = d["adaptive_rate_control"]
    i = at(t_us, ar["timestamp"].astype(np.int64))
    for k, (rate, cmd) in enumerate((("p", "p_d"), ("q", "q_d"), ("r", "r_d"))):
        assert np.array_equal(ar[f"nu2_error[{k}]"], f32(c[rate][i] - c[cmd][i])), f"nu2_error[{k}] (FLU)"
    return len(t_us)


def check_telemetry(u: ULog, g: LogGcs):
    """LOCAL_POSITION_NED, ATTITUDE and ATTITUDE_QUATERNION as received against the log."""
    d = {x.name: x.data for x in u.data_list}
    lp, va, av = d["vehicle_local_position"], d["vehicle_attitude"], d["vehicle_angular_velocity"]
    lp_t, va_t = lp["timestamp"].astype(np.int64), va["timestamp"].astype(np.int64)
    matched = {"LOCAL_POSITION_NED": 0, "ATTITUDE": 0, "ATTITUDE_QUATERNION": 0}
    for m in g.samples["LOCAL_POSITION_NED"]:
        j = np.searchsorted(lp_t, m.time_boot_ms * 1000)
        if j < len(lp_t) and lp_t[j] == m.time_boot_ms * 1000:
            got = [lp[f][j] for f in ("x", "y", "z", "vx", "vy", "vz")]
            assert np.array_equal(f32(got), f32([m.x, m.y, m.z, m.vx, m.vy, m.vz])), f"LOCAL_POSITION_NED {m}"
            matched["LOCAL_POSITION_NED"] += 1
    for m in g.samples["ATTITUDE"]:
        j = np.searchsorted(va_t, m.time_boot_ms * 1000)
        if j < len(va_t) and va_t[j] == m.time_boot_ms * 1000:
            roll, pitch, yaw = euler_of([va[f"q[{k}]"][j] for k in range(4)])
            wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
            assert abs(roll - m.roll) < 1e-5 and abs(pitch - m.pitch) < 1e-5 and abs(wrap(yaw - m.yaw)) < 1e-5, (
                f"ATTITUDE {m} vs the log's q: {roll}, {pitch}, {yaw}")
            rates = [av[f"xyz[{k}]"][j] for k in range(3)]
            assert np.array_equal(f32(rates), f32([m.rollspeed, m.pitchspeed, m.yawspeed])), f"ATTITUDE rates {m}"
            matched["ATTITUDE"] += 1
    for m in g.samples["ATTITUDE_QUATERNION"]:
        j = np.searchsorted(va_t, m.time_boot_ms * 1000)
        if j < len(va_t) and va_t[j] == m.time_boot_ms * 1000:
            got = [va[f"q[{k}]"][j] for k in range(4)]
            assert np.array_equal(f32(got), f32([m.q1, m.q2, m.q3, m.q4])), f"ATTITUDE_QUATERNION {m}"
            matched["ATTITUDE_QUATERNION"] += 1
    return matched


def test_a_flight_log_reads_in_pyulog_and_matches_the_csv_and_the_telemetry(tmp_path):
    csv_path = tmp_path / "steps.csv"
    log_dir = tmp_path / "logs"
    sitl = start_sitl(SITL_INSTANCES["flight"], "px4", tmp_path,
                      extra_args=["--takeoff", str(TAKEOFF), "--log", str(csv_path), "--log-dir", str(log_dir)])
    try:
        g = fly(sitl)
    finally:
        sitl.stop()
    files = log_files(log_dir)
    assert len(files) == 1, f"one flight, one log: {files}"
    path = files[0]
    assert path.parent.name[4] == "-" and path.stem.count("_") == 2, f"named <YYYY-MM-DD>/<HH_MM_SS>.ulg: {path}"

    u = ULog(str(path))
    info = run_tool("ulog_info", path)
    assert "No Dropouts" in info, info
    out = tmp_path / "csv"
    out.mkdir()
    run_tool("ulog2csv", "-o", out, path)
    assert {p.name for p in out.glob("*.csv")} >= {f"{path.stem}_{t}_0.csv" for t in TOPICS}

    # Topics and fields as the contract names them; timestamps strictly increasing.
    d = {x.name: x for x in u.data_list}
    assert set(TOPICS) <= set(d), f"missing topics: {set(TOPICS) - set(d)}"
    for name, fields in TOPICS.items():
        got = [f.field_name for f in d[name].field_data if not f.field_name.startswith("_padding")]
        assert got == fields, f"{name}: {got}"
        ts = d[name].data["timestamp"]
        assert np.all(np.diff(ts.astype(np.int64)) > 0), f"{name}: timestamps not strictly increasing"
    assert u.msg_info_dict["sys_name"] == "autopilot"
    assert "ver_sw" in u.msg_info_dict and "sim_args" in u.msg_info_dict

    # Every parameter in the header; the change in the data section.
    assert len(u.initial_parameters) == g.param_count, "every parameter in the header"
    assert u.initial_parameters["AC_K1_P"] == pytest.approx(25.0)
    assert isinstance(u.initial_parameters["RATE_CTRL"], int)
    changes = [(t, n, v) for t, n, v in u.changed_parameters if n == "AC_K1_P"]
    assert len(changes) == 1 and changes[0][2] == K1_P, u.changed_parameters

    # Every STATUSTEXT the client received is a logged message with its severity as level.
    logged = {(m.log_level - ord("0"), m.message) for m in u.logged_messages}
    print(f"STATUSTEXTs received: {g.texts}")
    assert g.texts, "the flight sent no STATUSTEXT"
    missing = [t for t in g.texts if t not in logged]
    assert not missing, f"STATUSTEXTs not in the log: {missing}; logged: {sorted(logged)}"

    # vehicle_status: armed in AUTO.TAKEOFF first, standby at the end, AUTO.LAND on the way.
    vs = d["vehicle_status"].data
    assert vs["arming_state"][0] == 2 and vs["arming_state"][-1] == 1
    assert {17, 4, 18} <= set(vs["nav_state"].tolist()), vs["nav_state"]
    assert len(d["manual_control_setpoint"].data["timestamp"]) >= 1

    rows = check_csv(u, csv_path)
    matched = check_telemetry(u, g)
    print(f"log {path.name}: {path.stat().st_size} bytes; CSV rows {rows}; telemetry matched {matched}")
    assert matched["ATTITUDE"] >= 20 and matched["ATTITUDE_QUATERNION"] >= 20, matched
    assert matched["LOCAL_POSITION_NED"] >= 5, matched


def data_section(path: Path) -> bytes:
    """The bytes after the definitions (header, B, F, I, P messages)."""
    b = path.read_bytes()
    i = 16
    while i < len(b) and b[i + 2] in b"BFIPQM":
        i += 3 + int.from_bytes(b[i:i + 2], "little")
    return b[i:]


def test_the_same_flight_gives_the_same_data_section_at_any_speed(tmp_path):
    sections = {}
    for name, speed in (("fast", "max"), ("slow", "4")):
        log_dir = tmp_path / name
        args = [str(AUTOPILOT_BIN), "sim", "--instance", str(SITL_INSTANCES[name]), "--speed", speed,
                "--sitl-bin", str(SITL_BIN), "--takeoff", str(TAKEOFF), "--max-time", "6",
                "--params-save", str(tmp_path / f"{name}.params"), "--plans-dir", str(tmp_path),
                "--log-dir", str(log_dir)]  # fmt: skip
        r = subprocess.run(args, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
        assert r.returncode == 0, f"{' '.join(args)}: exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        files = log_files(log_dir)
        assert len(files) == 1, files
        sections[name] = data_section(files[0])
        u = ULog(str(files[0]))
        assert u.last_timestamp >= 5_900_000, u.last_timestamp
    assert len(sections["fast"]) > 1_000_000
    assert sections["fast"] == sections["slow"], "the data sections differ between --speed max and --speed 4"
