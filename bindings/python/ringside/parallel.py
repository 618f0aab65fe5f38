"""PettingZoo parallel env: both fighters are agents (``red``, ``blue``)."""

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ringside._common import (
    ReplayState,
    action_space,
    as_action,
    check_reset_options,
    default_frames_per_step,
    observation_space,
)
from ringside._ringside import Env

AGENTS = ["red", "blue"]


class BoxingParallelEnv(ParallelEnv):
    """Both fighters external. Keyword arguments as :class:`ringside.gym_env.BoxingEnv`'s (no opponent), plus
    ``max_cycles``: the bout is truncated after this many steps (default: ``max_frames`` frames, 1800).
    ``state()`` is both fighters' observations, red's then blue's (``state_space``)."""

    metadata = {"name": "ringside_boxing_v0", "render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, physics="resolve", action_mode="body", frames_per_step=None, max_frames=1800, max_cycles=None,
                 start_distance=1.2, tolerance=0.01, rewards=None, render_mode=None, models=None,
                 normalize_observations=True, rigid=True, blend_chunks=True, assist=None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}: expected None or 'rgb_array'")
        self._kwargs = dict(physics=physics, action_mode=action_mode, frames_per_step=frames_per_step,
                            max_frames=max_frames, max_cycles=max_cycles, start_distance=start_distance,
                            tolerance=tolerance, rewards=rewards, render_mode=render_mode, models=models,
                            normalize_observations=normalize_observations, rigid=rigid, blend_chunks=blend_chunks,
                            assist=assist)
        self.render_mode = render_mode
        frames_per_step = default_frames_per_step(action_mode, frames_per_step)
        if max_cycles is not None:
            if int(max_cycles) < 1:
                raise ValueError(f"max_cycles={max_cycles!r}: must be at least 1")
            max_frames = int(max_cycles) * frames_per_step
        self.max_cycles = -(-max_frames // frames_per_step)
        self._env = Env(red="external", blue="external", physics=physics, action_mode=action_mode,
                        frames_per_step=frames_per_step, max_frames=max_frames, start_distance=start_distance,
                        tolerance=tolerance, rewards=rewards, models=models,
                        normalize_observations=normalize_observations, rigid=rigid, blend_chunks=blend_chunks,
                        assist=assist)
        self.possible_agents = list(AGENTS)
        self.agents = []
        self._obs_space = observation_space(normalize_observations, self._env.obs_dim)
        self._act_space = action_space(self._env.action_dim)
        bound = self._obs_space.high[0]
        self.state_space = spaces.Box(-bound, bound, shape=(2 * self._env.obs_dim,), dtype=np.float32)
        self._rng = np.random.default_rng()
        self._obs = None
        self._replay = ReplayState()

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
            self._act_space.seed(seed)
        native_seed = int(self._rng.integers(0, 2**63 - 1))
        self._obs = self._env.reset(native_seed)
        self._replay.started(native_seed)
        self.agents = list(AGENTS)
        return {a: self._obs[i] for i, a in enumerate(AGENTS)}, {a: {} for a in AGENTS}

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("step() after the episode ended: call reset()")
        unknown = sorted(set(map(str, actions)) - set(AGENTS))
        if unknown:
            raise ValueError(f"actions for unknown agents {unknown} (agents: {AGENTS})")
        missing = [a for a in AGENTS if a not in actions]
        if missing:
            raise ValueError(f"actions missing for {missing}")
        red = as_action(actions["red"], self._act_space.shape, "red action")
        blue = as_action(actions["blue"], self._act_space.shape, "blue action")
        obs, rewards, terminated, truncated, infos = self._env.step(red, blue)
        self._replay.stepped((red, blue))
        self._obs = obs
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

    def set_assist(self, assist):
        """Changes both fighters' assist (physics "dynamic" only; body weights, 0 to 10) from the next frame on.
        A copy or pickle of the env takes the assist in force for its whole replay."""
        self._env.set_assist(float(assist))
        self._kwargs["assist"] = float(assist)

    def state(self):
        """Both observations, red's then blue's (float32, ``state_space``)."""
        if self._obs is None:
            raise RuntimeError("state() before reset()")
        return np.concatenate([self._obs[0], self._obs[1]]).astype(np.float32)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._env.render(320, 240)
        return None

    def __getstate__(self):
        return {"kwargs": self._kwargs, "rng": self._rng.bit_generator.state, "seed": self._replay.seed,
                "actions": list(self._replay.actions), "agents": list(self.agents)}

    def __setstate__(self, state):
        self.__init__(**state["kwargs"])
        if state["seed"] is not None:
            self._obs = self._env.reset(state["seed"])
            self._replay.started(state["seed"])
            for red, blue in state["actions"]:
                self._obs = self._env.step(red, blue)[0]
                self._replay.stepped((red, blue))
        self._rng.bit_generator.state = state["rng"]
        self.agents = state["agents"]
