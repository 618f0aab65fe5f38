"""PettingZoo parallel env: both fighters are agents (``red``, ``blue``)."""

import functools

import numpy as np
from pettingzoo import ParallelEnv

from ringside._common import action_space, as_action, check_reset_options, observation_space
from ringside._ringside import Env

AGENTS = ["red", "blue"]


class BoxingParallelEnv(ParallelEnv):
    metadata = {"name": "ringside_boxing_v0", "render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, physics="resolve", action_mode="pose", frames_per_step=None, max_frames=1800,
                 start_distance=1.2, tolerance=0.01, rewards=None, render_mode=None, models=None):
        self.render_mode = render_mode
        self._env = Env(red="external", blue="external", physics=physics, action_mode=action_mode,
                        frames_per_step=frames_per_step, max_frames=max_frames, start_distance=start_distance,
                        tolerance=tolerance, rewards=rewards, models=models)
        self.possible_agents = list(AGENTS)
        self.agents = []
        self._obs_space = observation_space()
        self._act_space = action_space(self._env.action_dim)
        self._rng = np.random.default_rng()

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return self._obs_space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return self._act_space

    def reset(self, seed=None, options=None):
        """``options``: ringside takes none; any given are ignored with a ``UserWarning`` (PettingZoo's API test
        requires an env to accept them)."""
        check_reset_options(options, strict=False)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            for agent in AGENTS:
                self._act_space.seed(seed)
        obs = self._env.reset(int(self._rng.integers(0, 2**63 - 1)))
        self.agents = list(AGENTS)
        return {a: obs[i] for i, a in enumerate(AGENTS)}, {a: {} for a in AGENTS}

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        missing = [a for a in AGENTS if a not in actions]
        if missing:
            raise ValueError(f"actions missing for {missing}")
        red = as_action(actions["red"], self._act_space.shape, "red action")
        blue = as_action(actions["blue"], self._act_space.shape, "blue action")
        obs, rewards, terminated, truncated, infos = self._env.step(red, blue)
        out = (
            {a: obs[i] for i, a in enumerate(AGENTS)},
            {a: float(rewards[i]) for i, a in enumerate(AGENTS)},
            {a: terminated for a in AGENTS},
            {a: truncated for a in AGENTS},
            {a: infos[i] for i, a in enumerate(AGENTS)},
        )
        if terminated or truncated:
            self.agents = []
        return out

    def state(self):
        raise NotImplementedError("no global state beyond the two observations yet")

    def render(self):
        if self.render_mode == "rgb_array":
            return self._env.render(320, 240)
        return None
