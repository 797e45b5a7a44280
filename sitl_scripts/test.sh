#!/usr/bin/env bash
# The one test command: every Rust test (unit, property, integration) and every Python test
# (pymavlink plan checker, fake-vehicle uploads, geodesy reference). Works on a fresh machine:
# it makes its own Python venv with what the Python tests need, from PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV="${RISKROUTE_VENV:-.venv}"
REQ=sitl_scripts/requirements.txt
STAMP="$VENV/.requirements.sha"
want=$(sha256sum "$REQ" | cut -d' ' -f1)
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
  echo "== making Python venv $VENV from $REQ"
  python3 -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"
  echo "$want" > "$STAMP"
fi

echo "== cargo fmt --check"
if cargo fmt --version >/dev/null 2>&1; then
  cargo fmt --check
else
  echo "skipped: rustfmt is not installed (rustup component add rustfmt)"
fi

echo "== cargo test"
cargo test --quiet 2>&1

# cargo test already built target/debug/riskroute for the integration tests; reuse it.
export RISKROUTE_BIN="$PWD/target/debug/riskroute"
if [ ! -x "$RISKROUTE_BIN" ]; then
  echo "== building the binary for the Python tests"
  cargo build --quiet
fi

echo "== Python tests"
"$VENV/bin/python" -m unittest discover -s sitl_scripts -p 'test_*.py' -v 2>&1
