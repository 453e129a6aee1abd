#!/usr/bin/env bash
# Runs every test of the project: Rust unit, closed-loop and process tests.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
cargo test --release --workspace
