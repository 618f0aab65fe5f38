"""A Stable-Baselines3 ``VecEnv`` over the native vector env: ``n_envs`` bouts stepped in Rust threads, the
agent red against ``opponent``, with SB3's conventions (same-step autoreset: a finished bout's last
observation is in ``infos[i]["terminal_observation"]`` and the returned one is the next bout's first;
``infos[i]["TimeLimit.truncated"]`` marks a truncation). Keyword arguments as
:class:`ringside.vector.BoxingVectorEnv`'s. Requires ``stable-baselines3``."""

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env.base_vec_env import VecEnv as Sb3VecEnv

from ringside._common import as_action, default_frames_per_step, action_space, observation_space
from ringside._ringside import VecEnv


class BoxingSB3VecEnv(Sb3VecEnv):
    def __init__(self, n_envs=8, opponent="scripted", threads=0, seed=0, render_mode=None, **kwargs):
        kwargs["frames_per_step"] = default_frames_per_step(kwargs.get("action_mode", "body"), kwargs.get("frames_per_step"))
        self._native = VecEnv(n_envs, red="external", blue=opponent, threads=threads, **kwargs)
        super().__init__(n_envs, observation_space(kwargs.get("normalize_observations", True), self._native.obs_dim),
                         action_space(self._native.action_dim))
        self.render_mode = render_mode
        self._seed = seed
        self._actions = None
        self._names = self._native.reward_terms

    def reset(self):
        obs = self._native.reset(self._seed)
        self._seed += self.num_envs
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs[:, 0].copy()

    def step_async(self, actions):
        self._actions = as_action(actions, (self.num_envs,) + self.action_space.shape, "actions")

    def step_wait(self):
        obs, rewards, terminated, truncated = self._native.step(self._actions.reshape(self.num_envs, 1, -1))
        raw = self._native.infos()
        obs = obs[:, 0].copy()
        dones = terminated | truncated
        infos = []
        for i in range(self.num_envs):
            info = {f"reward_{n}": float(raw["reward_terms"][i, 0, k]) for k, n in enumerate(self._names)}
            info["hits_landed"] = int(raw["hits"][i, 0])
            info["hits_received"] = int(raw["hits"][i, 1])
            info["termination"] = raw["termination"][i]
            if dones[i]:
                info["terminal_observation"] = obs[i].copy()
                info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos.append(info)
        if dones.any():
            done, fresh = self._native.reset_ended()
            for i in done:
                obs[i] = fresh[i, 0]
        return obs, rewards[:, 0].astype(np.float32), dones, infos

    def seed(self, seed=None):
        if seed is not None:
            self._seed = int(seed)
        return [None if seed is None else int(seed) + i for i in range(self.num_envs)]

    def set_assist(self, assist):
        """Changes every bout's assist (physics "dynamic" only; body weights, 0 to 10) from the next frame on."""
        self._native.set_assist(float(assist))

    def close(self):
        pass

    def render(self, mode=None):
        return self._native.render(0, 320, 240)

    def get_images(self):
        return [self._native.render(i, 320, 240) for i in range(self.num_envs)]

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name, None) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError(f"env_method({method_name!r}): the bouts live in Rust and have no Python methods")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._get_indices(indices)]


def assist_at(progress, start=1.0, end=0.0, until=0.8):
    """A linear assist schedule: ``start`` body weights at the beginning of training, ``end`` once
    ``progress`` (the share of training done, 0 to 1) reaches ``until``, held after."""
    if until <= 0:
        return end
    return start + (end - start) * min(max(progress, 0.0), until) / until


class AssistSchedule(BaseCallback):
    """An SB3 callback that anneals a physics "dynamic" env's assist along :func:`assist_at` (at every
    rollout's start), so an agent learns to stand with less and less help. Works on
    :class:`BoxingSB3VecEnv` and any SB3 wrapper of it (``VecMonitor``, ``VecNormalize``)."""

    def __init__(self, total_timesteps, start=1.0, end=0.0, until=0.8):
        super().__init__()
        self.total, self.start, self.end, self.until = total_timesteps, start, end, until
        self.assist = start

    def _on_rollout_start(self):
        self.assist = assist_at(self.num_timesteps / max(self.total, 1), self.start, self.end, self.until)
        self.training_env.unwrapped.set_assist(self.assist)

    def _on_step(self):
        return True
