"""MAVProxy 1.8.75, headless, against the ArduPilot personality over the TCP server
(ArduPilot SITL's convention, 5760+10N): the parameter download completes quickly, `wp load`
of a QGC WPL 110 file uploads the mission, `wp list`, `fence list` and `rally list` are
answered, and `arm throttle`, `mode AUTO`, `long MISSION_START` fly it, watched by a separate
pymavlink connection (udpout to the vehicle's own UDP port).

MAVProxy reads its commands from a pipe on stdin (without --non-interactive, which reads no
stdin at all); --no-state keeps it from writing logs.
"""

from __future__ import annotations

import math
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import HOME_AMSL, HOME_LAT, HOME_LON, offset_latlon
from test_mission_pymavlink import FENCE, MISSION, RALLY, F_GLOBAL, F_REL, Gcs, Item, mavlink, plans_differ, pos

SITL_INSTANCES = {"ardupilot": 12}
TCP_BASE_PORT = 5760

pytestmark = pytest.mark.timeout(240)

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")

WP1, WP2, WP3 = (12.0, 0.0), (12.0, 12.0), (0.0, 12.0)
ALT = 5.0


class MavProxy:
    """mavproxy.py as a subprocess: commands on stdin, every stdout line kept with its wall time."""

    def __init__(self, master: str, cwd: Path):
        self.t0 = time.monotonic()
        self.lines = []  # (wall s since start, text)
        self.q = queue.Queue()
        args = [sys.executable, str(MAVPROXY), f"--master={master}", "--no-state", "--source-system=254"]
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        env.pop("DISPLAY", None)  # headless: no wx console or map
        self.proc = subprocess.Popen(args, cwd=str(cwd), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1, env=env,
                                     start_new_session=True)
        self.args = args
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append((time.monotonic() - self.t0, line.rstrip("\n")))

    def send(self, cmd: str):
        assert self.proc.poll() is None, f"mavproxy exited ({self.proc.returncode}):\n{self.tail()}"
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()

    def find(self, pattern, since=0):
        rx = re.compile(pattern)
        for i, (t, text) in enumerate(self.lines[since:], since):
            m = rx.search(text)
            if m:
                return i, t, m
        return None

    def wait_line(self, pattern, timeout, since=0, what=None, pump=None):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            r = self.find(pattern, since)
            if r:
                return r
            if self.proc.poll() is not None:
                break
            if pump is not None:
                pump()
            else:
                time.sleep(0.02)
        raise AssertionError(f"mavproxy printed no line matching {pattern!r} ({what or ''}) within {timeout} s:\n{self.tail()}")

    def tail(self, n=40):
        return "\n".join(f"{t:7.2f} {s}" for t, s in self.lines[-n:])

    def close(self):
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()  # EOF ends MAVProxy's input loop
            except OSError:
                pass
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGTERM)
                try:
                    self.proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                    self.proc.wait(timeout=5)


def wpl_line(seq, frame, cmd, lat, lon, alt, p1=0.0, p2=0.0, p3=0.0, p4=0.0, current=0):
    return f"{seq}\t{current}\t{frame}\t{cmd}\t{p1:.6f}\t{p2:.6f}\t{p3:.6f}\t{p4:.6f}\t{lat:.8f}\t{lon:.8f}\t{alt:.6f}\t1"


