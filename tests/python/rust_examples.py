"""The Rust binaries the Python tests drive: the examples (volume_cases, parity_dump, policy_cli) and, through
conftest.py, the `ringside` CLI.

Each example is built once per test session with the whole workspace's feature set, the one `cargo test
--workspace --release --features ...` of scripts/test.sh uses (the CLI with scripts/setup.sh's): after those
the build is a no-op, while a narrower `cargo run -p CRATE` would unify features differently and rebuild the
crate's whole dependency tree. A stale binary is never used: cargo rebuilds it when a source changed.
"""

import os
import pathlib
import subprocess

REPO = pathlib.Path(__file__).resolve().parents[2]
WORKSPACE_FEATURES = "ringside/mujoco,ringside-full/mujoco"
_built = {}


def release_build(*args: str) -> pathlib.Path:
    """`cargo build --release -q ARGS` in the checkout; returns the release folder the artifacts are in."""
    cmd = ["cargo", "build", "--release", "-q", *args]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stderr}"
    return pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / "release"


def example(name: str) -> pathlib.Path:
    """Path of the release build of the workspace example `name`, built first if needed."""
    if name not in _built:
        _built[name] = release_build("--workspace", "--features", WORKSPACE_FEATURES, "--example", name) / "examples" / name
    return _built[name]
