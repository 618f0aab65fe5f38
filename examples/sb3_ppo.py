"""Stable-Baselines3 PPO for the red fighter against the scripted boxer, measured against honest baselines.

The agent trains on the native vector env through ``ringside.sb3.BoxingSB3VecEnv`` (bouts stepped in Rust
threads), in the ``body`` action mode (its own joints and root, the default) or the ``residual`` mode (an
offset to the bundled reaction policy's own latent: a zero action is the policy). After training, the
trained policy (its mean action) and the baselines play the same evaluation bouts (the same seeds, none of
them seen in training):

- ``zero``: a zero action (body: the starting guard, held; residual: the untrained reaction policy itself);
- ``noise``: Gaussian actions at the spread the trained policy itself explores with (its final ``log_std``),
  around zero.

It prints and writes (``--out``) the return, hits landed and hits taken per bout of each, and a learning
curve (PNG) of the training episodes' return and hits.

    .venv/bin/python examples/sb3_ppo.py --timesteps 600000 --out runs/body       # a shorter run (docs/rl-baselines.md has the 3 M one)
    .venv/bin/python examples/sb3_ppo.py --action-mode residual --timesteps 60000 --out runs/residual
    .venv/bin/python examples/sb3_ppo.py --smoke                                   # the tests' smoke run
    .venv/bin/python examples/sb3_ppo.py --physics dynamic --timesteps 400000 --out runs/dynamic
    .venv/bin/python examples/sb3_ppo.py --physics dynamic --anneal-assist 1,0,0.8 --out runs/dynamic_anneal

With ``--physics dynamic`` the task is ``ringside/BoxingDynamic-v0``'s (the simulated body, its observations
and its gated, capped hits); ``--anneal-assist START,END,UNTIL`` anneals the assist linearly from START to
END body weights over the first UNTIL share of training (``ringside.sb3.AssistSchedule``), and the
evaluation then runs at END. Falls per bout (the agent's own knockdowns) are counted beside the hits.
"""

import argparse
import json
import os
import time

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor

from ringside.dynamic import DYNAMIC_REWARDS
from ringside.sb3 import AssistSchedule, BoxingSB3VecEnv

EVAL_SEED = 1_000_000


class Curve(BaseCallback):
    """The mean return and hits landed of the training episodes that ended in each rollout."""

    def __init__(self, anneal=None):
        super().__init__()
        self.anneal = anneal
        self.rows = []
        self._returns, self._hits, self._ep_hits = [], [], None
        self._start = time.time()

    def _on_training_start(self):
        self._ep_hits = np.zeros(self.training_env.num_envs)

    def _on_step(self):
        for i, info in enumerate(self.locals["infos"]):
            self._ep_hits[i] += info.get("hits_landed", 0)
            if "episode" in info:
                self._returns.append(info["episode"]["r"])
                self._hits.append(self._ep_hits[i])
                self._ep_hits[i] = 0
        return True

    def _on_rollout_end(self):
        if self._returns:
            self.rows.append({"timesteps": int(self.num_timesteps), "seconds": round(time.time() - self._start, 1),
                              "episodes": len(self._returns), "return": float(np.mean(self._returns)),
                              "hits_landed": float(np.mean(self._hits))})
            if self.anneal is not None:
                self.rows[-1]["assist"] = self.anneal.assist
            print(f"  {self.num_timesteps:>8} steps  {self.rows[-1]['seconds']:>7.0f} s  return {self.rows[-1]['return']:8.2f}"
                  f"  hits landed {self.rows[-1]['hits_landed']:.2f}  ({len(self._returns)} bouts)"
                  + (f"  assist {self.anneal.assist:.2f}" if self.anneal is not None else ""), flush=True)
            self._returns, self._hits = [], []


def evaluate(act, bouts, env_kwargs):
    """Plays one bout on each of the seeds EVAL_SEED .. EVAL_SEED + bouts - 1; mean return, hits landed and
    hits taken per bout."""
    env = BoxingSB3VecEnv(n_envs=bouts, seed=EVAL_SEED, **env_kwargs)
    obs = env.reset()
    ret, landed, taken, steps = np.zeros(bouts), np.zeros(bouts), np.zeros(bouts), np.zeros(bouts)
    fell, floored = np.zeros(bouts), np.zeros(bouts)
    ends = [""] * bouts
    running = np.ones(bouts, dtype=bool)
    while running.any():
        obs, rew, done, infos = env.step(act(obs))
        ret += np.where(running, rew, 0.0)
        landed += np.where(running, [i["hits_landed"] for i in infos], 0)
        taken += np.where(running, [i["hits_received"] for i in infos], 0)
        steps += running
        for i in np.flatnonzero(running & done):
            ends[i] = infos[i]["termination"] or "truncated"
            # A knockdown costs the fighter who is down and pays the other (docs/env.md).
            fell[i] = infos[i]["reward_knockdown"] < 0
            floored[i] = infos[i]["reward_knockdown"] > 0
        running &= ~done
    return {"return": float(ret.mean()), "return_std": float(ret.std()), "hits_landed": float(landed.mean()),
            "hits_taken": float(taken.mean()), "frames": float(steps.mean() * env_kwargs["frames_per_step"]),
            "falls": float(fell.mean()), "opponent_falls": float(floored.mean()),
            "ends": {e: ends.count(e) for e in sorted(set(ends))}, "bouts": bouts}


