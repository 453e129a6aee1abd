"""Many vehicles at once, as PX4's multi-vehicle SITL: `autopilot sim --count 4 --instance 100`
flies instances 100..103 with system ids 101..104. Four MAVSDK clients (one per vehicle, on
its API port 14580+N) take off and fly each vehicle to its own point at the same time; each
client sees its own vehicle's system id. A pymavlink listener on the fleet's `--gcs` port
hears the four vehicles' HEARTBEATs, each with its own system id from its own port.

`--gcs HOST:PORT`: a single vehicle (its system id set by a `--params` file: MAV_SYS_ID)
sends its telemetry to each given port (here two) instead of 127.0.0.1:14550 and answers a
request from there, but not one for another system id; a bad address is a CLI error.
"""

from __future__ import annotations

import socket
import struct
import subprocess
import time

import pytest
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.telemetry import Telemetry
from pymavlink.dialects.v20 import common as mavlink2

from conftest import AUTOPILOT_BIN, HOME_AMSL, HOME_LAT, HOME_LON, SITL_BIN, ne_offset, offset_latlon

pytestmark = pytest.mark.timeout(240)

FIRST = 100  # instances 100..103: the fleet
COUNT = 4
SINGLE = 104  # the --gcs test's vehicle
ALT = 5.0  # m above home
# Each vehicle's own goto point, north/east of home (m): four different directions.
TARGETS = [(25.0, 0.0), (0.0, 25.0), (-25.0, 0.0), (0.0, -25.0)]
ARRIVED_M = 1.5


