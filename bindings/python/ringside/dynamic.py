"""``ringside/BoxingDynamic-v0``: the Gymnasium task on the simulated body (physics ``"dynamic"``).

A new id, as Gymnasium asks of a change of dynamics and reward (``ringside/Boxing-v1`` keeps its behaviour):

- the agent's actions are the PD targets of its own simulated body (every action mode: ``body`` targets
  its joints and root, ``residual`` and ``latent`` the reaction policy's poses, which the body then
  simulates), with the assist (``assist``, body weights, default 1) holding up what the legs cannot;
- observations are ``OBS_DIM + BODY_STATE_DIM`` long: the kinematic ones of the simulated pose and the body
  block (links' angular velocities, contact forces on the agent's own links, the soles' floor forces, the
  assist in use and the fall flag; docs/env.md);
- a knockdown is a fall as the dynamic mode defines it (docs/dynamic.md), 30 frames down in a row;
- a hit scores its impulse gated and capped (``hit_gate_ns`` 2 N·s, ``hit_cap_ns`` 10 N·s: SMPLOlympics'
  rule for punches), on the simulated bodies' poses.

``rewards`` given here are merged into these defaults (a ``rewards={"range": 0}`` keeps the gate and cap).
"""

from ringside.gym_env import BoxingEnv
from ringside.vector import BoxingVectorEnv

#: The reward settings the dynamic id adds to Boxing-v1's (docs/env.md's reward table).
DYNAMIC_REWARDS = {"hit_gate_ns": 2.0, "hit_cap_ns": 10.0}


def dynamic_kwargs(physics, rewards):
    if physics != "dynamic":
        raise ValueError(f"physics={physics!r}: ringside/BoxingDynamic-v0 is the simulated body; "
                         "ringside/Boxing-v1 takes the other physics modes")
    return dict(physics="dynamic", rewards={**DYNAMIC_REWARDS, **(rewards or {})})


class BoxingDynamicEnv(BoxingEnv):
    """:class:`ringside.gym_env.BoxingEnv` on the simulated body; keyword arguments as its own."""

    def __init__(self, opponent="scripted", physics="dynamic", rewards=None, **kwargs):
        super().__init__(opponent=opponent, **dynamic_kwargs(physics, rewards), **kwargs)


class BoxingDynamicVectorEnv(BoxingVectorEnv):
    """:class:`ringside.vector.BoxingVectorEnv` on the simulated body; keyword arguments as its own."""

    def __init__(self, num_envs=1, opponent="scripted", physics="dynamic", rewards=None, **kwargs):
        super().__init__(num_envs=num_envs, opponent=opponent, **dynamic_kwargs(physics, rewards), **kwargs)