def plot(rows, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [r["timesteps"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    ax.plot(t, [r["return"] for r in rows], color="tab:red", label="return per bout")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("return per bout", color="tab:red")
    ax2 = ax.twinx()
    ax2.plot(t, [r["hits_landed"] for r in rows], color="tab:blue", label="hits landed per bout")
    ax2.set_ylabel("hits landed per bout", color="tab:blue")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--action-mode", default="body", choices=["body", "residual"])
    p.add_argument("--timesteps", type=int, default=600_000)
    p.add_argument("--n-envs", type=int, default=16)
    p.add_argument("--threads", type=int, default=1, help="Rust threads stepping the bouts (0 = all cores)")
    p.add_argument("--max-frames", type=int, default=1800)
    p.add_argument("--eval-bouts", type=int, default=16)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="folder for figures.json, curve.png and the model")
    p.add_argument("--physics", default="resolve", choices=["resolve", "dynamic"])
    p.add_argument("--anneal-assist", default=None, metavar="START,END,UNTIL",
                   help="physics dynamic: anneal the assist from START to END body weights over the first UNTIL share of training")
    p.add_argument("--smoke", action="store_true", help="a few hundred steps, to check that it runs")
    args = p.parse_args()
    if args.smoke:
        args.timesteps, args.n_envs, args.max_frames, args.eval_bouts = 512, 4, 120, 2
    torch.set_num_threads(1)
    env_kwargs = dict(opponent="scripted", action_mode=args.action_mode, frames_per_step=4,
                      max_frames=args.max_frames, threads=args.threads)
    callbacks, anneal = [], None
    if args.physics == "dynamic":
        env_kwargs.update(physics="dynamic", rewards=dict(DYNAMIC_REWARDS))
        if args.anneal_assist:
            start, end, until = (float(x) for x in args.anneal_assist.split(","))
            anneal = AssistSchedule(args.timesteps, start, end, until)
            callbacks.append(anneal)
            env_kwargs["assist"] = start
    elif args.anneal_assist:
        p.error("--anneal-assist needs --physics dynamic")
    env = VecMonitor(BoxingSB3VecEnv(n_envs=args.n_envs, seed=args.seed * 100_000, **env_kwargs))
    n_steps = 64 if args.smoke else 256
    model = PPO("MlpPolicy", env, n_steps=n_steps, batch_size=min(1024, n_steps * args.n_envs), n_epochs=5,
                learning_rate=3e-4, gamma=0.99, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0,
                policy_kwargs=dict(net_arch=[256, 256], log_std_init=-1.0), seed=args.seed, device="cpu", verbose=0)
    curve = Curve(anneal)
    print(f"PPO, {args.action_mode} actions, physics {args.physics}, against the scripted boxer: {args.timesteps} steps on {args.n_envs} bouts",
          flush=True)
    start = time.time()
    model.learn(total_timesteps=args.timesteps, callback=[curve] + callbacks)
    if anneal is not None:
        env_kwargs["assist"] = anneal.end
    train_s = time.time() - start
    sigma = float(model.policy.log_std.exp().mean().item())
    rng = np.random.default_rng(args.seed + 1)
    dim = env.action_space.shape[0]
    policies = {
        "trained (mean action)": lambda o: model.predict(o, deterministic=True)[0],
        "zero action" + (" (the untrained reaction policy)" if args.action_mode == "residual" else " (guard held)"):
            lambda o: np.zeros((o.shape[0], dim), dtype=np.float32),
        f"Gaussian noise, sigma {sigma:.3f} (the trained policy's)":
            lambda o: np.clip(rng.normal(0.0, sigma, (o.shape[0], dim)), -1, 1).astype(np.float32),
    }
    results = {}
    print(f"\nevaluation on {args.eval_bouts} bouts (seeds {EVAL_SEED}..), per bout:")
    for name, act in policies.items():
        r = evaluate(act, args.eval_bouts, env_kwargs)
        results[name] = r
        print(f"  {name:<48} return {r['return']:8.2f} ± {r['return_std']:6.2f}   hits landed {r['hits_landed']:5.2f}"
              f"   taken {r['hits_taken']:5.2f}   falls {r['falls']:.2f}   frames {r['frames']:6.0f}   ends {r['ends']}", flush=True)
    trained = results["trained (mean action)"]["return"]
    best_baseline = max(v["return"] for k, v in results.items() if not k.startswith("trained"))
    print(f"\ntrained minus the best baseline: {trained - best_baseline:+.2f} per bout "
          f"({'beats' if trained > best_baseline else 'does not beat'} every baseline); training took {train_s:.0f} s "
          f"({args.timesteps / train_s:.0f} steps/s)")
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        figures = {"action_mode": args.action_mode, "physics": args.physics, "anneal_assist": args.anneal_assist,
                   "eval_assist": env_kwargs.get("assist"), "timesteps": args.timesteps, "train_seconds": round(train_s, 1),
                   "n_envs": args.n_envs, "max_frames": args.max_frames, "eval_seed": EVAL_SEED,
                   "policy_sigma": sigma, "evaluation": results, "curve": curve.rows}
        with open(os.path.join(args.out, "figures.json"), "w") as f:
            json.dump(figures, f, indent=1)
        if curve.rows:
            plot(curve.rows, os.path.join(args.out, "curve.png"),
                 f"SB3 PPO, {args.action_mode} actions, physics {args.physics}, vs the scripted boxer")
        model.save(os.path.join(args.out, "model"))
        print(f"wrote {args.out}/figures.json, curve.png, model.zip")


if __name__ == "__main__":
    main()
