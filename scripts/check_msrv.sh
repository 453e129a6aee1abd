#!/usr/bin/env bash
# The declared `rust-version` (workspace Cargo.toml) must be true:
#  * every dependency built for this platform declares a rust-version no newer than ours
#    (from `cargo metadata`), and
#  * the toolchain in use is at least that version.
# Clippy's `incompatible_msrv` lint (on by default, run by .ci/run) covers the other half: it
# flags uses of standard-library items stabilized after the declared version.
set -euo pipefail
cd "$(dirname "$0")/.."
target=$(rustc -vV | sed -n 's/^host: //p')
cargo metadata --format-version 1 --filter-platform "$target" | python3 -c '
import json, subprocess, sys
meta = json.load(sys.stdin)
ver = lambda s: tuple(int(x) for x in (s.split(".") + ["0", "0"])[:3])
members = set(meta["workspace_members"])
declared = {p["rust_version"] for p in meta["packages"] if p["id"] in members}
if len(declared) != 1 or None in declared:
    sys.exit(f"MSRV: every workspace member must declare the same rust-version, found {sorted(map(str, declared))}")
msrv = declared.pop()
used = {n["id"] for n in meta["resolve"]["nodes"]}
newer = sorted((p["rust_version"], p["name"], p["version"]) for p in meta["packages"]
               if p["id"] in used and p.get("rust_version") and ver(p["rust_version"]) > ver(msrv))
if newer:
    sys.exit("MSRV: rust-version " + msrv + " is older than what these dependencies need: " +
             ", ".join(f"{n} {v} (rust {r})" for r, n, v in newer))
rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True, check=True).stdout.split()[1]
if ver(rustc) < ver(msrv):
    sys.exit(f"MSRV: the toolchain is rustc {rustc}, older than the declared rust-version {msrv}")
top = max((ver(p["rust_version"]), p["name"], p["rust_version"]) for p in meta["packages"] if p["id"] in used and p.get("rust_version"))
print(f"MSRV: rust-version {msrv} covers every dependency (the most demanding: {top[1]}, rust {top[2]}); toolchain rustc {rustc}")
'
