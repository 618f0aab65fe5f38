"""ringside: a physics-coupled two-fighter boxing environment.

- ``gymnasium.make("ringside/Boxing-v1", opponent="replay", ...)``: one external fighter (red) against an
  opponent, ``"replay"`` (the bundled capture) or ``"scripted"`` (the scripted boxer) (see
  :class:`ringside.gym_env.BoxingEnv`);
- ``gymnasium.make_vec("ringside/Boxing-v1", num_envs=N, vectorization_mode="vector_entry_point")``: the
  Rust vector env (:class:`ringside.vector.BoxingVectorEnv`), next-step autoreset;
- ``gymnasium.make("ringside/BoxingDynamic-v0", ...)`` (and ``make_vec``): the same task on the simulated
  body, physics ``"dynamic"`` (:mod:`ringside.dynamic`);
- ``ringside.parallel_env(...)``: PettingZoo parallel env with agents ``red`` and ``blue``.
"""

import os

import gymnasium
import torch  # noqa: F401  (loads libtorch, which the native module links for the reaction policy)

from ringside import _ringside
from ringside._ringside import BODY_STATE_DIM, OBS_CLIP, OBS_DIM, Env, VecEnv, __version__, assets_dir, numerics

# The bundled capture and models ship inside the package (ringside/assets); RINGSIDE_ASSETS, when set, wins.
_PACKAGE_ASSETS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "assets")
if os.path.isfile(os.path.join(_PACKAGE_ASSETS, "mocap", "Boxing_Toes.bvh")):
    _ringside.set_assets_dir(_PACKAGE_ASSETS)

#: The id to give ``gymnasium.make``/``make_vec`` in a process that may not have imported ringside (Ray
#: RLlib's env runners, SB3's subprocesses): Gymnasium imports the module before the ``:`` first.
ENV_ID = "ringside:ringside/Boxing-v1"
#: The same, for the task on the simulated body.
DYNAMIC_ENV_ID = "ringside:ringside/BoxingDynamic-v0"


def register():
    """Registers ``ringside/Boxing-v1`` and ``ringside/BoxingDynamic-v0`` with Gymnasium (done on import;
    call again after clearing the registry). Idempotent."""
    if "ringside/Boxing-v1" not in gymnasium.registry:
        gymnasium.register(
            id="ringside/Boxing-v1",
            entry_point="ringside.gym_env:BoxingEnv",
            vector_entry_point="ringside.vector:BoxingVectorEnv",
        )
    if "ringside/BoxingDynamic-v0" not in gymnasium.registry:
        gymnasium.register(
            id="ringside/BoxingDynamic-v0",
            entry_point="ringside.dynamic:BoxingDynamicEnv",
            vector_entry_point="ringside.dynamic:BoxingDynamicVectorEnv",
        )


register()


def parallel_env(**kwargs):
    """The PettingZoo parallel env (both fighters external); keyword arguments as ``BoxingEnv``'s."""
    from ringside.parallel import BoxingParallelEnv

    return BoxingParallelEnv(**kwargs)


__all__ = ["Env", "VecEnv", "OBS_DIM", "BODY_STATE_DIM", "OBS_CLIP", "ENV_ID", "DYNAMIC_ENV_ID", "assets_dir", "numerics", "parallel_env", "register", "__version__"]