def write_mission(path: Path):
    lines = ["QGC WPL 110", wpl_line(0, F_GLOBAL, 16, HOME_LAT, HOME_LON, HOME_AMSL, current=1),
             wpl_line(1, F_REL, 22, HOME_LAT, HOME_LON, ALT)]
    for seq, (n, e) in ((2, WP1), (3, WP2), (4, WP3)):
        lat, lon = offset_latlon(HOME_LAT, HOME_LON, n, e)
        lines.append(wpl_line(seq, F_REL, 16, lat, lon, ALT, p2=1.0))
    lines.append(wpl_line(5, 2, 20, 0, 0, 0))
    path.write_text("\n".join(lines) + "\n")
    items = [Item(16, F_GLOBAL, 0, 0, 0, 0, round(HOME_LAT * 1e7), round(HOME_LON * 1e7), HOME_AMSL),
             Item(22, F_REL, 0, 0, 0, 0, round(HOME_LAT * 1e7), round(HOME_LON * 1e7), ALT)]
    for n, e in (WP1, WP2, WP3):
        lat, lon = offset_latlon(HOME_LAT, HOME_LON, n, e)
        items.append(Item(16, F_REL, 0, 1.0, 0, 0, round(float(f"{lat:.8f}") * 1e7), round(float(f"{lon:.8f}") * 1e7), ALT))
    items.append(Item(20, 2, 0, 0, 0, 0, 0, 0, 0.0))
    return items


