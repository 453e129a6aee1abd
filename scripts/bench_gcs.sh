#!/usr/bin/env bash
# Ground-station costs against the running SITL (--speed 1, no other flag): full parameter
# download time, COMMAND_LONG -> COMMAND_ACK round trips (p50/p99), and the autopilot's CPU
# with default telemetry streaming.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins -q
B=target/release
$B/autopilot sim --instance 9 --speed 1 --takeoff 3 --max-time 120 >/dev/null 2>&1 &
sim=$!
trap 'kill -TERM $sim 2>/dev/null || true' EXIT
sleep 2
$B/autopilot bench gcs --instance 9 --n 2000
hz=$(getconf CLK_TCK)
ticks() { awk '{print $14+$15}' "/proc/$1/stat"; }
a0=$(ticks $sim); sleep 10; a1=$(ticks $sim)
echo "autopilot CPU with default telemetry: $(python3 -c "print(f'{100*($a1-$a0)/$hz/10:.2f}')") % of a core"
