#!/usr/bin/env bash
# Sets everything up and runs the main job on the bundled default: inspect the bundled real capture and
# report its motion quality.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
./target/release/ringside inspect assets/mocap/Boxing_Toes.bvh
./target/release/ringside report assets/mocap/Boxing_Toes.bvh
