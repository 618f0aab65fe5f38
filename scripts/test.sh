#!/usr/bin/env bash
# Sets everything up and runs every test: the Rust workspace's tests, then the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test --workspace --release -q --features ringside/mujoco,ringside-full/mujoco 2>&1
.venv/bin/python -m pytest -q tests/python
