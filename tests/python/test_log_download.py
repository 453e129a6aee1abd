"""Log download over MAVLink from the real SITL, as PX4 serves it, and the `--tlog` recording.

The tests write their own logs (random bytes; the ULog writer is not needed for the transfer)
as `<log-dir>/log/<YYYY-MM-DD>/<HH_MM_SS>.ulg` before the autopilot starts, then:

* MAVSDK's `log_files` plugin lists them (ids 0.. oldest first, dates from the names, sizes)
  and downloads some byte-identical, including a 10 MB log (its throughput is printed);
* a pymavlink client asks as QGroundControl does (LOG_REQUEST_LIST, then LOG_REQUEST_DATA of
  seeded random offsets and counts, "to the end" near the end, at and past the end) and gets
  exactly the right bytes in 90-byte LOG_DATA chunks, never one out of range; a stream to the
  end of a log is stopped by LOG_REQUEST_END; an unknown id and a file deleted after the
  listing are answered (a 0-byte LOG_DATA and a STATUSTEXT), not ignored;
* LOG_ERASE empties the list (MAVSDK's erase_all_log_files) and deletes the files, and is
  refused with a STATUSTEXT while armed;
* a `.tlog` of a short session (a UDP and a TCP client) is read back by pymavlink's
  mavlogdump.py: HEARTBEATs both ways, the client's COMMAND_LONG and the vehicle's COMMAND_ACK.

Instances > 9 share the API port 14549, so every client connects with udpout to the
vehicle's own port (14580+N), which answers every peer.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav2

from conftest import start_sitl
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
from mavsdk.plugins.log_files import LogFiles, LogFilesError, LogFilesResult

SITL_INSTANCES = {"mavsdk": 55, "qgc": 56, "erase": 57, "armed": 58, "tlog": 59, "flight": 69}

pytestmark = pytest.mark.timeout(240)

GCS = (255, 190)
TCP_GCS = 245  # the system id of the TCP client of the tlog test
TCP_BASE_PORT = 5760
CHUNK = 90  # LOG_DATA.data
BURST = 512 * CHUNK  # MAVSDK's and QGC's request size
TO_THE_END = 0xFFFFFFFF
ANSWER_S = 2.0
BIG_LOG_BYTES = 10_000_000
BIG_LOG_TIMEOUT_S = 120.0  # generous: the machine is shared

# (date, time, size) of the logs the tests write; listed oldest first.
LOGS = [
    ("2024-05-06", "08_30_00", 1),
    ("2024-05-06", "09_15_42", 89),
    ("2024-05-06", "23_59_59", 91),
    ("2024-05-07", "00_00_00", BURST),
    ("2024-05-07", "12_34_56", 300_001),
]


def write_logs(log_dir: Path, logs, seed: int) -> list:
    """Writes `logs` with seeded random contents; their (path, bytes) in listing order."""
    rng = random.Random(seed)
    out = []
    # Written newest first, so that the listing order is not the order of creation.
    for date, hms, size in sorted(logs, reverse=True):
        day = log_dir / "log" / date
        day.mkdir(parents=True, exist_ok=True)
        data = rng.randbytes(size)
        (day / f"{hms}.ulg").write_bytes(data)
        out.append((day / f"{hms}.ulg", data))
    return sorted(out)


def iso_date(date: str, hms: str) -> str:
    return f"{date}T{hms.replace('_', ':')}Z"


@pytest.fixture
def workdir(tmp_path):
    return tmp_path


def start(name: str, workdir: Path, extra=()):
    log_dir = workdir / "logs"
    log_dir.mkdir(exist_ok=True)
    return start_sitl(SITL_INSTANCES[name], "px4", workdir, extra_args=["--log-dir", str(log_dir), *extra])


@pytest.fixture
def sitl_for(request, workdir):
    """start(name, extra) -> a SITL stopped at the end of the test (its tail shown on failure)."""
    started = []

    def go(name: str, extra=()):
        s = start(name, workdir, extra)
        started.append(s)
        return s

    yield go
    for s in started:
        s.stop()
        rep = getattr(request.node, "rep_call", None)
        if rep is not None and rep.failed:
            print(f"\nautopilot sim ({' '.join(s.args)}) exit code {s.proc.returncode}\n{s.tail()}")


# ---- clients ------------------------------------------------------------------------------------


class Sdk:
    """MAVSDK (native 4.x binding) on udpout to the vehicle's port, with its log_files plugin."""

    def __init__(self, sitl):
        self.sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        url = f"udpout://127.0.0.1:{sitl.vehicle_port}"
        assert self.sdk.add_any_connection(url) == ConnectionResult.SUCCESS
        system = self.sdk.first_autopilot(20.0)
        assert system is not None, f"no autopilot on {url} within 20 s"
        self.log_files = LogFiles(system)

    def entries(self):
        try:
            return self.log_files.get_entries()
        except LogFilesError as e:
            assert e.result == LogFilesResult.NO_LOGFILES, f"get_entries(): {e}"
            return []

    def download(self, entry, path: Path, timeout: float) -> float:
        """Downloads `entry` to `path`; the wall time it took (asserted successful)."""
        done, results = threading.Event(), []

        def cb(result, _progress, _ud):
            if result != LogFilesResult.NEXT:
                results.append(result)
                done.set()

        t0 = time.monotonic()
        self.log_files.download_log_file_async(entry, str(path), cb)
        assert done.wait(timeout), f"download of {entry} not done within {timeout} s"
        took = time.monotonic() - t0
        assert results == [LogFilesResult.SUCCESS], f"download of {entry}: {results}"
        return took

    def close(self):
        self.log_files.destroy()
        self.sdk.destroy()


