"""Shared fixtures: the `ringside` CLI binary, built once per test session with the same features as
scripts/setup.sh (so the build is a no-op after set-up), or taken from $RINGSIDE_BIN."""

import os
import pathlib

import pytest

from rust_examples import release_build

FEATURES = "mujoco"


@pytest.fixture(scope="session")
def ringside_bin():
    if "RINGSIDE_BIN" in os.environ:
        return pathlib.Path(os.environ["RINGSIDE_BIN"])
    return release_build("-p", "ringside", "--features", FEATURES) / "ringside"
