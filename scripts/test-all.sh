#!/usr/bin/env bash
# Runs every test of the project: the Rust workspace (unit, integration,
# allocation-free and doc tests) and, once the Python package exists, the
# Python suite in a virtual environment this script creates and fills itself.
set -euo pipefail
cd "$(dirname "$0")/.."

# The C ABI's tests (crates/intent-capi) compile C and C++ programs with
# the system's cc and c++: stop, saying how to install them, rather than
# skip those tests (this script never needs root).
if ! command -v cc >/dev/null 2>&1 || ! command -v c++ >/dev/null 2>&1; then
    echo "test-all: the C ABI's tests need a C and a C++ compiler (cc, c++); install them, e.g." >&2
    echo "    sudo apt-get install -y gcc g++" >&2
    exit 1
fi

# Every package of the lock file, the Python crate's too: tests/deps.rs
# reads the dependency graph offline (`cargo tree --offline`).
cargo fetch --locked

echo "== Rust: cargo test (workspace) =="
cargo test --workspace --exclude intent-py

if [ -d python/tests ] && ls python/tests/test_*.py >/dev/null 2>&1; then
    echo "== Python: venv, build, pytest =="
    VENV="${INTENT_VENV:-.venv}"
    if [ ! -x "$VENV/bin/python" ]; then
        python3 -m venv "$VENV"
    fi
    "$VENV/bin/python" -m pip install --quiet --upgrade pip
    "$VENV/bin/python" -m pip install --quiet -r python/requirements-test.txt
    # Without build isolation the maturin build backend runs the `maturin`
    # executable from PATH: put the venv's (from requirements-test.txt) first.
    PATH="$(cd "$VENV/bin" && pwd):$PATH"
    export PATH
    # With the ROS 2 loop (feature `live`), so test_live.py has a session to
    # run; a default wheel leaves it out (python/intent_assist/live.py).
    MATURIN_PEP517_ARGS="--features live" \
        "$VENV/bin/python" -m pip install --quiet --no-build-isolation --force-reinstall --no-deps .
    # test_sim.py compares sim.run_experiment with the summary.json of
    # `intent demo`: the binary `cargo test` built above.
    TARGET_DIR="$(cargo metadata --format-version 1 --no-deps |
        "$VENV/bin/python" -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
    if [ -x "$TARGET_DIR/debug/intent" ]; then
        export INTENT_BIN="$TARGET_DIR/debug/intent"
    fi
    "$VENV/bin/python" -m pytest -q -rs python/tests
    # `intent live` (feature `live`) against a Cyclone DDS peer from the
    # venv (cyclonedds is in requirements-test.txt), in a private network
    # namespace; the test says so and skips when unshare is not permitted.
    echo "== Rust: intent live against Cyclone DDS (cargo test --features live --test live) =="
    INTENT_LIVE_PYTHON="$VENV/bin/python" cargo test --features live --test live
else
    echo "== Python: no tests yet (python/tests/test_*.py), skipped =="
fi
