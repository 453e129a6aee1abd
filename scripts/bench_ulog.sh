#!/usr/bin/env bash
# The cost of the ULog flight log, in one run so that the ratios hold on a noisy machine:
#  1. the lockstep speed factor at `--speed max` (1 kHz, default gains, rotor plant, take-off to
#     5 m, SIM_S of simulated time) with logging off (SDLOG_MODE -1) and on (the defaults: the
#     rate-loop topics at every step), RUNS runs of each, interleaved, median; with the default
#     placement (two CPUs, spinning) and with `--pin 0` (one core, blocking: the lockstep
#     thread's own work shows there, the spinning placement's speed is set by scheduling);
#  2. the log's size per simulated minute;
#  3. the lockstep thread's cost per step in process (`autopilot bench ulog`: a hovering pilot's
#     step without and with the flight log, no sockets).
# Usage: scripts/bench_ulog.sh [RUNS] [SIM_S]   (defaults 5, 120)
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:-5}
SIM_S=${2:-120}
cargo build --release --workspace --bins -q
B=target/release
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '1\t1\tSDLOG_MODE\t-1\t6\n' >"$out/off.params"

median() { sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2}'; }

speed() { # label, extra args...: one run, prints the speed factor
  local label=$1; shift
  rm -rf "$out/$label"
  $B/autopilot sim --instance 53 --speed max --takeoff 5 --max-time "$SIM_S" --sitl-bin $B/sitl \
    --params-save "$out/p.params" --log-dir "$out/$label" "$@" 2>/dev/null |
    sed -n 's/.*speed factor \([0-9.]*\).*/\1/p'
}

compare() { # placement label, extra args...
  local place=$1; shift
  : >"$out/off.txt"
  : >"$out/on.txt"
  for _ in $(seq "$RUNS"); do
    speed off --params "$out/off.params" "$@" >>"$out/off.txt"
    speed on "$@" >>"$out/on.txt"
  done
  if find "$out/off" -name '*.ulg' 2>/dev/null | grep -q .; then
    echo "bench_ulog.sh: SDLOG_MODE -1 wrote a log" >&2
    exit 1
  fi
  local off on
  off=$(median <"$out/off.txt")
  on=$(median <"$out/on.txt")
  echo "$place: logging off (SDLOG_MODE -1) ${off}x, on (defaults) ${on}x real time: cost $(python3 -c "print(f'{100 * (1 - $on / $off):.1f}')") %"
  echo "    runs off: $(tr '\n' ' ' <"$out/off.txt"); on: $(tr '\n' ' ' <"$out/on.txt")"
}

echo "== ULog cost: 1 kHz lockstep, --speed max, take-off to 5 m, $SIM_S s simulated (median of $RUNS, interleaved)"
compare "default placement"
compare "--pin 0" --pin 0
size=$(find "$out/on" -name '*.ulg' -exec stat -c %s {} + | awk '{s += $1} END {print s}')
python3 -c "print(f'log size: {$size / 1e6:.1f} MB for {$SIM_S} s = {$size / 1e6 * 60 / $SIM_S:.1f} MB per simulated minute')"
echo "== the lockstep thread's cost per step, in process (median of 5 x 100000 steps)"
$B/autopilot bench ulog 2>/dev/null
