"""Shared fixtures of the end-to-end tests: a real SITL (`autopilot sim`) per test.

Each test module names its own instance numbers (``SITL_INSTANCES = {"px4": 1, ...}``) so that
modules can run in parallel: instance N binds 18570+N / 14580+N and sends to 14550 / 14540+N.
The tests connect on 14540+N (PX4's API port), never on the shared 14550.

Environment:
  AUTOPILOT_BIN   the autopilot binary (default target/release/autopilot)
  SITL_BIN        the plant binary     (default target/release/sitl)
  SITL_SPEED      simulation speed     (default 2)
  SITL_MAX_TIME   simulated seconds after which the SITL stops itself (default 900)

Every SITL gets its own plans directory (``Sitl.plans_dir``, the ``plans_dir`` fixture):
``--plans-dir`` (mission/fence/rally plans) and ``--params-save`` point into the test's tmp dir,
so no test sees another's plans or saved parameters; ``restart_sitl`` starts the same instance
again on the same directory (persistence tests).
"""

from __future__ import annotations

import functools
import math
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
AUTOPILOT_BIN = Path(os.environ.get("AUTOPILOT_BIN", ROOT / "target" / "release" / "autopilot"))
SITL_BIN = Path(os.environ.get("SITL_BIN", ROOT / "target" / "release" / "sitl"))
SPEED = os.environ.get("SITL_SPEED", "2")

# PX4's default SITL home, which the autopilot uses (src/geo.rs).
HOME_LAT = 47.397742
HOME_LON = 8.545594
HOME_AMSL = 488.0

EARTH_RADIUS = 6_378_137.0  # m, as src/geo.rs


def ne_offset(lat0: float, lon0: float, lat: float, lon: float) -> tuple:
    """North/east metres of (lat, lon) from (lat0, lon0), flat earth (exact to mm at 100 m)."""
    n = math.radians(lat - lat0) * EARTH_RADIUS
    e = math.radians(lon - lon0) * EARTH_RADIUS * math.cos(math.radians(lat0))
    return n, e


def offset_latlon(lat0: float, lon0: float, north: float, east: float) -> tuple:
    """The point `north`/`east` metres from (lat0, lon0)."""
    lat = lat0 + math.degrees(north / EARTH_RADIUS)
    lon = lon0 + math.degrees(east / (EARTH_RADIUS * math.cos(math.radians(lat0))))
    return lat, lon


STARTUP_TIMEOUT_S = 20.0
STOP_GRACE_S = 5.0
TAIL_LINES = 40


@dataclass
class Sitl:
    """A running `autopilot sim` (which spawned the plant)."""

    instance: int
    personality: str
    proc: subprocess.Popen
    stdout_path: Path
    stderr_path: Path
    args: list = field(default_factory=list)
    workdir: Path = None
    plans_dir: Path = None
    extra_args: tuple = ()

    @property
    def api_port(self) -> int:
        """The UDP port the autopilot sends to for this instance: PX4's 14540 + N, and 14549 for
        every instance past 9 (as PX4's px4-rc.mavlink). Tests of instances > 9 connect to
        `vehicle_port` instead (udpout), which is unique per instance."""
        return 14540 + min(self.instance, 9)

    @property
    def vehicle_port(self) -> int:
        """The autopilot's own UDP port of the API link (PX4's 14580 + N)."""
        return 14580 + self.instance

    def alive(self) -> bool:
        return self.proc.poll() is None

    def tail(self, lines: int = TAIL_LINES) -> str:
        out = []
        for label, path in (("stderr", self.stderr_path), ("stdout", self.stdout_path)):
            try:
                text = path.read_text(errors="replace").splitlines()
            except OSError as e:
                text = [f"<cannot read {path}: {e}>"]
            out.append(f"--- autopilot {label} ({path}), last {lines} lines ---")
            out.extend(text[-lines:])
        return "\n".join(out)

    def assert_alive(self) -> None:
        assert self.alive(), (
            f"autopilot sim (instance {self.instance}, {self.personality}) exited with "
            f"code {self.proc.returncode}\n{self.tail()}"
        )

    def stop(self) -> None:
        """SIGTERM, then SIGKILL of the process group after STOP_GRACE_S."""
        if self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=STOP_GRACE_S)
        except subprocess.TimeoutExpired:
            # The autopilot did not stop: kill it and the plant it spawned (its own session).
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(timeout=STOP_GRACE_S)


