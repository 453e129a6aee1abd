#!/usr/bin/env bash
# Runs every test of the project: Rust unit, closed-loop and process tests, then the end-to-end
# flights with the real ground-station clients (pymavlink and MAVSDK from PyPI, in a venv).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
cargo test --release --workspace
scripts/python_tests.sh
