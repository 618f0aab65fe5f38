"""The Rust example binaries the Python tests drive (volume_cases, parity_dump, policy_cli).

Each is built once per test session with the whole workspace's feature set, the one `cargo test --workspace
--release --features ...` of scripts/test.sh uses: after that run the build is a no-op, while a narrower
`cargo run -p CRATE` would unify features differently and rebuild the crate's whole dependency tree. A stale
binary is never used: cargo rebuilds it when a source changed.
"""

import os
import pathlib
import subprocess

REPO = pathlib.Path(__file__).resolve().parents[2]
WORKSPACE_FEATURES = "ringside/mujoco,ringside-full/mujoco"
_built = {}


def example(name: str) -> pathlib.Path:
    """Path of the release build of the workspace example `name`, built first if needed."""
    if name not in _built:
        cmd = ["cargo", "build", "--release", "-q", "--workspace", "--features", WORKSPACE_FEATURES, "--example", name]
        proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
        assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stderr}"
        target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
        _built[name] = target / "release" / "examples" / name
    return _built[name]
