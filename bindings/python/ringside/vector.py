"""Gymnasium vector env backed by the Rust ``VecEnv`` (bouts stepped in parallel threads)."""

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ringside._common import (
    action_space,
    as_action,
    check_reset_options,
    default_frames_per_step,
    episode_steps,
    observation_space,
    seed_from,
)
from ringside._ringside import VecEnv


def vector_infos(native):
    """Gymnasium's vector info dict of the native env's last step: each reward term as ``reward_<term>``,
    ``hits_landed``, ``hits_received``, ``blocks``, ``frame`` and ``termination`` (each with its ``_`` mask,
    all true)."""
    raw = native.infos()
    n = raw["hits"].shape[0]
    info = {}
    for k, name in enumerate(native.reward_terms):
        info[f"reward_{name}"] = raw["reward_terms"][:, 0, k]
    info["hits_landed"] = raw["hits"][:, 0]
    info["hits_received"] = raw["hits"][:, 1]
    info["blocks"] = raw["blocks"][:, 0]
    info["frame"] = raw["frame"]
    info["termination"] = np.array(raw["termination"], dtype=object)
    for key in list(info):
        info["_" + key] = np.ones(n, dtype=bool)
    return info


class BoxingVectorEnv(VectorEnv):
    """``num_envs`` bouts of red (the agent) against ``opponent``; keyword arguments as ``BoxingEnv``'s,
    plus ``threads`` (0 = all cores) and ``policy_threads`` (libtorch threads of the batched policy
    predictions, default 1: more is faster with many policy fighters, but bouts then depend on the thread
    count). Autoreset: next step (declared in ``metadata["autoreset_mode"]``).
    ``render()`` (``render_mode="rgb_array"``) gives one image per bout."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, num_envs=1, opponent="replay", physics="resolve", action_mode="body", frames_per_step=None,
                 max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, threads=0, render_mode=None,
                 models=None, normalize_observations=True, rigid=True, blend_chunks=True, policy_threads=1, assist=None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}: expected None or 'rgb_array'")
        frames_per_step = default_frames_per_step(action_mode, frames_per_step)
        self._env = VecEnv(num_envs, red="external", blue=opponent, physics=physics, action_mode=action_mode,
                           frames_per_step=frames_per_step, max_frames=max_frames, start_distance=start_distance,
                           tolerance=tolerance, rewards=rewards, models=models, threads=threads,
                           normalize_observations=normalize_observations, rigid=rigid, blend_chunks=blend_chunks,
                           policy_threads=policy_threads, assist=assist)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.max_episode_steps = episode_steps(max_frames, frames_per_step)
        self.single_observation_space = observation_space(normalize_observations, self._env.obs_dim)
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
        obs, rewards, terminated, truncated = self._env.step(a.reshape(self.num_envs, 1, -1))
        return obs[:, 0], rewards[:, 0].astype(np.float64), terminated, truncated, vector_infos(self._env)

    def set_assist(self, assist):
        """Changes every bout's assist (physics "dynamic" only; body weights, 0 to 10) from the next frame on."""
        self._env.set_assist(float(assist))

    def render(self):
        if self.render_mode == "rgb_array":
            return tuple(self._env.render(i, 320, 240) for i in range(self.num_envs))
        return None