class Link:
    """A pymavlink MAVLink 2 client as a GCS (255/190), udpout to the vehicle's own port."""

    def __init__(self, sitl):
        conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{sitl.vehicle_port}", source_system=GCS[0], source_component=GCS[1]
        )
        conn.mav = mav2.MAVLink(conn, srcSystem=GCS[0], srcComponent=GCS[1])
        conn.mav.robust_parsing = True
        conn.WIRE_PROTOCOL_VERSION = "2.0"
        self.conn = conn
        self.texts = []
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            if self.recv("HEARTBEAT", timeout=0.5) is not None:
                return
        raise AssertionError(f"no HEARTBEAT from 127.0.0.1:{sitl.vehicle_port}")

    def close(self):
        self.conn.close()

    def recv(self, types, timeout=ANSWER_S):
        """The next message of `types` from the vehicle (1/1), or None; STATUSTEXTs are kept."""
        types = [types] if isinstance(types, str) else list(types)
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            m = self.conn.recv_match(blocking=True, timeout=min(left, 0.1))
            if m is None or (m.get_srcSystem(), m.get_srcComponent()) != (1, 1):
                continue
            if m.get_type() == "STATUSTEXT":
                self.texts.append(m.text)
            if m.get_type() in types:
                return m
        return None

    def listing(self) -> list:
        self.conn.mav.log_request_list_send(1, 1, 0, 0xFFFF)
        first = self.recv("LOG_ENTRY")
        assert first is not None, "no LOG_ENTRY"
        entries = {first.id: first}
        while len(entries) < first.num_logs:
            e = self.recv("LOG_ENTRY")
            assert e is not None, f"LOG_ENTRY ids {sorted(entries)} of {first.num_logs}"
            entries[e.id] = e
        return [entries[i] for i in sorted(entries)] if first.num_logs else []

    def data(self, log_id: int, ofs: int, count: int, expect: int, quiet=0.5) -> list:
        """LOG_REQUEST_DATA; every LOG_DATA answering it until `expect` messages came (or
        `quiet` s passed without one)."""
        self.conn.mav.log_request_data_send(1, 1, log_id, ofs, count)
        out = []
        while len(out) < expect:
            m = self.recv("LOG_DATA", timeout=quiet if out else ANSWER_S)
            if m is None:
                break
            out.append(m)
        return out


def check_answer(chunks, log_id: int, ofs: int, count: int, content: bytes) -> bytes:
    """The bytes of the LOG_DATA `chunks` answering (ofs, count) of a log with `content`,
    after checking each chunk is in range, in order, and 90 bytes but the last."""
    end = min(len(content), ofs + count)
    got = bytearray()
    for i, d in enumerate(chunks):
        assert d.id == log_id, f"chunk {i}: id {d.id}"
        assert d.ofs == ofs + len(got), f"chunk {i}: ofs {d.ofs}, expected {ofs + len(got)}"
        assert d.ofs + d.count <= end, f"chunk {i}: {d.ofs}+{d.count} past the end {end}"
        if i < len(chunks) - 1:
            assert d.count == CHUNK, f"chunk {i} of {len(chunks)}: count {d.count}"
        got += bytes(d.data[: d.count])
    return bytes(got)


