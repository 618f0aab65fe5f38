"""Self-play on Ray RLlib: multi-agent PPO with two policies, the red and the blue fighter, each learning
against the other through PettingZoo's parallel API (RLlib's ``ParallelPettingZooEnv``), with ``N`` env
runners on a Ray cluster. ``--single-agent`` trains red alone against the scripted boxer instead, on the
native Rust vector env (``vector_entry_point``), the path where RLlib can use it.

Set up once (Ray 2.61 and its gymnasium pin, 1.2.2, into ``.venv/rllib``, beside the project's 1.4.0)::

    bash scripts/setup_rllib.sh

Run on a local cluster (started by the script) with 2 env runners, 3 iterations::

    PYTHONPATH=.venv/rllib .venv/bin/python examples/rllib_selfplay.py --env-runners 2 --iterations 3

On a multi-node cluster: ``ray start --head`` on one node, ``ray start --address=HEAD_IP:6379`` on the others,
the ringside wheel (``bash scripts/wheel_check.sh`` builds one) and ``ray[rllib]==2.61.0`` installed on every
node, then ``--address auto`` here. The env runners import ``ringside`` themselves (the env creator below does),
so nothing else needs registering on the workers; the bundled assets ship inside the wheel.

Each iteration prints env steps sampled and their rate (sampling and learning), each fighter's episode
return and learner statistics; at the end a sampling-only measurement (all env runners at once) gives the
env steps per second the runners deliver; ``--json FILE`` writes every figure. ``--physics dynamic`` runs
both on the simulated bodies (``ringside/BoxingDynamic-v0``'s task: its observations, its gated and capped
hits, a fall is a knockdown).
"""

import argparse
import json
import time


def make_selfplay_env(env_config):
    # Imported here, in the env runner's process: the import registers the package's assets and the
    # Gymnasium id there.
    import ringside
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    return ParallelPettingZooEnv(ringside.parallel_env(**env_config))


def build_config(args):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    model = {"fcnet_hiddens": [256, 256], "fcnet_activation": "tanh"}
    config = (
        PPOConfig()
        .env_runners(num_env_runners=args.env_runners, num_envs_per_env_runner=args.envs_per_runner,
                     rollout_fragment_length="auto")
        .training(train_batch_size_per_learner=args.batch, minibatch_size=args.minibatch, num_epochs=args.epochs,
                  lr=3e-4, gamma=0.99, lambda_=0.95, clip_param=0.2, entropy_coeff=0.0)
        .debugging(seed=args.seed)
    )
    bout = bout_config(args)
    if args.single_agent:
        import ringside

        # Gymnasium imports `ringside` before the `:` in every env runner, then builds the native vector env
        # (all bouts of a runner stepped in Rust) from the id's vector_entry_point.
        env_id = ringside.DYNAMIC_ENV_ID if args.physics == "dynamic" else ringside.ENV_ID
        config = config.environment(env_id, env_config=dict(bout, opponent="scripted"))
        config = config.env_runners(gym_env_vectorize_mode="vector_entry_point")
        config = config.rl_module(rl_module_spec=RLModuleSpec(model_config=model))
    else:
        from ray.tune.registry import register_env

        register_env("ringside_selfplay", make_selfplay_env)
        config = config.environment("ringside_selfplay", env_config=bout)
        config = config.multi_agent(policies={"red", "blue"},
                                    policy_mapping_fn=lambda agent_id, episode, **kwargs: agent_id)
        config = config.rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
            "red": RLModuleSpec(model_config=model), "blue": RLModuleSpec(model_config=model)}))
    return config


def bout_config(args):
    """The bouts both runs play: body actions, ``--bout-frames`` frames, ``--physics`` (dynamic: the dynamic
    id's rewards, which the self-play env takes by hand)."""
    bout = dict(action_mode="body", physics=args.physics, max_frames=args.bout_frames)
    if args.physics == "dynamic":
        from ringside.dynamic import DYNAMIC_REWARDS

        bout["rewards"] = dict(DYNAMIC_REWARDS)
    return bout


