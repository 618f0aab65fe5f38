#!/usr/bin/env bash
# Ray RLlib for examples/rllib_selfplay.py, beside the project's .venv (scripts/setup.sh first): Ray 2.61 and
# its dependencies go into .venv/rllib, put first on PYTHONPATH when running the example. Ray pins gymnasium
# 1.2.2 (the project pins 1.4.0; scripts/test.sh tests the env on both). Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv/bin/python ] || bash scripts/setup.sh
if ! PYTHONPATH=.venv/rllib .venv/bin/python -c 'import ray; assert ray.__version__ == "2.61.0"' 2>/dev/null; then
  .venv/bin/pip install -q --disable-pip-version-check --target .venv/rllib "ray[rllib]==2.61.0"
fi
PYTHONPATH=.venv/rllib .venv/bin/python -c 'import ray, gymnasium; print(f"setup_rllib: ray {ray.__version__}, gymnasium {gymnasium.__version__}")'
