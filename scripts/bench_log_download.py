#!/usr/bin/env python3
"""Log download benchmark (not part of CI): a 10 MB log over MAVLink from the real SITL.

    target/pyenv/bin/python scripts/bench_log_download.py                  # instance 59, --speed 10, 3 runs
    target/pyenv/bin/python scripts/bench_log_download.py --speed max --runs 5 --mb 20

Writes a log of random bytes as `<tmp>/log/2024-06-01/10_00_00.ulg`, starts `autopilot sim
--log-dir <tmp>` and measures, each a one-line summary (best and median of --runs):
  * MAVSDK's log_files download (512 × 90-byte chunks per request, as QGC asks), wall time
    from the request to the file complete, MB/s, byte-identical checked;
  * pymavlink into an 8 MB socket buffer, QGC-style (46,080 bytes per LOG_REQUEST_DATA, the
    next asked when the last is in) and with one request to the end (count 0xFFFFFFFF, as
    MAVProxy asks): MB/s, bytes missing, the speed factor meanwhile;
  * the autopilot's CPU per MB downloaded, by thread (I/O thread, its blocking pool, lockstep);
  * the lockstep's speed factor (simulated over wall time, from ATTITUDE.time_boot_ms seen by
    a second client) while idle and during each download: log download runs on the I/O
    thread and must not slow the lockstep. (MAVSDK's own threads compete for the CPUs: on a
    2-core machine the factor dips during its downloads, not during pymavlink's, which send
    the same requests through the same path.)
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav2

from mavsdk import ComponentType, Configuration, ConnectionResult, Mavsdk
from mavsdk.plugins.log_files import LogFiles, LogFilesResult

ROOT = Path(__file__).resolve().parents[1]
CHUNK = 90
TO_THE_END = 0xFFFFFFFF


def start_sim(args, workdir: Path):
    autopilot = os.environ.get("AUTOPILOT_BIN", str(ROOT / "target/release/autopilot"))
    sitl = os.environ.get("SITL_BIN", str(ROOT / "target/release/sitl"))
    cmd = [autopilot, "sim", "--instance", str(args.instance), "--speed", args.speed, "--sitl-bin", sitl,
           "--log-dir", str(workdir), "--plans-dir", str(workdir), "--params-save", str(workdir / "bench.params"),
           "--max-time", "100000"]
    out = workdir / "autopilot.stdout"
    proc = subprocess.Popen(cmd, cwd=str(workdir), stdin=subprocess.DEVNULL, stdout=open(out, "wb"),
                            stderr=open(workdir / "autopilot.stderr", "wb"), start_new_session=True)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            sys.exit(f"autopilot sim exited: {(workdir / 'autopilot.stderr').read_text()[-2000:]}")
        if b"GCS links" in out.read_bytes():
            return proc
        time.sleep(0.02)
    proc.kill()
    sys.exit("autopilot sim did not start within 20 s")


def stop_sim(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


class SimClock:
    """A second client that follows ATTITUDE.time_boot_ms: the simulated time over wall time."""

    def __init__(self, port: int):
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=254)
        self.conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        self.samples = []  # (wall, sim s)
        self.running = True
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        while self.running:
            m = self.conn.recv_match(type="ATTITUDE", blocking=True, timeout=0.2)
            if m is not None:
                self.samples.append((time.monotonic(), m.time_boot_ms * 1e-3))

    def factor(self, t0: float, t1: float) -> float:
        s = [x for x in self.samples if t0 <= x[0] <= t1]
        if len(s) < 2 or s[-1][0] == s[0][0]:
            return float("nan")
        return (s[-1][1] - s[0][1]) / (s[-1][0] - s[0][0])

    def stop(self):
        self.running = False
        self.thread.join()
        self.conn.close()


def thread_cpu(pid: int) -> dict:
    """CPU seconds so far of each thread of `pid`, by thread name."""
    hz = os.sysconf("SC_CLK_TCK")
    out = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            name = (task / "comm").read_text().strip()
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / hz
    return out


def mavsdk_download(lf, entry, path: Path) -> float:
    if path.exists():
        path.unlink()
    done, results = threading.Event(), []

    def cb(result, _p, _ud):
        if result != LogFilesResult.NEXT:
            results.append(result)
            done.set()

    t0 = time.monotonic()
    lf.download_log_file_async(entry, str(path), cb)
    if not done.wait(300) or results != [LogFilesResult.SUCCESS]:
        sys.exit(f"MAVSDK download failed: {results}")
    return time.monotonic() - t0


def pymavlink_download(port: int, size: int, chunk: int) -> tuple:
    """The log with pymavlink, `chunk` bytes per LOG_REQUEST_DATA (each asked once the last is
    in, as QGC does; TO_THE_END: one request, as MAVProxy asks), into an 8 MB socket buffer:
    (seconds, bytes missing)."""
    c = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255, source_component=190)
    c.mav = mav2.MAVLink(c, srcSystem=255, srcComponent=190)
    c.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    c.mav.heartbeat_send(6, 8, 0, 0, 0)
    c.mav.log_request_list_send(1, 1, 0, 0xFFFF)
    c.recv_match(type="LOG_ENTRY", blocking=True, timeout=5)
    t0 = time.monotonic()
    got = ofs = 0
    while ofs < size:
        n = size - ofs if chunk == TO_THE_END else min(chunk, size - ofs)
        c.mav.log_request_data_send(1, 1, 0, ofs, chunk if chunk == TO_THE_END else n)
        k = 0
        while k < n:
            m = c.recv_match(type="LOG_DATA", blocking=True, timeout=1.0)
            if m is None:
                break
            k += m.count
        got, ofs = got + k, ofs + n
    took = time.monotonic() - t0
    c.close()
    return took, size - got


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instance", type=int, default=59)
    ap.add_argument("--speed", default="10")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--mb", type=float, default=10.0)
    args = ap.parse_args()
    size = int(args.mb * 1e6)
    with tempfile.TemporaryDirectory(prefix="bench-logdl-") as tmp:
        work = Path(tmp)
        day = work / "log" / "2024-06-01"
        day.mkdir(parents=True)
        content = random.Random(1).randbytes(size)
        (day / "10_00_00.ulg").write_bytes(content)
        proc = start_sim(args, work)
        port = 14580 + args.instance
        clock = SimClock(port)
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            assert sdk.add_any_connection(f"udpout://127.0.0.1:{port}") == ConnectionResult.SUCCESS
            system = sdk.first_autopilot(20.0)
            lf = LogFiles(system)
            (entry,) = lf.get_entries()
            time.sleep(2.0)
            idle = clock.factor(time.monotonic() - 1.5, time.monotonic())
            times, during = [], []
            cpu0 = thread_cpu(proc.pid)
            for _ in range(args.runs):
                t0 = time.monotonic()
                times.append(mavsdk_download(lf, entry, work / "dl.ulg"))
                during.append(clock.factor(t0, time.monotonic()))
                if (work / "dl.ulg").read_bytes() != content:
                    sys.exit("MAVSDK download differs")
            cpu1 = thread_cpu(proc.pid)
            others = {}
            for name, chunk in (("QGC-style, 46,080 bytes per request", 512 * CHUNK), ("one request to the end", TO_THE_END)):
                runs = []
                for _ in range(args.runs):
                    t0 = time.monotonic()
                    took, missing = pymavlink_download(port, size, chunk)
                    runs.append((took, missing, clock.factor(t0, time.monotonic())))
                others[name] = runs
            lf.destroy()
        finally:
            sdk.destroy()
            clock.stop()
            stop_sim(proc)
    mb = size / 1e6
    print(f"log download, {mb:.0f} MB, --speed {args.speed}, {args.runs} runs")
    print(f"  MAVSDK log_files: best {min(times):.2f} s ({mb / min(times):.2f} MB/s), "
          f"median {statistics.median(times):.2f} s ({mb / statistics.median(times):.2f} MB/s), byte-identical")
    for name, runs in others.items():
        st = [t for t, _, _ in runs]
        print(f"  pymavlink, {name}: best {mb / min(st):.2f} MB/s, median {mb / statistics.median(st):.2f} MB/s, "
              f"missing bytes {[m for _, m, _ in runs]}, speed factor {', '.join(f'{f:.2f}' for _, _, f in runs)}")
    busy = sorted(((cpu1[n] - cpu0.get(n, 0.0), n) for n in cpu1), reverse=True)
    per_mb = ", ".join(f"{n} {c / (mb * args.runs) * 1e3:.0f}" for c, n in busy if c > 0)
    print(f"  autopilot CPU per MB downloaded by MAVSDK, by thread (ms): {per_mb}")
    print("    (gcs-io: the I/O thread; tokio-runtime-w: its blocking pool; autopilot: the lockstep thread, "
          "whose share is the flight's own)")
    print(f"  lockstep speed factor: idle {idle:.2f}, during MAVSDK downloads {', '.join(f'{f:.2f}' for f in during)}")


if __name__ == "__main__":
    main()
