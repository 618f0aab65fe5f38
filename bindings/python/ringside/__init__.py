"""ringside: a physics-coupled two-fighter boxing environment.

- ``gymnasium.make("ringside/Boxing-v0", opponent="replay", ...)``: one external fighter (red) against an
  opponent, ``"replay"`` (the bundled capture) or ``"scripted"`` (the scripted boxer) (see
  :class:`ringside.gym_env.BoxingEnv`);
- ``gymnasium.make_vec("ringside/Boxing-v0", num_envs=N, vectorization_mode="vector_entry_point")``: the
  Rust vector env (:class:`ringside.vector.BoxingVectorEnv`), next-step autoreset;
- ``ringside.parallel_env(...)``: PettingZoo parallel env with agents ``red`` and ``blue``.
"""

import gymnasium
import torch  # noqa: F401  (loads libtorch, which the native module links for the reaction policy)

from ringside._ringside import OBS_CLIP, OBS_DIM, Env, VecEnv, __version__

gymnasium.register(
    id="ringside/Boxing-v0",
    entry_point="ringside.gym_env:BoxingEnv",
    vector_entry_point="ringside.vector:BoxingVectorEnv",
)


def parallel_env(**kwargs):
    """The PettingZoo parallel env (both fighters external); keyword arguments as ``BoxingEnv``'s."""
    from ringside.parallel import BoxingParallelEnv

    return BoxingParallelEnv(**kwargs)


__all__ = ["Env", "VecEnv", "OBS_DIM", "OBS_CLIP", "parallel_env", "__version__"]
