"""Gymnasium single-agent env: the red fighter is the agent, blue the chosen opponent."""

import gymnasium
import numpy as np

from ringside._common import (
    ReplayState,
    action_space,
    as_action,
    check_reset_options,
    default_frames_per_step,
    episode_steps,
    observation_space,
    seed_from,
    with_max_episode_steps,
)
from ringside._ringside import Env


class BoxingEnv(gymnasium.Env):
    """One bout of ringside: red (the agent) against ``opponent``.

    Keyword arguments:

    - ``opponent``: ``"replay"`` (the default: the bundled real capture, replayed from a seeded start frame;
      it does not react), ``"scripted"`` (the scripted boxer: a seeded style reacting to the agent's
      corrected pose), ``"policy"`` (the bundled reaction policy); ``"external"`` is for the PettingZoo env.
    - ``action_mode``, every mode in [-1, 1] (values beyond are clipped):

      - ``"body"`` (default): 66 numbers per step, the agent's own body: forward and sideways speed, turn
        rate, and per joint a bounded rotation from its starting guard, reached at joint speed limits; the
        body stays whole and on its feet whatever the action;
      - ``"pose"``: the next frames' agent features (Eq. 2), 256 numbers a frame, 1 = 3 standard deviations;
        the pose is projected onto the fighter's skeleton;
      - ``"latent"``: one motion latent per policy round (128 numbers, 1 = 3 codebook spreads), decoded into
        the next 4 frames by the default policy's online decoder;
      - ``"residual"``: one latent offset per round (128 numbers, 1 = 2 spreads) added to the default
        policy's own sample: a zero action is the policy itself;
      - ``"sparse"``: head and hands targets for the sparse-control model, 27 numbers a frame.

    - ``frames_per_step`` (1 or 4; default 4 for latent and residual, which need it, and 1 otherwise),
      ``max_frames`` (truncation, default 1800 = 60 s at 30 fps), ``physics`` ("resolve", "dynamic", "detect", "off"),
      ``start_distance`` (m), ``tolerance`` (m), ``assist`` (physics "dynamic" only: the cap of the residual
      root force that helps a simulated body stand, in body weights; default 1, 0 is pure physics).
    - ``rewards``: weights by term (hit_landed, hit_received, penetration, out_of_ring, facing_away,
      knockdown, ring_out, range, glove_speed, guard; docs/env.md's reward table); each weighted term is in
      ``info`` as ``reward_<term>``.
    - ``normalize_observations`` (default True: standardised by the bundled statistics and clipped to ±10;
      ``raw_observation()`` gives the raw values either way), ``rigid`` (default True: every pose projected
      onto the fighter's skeleton; False is the paper's reconstruction), ``blend_chunks`` (default True: a
      policy-driven fighter enters each 4-frame prediction on the velocity it had, the gap faded out over the
      chunk; False plays the predictions as they are), ``feedback`` (physics "dynamic", a policy opponent:
      "contact", the default, shows its history its target moved by what the contacts did to its body;
      "body" shows it the simulated pose itself; docs/dynamic.md).
    - ``render_mode`` (None or "rgb_array"), ``record`` (keep frames for ``save_bout``), ``record_targets``
      (with ``record``, ``save_bout`` also writes what each controller proposed on every frame:
      ``target_positions``, ``target_rotations``), ``models`` (``{"policy": DIR, "sparse": DIR}``; default the
      bundled ones).

    Pickling and ``copy.deepcopy`` rebuild the env from these arguments and replay the bout so far (see
    :class:`ringside._common.ReplayState`).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, opponent="replay", physics="resolve", action_mode="body", frames_per_step=None,
                 max_frames=1800, start_distance=1.2, tolerance=0.01, rewards=None, render_mode=None,
                 record=False, models=None, normalize_observations=True, rigid=True, blend_chunks=True, assist=None,
                 record_targets=False, feedback="contact"):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}: expected None or 'rgb_array'")
        self._kwargs = dict(opponent=opponent, physics=physics, action_mode=action_mode,
                            frames_per_step=frames_per_step, max_frames=max_frames, start_distance=start_distance,
                            tolerance=tolerance, rewards=rewards, render_mode=render_mode, record=record,
                            models=models, normalize_observations=normalize_observations, rigid=rigid, blend_chunks=blend_chunks,
                            assist=assist, record_targets=record_targets, feedback=feedback)
        self.render_mode = render_mode
        frames_per_step = default_frames_per_step(action_mode, frames_per_step)
        self._env = Env(red="external", blue=opponent, physics=physics, action_mode=action_mode,
                        frames_per_step=frames_per_step, max_frames=max_frames, start_distance=start_distance,
                        tolerance=tolerance, rewards=rewards, models=models, record=record,
                        normalize_observations=normalize_observations, rigid=rigid, blend_chunks=blend_chunks,
                        assist=assist, record_targets=record_targets, feedback=feedback)
        self.max_episode_steps = episode_steps(max_frames, frames_per_step)
        self.observation_space = observation_space(normalize_observations, self._env.obs_dim)
        self.action_space = action_space(self._env.action_dim)
        self._replay = ReplayState()
        self._spec = None

    @property
    def spec(self):
        return self._spec

    @spec.setter
    def spec(self, value):
        self._spec = with_max_episode_steps(value, self.max_episode_steps)

    def reset(self, *, seed=None, options=None):
        """``options`` must be None or empty (ringside takes none; anything else is a ValueError)."""
        check_reset_options(options)
        super().reset(seed=seed)
        native_seed = seed_from(self.np_random)
        obs = self._env.reset(native_seed)
        self._replay.started(native_seed)
        return obs[0], {}

    def step(self, action):
        a = as_action(action, self.action_space.shape)
        obs, rewards, terminated, truncated, infos = self._env.step(a, None)
        self._replay.stepped(a)
        return obs[0], float(rewards[0]), terminated, truncated, infos[0]

    def set_assist(self, assist):
        """Changes the assist (physics "dynamic" only; body weights, 0 to 10) from the next frame on: a
        curriculum anneals it. A copy or pickle of the env takes the assist in force for its whole replay."""
        self._env.set_assist(float(assist))
        self._kwargs["assist"] = float(assist)

    def raw_observation(self):
        """The agent's current observation before normalisation (metres, m/s, counts)."""
        return self._env.raw_observations()[0]

    def render(self):
        if self.render_mode == "rgb_array":
            return self._env.render(320, 240)
        return None

    def save_bout(self, path):
        """Writes the bout so far (built with ``record=True``) as a bout .npz."""
        self._env.save_bout(str(path))

    def __getstate__(self):
        rng = None if self._np_random is None else self._np_random.bit_generator.state
        return {"kwargs": self._kwargs, "rng": rng, "seed": self._replay.seed,
                "actions": list(self._replay.actions), "spec": self._spec}

    def __setstate__(self, state):
        self.__init__(**state["kwargs"])
        self._spec = state["spec"]
        if state["rng"] is not None:
            self._np_random = np.random.Generator(np.random.PCG64())
            self._np_random.bit_generator.state = state["rng"]
        if state["seed"] is not None:
            self._env.reset(state["seed"])
            self._replay.started(state["seed"])
            for a in state["actions"]:
                self._env.step(a, None)
                self._replay.stepped(a)