# ---- MAVSDK ---------------------------------------------------------------------------------


def test_mavsdk_lists_the_logs_and_downloads_them_byte_identical(sitl_for, workdir):
    logs = write_logs(workdir / "logs", LOGS, seed=55)
    sitl = sitl_for("mavsdk")
    sdk = Sdk(sitl)
    try:
        t0 = time.monotonic()
        entries = sdk.entries()
        took = time.monotonic() - t0
        assert took < 2.0, f"get_entries() took {took:.2f} s"
        got = [(e.id, e.date, e.size_bytes) for e in entries]
        want = [(i, iso_date(d, t), s) for i, (d, t, s) in enumerate(sorted(LOGS))]
        assert got == want
        for entry, (_, content) in zip(entries, logs):
            path = workdir / f"download-{entry.id}.ulg"
            sdk.download(entry, path, timeout=30)
            assert path.read_bytes() == content, f"log {entry.id} ({entry.size_bytes} bytes) differs"
    finally:
        sdk.close()


def test_a_10_mb_log_downloads_byte_identical_with_mavsdk(sitl_for, workdir):
    logs = write_logs(workdir / "logs", [("2024-06-01", "10_00_00", BIG_LOG_BYTES)], seed=10)
    sitl = sitl_for("mavsdk")
    sdk = Sdk(sitl)
    try:
        (entry,) = sdk.entries()
        assert entry.size_bytes == BIG_LOG_BYTES
        path = workdir / "big.ulg"
        took = sdk.download(entry, path, timeout=BIG_LOG_TIMEOUT_S)
        assert path.read_bytes() == logs[0][1], "the 10 MB download differs"
        print(f"\nMAVSDK download of {BIG_LOG_BYTES / 1e6:.0f} MB: {took:.2f} s, {BIG_LOG_BYTES / took / 1e6:.2f} MB/s")
    finally:
        sdk.close()


def test_mavsdk_downloads_the_flights_own_ulog_byte_identical(sitl_for, workdir):
    """The log the ULog writer is writing (SDLOG_MODE 0: from arming), fetched while it grows:
    the download is the file as it was at the listing, and pyulog reads it."""
    from pyulog import ULog

    sitl = sitl_for("flight", extra=["--takeoff", "3"])
    sdk = Sdk(sitl)
    try:
        deadline, entries = time.monotonic() + 30, []
        while time.monotonic() < deadline and not (entries and entries[-1].size_bytes > 200_000):
            time.sleep(0.5)
            entries = sdk.entries()
        assert entries and entries[-1].size_bytes > 200_000, f"the flight's log was not listed: {entries}"
        entry = entries[-1]
        path = workdir / "flight.ulg"
        sdk.download(entry, path, timeout=60)
        (on_disk,) = (workdir / "logs").glob("log/*/*.ulg")
        got = path.read_bytes()
        assert len(got) == entry.size_bytes
        assert on_disk.read_bytes()[: len(got)] == got
        topics = {d.name for d in ULog(str(path)).data_list}
        assert {"vehicle_attitude", "vehicle_local_position", "adaptive_rate_control"} <= topics, topics
    finally:
        sdk.close()


# ---- QGroundControl-style pymavlink client ------------------------------------------------------


