#!/usr/bin/env bash
# SITL speed and cost, all in one run so that the ratios hold on a noisy machine:
#  1. the loopback UDP round-trip floor of a lockstep (`autopilot bench udp-floor`: two
#     threads, a step's datagram sizes, the SITL's own idle strategy and placement, no work):
#     by default (two CPUs, spinning) and with both threads on core 0 (blocking);
#  2. the lockstep speed factor at 1 kHz (default gains, rotor plant, take-off to 5 m, 120 s),
#     `--speed max` with no other flag, with `--no-pin`, with `--pin 0` and over TCP
#     (`--hil-transport tcp`, as a ratio to UDP's): RUNS runs each, median;
#  3. the same at 10 kHz with the paper's gains on the ideal-wrench plant;
#  4. CPU and resident memory of both processes at `--speed 1` (nothing spins there).
# Usage: scripts/bench_sitl.sh [RUNS]   (default 5)
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:-5}
cargo build --release --workspace --bins -q
B=target/release
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

median() { sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2}'; }

floor() { # label, extra args...
  local label=$1; shift
  for _ in $(seq "$RUNS"); do
    $B/autopilot bench udp-floor --n 100000 "$@" | sed -n 's/.*: \([0-9]*\) round trips.*/\1/p'
  done | median
}

speed() { # extra args...
  for _ in $(seq "$RUNS"); do
    $B/autopilot sim --instance 9 --speed max "$@" 2>/dev/null | sed -n 's/.*speed factor \([0-9.]*\).*/\1/p'
  done | median
}

echo "== loopback UDP floor of a lockstep (median of $RUNS)"
f_spin=$(floor spin)
f_pin=$(floor pinned --pin 0)
echo "default (two CPUs, spin then block): $f_spin round trips/s"
echo "both threads on core 0 (block): $f_pin round trips/s"

echo "== 1 kHz lockstep, --speed max, take-off to 5 m, 120 s of simulated time (median of $RUNS)"
s_default=$(speed --takeoff 5 --max-time 120)
s_nopin=$(speed --no-pin --takeoff 5 --max-time 120)
s_pin=$(speed --pin 0 --takeoff 5 --max-time 120)
echo "no flag:  ${s_default}x real time"
echo "--no-pin: ${s_nopin}x real time"
echo "--pin 0:  ${s_pin}x real time"
s_tcp=$(speed --hil-transport tcp --takeoff 5 --max-time 120)
echo "--hil-transport tcp: ${s_tcp}x real time ($(python3 -c "print(f'{$s_tcp/$s_default:.2f}')") of UDP's)"

echo "== 10 kHz lockstep (paper gains eq 45, ideal wrench), --speed max, 20 s (median of $RUNS)"
s10=$(speed --takeoff 5 --max-time 20 --params params/paper_eq45_ecaa_scenario1.params \
  --scenario sitl/scenarios/ideal_hover.toml)
echo "no flag:  ${s10}x real time"

python3 - "$f_spin" "$f_pin" "$s_default" "$s_nopin" "$s_pin" "$s10" <<'PY'
import sys
f_spin, f_pin, s_default, s_nopin, s_pin, s10 = map(float, sys.argv[1:])
print(f"1 kHz, no flag:  {s_default*1000:.0f} steps/s = {100*s_default*1000/f_spin:.0f} % of the default floor")
print(f"1 kHz, --no-pin: {s_nopin*1000:.0f} steps/s = {100*s_nopin*1000/f_spin:.0f} % of the default floor")
print(f"1 kHz, --pin 0:  {s_pin*1000:.0f} steps/s = {100*s_pin*1000/f_pin:.0f} % of the pinned floor")
print(f"10 kHz, no flag: {s10*10000:.0f} steps/s = {100*s10*10000/f_spin:.0f} % of the default floor")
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
