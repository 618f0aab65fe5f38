"""What the Gymnasium, PettingZoo and vector layers share: spaces, argument checks and the pickling rule."""

import dataclasses
import math
import warnings

import numpy as np
from gymnasium import spaces

from ringside._ringside import OBS_CLIP

# Every action mode takes values in [-1, 1] (values beyond are clipped; docs/env.md lists each mode).
ACTION_BOUND = 1.0


def observation_space(normalize_observations, obs_dim):
    """``obs_dim`` numbers (the native env's ``obs_dim``: OBS_DIM, and BODY_STATE_DIM more in physics
    "dynamic"); normalised observations are clipped to ±OBS_CLIP, raw ones are unbounded."""
    bound = OBS_CLIP if normalize_observations else np.inf
    return spaces.Box(-bound, bound, shape=(obs_dim,), dtype=np.float32)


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


def default_frames_per_step(action_mode, frames_per_step):
    """Latent and residual actions cover one policy round (4 frames); the other modes default to 1."""
    if frames_per_step is not None:
        return frames_per_step
    return 4 if action_mode in ("latent", "residual") else 1


def episode_steps(max_frames, frames_per_step):
    """Steps in a bout that runs to truncation."""
    return math.ceil(max_frames / frames_per_step)


class ReplayState:
    """How a ringside env is pickled and deep-copied: a bout is fully determined by its seed and the actions
    since its reset (the same seed and actions give the same bout, bit for bit), so the copy is rebuilt from
    the constructor's arguments and replays them. Copies cost one replay of the bout so far; ``reset``
    clears the log."""

    def __init__(self):
        self.seed = None
        self.actions = []

    def started(self, seed):
        self.seed = seed
        self.actions = []

    def stepped(self, actions):
        self.actions.append(actions)


def with_max_episode_steps(spec, steps):
    """The registered spec, with ``max_episode_steps`` the bout length this instance truncates at (the env
    truncates itself: no TimeLimit wrapper is added)."""
    if spec is None or spec.max_episode_steps == steps:
        return spec
    return dataclasses.replace(spec, max_episode_steps=steps)