@functools.lru_cache(maxsize=None)
def _sim_help() -> str:
    try:
        r = subprocess.run(
            [str(AUTOPILOT_BIN), "sim", "--help"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return r.stdout


def _supports_personality() -> bool:
    """Whether this autopilot binary has `sim --personality` (added with the GCS work)."""
    return "--personality" in _sim_help()


def supports_plans_dir() -> bool:
    """Whether this autopilot binary has `sim --plans-dir` (added with the mission work)."""
    return "--plans-dir" in _sim_help()


def start_sitl(instance: int, personality: str, workdir: Path, extra_args=(), plans_dir=None) -> Sitl:
    """Starts `autopilot sim`; its plans and saved parameters live in `plans_dir`
    (default: a fresh `plans-<instance>` directory under `workdir`)."""
    for b in (AUTOPILOT_BIN, SITL_BIN):
        if not b.is_file() or not os.access(b, os.X_OK):
            pytest.fail(
                f"{b} is missing: build it first with `cargo build --release --workspace --bins`",
                pytrace=False,
            )
    args = [
        str(AUTOPILOT_BIN),
        "sim",
        "--instance",
        str(instance),
        "--speed",
        SPEED,
        # Explicit plant binary: without it `autopilot sim` runs `cargo build -p sitl` first.
        "--sitl-bin",
        str(SITL_BIN),
        # Safety net: a SITL leaked by a killed pytest stops by itself (simulated seconds;
        # a test's 300 s wall timeout is 600 s simulated at --speed 2).
        "--max-time",
        os.environ.get("SITL_MAX_TIME", "900"),
    ]
    if _supports_personality():
        args += ["--personality", personality]
    elif personality != "px4":
        pytest.fail(
            f"{AUTOPILOT_BIN} has no `sim --personality` option: cannot fly the {personality} personality",
            pytrace=False,
        )
    workdir.mkdir(parents=True, exist_ok=True)
    plans_dir = Path(plans_dir) if plans_dir is not None else workdir / f"plans-{instance}"
    plans_dir.mkdir(parents=True, exist_ok=True)
    if supports_plans_dir():
        args += ["--plans-dir", str(plans_dir)]
    args += ["--params-save", str(plans_dir / f"params-{instance}.params")]
    args += list(extra_args)
    run = 1  # a restart on the same workdir keeps the earlier run's output
    while (workdir / f"autopilot-{instance}-{personality}{'' if run == 1 else f'-{run}'}.stdout").exists():
        run += 1
    stem = f"autopilot-{instance}-{personality}{'' if run == 1 else f'-{run}'}"
    stdout_path = workdir / f"{stem}.stdout"
    stderr_path = workdir / f"{stem}.stderr"
    with open(stdout_path, "wb") as out, open(stderr_path, "wb") as err:
        proc = subprocess.Popen(
            args,
            cwd=str(workdir),
            stdin=subprocess.DEVNULL,
            stdout=out,
            stderr=err,
            start_new_session=True,  # its own process group, so a hung run can be killed whole
        )
    sitl = Sitl(instance, personality, proc, stdout_path, stderr_path, args, workdir, plans_dir, tuple(extra_args))
    # Ready when the autopilot has printed its link line (it is then serving the GCS ports).
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while time.monotonic() < deadline:
        if not sitl.alive():
            sitl.assert_alive()
        if b"GCS links" in stdout_path.read_bytes():
            return sitl
        time.sleep(0.05)
    sitl.stop()
    pytest.fail(
        f"autopilot sim did not start within {STARTUP_TIMEOUT_S} s: {' '.join(args)}\n{sitl.tail()}",
        pytrace=False,
    )


def restart_sitl(s: Sitl) -> Sitl:
    """Stops `s` and starts the same instance again with the same options and plans dir."""
    s.stop()
    return start_sitl(s.instance, s.personality, s.workdir, s.extra_args, plans_dir=s.plans_dir)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keeps each phase's report on the item, so the fixture knows whether the test failed."""
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)


@pytest.fixture
def sitl(request, tmp_path):
    """A fresh SITL for one test: ``request.param`` is the personality (px4 | ardupilot) and the
    test module's ``SITL_INSTANCES`` maps it to the instance number; a module that sets
    ``SITL_GROUND_TRUTH = True`` flies on the simulator's truth instead of the estimator."""
    personality = request.param
    instance = request.module.SITL_INSTANCES[personality]
    extra = ()
    if getattr(request.module, "SITL_GROUND_TRUTH", False):
        # The module tests flight logic on exact state: EST_SOURCE 1 (the simulator's truth).
        truth = tmp_path / "ground-truth.params"
        truth.write_text("1\t1\tEST_SOURCE\t1\t6\n")
        extra = ("--params", str(truth))
    s = start_sitl(instance, personality, tmp_path, extra)
    try:
        yield s
    finally:
        s.stop()
        rep = getattr(request.node, "rep_call", None)
        if rep is not None and rep.failed:
            # Shown under "Captured stdout teardown" of the failed test.
            print(f"\nautopilot sim ({' '.join(s.args)}) exit code {s.proc.returncode}\n{s.tail()}")


@pytest.fixture
def plans_dir(sitl):
    """The SITL's own plans directory (its --plans-dir and --params-save live there)."""
    return sitl.plans_dir
