"""MAVLink 2 signing and the peer table, from the client side, on the real SITL.

* test_signing_flight: a ground station sets a key with SETUP_SIGNING (pymavlink's signing,
  as MAVProxy's `signing setup` does it); the key file appears (mode 0600); with the key the
  vehicle arms, takes off and changes mode, and everything it sends verifies with the key.
  Then, in flight, an attacker on another port sends a force-disarm unsigned, signed with a
  wrong key and with a corrupted signature, a blank SETUP_SIGNING unsigned, and replays a signed
  mode change captured from the ground station (from its own port and from the ground
  station's): nothing is answered, nothing changes (armed, airborne, same mode), and the
  counters in the autopilot's last log line say exactly that (2 unsigned, 2 bad signatures,
  2 replays). A signed blank SETUP_SIGNING turns signing off and removes the key file.
* test_signing_key_file_at_start: a key file given with --signing-key is read at start:
  unsigned commands are refused from the first frame, signed ones are answered.
* test_signing_over_tcp: the TCP link checks and signs like the UDP links, with one stream
  table for all: an unsigned command over TCP is refused, a signed one is answered, and a
  signed frame accepted over TCP and replayed over UDP is refused.
* test_peer_flood_keeps_an_active_ground_station: 20 HEARTBEATs from new ports (more than the
  16 places of the peer table) do not cut off a ground station that is talking: it keeps
  receiving telemetry without sending anything more, and the 5 ports too many are refused
  and counted.

The attacker is a plain UDP socket: its frames are built with pymavlink's encoder exactly as
sent, and it reads every frame sent back to it without checking signatures.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import socket
import stat
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav2

from conftest import start_sitl
from test_mission_pymavlink import Gcs, force_mavlink2

mavlink = mavutil.mavlink

SITL_INSTANCES = {"px4": 35}
KEY_FILE_INSTANCE = 36
FLOOD_INSTANCE = 37
TCP_INSTANCE = 38
TCP_BASE_PORT = 5760

pytestmark = pytest.mark.timeout(240)

KEY = hashlib.sha256(b"the ground station's key").digest()
WRONG_KEY = hashlib.sha256(b"somebody else's key").digest()
FORCE_DISARM = 21196  # COMPONENT_ARM_DISARM param2: disarm even in flight
TAKEOFF_ALT = 5.0
NO_ANSWER_S = 2.0  # wall seconds a refused frame is given to be (wrongly) answered
SIGNING_EPOCH = 1420070400  # 2015-01-01, Unix seconds
PX4_POSCTL = (3, 0)
PX4_LOITER = (4, 3)
ATTACKER = (77, 190)


def signing_now() -> int:
    """The signing timestamp of the wall clock: 10 µs units since 2015."""
    return int((time.time() - SIGNING_EPOCH) * 100_000)


class Raw:
    """A plain UDP socket on its own port, talking to the vehicle's API port."""

    def __init__(self, sitl, sysid=ATTACKER[0], compid=ATTACKER[1]):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.to = ("127.0.0.1", sitl.vehicle_port)
        self.ids = (sysid, compid)
        self.reader = mav2.MAVLink(None)  # no key: signed frames are read, not checked
        self.reader.robust_parsing = True

    def frame(self, msg, key=None, link_id=9, timestamp=None) -> bytes:
        """`msg` encoded by pymavlink as this sender, signed with `key` if given."""
        enc = mav2.MAVLink(None, srcSystem=self.ids[0], srcComponent=self.ids[1])
        if key is not None:
            enc.signing.secret_key = key
            enc.signing.sign_outgoing = True
            enc.signing.link_id = link_id
            enc.signing.timestamp = signing_now() if timestamp is None else timestamp
        return bytes(msg.pack(enc))

    def send(self, data: bytes):
        self.sock.sendto(data, self.to)

    def received(self, seconds: float) -> list:
        """Every message that reached this socket within `seconds`."""
        out = []
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                data = self.sock.recv(65536)
            except socket.timeout:
                continue
            for m in self.reader.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    out.append(m)
        return out

    def acks(self, seconds: float = NO_ANSWER_S) -> list:
        return [m for m in self.received(seconds) if m.get_type() == "COMMAND_ACK"]

    def close(self):
        self.sock.close()


