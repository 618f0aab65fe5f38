"""Steps per second through Stable-Baselines3's VecEnv interface: ringside's adapter over the native vector
env (``ringside.sb3.BoxingSB3VecEnv``, bouts stepped in Rust threads) against SB3's ``DummyVecEnv`` of the
Gymnasium env (bouts stepped one after another in Python), the same bouts (body actions against the scripted
boxer, 4 frames a step), in alternating rounds; the best round of each.

    .venv/bin/python examples/bench_sb3.py [--n-envs 16] [--steps 300] [--threads 2]
"""

import argparse
import time

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

from ringside.gym_env import BoxingEnv
from ringside.sb3 import BoxingSB3VecEnv


def rate(venv, steps, rng):
    venv.reset()
    actions = rng.uniform(-1, 1, (steps, venv.num_envs) + venv.action_space.shape).astype(np.float32)
    start = time.perf_counter()
    for a in actions:
        venv.step(a)
    return steps * venv.num_envs / (time.perf_counter() - start)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n-envs", type=int, default=16)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args()
    kwargs = dict(opponent="scripted", frames_per_step=4, max_frames=1800)
    native = BoxingSB3VecEnv(n_envs=a.n_envs, threads=a.threads, **kwargs)
    dummy = DummyVecEnv([lambda: BoxingEnv(**kwargs) for _ in range(a.n_envs)])
    rng = np.random.default_rng(0)
    best = {"native": 0.0, "dummy": 0.0}
    for _ in range(a.rounds):
        best["native"] = max(best["native"], rate(native, a.steps, rng))
        best["dummy"] = max(best["dummy"], rate(dummy, a.steps, rng))
    print(f"SB3 VecEnv, {a.n_envs} bouts, body actions vs scripted, 4 frames a step, best of {a.rounds} rounds of "
          f"{a.steps} steps:")
    print(f"  ringside.sb3.BoxingSB3VecEnv ({a.threads} Rust threads): {best['native']:10,.0f} steps/s")
    print(f"  DummyVecEnv of BoxingEnv:                     {best['dummy']:10,.0f} steps/s")
    print(f"  ratio: {best['native'] / best['dummy']:.2f}x")


if __name__ == "__main__":
    main()
