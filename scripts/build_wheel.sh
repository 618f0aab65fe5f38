#!/usr/bin/env bash
# Builds the Python wheel with the bundled assets inside it (ringside/assets: the capture, its labels, the
# models), into DIR (default target/wheels). Usage: bash scripts/build_wheel.sh [DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(realpath -m "${1:-target/wheels}")
[ -x .venv/bin/python ] || bash scripts/setup.sh
# maturin packs what is in the package folder and skips symlinks, so the assets are copied in for the build
# and removed after it (an editable install finds them in the checkout instead).
staged=bindings/python/ringside/assets
rm -rf "$staged"
trap 'rm -rf "$staged"' EXIT
cp -r assets "$staged"
# auditwheel would copy libtorch (GBs) into the wheel: the wheel depends on the torch wheel instead and finds
# its libraries through an rpath to site-packages/torch/lib (bindings/build.rs).
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" \
  maturin build --release -q -m bindings/Cargo.toml --auditwheel skip --out "$out" >/dev/null 2>&1 || { echo "build_wheel: maturin build failed; rerun without -q to see why" >&2; exit 1; }
ls -t "$out"/ringside-*.whl | head -1
