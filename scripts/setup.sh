#!/usr/bin/env bash
# Sets up everything ringside needs on a fresh clone: the project's own .venv (PyTorch 2.13.0, whose
# libtorch the policy crate links, and the Python test dependencies) and a release build of the CLI.
# Idempotent: a second run only checks.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PY" -m venv .venv
fi
if ! .venv/bin/python -c 'import sys, torch; sys.exit(torch.__version__.split("+")[0] != "2.13.0")' 2>/dev/null; then
  echo "setup: installing torch==2.13.0 (large download, once)"
  .venv/bin/pip install -q --disable-pip-version-check torch==2.13.0
fi
.venv/bin/pip install -q --disable-pip-version-check -r requirements-dev.txt
# Ray RLlib pins gymnasium 1.2.2: the tests run a second time against it (put first on PYTHONPATH).
if [ ! -d .venv/gymnasium-1.2.2/gymnasium ]; then
  .venv/bin/pip install -q --disable-pip-version-check --no-deps --target .venv/gymnasium-1.2.2 gymnasium==1.2.2
fi

# MuJoCo for the physics cross-check: mujoco-rs links the library shipped in the PyPI wheel.
site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
mkdir -p .venv/mujoco-link
for name in libmujoco.so libmujoco.so.3.17.0; do ln -sf "$site/mujoco/libmujoco.so.3.17.0" ".venv/mujoco-link/$name"; done

echo "setup: building ringside and ringside-full (release)"
cargo build --release -q -p ringside -p ringside-full --features ringside/mujoco,ringside-full/mujoco

echo "setup: building the Python package into .venv (maturin)"
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" maturin develop --release -q -m bindings/Cargo.toml >/dev/null