def test_random_requests_get_exactly_their_bytes(sitl_for, workdir):
    logs = write_logs(workdir / "logs", LOGS, seed=56)
    sitl = sitl_for("qgc")
    link = Link(sitl)
    try:
        entries = link.listing()
        assert [(e.id, e.size, e.num_logs, e.last_log_num) for e in entries] == [
            (i, s, len(LOGS), len(LOGS) - 1) for i, (_, _, s) in enumerate(sorted(LOGS))
        ]
        rng = random.Random(5656)
        requests = []
        for _ in range(40):
            log_id = rng.randrange(len(logs))
            size = len(logs[log_id][1])
            ofs = rng.randrange(size)
            requests.append((log_id, ofs, rng.randint(1, BURST)))
        big = len(LOGS) - 1
        big_size = len(logs[big][1])
        requests += [
            (big, big_size - 1, TO_THE_END),  # the last byte
            (big, big_size - 13, CHUNK),  # the partial last chunk
            (big, big_size - rng.randrange(1, BURST), TO_THE_END),
            (0, 0, TO_THE_END),  # a log of one byte
            (3, 0, BURST),  # exactly one burst
        ]
        for log_id, ofs, count in requests:
            content = logs[log_id][1]
            n = min(len(content), ofs + count) - ofs
            chunks = link.data(log_id, ofs, count, expect=-(-n // CHUNK))
            got = check_answer(chunks, log_id, ofs, count, content)
            assert got == content[ofs : ofs + n], f"log {log_id} ofs {ofs} count {count}: {len(got)} of {n} bytes"
        # At and past the end: one LOG_DATA of 0 bytes at the asked offset.
        for ofs in (big_size, big_size + 1, 2**31):
            (d,) = link.data(big, ofs, CHUNK, expect=1)
            assert (d.id, d.ofs, d.count) == (big, ofs, 0)
            assert link.recv("LOG_DATA", timeout=0.2) is None, "nothing more after the end"
    finally:
        link.close()


def test_a_stream_to_the_end_is_whole_and_log_request_end_stops_one(sitl_for, workdir):
    logs = write_logs(workdir / "logs", LOGS, seed=57)
    sitl = sitl_for("qgc")
    link = Link(sitl)
    try:
        link.listing()
        big = len(LOGS) - 1
        content = logs[big][1]
        # The whole log in one request, as MAVProxy asks: bursts paced for a Python reader.
        chunks = link.data(big, 0, TO_THE_END, expect=-(-len(content) // CHUNK))
        got = bytearray(len(content))
        seen = 0
        for d in chunks:
            assert d.ofs + d.count <= len(content)
            got[d.ofs : d.ofs + d.count] = bytes(d.data[: d.count])
            seen += d.count
        missing = len(content) - seen
        print(f"\nstream of {len(content)} bytes to a pymavlink reader: {missing} bytes missing (re-requested)")
        # Gaps (a reader too slow for its socket buffer) are asked again, as QGC does.
        holes = sorted({d.ofs for d in chunks} ^ set(range(0, len(content), CHUNK)))
        for ofs in holes:
            (d,) = link.data(big, ofs, CHUNK, expect=1)
            got[d.ofs : d.ofs + d.count] = bytes(d.data[: d.count])
        assert bytes(got) == content
        # LOG_REQUEST_END ends a stream: far fewer than all chunks arrive, then silence.
        link.conn.mav.log_request_data_send(1, 1, big, 0, TO_THE_END)
        assert link.recv("LOG_DATA") is not None
        link.conn.mav.log_request_end_send(1, 1)
        n = 1
        while link.recv("LOG_DATA", timeout=0.5) is not None:
            n += 1
        assert n * CHUNK < len(content) // 2, f"{n} chunks after LOG_REQUEST_END"
    finally:
        link.close()


def test_an_unknown_id_and_a_vanished_file_are_answered(sitl_for, workdir):
    logs = write_logs(workdir / "logs", LOGS, seed=58)
    sitl = sitl_for("qgc")
    link = Link(sitl)
    try:
        # Before any listing: refused, with why.
        (d,) = link.data(0, 0, CHUNK, expect=1)
        assert (d.id, d.ofs, d.count) == (0, 0, 0)
        assert link.recv("STATUSTEXT") is not None and "list first" in link.texts[-1], link.texts
        link.listing()
        (d,) = link.data(77, 180, CHUNK, expect=1)
        assert (d.id, d.ofs, d.count) == (77, 180, 0)
        assert link.recv("STATUSTEXT") is not None and "no such log" in link.texts[-1], link.texts
        logs[1][0].unlink()
        (d,) = link.data(1, 0, CHUNK, expect=1)
        assert (d.id, d.ofs, d.count) == (1, 0, 0)
        assert link.recv("STATUSTEXT") is not None and "gone" in link.texts[-1], link.texts
        # The others are still served.
        chunks = link.data(2, 0, TO_THE_END, expect=2)
        assert check_answer(chunks, 2, 0, TO_THE_END, logs[2][1]) == logs[2][1]
    finally:
        link.close()


# ---- erase ------------------------------------------------------------------------------------


def test_log_erase_empties_the_list(sitl_for, workdir):
    logs = write_logs(workdir / "logs", LOGS, seed=59)
    sitl = sitl_for("erase")
    sdk = Sdk(sitl)
    try:
        assert len(sdk.entries()) == len(LOGS)
        sdk.log_files.erase_all_log_files()
        deadline = time.monotonic() + 5
        while any(p.exists() for p, _ in logs) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(p.exists() for p, _ in logs), "the files are deleted"
        assert sdk.entries() == [], "the list is empty after LOG_ERASE"
    finally:
        sdk.close()


def test_log_erase_is_refused_while_armed(sitl_for, workdir):
    logs = write_logs(workdir / "logs", LOGS[:2], seed=60)
    sitl = sitl_for("armed", extra=["--takeoff", "3"])
    link = Link(sitl)
    try:
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            hb = link.recv("HEARTBEAT")
            if hb is not None and hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
                break
        else:
            raise AssertionError("the vehicle did not arm")
        link.conn.mav.log_erase_send(1, 1)
        deadline = time.monotonic() + ANSWER_S
        while not any("disarm first" in t for t in link.texts) and time.monotonic() < deadline:
            link.recv("STATUSTEXT", timeout=0.2)
        assert any("disarm first" in t for t in link.texts), link.texts
        assert all(p.exists() for p, _ in logs)
        # The two, and the flight's own log (SDLOG_MODE 0 starts one at arming), still there.
        assert len(link.listing()) == 3
    finally:
        link.close()


# ---- tlog -------------------------------------------------------------------------------------


def mavlogdump(path: Path) -> list:
    """The messages of `path` as pymavlink's mavlogdump.py prints them (JSON lines)."""
    script = Path(sys.executable).parent / "mavlogdump.py"
    env = dict(os.environ, MAVLINK20="1")
    r = subprocess.run(
        [sys.executable, str(script), "--format", "json", "--show-source", "--dialect", "common", str(path)],
        capture_output=True, text=True, timeout=60, env=env,
    )
    assert r.returncode == 0, r.stderr
    return [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]


def test_a_tlog_of_a_session_is_read_by_mavlogdump(sitl_for, workdir):
    tlog = workdir / "session.tlog"
    t_start = time.time()
    sitl = sitl_for("tlog", extra=["--tlog", str(tlog)])
    link = Link(sitl)
    try:
        link.conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        ack = link.recv("COMMAND_ACK")
        assert ack is not None and ack.command == mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE
        link.conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        # A TCP client too (MAVProxy's link): its frames are recorded as well.
        tcp = mavutil.mavlink_connection(f"tcp:127.0.0.1:{TCP_BASE_PORT + 10 * sitl.instance}", source_system=TCP_GCS)
        tcp.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert tcp.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None, "no HEARTBEAT over TCP"
        time.sleep(0.5)
        tcp.close()
    finally:
        link.close()
    sitl.stop()
    t_end = time.time()
    msgs = mavlogdump(tlog)
    kinds = {(m["meta"]["type"], m["meta"]["srcSystem"]) for m in msgs}
    assert ("HEARTBEAT", 1) in kinds, "the vehicle's HEARTBEAT"
    assert ("HEARTBEAT", GCS[0]) in kinds, "the client's HEARTBEAT"
    assert ("HEARTBEAT", TCP_GCS) in kinds, "the TCP client's HEARTBEAT"
    assert ("COMMAND_LONG", GCS[0]) in kinds, "the client's command"
    acks = [m for m in msgs if m["meta"]["type"] == "COMMAND_ACK" and m["meta"]["srcSystem"] == 1]
    assert acks and acks[0]["data"]["command"] == mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE
    stamps = [m["meta"]["timestamp"] for m in msgs]
    assert t_start - 1 <= min(stamps) and max(stamps) <= t_end + 1, "Unix times of the session"
    assert not [m for m in msgs if m["meta"]["type"] == "BAD_DATA"], "every record parses"
    print(f"\n{tlog.name}: {len(msgs)} messages, {tlog.stat().st_size} bytes")