def force_disarm():
    return mav2.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, FORCE_DISARM, 0, 0, 0, 0, 0)


def request_home():
    return mav2.MAVLink_command_long_message(
        1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0
    )


def set_mode(main_sub):
    return mav2.MAVLink_command_long_message(
        1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main_sub[0], main_sub[1], 0, 0, 0, 0
    )


def final_counts(sitl) -> dict:
    """The refusal counters of the autopilot's last line (after it stopped)."""
    text = sitl.stderr_path.read_text(errors="replace")
    m = re.search(
        r"signing refused: unsigned (\d+), bad signature (\d+), replay (\d+), too many streams (\d+); "
        r"new peers refused: (\d+)",
        text,
    )
    assert m is not None, f"no final counter line in the autopilot's log\n{sitl.tail()}"
    keys = ("unsigned", "bad_signature", "replay", "too_many_streams", "peers_refused")
    return dict(zip(keys, map(int, m.groups())))


def connect(sitl, key=None) -> Gcs:
    v = Gcs(sitl)
    if key is not None:
        v.conn.setup_signing(key, sign_outgoing=True, link_id=1)
        v.heartbeat()
    v.wait(lambda: v.hb is not None and "GLOBAL_POSITION_INT" in v.last, 20, "HEARTBEAT and telemetry")
    return v


def hovering(v: Gcs) -> bool:
    return v.armed() and v.rel_alt() > TAKEOFF_ALT - 1.5


