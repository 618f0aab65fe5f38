"""What the Gymnasium, PettingZoo and vector layers share: spaces and argument checks."""

import warnings

import numpy as np
from gymnasium import spaces

from ringside._ringside import OBS_DIM

# Pose actions are normalised agent features (Eq. 2): within a few standard deviations of the data.
ACTION_BOUND = 5.0


def observation_space():
    return spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)


def action_space(action_dim):
    return spaces.Box(-ACTION_BOUND, ACTION_BOUND, shape=(action_dim,), dtype=np.float32)


def as_action(action, shape, what="action"):
    """A float32 array of `shape`, or a clear error (wrong shape or dtype, NaN or inf)."""
    a = np.asarray(action)
    if a.dtype.kind not in "fiu":
        raise TypeError(f"{what}: expected a float array, got dtype {a.dtype}")
    if a.shape != tuple(shape):
        raise ValueError(f"{what}: expected shape {tuple(shape)}, got {a.shape}")
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: NaN or inf values are rejected")
    return a


def check_reset_options(options, strict=True):
    """``reset(options=...)`` takes no options yet: ``None`` or an empty dict. Anything else is a ValueError
    (``strict``) or, where the API's own test requires an env to accept options (PettingZoo's
    ``parallel_api_test`` passes ``{"options": 1}``), a ``UserWarning`` saying they are ignored: never
    silently ignored."""
    if options is None:
        return
    if not isinstance(options, dict):
        raise TypeError(f"reset options: expected a dict or None, got {type(options).__name__}")
    if not options:
        return
    message = f"reset options: ringside takes none, got {sorted(map(str, options))}"
    if strict:
        raise ValueError(message)
    warnings.warn(message + " (ignored)", UserWarning, stacklevel=3)


def seed_from(rng):
    """A 63-bit seed drawn from a numpy Generator (so unseeded resets follow the seeded sequence)."""
    return int(rng.integers(0, 2**63 - 1))