def figures(result, modules):
    runners = result.get("env_runners", {})
    steps = runners.get("num_env_steps_sampled", 0)
    row = {
        "iteration": result["training_iteration"],
        "env_steps_sampled": int(steps),
        "env_steps_sampled_lifetime": int(runners.get("num_env_steps_sampled_lifetime", 0)),
        "iteration_s": result["time_this_iter_s"],
        "env_steps_per_s_iteration": steps / result["time_this_iter_s"],
        "episodes": int(runners.get("num_episodes", 0)),
        "modules": {},
    }
    returns = runners.get("module_episode_returns_mean", {})
    for m in modules:
        stats = result.get("learners", {}).get(m, {})
        row["modules"][m] = {
            # A single-agent run reports its return for the whole episode only.
            "episode_return_mean": returns.get(m, runners.get("episode_return_mean") if len(modules) == 1 else None),
            "policy_loss": stats.get("policy_loss"),
            "vf_loss": stats.get("vf_loss"),
            "mean_kl_loss": stats.get("mean_kl_loss"),
            "entropy": stats.get("entropy"),
            "module_train_batch_size_mean": stats.get("module_train_batch_size_mean"),
        }
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env-runners", type=int, default=2)
    p.add_argument("--envs-per-runner", type=int, default=1,
                   help="bouts per env runner (self-play: RLlib's sync vector of Python envs; "
                        "--single-agent: the native Rust vector env)")
    p.add_argument("--iterations", type=int, default=3)
    p.add_argument("--batch", type=int, default=2000, help="env steps per iteration (train_batch_size_per_learner)")
    p.add_argument("--minibatch", type=int, default=500)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--bout-frames", type=int, default=300, help="frames per bout (30 fps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--physics", default="resolve", choices=["resolve", "dynamic"])
    p.add_argument("--single-agent", action="store_true", help="red alone against the scripted boxer, native vector env")
    p.add_argument("--address", default=None, help="a running Ray cluster ('auto'); default: start a local one")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local cluster (default: Ray's count)")
    p.add_argument("--sample-steps", type=int, default=4000, help="env steps of the sampling-only measurement")
    p.add_argument("--checkpoint", default=None, help="save the trained algorithm here at the end")
    p.add_argument("--json", default=None, help="write the per-iteration figures here")
    args = p.parse_args()
    if args.env_runners < 0 or args.iterations < 1:
        p.error("--env-runners must be >= 0 and --iterations >= 1")

    bare = bare_env_throughput(args)
    print(f"bare env (no RLlib, this process, random actions): {bare['env_steps_per_s']:.0f} env steps/s", flush=True)

    import ray

    ray.init(address=args.address, num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    modules = ["default_policy"] if args.single_agent else ["red", "blue"]
    algo = build_config(args).build_algo()
    rows = []
    t0 = time.perf_counter()
    for _ in range(args.iterations):
        row = figures(algo.train(), modules)
        rows.append(row)
        per = "  ".join(
            f"{m}: return {_fmt(v['episode_return_mean'])} kl {_fmt(v['mean_kl_loss'], 4)} "
            f"policy loss {_fmt(v['policy_loss'], 4)}" for m, v in row["modules"].items())
        print(f"iter {row['iteration']}: {row['env_steps_sampled']} env steps in {row['iteration_s']:.1f} s "
              f"({row['env_steps_per_s_iteration']:.0f}/s, sampling and learning), {row['episodes']} episodes  {per}",
              flush=True)
    wall = time.perf_counter() - t0
    sampling = sampling_throughput(algo, args)
    if args.checkpoint:
        algo.save_to_path(args.checkpoint)
        print(f"checkpoint: {args.checkpoint}")
    # Iteration 1 includes the env runners' warm-up (libtorch, the bundled capture): the steady figure
    # leaves it out where there is more than one.
    steady = rows[1:] or rows
    summary = {
        "mode": "single_agent_vector_env" if args.single_agent else "selfplay_two_policies",
        "env_runners": args.env_runners,
        "envs_per_runner": args.envs_per_runner,
        "iterations": args.iterations,
        "wall_s": wall,
        "steady_env_steps_per_s_training": _mean([r["env_steps_per_s_iteration"] for r in steady]),
        "sampling_only": sampling,
        "bare_env": bare,
        "rows": rows,
    }
    which = "iterations 2+" if len(rows) > 1 else "iteration 1, with the warm-up"
    print(f"{args.env_runners} env runner(s): {_fmt(summary['steady_env_steps_per_s_training'], 0)} env steps/s "
          f"training ({which}), {sampling['env_steps_per_s']:.0f} env steps/s sampling only "
          f"({sampling['env_steps']} steps in {sampling['seconds']:.1f} s; "
          f"{sampling['env_steps_per_s'] / bare['env_steps_per_s']:.2f}x the bare env)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)
    algo.stop()
    ray.shutdown()


def sampling_throughput(algo, args):
    """Env steps per second of sampling alone, all env runners at once with the trained policies (RLlib's own
    sampling timer is a moving average weighted to the first, warm-up iteration, so it is measured here)."""
    group = algo.env_runner_group
    local = args.env_runners == 0
    per_runner = max(1, args.sample_steps // max(1, args.env_runners))
    t = time.perf_counter()
    counts = group.foreach_env_runner(lambda r: sum(len(e) for e in r.sample(num_timesteps=per_runner)),
                                      local_env_runner=local)
    seconds = time.perf_counter() - t
    steps = int(sum(counts))
    return {"env_steps": steps, "seconds": seconds, "env_steps_per_s": steps / seconds}


def bare_env_throughput(args, steps=4000):
    """The peer: env steps per second of the same bouts stepped directly in this process with random actions,
    no RLlib (self-play: the PettingZoo env RLlib wraps; single agent: the native vector env of one runner)."""
    import gymnasium as gym
    import numpy as np
    import ringside

    bout = bout_config(args)
    rng = np.random.default_rng(0)
    if args.single_agent:
        env = gym.make_vec(ringside.DYNAMIC_ENV_ID if args.physics == "dynamic" else ringside.ENV_ID, num_envs=args.envs_per_runner, vectorization_mode="vector_entry_point",
                           opponent="scripted", **bout)
        env.reset(seed=0)
        shape = env.action_space.shape
        t = time.perf_counter()
        for _ in range(steps // args.envs_per_runner):
            env.step(rng.uniform(-1, 1, shape).astype(np.float32))
        done = (steps // args.envs_per_runner) * args.envs_per_runner
    else:
        env = ringside.parallel_env(**bout)
        env.reset(seed=0)
        dim = env.action_space("red").shape
        t = time.perf_counter()
        for _ in range(steps):
            if not env.agents:
                env.reset()
            env.step({a: rng.uniform(-1, 1, dim).astype(np.float32) for a in env.agents})
        done = steps
    seconds = time.perf_counter() - t
    env.close()
    return {"env_steps": done, "seconds": seconds, "env_steps_per_s": done / seconds}


def _mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def _fmt(x, digits=1):
    return "n/a" if x is None else f"{x:.{digits}f}"


if __name__ == "__main__":
    main()
