"""Gymnasium vector env backed by the Rust ``VecEnv`` (bouts stepped in parallel threads)."""

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ringside._common import action_space, as_action, check_reset_options, observation_space, seed_from
from ringside._ringside import VecEnv


class BoxingVectorEnv(VectorEnv):
    """``num_envs`` bouts of red (the agent) against ``opponent``; keyword arguments as ``BoxingEnv``'s,
    plus ``threads`` (0 = all cores). Autoreset: next step (declared in ``metadata["autoreset_mode"]``)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs=1, opponent="replay", physics="resolve", action_mode="pose", frames_per_step=None,
                 max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, threads=0, render_mode=None, models=None):
        self._env = VecEnv(num_envs, red="external", blue=opponent, physics=physics, action_mode=action_mode,
                           frames_per_step=frames_per_step, max_frames=max_frames, start_distance=start_distance,
                           tolerance=tolerance, rewards=rewards, models=models, threads=threads)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.single_observation_space = observation_space()
        self.single_action_space = action_space(self._env.action_dim)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._np_random = None

    def reset(self, *, seed=None, options=None):
        """``options`` must be None or empty (ringside takes none; anything else is a ValueError)."""
        check_reset_options(options)
        if seed is not None:
            self._np_random = np.random.default_rng(seed)
        elif self._np_random is None:
            self._np_random = np.random.default_rng()
        obs = self._env.reset(seed_from(self._np_random))
        return obs[:, 0], {}

    def step(self, actions):
        a = as_action(actions, self.action_space.shape, "actions")
        obs, rewards, terminated, truncated, hits = self._env.step(a.reshape(self.num_envs, 1, -1))
        info = {"hits_landed": hits[:, 0], "_hits_landed": np.ones(self.num_envs, dtype=bool),
                "hits_received": hits[:, 1], "_hits_received": np.ones(self.num_envs, dtype=bool)}
        return obs[:, 0], rewards[:, 0].astype(np.float64), terminated, truncated, info
