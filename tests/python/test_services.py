"""Every request a ground station sends gets its answer at once (within a second), from the real
SITL: PROTOCOL_VERSION (REQUEST_MESSAGE 300 and MAV_CMD_REQUEST_PROTOCOL_VERSION), TIMESYNC,
SYSTEM_TIME at 1 Hz of simulated time with a plausible Unix time, GPS_GLOBAL_ORIGIN (home),
HIGHRES_IMU / SCALED_PRESSURE / ALTITUDE (off by default, at the asked rate of simulated time
after SET_MESSAGE_INTERVAL), MAVLink FTP (a NAK: this vehicle has no files), the log protocol
(no logs), and a clean refusal of COMPONENT_INFORMATION / COMPONENT_METADATA. Then the real
clients: MAVSDK's log_files.get_entries() and ftp.list_directory() return in well under 2 s
(not after their timeouts), and MAVProxy, which asks for its parameters over FTP first, falls
back to PARAM_REQUEST_LIST and has them all within 2 s of seeing the vehicle.

pymavlink 2.4.50 knows neither PROTOCOL_VERSION nor TIMESYNC's target fields: those are read
from the raw frame (CRC checked here with the message's CRC_EXTRA).
"""

from __future__ import annotations

import math
import queue
import shutil
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav2

from conftest import HOME_AMSL, HOME_LAT, HOME_LON, SPEED
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
from mavsdk.plugins.ftp import Ftp, FtpError, FtpResult
from mavsdk.plugins.log_files import LogFiles, LogFilesError, LogFilesResult

SITL_INSTANCES = {"px4": 7, "ardupilot": 8}

pytestmark = pytest.mark.timeout(120)

GCS = (255, 190)
ANSWER_S = 1.0  # every answer within this much wall time
CLIENT_S = 2.0  # MAVSDK / MAVProxy: done within this much wall time
TCP_BASE_PORT = 5760

# Message ids pymavlink 2.4.50 does not know.
PROTOCOL_VERSION_ID = 300
PROTOCOL_VERSION_CRC_EXTRA = 217
COMPONENT_INFORMATION_ID = 395
COMPONENT_METADATA_ID = 397

# MAVLink FTP (payload offsets, opcodes, errors).
FTP_OPEN_FILE_RO, FTP_LIST_DIRECTORY, FTP_RESET_SESSIONS = 4, 3, 2
FTP_ACK, FTP_NAK = 128, 129
FTP_ERR_FILE_NOT_FOUND = 10

# The simulated time factor (at `max` the SITL is faster still; 1 bounds the waits).
SPEED_FACTOR = 1.0 if SPEED == "max" else float(SPEED)

V2_HEADER = 10  # bytes before a MAVLink 2 payload


def payload_of(frame: bytes) -> bytes:
    """The payload of one raw MAVLink 2 frame."""
    assert frame[0] == 0xFD, f"not a MAVLink 2 frame: {frame[:4].hex()}"
    return bytes(frame[V2_HEADER : V2_HEADER + frame[1]])


def crc_ok(frame: bytes, crc_extra: int) -> bool:
    n = frame[1]
    crc = mav2.x25crc(bytearray(frame[1 : V2_HEADER + n]) + bytearray([crc_extra]))
    return struct.unpack("<H", bytes(frame[V2_HEADER + n : V2_HEADER + n + 2]))[0] == crc.crc


