"""Client timeouts scale with the simulation speed, as PX4's SITL scales them: MAVSDK streams
offboard set points 20 times per *wall* second, so at `--speed max` (more than 100x here) they
arrive several simulated seconds apart, far past COM_OF_LOSS_T = 1 s. The autopilot measures
the speed factor and multiplies the timeout by it, so the whole commanded leg (1 km at 5 m/s
north) is flown in OFFBOARD, without a stop and without the offboard-loss failsafe.
"""

from __future__ import annotations

import math
import subprocess
import time

import pytest
from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
from mavsdk.plugins.offboard import Offboard, VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode, Telemetry

from conftest import AUTOPILOT_BIN, SITL_BIN

pytestmark = pytest.mark.timeout(240)

INSTANCE = 48
LEG_NORTH = 1000.0  # m: 200 s simulated, over a second of wall time even at 150x
SPEED = 5.0  # m/s north
TAKEOFF = 5.0


def wait(what, predicate, timeout, proc):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"autopilot sim exited with {proc.returncode}"
        r = predicate()
        if r:
            return r
        time.sleep(0.01)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def test_mavsdk_offboard_at_max_speed_flies_the_whole_leg(tmp_path):
    plans = tmp_path / "plans"
    plans.mkdir()
    args = [
        str(AUTOPILOT_BIN), "sim", "--instance", str(INSTANCE), "--speed", "max", "--sitl-bin", str(SITL_BIN),
        "--max-time", "3000", "--plans-dir", str(plans), "--params-save", str(plans / "p.params"),
        "--takeoff", str(TAKEOFF),
    ]  # fmt: skip
    out = open(tmp_path / "sim.stdout", "wb")
    proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        url = f"udpout://127.0.0.1:{14580 + INSTANCE}"
        assert mavsdk.add_any_connection(url) == ConnectionResult.SUCCESS
        system = mavsdk.first_autopilot(20.0)
        assert system is not None, "MAVSDK found no autopilot"
        telemetry, offboard = Telemetry(system), Offboard(system)
        wait("the take-off", lambda: telemetry.position().relative_altitude_m > TAKEOFF - 0.3, 60, proc)
        t_sim0 = telemetry.attitude_euler().timestamp_us * 1e-6
        t_wall0 = time.monotonic()
        offboard.set_velocity_ned(VelocityNedYaw(SPEED, 0.0, 0.0, 0.0))
        offboard.start()
        modes = set()

        def arrived():
            modes.add(telemetry.flight_mode())
            return telemetry.position_velocity_ned().position.north_m > LEG_NORTH

        wait(f"the end of the {LEG_NORTH} m leg", arrived, 60, proc)
        wall = time.monotonic() - t_wall0
        sim = telemetry.attitude_euler().timestamp_us * 1e-6 - t_sim0
        factor = sim / wall
        print(f"leg of {LEG_NORTH} m at {SPEED} m/s: {sim:.1f} s simulated in {wall:.2f} s wall ({factor:.0f}x); modes {modes}")
        assert factor > 20, f"not sped up enough to test the scaling: {factor:.1f}x"
        assert wall > 0.5, f"the leg took {wall:.2f} s of wall time: too few set points to test the stream"
        assert sim < LEG_NORTH / SPEED + 8, f"{sim:.1f} s for the leg: the vehicle stopped on the way"
        assert modes == {FlightMode.OFFBOARD}, f"left offboard on the leg: {modes}"
        assert offboard.is_active()
        assert telemetry.flight_mode() == FlightMode.OFFBOARD
        offboard.stop()
    finally:
        mavsdk.destroy()
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        out.close()
    log = (tmp_path / "sim.stdout").read_bytes().decode(errors="replace")
    assert "Offboard lost" not in log, log[-2000:]