def start(args, tmp_path, name):
    out = open(tmp_path / f"{name}.stdout", "wb")
    proc = subprocess.Popen(
        [str(AUTOPILOT_BIN), *args], cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=out,
        stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip
    return proc, tmp_path / f"{name}.stdout"


def stop(proc):
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class Listener:
    """A pymavlink ground station on a free UDP port that keeps where each datagram came from."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.5)
        self.port = self.sock.getsockname()[1]
        self.mav = mavlink2.MAVLink(None, srcSystem=250, srcComponent=190)
        self.mav.robust_parsing = True

    def messages(self, timeout):
        """(message, source address) for everything heard within `timeout`."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                data, addr = self.sock.recvfrom(65536)
            except socket.timeout:
                continue
            for m in self.mav.parse_buffer(data) or []:
                yield m, addr

    def heartbeats(self, want, timeout):
        """{system id: source address} of the vehicles' HEARTBEATs heard until `want` ids are."""
        seen = {}
        for m, addr in self.messages(timeout):
            if m.get_type() == "HEARTBEAT" and m.type == mavlink2.MAV_TYPE_QUADROTOR:
                seen[m.get_srcSystem()] = addr
                if len(seen) >= want:
                    break
        return seen

    def send(self, msg, to):
        self.sock.sendto(msg.pack(self.mav), to)

    def close(self):
        self.sock.close()


def wait(what, predicate, timeout, proc, log):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"autopilot sim exited with {proc.returncode}:\n{log.read_text()[-3000:]}"
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


class Vehicle:
    def __init__(self, instance):
        self.instance = instance
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        url = f"udpout://127.0.0.1:{14580 + instance}"
        assert self.mavsdk.add_any_connection(url) == ConnectionResult.SUCCESS, url
        self.system = self.mavsdk.first_autopilot(20.0)
        assert self.system is not None, f"MAVSDK found no autopilot on {url}"
        self.telemetry, self.action = Telemetry(self.system), Action(self.system)

    def ne(self):
        p = self.telemetry.position()
        return ne_offset(HOME_LAT, HOME_LON, p.latitude_deg, p.longitude_deg)

    def off(self, target):
        n, e = self.ne()
        return ((n - target[0]) ** 2 + (e - target[1]) ** 2) ** 0.5


def arm_when_ready(v, proc, log):
    deadline = time.monotonic() + 30
    while True:
        try:
            v.action.arm()
            return
        except Exception as e:  # pre-arm checks until the estimate settles
            if time.monotonic() > deadline:
                raise AssertionError(f"vehicle {v.instance} would not arm: {e!r}") from e
            assert proc.poll() is None, log.read_text()[-3000:]
            time.sleep(0.5)


def test_four_vehicles_fly_to_their_own_points_at_once(tmp_path):
    gcs = Listener()
    port = gcs.port
    args = [
        "sim", "--count", str(COUNT), "--instance", str(FIRST), "--speed", "2", "--sitl-bin", str(SITL_BIN),
        "--max-time", "400", "--params-save", str(tmp_path / "fleet.params"), "--gcs", f"127.0.0.1:{port}",
    ]  # fmt: skip
    proc, log = start(args, tmp_path, "fleet")
    vehicles = []
    try:
        # The four system ids on one ground-station port, each vehicle from its own port.
        seen = gcs.heartbeats(COUNT, 30)
        want = {FIRST + k + 1 for k in range(COUNT)}
        assert set(seen) == want, f"HEARTBEAT system ids {sorted(seen)}, expected {sorted(want)}"
        ports = {sysid: addr[1] for sysid, addr in seen.items()}
        assert ports == {FIRST + k + 1: 18570 + FIRST + k for k in range(COUNT)}, ports

        vehicles = [Vehicle(FIRST + k) for k in range(COUNT)]
        for v in vehicles:
            assert v.system.get_system_id() == v.instance + 1, f"vehicle {v.instance}: system id"
        for v in vehicles:
            v.action.set_takeoff_altitude(ALT)
            arm_when_ready(v, proc, log)
            v.action.takeoff()
        for v in vehicles:
            wait(f"vehicle {v.instance} at {ALT} m", lambda v=v: v.telemetry.position().relative_altitude_m > ALT - 0.5,
                 60, proc, log)  # fmt: skip
        # All four gotos issued before any vehicle arrives: the flights overlap.
        for v, (n, e) in zip(vehicles, TARGETS):
            lat, lon = offset_latlon(HOME_LAT, HOME_LON, n, e)
            v.action.goto_location(lat, lon, HOME_AMSL + ALT, 0.0)
        assert all(v.off(t) > 10.0 for v, t in zip(vehicles, TARGETS)), "a vehicle was at its point before its goto"
        for v, t in zip(vehicles, TARGETS):
            wait(f"vehicle {v.instance} at {t}", lambda v=v, t=t: v.off(t) < ARRIVED_M, 60, proc, log)
        for v, t in zip(vehicles, TARGETS):
            n, e = v.ne()
            print(f"vehicle {v.instance} (system {v.system.get_system_id()}): at N {n:.2f} E {e:.2f}, target {t}")
            assert v.off(t) < ARRIVED_M, f"vehicle {v.instance} left its point: N {n:.2f} E {e:.2f}"
            assert abs(v.telemetry.position().relative_altitude_m - ALT) < 0.5
        # Each vehicle's own files: logs per instance, never one shared name.
        assert sorted(p.name for p in tmp_path.glob("instance_*")) == [f"instance_{FIRST + k}" for k in range(COUNT)]
    finally:
        for v in vehicles:
            v.mavsdk.destroy()
        stop(proc)
        gcs.close()
    out = log.read_text()
    for k in range(COUNT):
        assert f"system id {FIRST + k + 1}," in out, out[-3000:]


def test_gcs_option_sends_telemetry_to_each_given_port_and_answers_there(tmp_path):
    a, b = Listener(), Listener()
    ours = SINGLE + 1
    params = tmp_path / "sysid.params"
    params.write_text(f"1\t1\tMAV_SYS_ID\t{ours}\t6\n")
    args = [
        "sim", "--instance", str(SINGLE), "--speed", "1", "--sitl-bin", str(SITL_BIN), "--max-time", "60",
        "--params-save", str(tmp_path / "p.params"), "--gcs", f"127.0.0.1:{a.port}", "--gcs", f"localhost:{b.port}",
        "--params", str(params),
    ]  # fmt: skip
    proc, log = start(args, tmp_path, "gcs")
    try:
        for conn in (a, b):
            seen = conn.heartbeats(1, 20)
            assert set(seen) == {ours}, f"port {conn.port}: HEARTBEATs from {seen}"
            assert seen[ours][1] == 18570 + SINGLE
        vehicle = ("127.0.0.1", 18570 + SINGLE)

        def ask(target, timeout):
            """MAV_SYS_ID's PARAM_VALUE for a PARAM_REQUEST_READ to `target`, or None."""
            a.send(mavlink2.MAVLink_param_request_read_message(target, 1, b"MAV_SYS_ID", -1), vehicle)
            for m, addr in a.messages(timeout):
                if m.get_type() == "PARAM_VALUE" and m.param_id == "MAV_SYS_ID":
                    assert (m.get_srcSystem(), addr) == (ours, vehicle)
                    return m.param_value
            return None

        value = next((v for v in (ask(ours, 0.5) for _ in range(10)) if v is not None), None)
        assert value is not None, "no PARAM_VALUE for MAV_SYS_ID"
        # PX4's encoding of an INT32 parameter: its bytes in the float.
        assert struct.unpack("<i", struct.pack("<f", value))[0] == ours, value
        # A request for another vehicle's system id (1 too) is not this vehicle's to answer.
        for other in (1, ours + 1):
            assert ask(other, 1.0) is None, f"vehicle {ours} answered a request for system {other}"
        assert ask(0, 1.0) is not None, "a request for every system (0) is answered"
    finally:
        stop(proc)
        a.close()
        b.close()


@pytest.mark.parametrize("bad", ["localhost", "127.0.0.1:0", "1.2.3:14550", "0.0.0.0:14550", "999.1.1.1:14550"])
def test_a_bad_gcs_address_is_a_clear_cli_error(bad):
    r = subprocess.run(
        [str(AUTOPILOT_BIN), "sim", "--instance", str(SINGLE), "--gcs", bad, "--max-time", "1"],
        capture_output=True, text=True, timeout=20,
    )  # fmt: skip
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert f"invalid value '{bad}' for '--gcs <HOST:PORT>'" in r.stderr, r.stderr
