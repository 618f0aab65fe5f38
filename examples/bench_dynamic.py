"""The task on the simulated body (``ringside/BoxingDynamic-v0``): how an agent stands, and what it costs.

    .venv/bin/python examples/bench_dynamic.py [--bouts 8] [--threads 2] [--json OUT.json]

Prints, against the scripted boxer:

- standing: under uniform random ``body`` actions (one frame a step) at the default assist, how many of
  ``--bouts`` bouts of 1 000 steps end with the agent down, and the mean frame it went down at; with a zero
  action, at the default assist and without it (assist 0), the same;
- throughput from Python, frames per second of the native ``VecEnv`` and of the SB3 ``VecEnv`` adapter
  (16 bouts, body actions, 4 frames a step) in physics ``dynamic``, beside the same bouts in the
  kinematic default (``resolve``), measured in alternating rounds in one process.
"""

import argparse
import json
import time

import numpy as np

import ringside
from ringside.dynamic import DYNAMIC_REWARDS


def standing(action, assist, bouts, steps=1000, seed=0):
    """Bouts (of ``steps`` one-frame steps) the agent ends down, and the frame each went down at."""
    rng = np.random.default_rng(seed)
    downs = []
    for b in range(bouts):
        env = ringside.Env(red="external", blue="scripted", physics="dynamic", frames_per_step=1,
                           max_frames=steps, assist=assist, rewards=DYNAMIC_REWARDS)
        env.reset(1_000 + b)
        for t in range(steps):
            a = rng.uniform(-1, 1, env.action_dim).astype(np.float32) if action == "random" else np.zeros(env.action_dim, np.float32)
            _, _, terminated, truncated, infos = env.step(a, None)
            if terminated or truncated:
                if terminated and infos[0]["reward_knockdown"] < 0:
                    downs.append(t + 1)
                break
    return downs


def fps(kind, physics, bouts, threads, steps, rounds):
    """Frames per second of ``kind`` ("native" or "sb3") over ``bouts`` bouts, the best of ``rounds``."""
    kw = dict(opponent="scripted", physics=physics, action_mode="body", frames_per_step=4, max_frames=1800, threads=threads)
    if physics == "dynamic":
        kw["rewards"] = dict(DYNAMIC_REWARDS)
    if kind == "sb3":
        from ringside.sb3 import BoxingSB3VecEnv

        env = BoxingSB3VecEnv(n_envs=bouts, seed=0, **kw)
        env.reset()
        a = np.zeros((bouts, env.action_space.shape[0]), np.float32)
        step = lambda: env.step(a)  # noqa: E731
    else:
        kw.pop("opponent")
        env = ringside.VecEnv(bouts, red="external", blue="scripted", **kw)
        env.reset(0)
        a = np.zeros((bouts, 1, env.action_dim), np.float32)
        step = lambda: env.step(a)  # noqa: E731
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(steps):
            step()
        best = min(best, (time.perf_counter() - t) / steps)
    return bouts * 4 / best


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bouts", type=int, default=8)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--json", default=None)
    args = p.parse_args()
    out = {"standing": {}, "fps": {}}
    for action, assist in (("random", None), ("zero", None), ("zero", 0.0)):
        downs = standing(action, assist, args.bouts)
        name = f"{action} body actions, assist {'default (1)' if assist is None else assist}"
        out["standing"][name] = {"bouts": args.bouts, "down": len(downs), "frames_to_down": downs}
        when = f", down at frame {np.mean(downs):.0f} on average ({min(downs)}-{max(downs)})" if downs else ""
        print(f"standing, {name}: {len(downs)} of {args.bouts} bouts of 1000 steps end with the agent down{when}", flush=True)
    for kind in ("native", "sb3"):
        rows = {}
        for _ in range(2):  # alternating rounds: the machine's noise hits both physics
            for physics in ("resolve", "dynamic"):
                rows[physics] = max(rows.get(physics, 0.0), fps(kind, physics, 16, args.threads, 40, 2))
        out["fps"][kind] = rows
        print(f"throughput, {kind} VecEnv from Python, 16 bouts vs scripted, body actions, {args.threads} threads: "
              f"dynamic {rows['dynamic']:,.0f} frames/s, resolve {rows['resolve']:,.0f} frames/s "
              f"(dynamic/resolve {rows['dynamic'] / rows['resolve']:.3f})", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
