"""Gymnasium single-agent env: the red fighter is the agent, blue the chosen opponent."""

import gymnasium
import numpy as np

from ringside._common import action_space, as_action, check_reset_options, observation_space, seed_from
from ringside._ringside import Env


class BoxingEnv(gymnasium.Env):
    """One bout of ringside: red (the agent) against ``opponent``.

    Keyword arguments: ``opponent`` ("replay": the bundled capture; "scripted": the scripted boxer, a seeded
    style reacting to the agent's corrected pose; "policy": the bundled reaction policy; "external" is for
    the PettingZoo env), ``physics`` ("resolve", "detect", "off"), ``action_mode``:

    - ``"pose"``: the next frames' normalised agent features (Eq. 2), 256 numbers a frame;
    - ``"latent"``: one motion latent per policy round (128 numbers, in units of the codebook's mean and
      spread), decoded into the next 4 frames by the default policy's online decoder;
    - ``"residual"``: one latent offset per round (128 numbers, in codebook spreads) added to the default
      policy's own sample: a zero action is the policy itself;
    - ``"sparse"``: head and hands targets for the sparse-control model, 27 numbers a frame (normalised with
      its ``ctrl_info`` statistics; the target of 4 frames ahead in the fighter's current root frame).

    ``frames_per_step`` (1 or 4; default 4 for latent and residual, which need it, and 1 otherwise),
    ``max_frames`` (truncation, default 1800 = 60 s at 30 fps), ``start_distance`` (m),
    ``tolerance`` (m), ``rewards`` (weights: hit_landed, hit_received, penetration, out_of_ring,
    facing_away), ``render_mode`` (None or "rgb_array"), ``record`` (keep frames for ``save_bout``),
    ``models`` (model directories: ``{"policy": DIR, "sparse": DIR}``; default the bundled ones).
    Each reward term is also in ``info`` as ``reward_<term>``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, opponent="replay", physics="resolve", action_mode="pose", frames_per_step=None,
                 max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, render_mode=None,
                 record=False, models=None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self._env = Env(red="external", blue=opponent, physics=physics, action_mode=action_mode,
                        frames_per_step=frames_per_step, max_frames=max_frames, start_distance=start_distance,
                        tolerance=tolerance, rewards=rewards, models=models, record=record)
        self.observation_space = observation_space()
        self.action_space = action_space(self._env.action_dim)

    def reset(self, *, seed=None, options=None):
        """``options`` must be None or empty (ringside takes none; anything else is a ValueError)."""
        check_reset_options(options)
        super().reset(seed=seed)
        obs = self._env.reset(seed_from(self.np_random))
        return obs[0], {}

    def step(self, action):
        a = as_action(action, self.action_space.shape)
        obs, rewards, terminated, truncated, infos = self._env.step(a, None)
        return obs[0], float(rewards[0]), terminated, truncated, infos[0]

    def render(self):
        if self.render_mode == "rgb_array":
            return self._env.render(320, 240)
        return None

    def save_bout(self, path):
        """Writes the bout so far (built with ``record=True``) as a bout .npz."""
        self._env.save_bout(str(path))
