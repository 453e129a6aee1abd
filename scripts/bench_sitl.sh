#!/usr/bin/env bash
# SITL speed and cost: the loopback UDP floor and the lockstep speed factor measured in the same
# run, at 1 kHz (default gains, rotor plant) and 10 kHz (paper gains, ideal-wrench plant), and
# CPU / resident memory of both processes at --speed 1.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins -q
B=target/release
out=$(mktemp -d)

echo "== loopback UDP floor, two threads on core 0"
$B/autopilot bench udp-floor --pin 0 | tee "$out/floor"
floor=$(sed -n 's/.*: \([0-9]*\) round trips.*/\1/p' "$out/floor")

run() { # label, extra args...
  local label=$1; shift
  $B/autopilot sim --instance 9 --speed max --pin 0 "$@" >"$out/$label" 2>/dev/null
  local f; f=$(sed -n 's/.*speed factor \([0-9.]*\).*/\1/p' "$out/$label")
  echo "$label: speed factor ${f}x real time"
  echo "$f"
}

echo "== 1 kHz lockstep, --speed max, both processes on core 0 (take off to 5 m, 60 s)"
f1=$(run 1khz --takeoff 5 --max-time 60 | tee /dev/stderr | tail -1)
echo "== 10 kHz lockstep (paper gains eq 45, wrench), --speed max, core 0 (20 s)"
f10=$(run 10khz --takeoff 5 --max-time 20 --params params/paper_eq45_ecaa_scenario1.params --scenario sitl/scenarios/ideal_hover.toml | tee /dev/stderr | tail -1)
python3 - "$floor" "$f1" "$f10" <<'PY'
import sys
floor, f1, f10 = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
print(f"1 kHz: {f1*1000:.0f} steps/s = {100*f1*1000/floor:.1f} % of the UDP floor ({floor:.0f} round trips/s)")
print(f"10 kHz: {f10*10000:.0f} steps/s = {100*f10*10000/floor:.1f} % of the UDP floor")
PY

echo "== --speed 1: CPU and resident memory per process (10 s window after 5 s of flight)"
$B/autopilot sim --instance 9 --speed 1 --takeoff 5 --max-time 20 >/dev/null 2>&1 &
sim=$!
sleep 5
plant=$(pgrep -f "sitl --instance 9" | head -1)
ticks() { awk '{print $14+$15}' "/proc/$1/stat"; }
a0=$(ticks $sim); p0=$(ticks $plant); sleep 10; a1=$(ticks $sim); p1=$(ticks $plant)
hz=$(getconf CLK_TCK)
rss() { awk '/VmRSS/ {print $2/1024 " MB"}' "/proc/$1/status"; }
echo "autopilot: CPU $(python3 -c "print(f'{100*($a1-$a0)/$hz/10:.2f}')") % of a core, RSS $(rss $sim)"
echo "plant:     CPU $(python3 -c "print(f'{100*($p1-$p0)/$hz/10:.2f}')") % of a core, RSS $(rss $plant)"
wait $sim || true
