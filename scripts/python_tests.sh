#!/usr/bin/env bash
# End-to-end tests of the SITL with the real ground-station clients (pymavlink, MAVSDK 4.x).
# Builds nothing: needs target/release/autopilot and target/release/sitl
# (`cargo build --release --workspace --bins`). Installs the clients into a venv at
# target/pyenv (pip's cache makes re-runs fast) and runs pytest on tests/python.
# Extra arguments go to pytest, e.g. `scripts/python_tests.sh -k pymavlink`.
set -euo pipefail
cd "$(dirname "$0")/.."

for bin in target/release/autopilot target/release/sitl; do
    if [[ ! -x "$bin" ]]; then
        echo "python_tests.sh: $bin is missing; build it first: cargo build --release --workspace --bins" >&2
        exit 1
    fi
done

export PYTHONDONTWRITEBYTECODE=1
PYTHON="${PYTHON:-python3}"
VENV=target/pyenv
REQ=tests/python/requirements.txt
STAMP="$VENV/.requirements.installed"

if [[ ! -x "$VENV/bin/python" ]]; then
    "$PYTHON" -m venv "$VENV"
fi
# Reinstall only when requirements.txt changed since the last successful install.
if [[ ! -f "$STAMP" ]] || ! cmp -s "$REQ" "$STAMP"; then
    "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"
    cp "$REQ" "$STAMP"
fi

# Per-test timeouts are in the test modules (pytest-timeout); this one bounds anything else.
exec "$VENV/bin/python" -m pytest -v -p no:cacheprovider --timeout=400 \
    tests/python "$@"