def assert_unchanged(v: Gcs, mode, what: str):
    """Pumps a second of telemetry: still armed, airborne and in `mode`."""
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        v.pump()
    assert hovering(v) and v.in_mode(mode), f"{what} changed the vehicle: {v.describe()}"


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_signing_flight(sitl, plans_dir):
    v = connect(sitl)
    bad = Raw(sitl)
    bad.send(bad.frame(mav2.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)))
    # Signing off: the attacker's port is answered (so "no answer" below means refused).
    bad.send(bad.frame(request_home()))
    assert [a.command for a in bad.acks()] == [mavlink.MAV_CMD_REQUEST_MESSAGE], "unsigned request unanswered while signing is off"

    # ---- SETUP_SIGNING, as MAVProxy's `signing setup` sends it --------------------------------
    start = signing_now()
    v.conn.mav.setup_signing_send(1, 1, KEY, start)
    v.conn.setup_signing(KEY, sign_outgoing=True, link_id=1, initial_timestamp=start)
    v.wait(lambda: any("signing on" in t for t in v.statustext), 5, "STATUSTEXT 'MAVLink 2 signing on'")
    key_file = plans_dir / f"signing-{sitl.instance}.key"
    assert key_file.is_file(), f"no key file {key_file}"
    assert stat.S_IMODE(os.stat(key_file).st_mode) == 0o600, f"key file mode {oct(os.stat(key_file).st_mode)}"
    assert KEY.hex() in key_file.read_text()
    good_before = v.conn.mav.signing.goodsig_count
    v.wait(lambda: v.conn.mav.signing.goodsig_count > good_before + 20, 5, "signed telemetry")
    hb = v.wait_msg("HEARTBEAT", timeout=3)
    assert hb.get_signed(), "the vehicle's HEARTBEAT is not signed with the key"

    # ---- the right key flies ------------------------------------------------------------------
    v.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    v.wait(v.armed, 5, "armed")
    v.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, v.home[2] + TAKEOFF_ALT)
    v.wait(lambda: hovering(v), 60, f"climbing to {TAKEOFF_ALT} m")
    # A mode change captured as sent (signed): obeyed once...
    captured = bytes(set_mode(PX4_POSCTL).pack(v.conn.mav))
    v.command_long(mavlink.MAV_CMD_DO_SET_MODE, send=lambda: v.conn.write(captured))
    v.wait(lambda: v.in_mode(PX4_POSCTL), 5, "POSCTL after the signed DO_SET_MODE")
    v.command_long(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, *PX4_LOITER)
    v.wait(lambda: v.in_mode(PX4_LOITER), 5, "AUTO.LOITER")
    assert_unchanged(v, PX4_LOITER, "nothing")

    # ---- everything else changes nothing -------------------------------------------------------
    attacks = [
        ("an unsigned force-disarm", bad.frame(force_disarm())),
        ("a force-disarm signed with a wrong key", bad.frame(force_disarm(), key=WRONG_KEY)),
    ]
    corrupted = bytearray(bad.frame(force_disarm(), key=KEY))
    corrupted[-1] ^= 0x01
    attacks.append(("a force-disarm with a corrupted signature", bytes(corrupted)))
    blank = mav2.MAVLink_setup_signing_message(1, 1, bytes(32), 0)
    attacks.append(("an unsigned blank SETUP_SIGNING", bad.frame(blank)))
    attacks.append(("the replayed mode change from another port", captured))
    for what, data in attacks:
        bad.send(data)
        assert bad.acks() == [], f"{what} was answered"
        assert_unchanged(v, PX4_LOITER, what)
    # The replay from the ground station's own port is refused too.
    v.conn.write(captured)
    ack = v.wait_msg("COMMAND_ACK", timeout=NO_ANSWER_S, fail=False)
    assert ack is None, f"the replayed mode change was answered: {ack}"
    assert_unchanged(v, PX4_LOITER, "the replay from the ground station's port")
    assert key_file.is_file(), "an unsigned SETUP_SIGNING removed the key"
    bad.send(bad.frame(request_home()))
    assert bad.acks() == [], "signing went off after the unsigned blank SETUP_SIGNING"
    # The key still commands.
    v.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert v.conn.mav.signing.badsig_count == 0, "a frame of the vehicle failed the key"

    # ---- a signed blank key turns signing off -----------------------------------------------
    v.conn.mav.setup_signing_send(1, 1, bytes(32), 0)
    v.conn.disable_signing()
    v.wait(lambda: any("signing off" in t for t in v.statustext), 5, "STATUSTEXT 'MAVLink 2 signing off'")
    assert not key_file.exists(), "the key file is still there after signing off"
    bad.send(bad.frame(request_home()))
    assert [a.command for a in bad.acks()] == [mavlink.MAV_CMD_REQUEST_MESSAGE], "unsigned request unanswered after signing off"
    assert hovering(v), f"the vehicle changed while signing was switched: {v.describe()}"
    bad.close()

    sitl.stop()
    counts = final_counts(sitl)
    # The 1 request + 4 attacks + 1 probe: unsigned force-disarm, blank SETUP_SIGNING, probe;
    # wrong key, corrupted; replay from the attacker and from the ground station.
    assert counts == {"unsigned": 3, "bad_signature": 2, "replay": 2, "too_many_streams": 0, "peers_refused": 0}, counts
    assert "autopilot: signing: refused message" in sitl.stderr_path.read_text(), "no log line of a refusal"


