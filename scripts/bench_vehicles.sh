#!/usr/bin/env bash
# How many vehicles keep real time: `autopilot sim --count K --speed 1` (K vehicles, each its
# own autopilot process and plant, taking off to 5 m and hovering) for SIM_S simulated
# seconds, for each K given. Per K: the slowest and the median vehicle's speed factor (each
# vehicle's exit line "speed factor F"; 1.0 = real time), the CPU of all the processes over
# the run (user + system, from the fleet's rusage of its reaped children: every autopilot and
# every plant) per vehicle as a share of one CPU, and the load average at the end. Flight logs
# are off (SDLOG_MODE -1) unless BENCH_ULOG=1.
# Usage: scripts/bench_vehicles.sh [K ...]   (default 1 5 10 20; SIM_S=20, FIRST=100 instance)
set -euo pipefail
cd "$(dirname "$0")/.."
SIM_S=${SIM_S:-20}
FIRST=${FIRST:-100}
COUNTS=("$@")
[[ ${#COUNTS[@]} -gt 0 ]] || COUNTS=(1 5 10 20)
cargo build --release --workspace --bins -q
B=$PWD/target/release
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
params=()
if [[ "${BENCH_ULOG:-0}" != 1 ]]; then
    printf '1\t1\tSDLOG_MODE\t-1\t6\n' >"$out/nolog.params"
    params=(--params "$out/nolog.params")
fi

median() { sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2] + v[NR/2+1]) / 2}'; }

echo "cpus $(nproc), load before: $(cut -d' ' -f1-3 /proc/loadavg); $SIM_S s simulated per run at --speed 1"
printf '%-9s %-12s %-12s %-18s %-10s %s\n' vehicles "slowest" "median" "CPU/vehicle" "wall s" "load"
for k in "${COUNTS[@]}"; do
    dir="$out/k$k"
    mkdir -p "$dir"
    # %U, %S: the fleet's children too (each process reaps its own: vehicles, plants).
    /usr/bin/time -f "%U %S %e" -o "$dir/time" \
        "$B/autopilot" sim --count "$k" --instance "$FIRST" --speed 1 --takeoff 5 --max-time "$SIM_S" \
        --sitl-bin "$B/sitl" --params-save "$dir/p.params" "${params[@]}" >"$dir/stdout" 2>"$dir/stderr" || {
        echo "K=$k: autopilot sim failed:" >&2
        tail -5 "$dir/stdout" "$dir/stderr" >&2
        continue
    }
    # "simulated S s in W s of wall time: speed factor F": S / W to three decimals.
    sed -n 's/.*simulated \([0-9.]*\) s in \([0-9.]*\) s of wall time: speed factor.*/\1 \2/p' "$dir/stdout" |
        awk '{printf "%.3f\n", $1 / $2}' >"$dir/factors"
    n=$(wc -l <"$dir/factors")
    if [[ "$n" -ne "$k" ]]; then
        echo "K=$k: $n exit lines for $k vehicles" >&2
    fi
    slowest=$(sort -g "$dir/factors" | head -1)
    med=$(median <"$dir/factors" | awk '{printf "%.3f", $1}')
    read -r user sys wall <"$dir/time"
    cpu=$(awk -v u="$user" -v s="$sys" -v w="$wall" -v k="$k" 'BEGIN {printf "%.1f %% of a CPU", 100 * (u + s) / w / k}')
    printf '%-9s %-12s %-12s %-18s %-10s %s\n' "$k" "$slowest" "$med" "$cpu" "$wall" "$(cut -d' ' -f1 /proc/loadavg)"
done
