"""Shared fixtures: the `ringside` CLI binary, built once per test session with the same features as
scripts/setup.sh (so the build is a no-op after set-up), or taken from $RINGSIDE_BIN."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
FEATURES = "mujoco"


@pytest.fixture(scope="session")
def ringside_bin():
    if "RINGSIDE_BIN" in os.environ:
        return pathlib.Path(os.environ["RINGSIDE_BIN"])
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "ringside", "--features", FEATURES],
                   cwd=REPO, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "ringside"
