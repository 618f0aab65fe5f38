#!/usr/bin/env bash
# Sets everything up and runs the main job on the bundled default: a 60-second bout through the coupled
# loop (physics resolve), written to out/bout.npz, with its summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
./target/release/ringside bout --out out/bout.npz