class Link:
    """A MAVLink 2 pymavlink connection on the instance's API port, as a GCS (255/190)."""

    def __init__(self, sitl):
        conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{sitl.api_port}", source_system=GCS[0], source_component=GCS[1]
        )
        conn.mav = mav2.MAVLink(conn, srcSystem=GCS[0], srcComponent=GCS[1])
        conn.mav.robust_parsing = True
        conn.WIRE_PROTOCOL_VERSION = "2.0"
        self.conn = conn
        self.sim_ms = 0  # latest time_boot_ms of the vehicle's telemetry
        assert self.recv("HEARTBEAT", timeout=10) is not None, f"no HEARTBEAT on {sitl.api_port} within 10 s"

    def close(self):
        self.conn.close()

    def recv(self, types, cond=lambda m: True, timeout=ANSWER_S):
        """The next message of `types` from the vehicle (1/1) that satisfies `cond`, or None."""
        types = [types] if isinstance(types, str) else list(types)
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.conn.recv_match(blocking=True, timeout=min(left, 0.1))
            if m is None:
                continue
            t = m.get_type()
            if t.startswith("UNKNOWN_"):
                src = (m.data[5], m.data[6])
            else:
                src = (m.get_srcSystem(), m.get_srcComponent())
            if src != (1, 1):
                continue
            tb = getattr(m, "time_boot_ms", None)
            if t in ("ATTITUDE", "SYSTEM_TIME", "GLOBAL_POSITION_INT") and tb is not None:
                self.sim_ms = max(self.sim_ms, tb)
            if t in types and cond(m):
                return m

    def collect(self, types, sim_s: float):
        """Every message of `types` while `sim_s` seconds of simulated time pass."""
        types = [types] if isinstance(types, str) else list(types)
        out = []
        self.recv("ATTITUDE", timeout=2)
        start = self.sim_ms
        deadline = time.monotonic() + sim_s / SPEED_FACTOR * 3 + 5
        while self.sim_ms - start < sim_s * 1000 and time.monotonic() < deadline:
            m = self.recv(types + ["ATTITUDE"], timeout=0.5)
            if m is not None and m.get_type() in types:
                out.append(m)
        assert self.sim_ms - start >= sim_s * 1000, f"simulated time stalled at {self.sim_ms} ms"
        return out

    def command(self, cmd: int, *params):
        """COMMAND_LONG to 1/1; its COMMAND_ACK within ANSWER_S (asserted)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        ack = self.recv("COMMAND_ACK", lambda a: a.command == cmd)
        assert ack is not None, f"no COMMAND_ACK for command {cmd} within {ANSWER_S} s"
        assert (ack.target_system, ack.target_component) == GCS, f"ack addressed to {ack.target_system}/{ack.target_component}"
        return ack

    def request(self, msg_id: int, mtype: str, cond=lambda m: True):
        """REQUEST_MESSAGE: ACCEPTED, then the message within ANSWER_S (both asserted)."""
        sent = time.monotonic()
        ack = self.command(mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, f"REQUEST_MESSAGE({msg_id}): result {ack.result}"
        m = self.recv(mtype, cond, timeout=ANSWER_S - (time.monotonic() - sent))
        assert m is not None, f"no {mtype} within {ANSWER_S} s of REQUEST_MESSAGE({msg_id})"
        return m

    def set_interval(self, msg_id: int, interval_us: float):
        ack = self.command(mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED, f"SET_MESSAGE_INTERVAL({msg_id}): {ack.result}"

    def ftp(self, seq: int, opcode: int, data: bytes = b""):
        payload = struct.pack("<HBBBBBBI", seq, 0, opcode, len(data), 0, 0, 0, 0) + data
        self.conn.mav.file_transfer_protocol_send(0, 1, 1, list(payload.ljust(251, b"\0")))


@pytest.fixture
def link(sitl):
    lk = Link(sitl)
    try:
        yield lk
    finally:
        lk.close()


def assert_protocol_version(frame: bytes):
    assert crc_ok(frame, PROTOCOL_VERSION_CRC_EXTRA), "PROTOCOL_VERSION with a bad CRC"
    p = payload_of(frame).ljust(22, b"\0")  # MAVLink 2 drops trailing zeros
    version, min_version, max_version = struct.unpack("<HHH", p[:6])
    assert (version, min_version, max_version) == (200, 100, 200)
    assert p[6:22] == bytes(16), "spec and library hashes are zero"


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_protocol_version_via_request_message_and_its_command(sitl, link):
    frame = link.request(PROTOCOL_VERSION_ID, f"UNKNOWN_{PROTOCOL_VERSION_ID}").data
    assert_protocol_version(frame)
    ack = link.command(mavutil.mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1)
    assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    m = link.recv(f"UNKNOWN_{PROTOCOL_VERSION_ID}")
    assert m is not None, f"no PROTOCOL_VERSION within {ANSWER_S} s of MAV_CMD_REQUEST_PROTOCOL_VERSION"
    assert_protocol_version(m.data)


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_timesync_requests_are_answered_with_simulated_time(sitl, link):
    link.recv("ATTITUDE", timeout=2)
    ts1 = time.time_ns()
    link.conn.mav.timesync_send(0, ts1)
    m = link.recv("TIMESYNC", lambda t: t.ts1 == ts1)
    assert m is not None, f"no TIMESYNC answer within {ANSWER_S} s"
    tc1_ms = m.tc1 / 1e6
    # The answer is simulated time: next to the telemetry's time_boot_ms.
    sim_before = link.sim_ms
    link.recv("ATTITUDE", timeout=2)
    assert sim_before - 200 <= tc1_ms <= link.sim_ms + 1, f"tc1 {tc1_ms} ms, telemetry at {sim_before}..{link.sim_ms} ms"
    # Addressed to the requester (extension fields pymavlink 2.4.50 does not decode).
    p = payload_of(m.get_msgbuf()).ljust(18, b"\0")
    assert (p[16], p[17]) == GCS, f"TIMESYNC answer addressed to {p[16]}/{p[17]}"
    # An answer (tc1 set) is not answered.
    link.conn.mav.timesync_send(12345, 777)
    assert link.recv("TIMESYNC", lambda t: t.ts1 == 777, timeout=0.5) is None


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_system_time_streams_at_one_hertz_of_simulated_time_with_a_unix_time(sitl, link):
    times = link.collect("SYSTEM_TIME", 3.5)
    assert len(times) >= 3, f"{len(times)} SYSTEM_TIME in 3.5 s of simulated time"
    boots = [t.time_boot_ms for t in times]
    steps = [b - a for a, b in zip(boots, boots[1:])]
    assert all(abs(s - 1000) <= 5 for s in steps), f"SYSTEM_TIME every {steps} ms of simulated time"
    # Unix time = the wall clock at start + simulated time.
    starts = [t.time_unix_usec - t.time_boot_ms * 1000 for t in times]
    assert max(starts) - min(starts) < 1000, f"Unix time does not advance with simulated time: {starts}"
    now_us = time.time() * 1e6
    assert now_us - 120e6 < starts[0] <= now_us, f"start of simulated time at Unix {starts[0] / 1e6:.3f} s, now {now_us / 1e6:.3f}"
    # On request too.
    m = link.request(mavutil.mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, "SYSTEM_TIME")
    assert abs((m.time_unix_usec - m.time_boot_ms * 1000) - starts[0]) < 1000


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_gps_global_origin_is_home_on_request_and_streamed_every_ten_seconds(sitl, link):
    home = (round(HOME_LAT * 1e7), round(HOME_LON * 1e7), round(HOME_AMSL * 1000))
    m = link.request(mavutil.mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, "GPS_GLOBAL_ORIGIN")
    assert (m.latitude, m.longitude, m.altitude) == home
    # Streamed: a second one 10 s of simulated time after the next.
    stream = link.collect("GPS_GLOBAL_ORIGIN", 21.0)
    streamed = [s for s in stream if s.time_usec != m.time_usec]
    assert len(streamed) >= 2, f"{len(streamed)} GPS_GLOBAL_ORIGIN streamed in 21 s of simulated time"
    gaps = [(b.time_usec - a.time_usec) / 1e6 for a, b in zip(streamed, streamed[1:])]
    assert all(abs(g - 10.0) < 0.01 for g in gaps), f"GPS_GLOBAL_ORIGIN every {gaps} s of simulated time"
    assert all((s.latitude, s.longitude, s.altitude) == home for s in streamed)


RAW = ("HIGHRES_IMU", "SCALED_PRESSURE", "ALTITUDE")


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_raw_sensor_messages_are_off_by_default_and_stream_at_the_asked_rate(sitl, link):
    mav = mavutil.mavlink
    seen = link.collect(list(RAW), 2.0)
    assert not seen, f"streamed without being asked for: {[m.get_type() for m in seen]}"
    # Requestable at once.
    imu = link.request(mav.MAVLINK_MSG_ID_HIGHRES_IMU, "HIGHRES_IMU")
    assert abs(imu.zacc + 9.81) < 0.5 and abs(imu.xacc) < 0.5, f"at rest, level: {imu}"
    assert 950 < imu.abs_pressure < 960 and imu.temperature == 15.0, f"{imu}"
    baro = link.request(mav.MAVLINK_MSG_ID_SCALED_PRESSURE, "SCALED_PRESSURE")
    assert abs(baro.press_abs - imu.abs_pressure) < 0.5 and baro.temperature == 1500, f"{baro}"
    alt = link.request(mav.MAVLINK_MSG_ID_ALTITUDE, "ALTITUDE")
    assert abs(alt.altitude_amsl - HOME_AMSL) < 0.5 and abs(alt.altitude_relative) < 0.5, f"{alt}"
    assert abs(alt.altitude_monotonic - HOME_AMSL) < 3 and math.isnan(alt.bottom_clearance), f"{alt}"
    # 50 Hz, 10 Hz and 5 Hz of simulated time.
    rates = {"HIGHRES_IMU": (mav.MAVLINK_MSG_ID_HIGHRES_IMU, 20_000),
             "SCALED_PRESSURE": (mav.MAVLINK_MSG_ID_SCALED_PRESSURE, 100_000),
             "ALTITUDE": (mav.MAVLINK_MSG_ID_ALTITUDE, 200_000)}
    for name, (msg_id, interval) in rates.items():
        asked = time.monotonic()
        link.set_interval(msg_id, interval)
        assert link.recv(name, timeout=ANSWER_S - (time.monotonic() - asked)) is not None, f"no {name} within {ANSWER_S} s"
    got = link.collect(list(RAW), 2.0)
    for name, (_, interval) in rates.items():
        ms = [m for m in got if m.get_type() == name]
        stamps = [m.time_boot_ms * 1000 if name == "SCALED_PRESSURE" else m.time_usec for m in ms]
        gaps = sorted({b - a for a, b in zip(stamps, stamps[1:])})
        assert len(ms) >= 2_000_000 // interval - 2, f"{len(ms)} {name} in 2 s of simulated time at {interval} us"
        assert all(abs(g - interval) <= 1000 for g in gaps), f"{name} gaps {gaps} us, asked {interval}"
    # −1 switches one off again.
    link.set_interval(mav.MAVLINK_MSG_ID_HIGHRES_IMU, -1)
    link.collect("HIGHRES_IMU", 0.2)  # what was on its way
    assert not link.collect("HIGHRES_IMU", 1.0), "HIGHRES_IMU still streams after interval -1"


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_ftp_requests_get_a_nak_at_once(sitl, link):
    def answer(seq, opcode, data=b""):
        link.ftp(seq, opcode, data)
        m = link.recv("FILE_TRANSFER_PROTOCOL", lambda f: f.payload[5] == opcode)
        assert m is not None, f"no FTP answer to opcode {opcode} within {ANSWER_S} s"
        assert (m.target_network, m.target_system, m.target_component) == (0,) + GCS
        p = bytes(m.payload)
        rseq, _session, code, size, req = struct.unpack("<HBBBB", p[:6])
        assert rseq == seq + 1, f"answer seq {rseq} to request seq {seq}"
        return code, size, p[12]

    # What MAVProxy asks first (its parameters), and a listing as MAVSDK asks it.
    assert answer(0, FTP_OPEN_FILE_RO, b"@PARAM/param.pck?withdefaults=1") == (FTP_NAK, 1, FTP_ERR_FILE_NOT_FOUND)
    assert answer(1, FTP_LIST_DIRECTORY, b"/\0") == (FTP_NAK, 1, FTP_ERR_FILE_NOT_FOUND)
    assert answer(2, FTP_RESET_SESSIONS) == (FTP_ACK, 0, 0)


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_log_requests_are_answered_with_no_logs(sitl, link):
    link.conn.mav.log_request_list_send(1, 1, 0, 0xFFFF)
    e = link.recv("LOG_ENTRY")
    assert e is not None, f"no LOG_ENTRY within {ANSWER_S} s of LOG_REQUEST_LIST"
    assert (e.id, e.num_logs, e.last_log_num, e.time_utc, e.size) == (0, 0, 0, 0, 0)
    link.conn.mav.log_request_data_send(1, 1, 0, 512, 90)
    d = link.recv("LOG_DATA")
    assert d is not None, f"no LOG_DATA within {ANSWER_S} s of LOG_REQUEST_DATA"
    assert (d.id, d.ofs, d.count) == (0, 512, 0)
    # END and ERASE need no answer and break nothing: the vehicle still answers at once.
    link.conn.mav.log_request_end_send(1, 1)
    link.conn.mav.log_erase_send(1, 1)
    assert link.recv(["LOG_ENTRY", "LOG_DATA"], timeout=0.3) is None
    link.conn.mav.log_request_list_send(1, 1, 0, 0xFFFF)
    assert link.recv("LOG_ENTRY") is not None


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_component_information_and_metadata_are_refused_at_once(sitl, link):
    for msg_id in (COMPONENT_INFORMATION_ID, COMPONENT_METADATA_ID):
        ack = link.command(mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id)
        assert ack.result == mavutil.mavlink.MAV_RESULT_DENIED, f"REQUEST_MESSAGE({msg_id}): {ack.result}"


@pytest.mark.parametrize("sitl", ["px4", "ardupilot"], indirect=True)
def test_mavsdk_log_files_and_ftp_return_at_once(sitl):
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    plugins = []
    try:
        url = f"udpin://127.0.0.1:{sitl.api_port}"
        assert sdk.add_any_connection(url) == ConnectionResult.SUCCESS
        system = sdk.first_autopilot(20.0)
        assert system is not None, f"no autopilot on {url} within 20 s"
        log_files, ftp = LogFiles(system), Ftp(system)
        plugins = [log_files, ftp]
        # No logs: MAVSDK ends the listing on the first LOG_ENTRY (its result NO_LOGFILES with
        # an empty list, which the binding raises).
        t0 = time.monotonic()
        try:
            entries = log_files.get_entries()
        except LogFilesError as e:
            assert e.result == LogFilesResult.NO_LOGFILES, f"get_entries(): {e}"
            entries = []
        took = time.monotonic() - t0
        assert entries == [] and took < CLIENT_S, f"get_entries() -> {entries} after {took:.2f} s"
        # No files: the listing fails at once (not after MAVSDK's FTP timeout).
        t0 = time.monotonic()
        with pytest.raises(FtpError) as e:
            ftp.list_directory("/")
        took = time.monotonic() - t0
        assert e.value.result == FtpResult.FILE_DOES_NOT_EXIST, f"list_directory('/'): {e.value}"
        assert took < CLIENT_S, f"list_directory('/') failed after {took:.2f} s"
    finally:
        # Plugins before the instance they point into.
        for p in plugins:
            p.destroy()
        sdk.destroy()


def mavproxy_bin():
    here = Path(sys.executable).parent / "mavproxy.py"
    return str(here) if here.exists() else shutil.which("mavproxy.py")


@pytest.mark.parametrize("sitl", ["ardupilot"], indirect=True)
def test_mavproxy_falls_back_from_ftp_to_the_parameter_list_at_once(sitl, tmp_path):
    """MAVProxy asks for `@PARAM/param.pck` over FTP first. The NAK (FileNotFound) comes at
    once and MAVProxy falls back to PARAM_REQUEST_LIST on its next parameter tick (it checks
    once a second): all parameters within 2 s of the FTP request. Without an answer it would
    retry the open 10 times, a second apart, before falling back."""
    exe = mavproxy_bin()
    if exe is None:
        pytest.skip("MAVProxy (mavproxy.py) is not installed")
    master = f"--master=tcp:127.0.0.1:{TCP_BASE_PORT + 10 * sitl.instance}"
    # FTP debug level 2 prints every FTP request (">") and answer ("<").
    args = [sys.executable, exe, master, "--non-interactive", "--daemon", f"--state-basedir={tmp_path}",
            "--cmd=ftp set debug 2"]
    proc = subprocess.Popen(args, cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, bufsize=1)
    started = time.monotonic()
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put((time.monotonic(), ln.rstrip())) for ln in proc.stdout],
                     daemon=True).start()
    log, asked, nak, received = [], None, None, None
    try:
        deadline = time.monotonic() + 30
        while received is None and time.monotonic() < deadline:
            try:
                t, line = lines.get(timeout=0.5)
            except queue.Empty:
                continue
            log.append(f"{t - started:6.3f} {line}")
            if asked is None and line.startswith("> OP") and " opcode:4 " in line:
                asked = t
            if nak is None and line.startswith("< OP") and "opcode:129 req_opcode:4" in line:
                nak = (t, line)
            if "Received" in line and "parameters" in line:
                received = (t, line)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
    text = "\n".join(log)
    assert asked is not None, f"MAVProxy never asked for its parameters over FTP:\n{text}"
    assert nak is not None and f" [{FTP_ERR_FILE_NOT_FOUND}] " in nak[1], f"no FileNotFound NAK:\n{text}"
    assert nak[0] - asked < 0.5, f"NAK {nak[0] - asked:.2f} s after the request:\n{text}"
    assert received is not None, f"MAVProxy never had the parameters:\n{text}"
    assert "(ftp)" not in received[1], f"not the fallback:\n{text}"
    took = received[0] - asked
    assert took <= CLIENT_S, f"parameters {took:.2f} s after the FTP request:\n{text}"