@pytest.mark.parametrize("sitl", ["ardupilot"], indirect=True)
def test_mavproxy_loads_lists_and_flies_a_mission(sitl, tmp_path):
    assert MAVPROXY.is_file(), f"{MAVPROXY} missing: pip install -r tests/python/requirements.txt"
    g = Gcs(sitl).connect()
    mp = None
    try:
        # The fence and rally plans MAVProxy will list (uploaded on the side).
        fence = [pos(mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 0, 0, 0.0, frame=F_GLOBAL, p1=300.0, p4=0.0)]
        rally = [pos(mavlink.MAV_CMD_NAV_RALLY_POINT, -10, 20, 10.0, frame=F_REL, p4=0.0)]
        g.upload_ok(fence, FENCE)
        g.upload_ok(rally, RALLY)
        g.conn.mav.param_request_read_send(1, 1, b"", 0)
        pv = g.wait_msg("PARAM_VALUE", timeout=5, what="for PARAM_REQUEST_READ(0)")
        count = pv.param_count

        mp = MavProxy(f"tcp:127.0.0.1:{TCP_BASE_PORT + 10 * sitl.instance}", tmp_path)
        _, t_conn, _ = mp.wait_line(r"Detected vehicle 1:1", 20, what="the heartbeat", pump=g.pump)
        _, t_params, m = mp.wait_line(r"Received (\d+) parameters", 30, what="the parameter download", pump=g.pump)
        print(f"mavproxy: vehicle detected {t_conn:.2f} s after start, '{m.group(0)}' at {t_params:.2f} s "
              f"({t_params - t_conn:.2f} s after connecting)", flush=True)
        failures = []
        if int(m.group(1)) != count:
            failures.append(f"MAVProxy received {m.group(1)} parameters, PARAM_VALUE.param_count is {count}")
        # MAVProxy's param module runs on its own 1 Hz timer, started with MAVProxy (before it connects):
        # its first tick tries FTP (@PARAM/param.pck), the vehicle NAKs, the second tick sends
        # PARAM_REQUEST_LIST. So ~2 s after MAVProxy's start is MAVProxy's own floor; the bound below
        # allows that floor plus 0.5 s for the vehicle (an FTP request left unanswered costs 12 s).
        if t_params - t_conn > 2.5:
            failures.append(f"parameters complete {t_params:.2f} s after MAVProxy's start "
                            f"({t_params - t_conn:.2f} s after connecting), contract: within 2 s of connecting "
                            f"(+0.5 s for MAVProxy's 1 Hz param timer)")
        ftp = mp.find(r"FTP: .*timed out")
        if ftp:
            failures.append(f"MAVProxy's FTP parameter request timed out (no NAK): '{ftp[2].string.strip()}'")

        # wp load: uploaded, the vehicle holds it.
        wpfile = tmp_path / "mission.txt"
        items = write_mission(wpfile)
        i0 = len(mp.lines)
        mp.send(f"wp load {wpfile}")
        mp.wait_line(rf"Loaded {len(items)} waypoints from", 10, i0, "wp load", pump=g.pump)
        mp.wait_line(rf"Sent all {len(items)} waypoints", 15, i0, "the upload", pump=g.pump)
        got, _ = g.download(MISSION)
        if d := plans_differ(items, got, legacy=True):
            failures.append(f"the mission MAVProxy uploaded, downloaded on the side: {d}")

        # wp list, fence list, rally list are answered.
        for cmd, word, n, plan in (("wp list", "waypoints", len(items), items), ("fence list", "fence items", 1, fence),
                                   ("rally list", "rally items", 1, rally)):
            i0 = len(mp.lines)
            mp.send(cmd)
            try:
                i, _, _ = mp.wait_line(rf"Requesting {n} {word}", 10, i0, cmd, pump=g.pump)
                deadline = time.monotonic() + 10
                rows = []
                while time.monotonic() < deadline and len(rows) < n:
                    g.pump()
                    rows = [s for (_, s) in mp.lines[i:] if re.search(r"\d+ \d+ -?\d+\.\d{10} -?\d+\.\d{10} ", s)]
                if len(rows) < n:
                    failures.append(f"'{cmd}': {len(rows)} of {n} items printed:\n{mp.tail(12)}")
                else:
                    cmds = [int(re.search(r"(\d+) \d+ -?\d+\.\d{10}", r).group(1)) for r in rows[:n]]
                    if cmds != [it.command for it in plan]:
                        failures.append(f"'{cmd}' listed commands {cmds}, expected {[it.command for it in plan]}")
            except AssertionError as e:
                failures.append(f"'{cmd}' not answered: {e}")

        # The rally point is gone before the flight, so the RTL item returns home.
        ack = g.clear(RALLY)
        assert ack.type == mavlink.MAV_MISSION_ACCEPTED, f"MISSION_CLEAR_ALL(RALLY): {ack.type}"
        # arm throttle, mode AUTO, MISSION_START: the mission is flown (watched on pymavlink).
        g.reached.clear()
        i0 = len(mp.lines)
        mp.send("arm throttle")
        g.wait(g.armed, 10, "armed after MAVProxy's 'arm throttle'")
        mp.send("mode AUTO")
        g.wait(lambda: g.in_mode(apm=3), 10, "AUTO (3) after 'mode AUTO'")
        mp.send("long MISSION_START")
        mp.wait_line(r"MISSION_START.*ACCEPTED|Got COMMAND_ACK: MISSION_START", 10, i0, "the MISSION_START ack", pump=g.pump)
        closest = {k: math.inf for k in ("WP1", "WP2", "WP3")}
        seqs_seen = set()

        def flown():
            for k, (n, e) in (("WP1", WP1), ("WP2", WP2), ("WP3", WP3)):
                closest[k] = min(closest[k], g.dist_to(n, e))
            if "MISSION_CURRENT" in g.last and g.armed():
                seqs_seen.add(g.last["MISSION_CURRENT"].seq)
            return not g.armed() and g.landed_state() == mavlink.MAV_LANDED_STATE_ON_GROUND and 4 in [s for _, s in g.reached]

        g.wait(flown, 150, lambda: f"the mission flown and the RTL landed (reached {[s for _, s in g.reached]})")
        reached = [s for _, s in g.reached]
        if [s for s in reached if s in (1, 2, 3, 4)][:4] != [1, 2, 3, 4]:
            failures.append(f"MISSION_ITEM_REACHED {reached}, expected 1, 2, 3, 4 (item 0 is home)")
        if 0 in seqs_seen:
            failures.append(f"MISSION_CURRENT went to 0 (home) in flight: {sorted(seqs_seen)}")
        for k, dmin in closest.items():
            if dmin > 1.0:
                failures.append(f"{k} passed {dmin:.2f} m off (p2 = 1 m)")
        if g.dist_to(0, 0) > 1.0:
            failures.append(f"landed {g.dist_to(0, 0):.2f} m from home after the RTL item")
        print(f"mavproxy flight: reached {reached}, closest {closest}", flush=True)
        assert not failures, f"{len(failures)} mismatch(es):\n" + "\n".join(failures) + f"\n--- mavproxy ---\n{mp.tail(25)}"
    finally:
        if mp is not None:
            mp.close()
        g.close()