def test_signing_key_file_at_start(tmp_path):
    key_file = tmp_path / "keys" / "vehicle.key"
    key_file.parent.mkdir()
    key_file.write_text(f"# test key\nkey {KEY.hex()}\ntimestamp 0\n")
    sitl = start_sitl(KEY_FILE_INSTANCE, "px4", tmp_path, extra_args=("--signing-key", str(key_file)))
    try:
        bad = Raw(sitl)
        bad.send(bad.frame(mav2.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)))
        assert any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1 for m in bad.received(3.0)), (
            "an unsigned HEARTBEAT did not make the attacker a peer (PX4 accepts HEARTBEAT unsigned)"
        )
        bad.send(bad.frame(request_home()))
        assert bad.acks() == [], "an unsigned command was answered with a key file at start"
        v = connect(sitl, key=KEY)
        v.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
        v.wait_msg("HOME_POSITION", timeout=3, what="after the signed REQUEST_MESSAGE")
        assert v.conn.mav.signing.goodsig_count > 0 and v.conn.mav.signing.badsig_count == 0
        assert "MAVLink 2 signing on (key file" in sitl.stderr_path.read_text()
        bad.close()
    finally:
        sitl.stop()
    assert final_counts(sitl)["unsigned"] == 1


def test_signing_over_tcp(tmp_path):
    key_file = tmp_path / "tcp.key"
    key_file.write_text(f"key {KEY.hex()}\n")
    sitl = start_sitl(TCP_INSTANCE, "px4", tmp_path, extra_args=("--signing-key", str(key_file)))
    port = TCP_BASE_PORT + 10 * TCP_INSTANCE
    try:
        m = force_mavlink2(mavutil.mavlink_connection(
            f"tcp:127.0.0.1:{port}", source_system=255, source_component=190, autoreconnect=False))
        m.setup_signing(KEY, sign_outgoing=True, link_id=2)
        assert m.wait_heartbeat(timeout=10) is not None, "no signed HEARTBEAT over TCP"
        # An unsigned command on a second TCP connection: refused.
        bad = socket.create_connection(("127.0.0.1", port), timeout=5)
        bad.settimeout(0.05)
        raw = Raw(sitl)
        bad.sendall(raw.frame(request_home()))
        reader = mav2.MAVLink(None)
        reader.robust_parsing = True
        acks = []
        end = time.monotonic() + NO_ANSWER_S
        while time.monotonic() < end:
            try:
                data = bad.recv(65536)
            except socket.timeout:
                continue
            acks += [x for x in reader.parse_buffer(data) or [] if x.get_type() == "COMMAND_ACK"]
        assert acks == [], "an unsigned command over TCP was answered"
        # A signed one is answered; the same bytes replayed over UDP are not.
        frame = bytes(request_home().pack(m.mav))
        m.write(frame)
        ack = m.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED, f"signed command over TCP: {ack}"
        assert m.mav.signing.goodsig_count > 0 and m.mav.signing.badsig_count == 0
        raw.send(frame)
        assert raw.acks() == [], "a signed TCP frame replayed over UDP was answered"
        bad.close()
        raw.close()
        m.close()
    finally:
        sitl.stop()
    counts = final_counts(sitl)
    assert (counts["unsigned"], counts["replay"], counts["bad_signature"]) == (1, 1, 0), counts


def test_peer_flood_keeps_an_active_ground_station(tmp_path):
    sitl = start_sitl(FLOOD_INSTANCE, "px4", tmp_path)
    try:
        v = connect(sitl)
        for _ in range(3):  # talking: a HEARTBEAT a second
            v.heartbeat()
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                v.pump()
        flood = [Raw(sitl, sysid=100 + k) for k in range(20)]
        for r in flood:
            r.send(r.frame(mav2.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)))
        # From now on the ground station only listens (within the 5 s an active peer is kept).
        v._hb_sent = float("inf")
        time.sleep(0.2)
        seen = 0
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            m = v.conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.1)
            seen += m is not None
        assert seen >= 10, f"the ground station got {seen} GLOBAL_POSITION_INT in 2 s after the flood: evicted"
        served = sum(any(m.get_type() == "GLOBAL_POSITION_INT" for m in r.received(0.3)) for r in flood)
        assert served == 15, f"{served} of the 20 new ports get telemetry; the table has 15 places left"
        for r in flood:
            r.close()
    finally:
        sitl.stop()
    assert final_counts(sitl)["peers_refused"] == 5
    assert "peer table full of active peers" in sitl.stderr_path.read_text()
