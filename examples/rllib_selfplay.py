"""Self-play on Ray RLlib: multi-agent PPO with two policies, the red and the blue fighter, each learning
against the other through PettingZoo's parallel API (RLlib's ``ParallelPettingZooEnv``), with ``N`` env
runners on a Ray cluster. ``--single-agent`` trains red alone against the scripted boxer instead, on the
native Rust vector env (``vector_entry_point``), the path where RLlib can use it.

Set up once (Ray 2.61 and its gymnasium pin, 1.2.2, into ``.venv/rllib``, beside the project's 1.4.0)::

    bash scripts/setup_rllib.sh

Run on a local cluster (started by the script) with 2 env runners, 3 iterations, then save and evaluate::

    PYTHONPATH=.venv/rllib .venv/bin/python examples/rllib_selfplay.py --env-runners 2 --iterations 3 \\
        --checkpoint runs/rllib_ckpt --eval-bouts 4

``--physics`` (resolve, dynamic) and ``--action-mode`` (body, residual, latent) choose the task; ``--physics
dynamic`` runs it on the simulated bodies (``ringside/BoxingDynamic-v0``'s task: its observations, its gated
and capped hits, a fall is a knockdown). ``--league K`` freezes a snapshot of both policies every K
iterations and lets each learner meet the other side's snapshots in half of the bouts (self-play's usual
guard against cycling). ``--evaluate CHECKPOINT`` only evaluates a saved run, no cluster needed: each policy
against the scripted boxer and, in self-play, red against blue (returns, hits landed and taken, falls).

On a multi-node cluster (``scripts/ray_two_nodes.sh`` runs this recipe on one machine, two nodes on
loopback): the ringside wheel and ``ray[rllib]==2.61.0`` on every node, ``ray start --head`` on one and
``ray start --address=HEAD:PORT --resources='{"ringside_worker": N}'`` on the others, then ``--address
HEAD:PORT --runner-resource ringside_worker`` here puts every env runner on those nodes. The env runners
import ``ringside`` themselves (the env creator below does), so nothing is registered by hand on the
workers; the bundled assets ship inside the wheel; each runner reports the node it runs on and where it
found ``ringside`` and its assets, and a version that differs from the driver's stops the run with an error
naming both.

Each iteration prints env steps sampled and their rate (sampling and learning), each fighter's episode
return and learner statistics; at the end a sampling-only measurement (all env runners at once) gives the
env steps per second the runners deliver, beside the same bouts stepped in the driver with no RLlib and,
with ``--compare-on RESOURCE``, beside the same runners placed on the nodes that hold RESOURCE instead;
``--json FILE`` writes every figure.
"""

import argparse
import json
import os
import re
import time
import zlib

MODULE_DIR = os.path.join("learner_group", "learner", "rl_module")
# Written beside RLlib's files in a checkpoint: the task it was trained on, which --evaluate replays.
TASK_FILE = "ringside_task.json"
TASK_ARGS = ("physics", "action_mode", "bout_frames", "single_agent", "policy_model")


def make_selfplay_env(env_config):
    # Imported here, in the env runner's process: the import registers the package's assets and the
    # Gymnasium id there.
    import ray
    import ringside
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    try:
        return ParallelPettingZooEnv(ringside.parallel_env(**env_config))
    except (OSError, ValueError) as e:
        # On a cluster the config is pickled on the driver and opened on each node: say which node refused it.
        raise RuntimeError(f"ringside env on node {ray.util.get_node_ip_address()} "
                           f"({ray.get_runtime_context().get_node_id()[:12]}): {e} (a file named in env_config must "
                           f"exist on every node; the bundled models and capture ship in the wheel)") from e


def pin_numerics():
    """ringside's pinned libtorch numerics (the same bits on every CPU) hold only where they are set before
    torch's first computation in the process."""
    import ringside

    ringside.numerics()


def league_mapping(red_pool, blue_pool):
    """Agent-to-module mapping with frozen snapshots: a quarter of the bouts put learning red against one
    of blue's snapshots, a quarter a red snapshot against learning blue, the rest the two learners. Chosen
    from the episode's id by CRC-32, so every runner and every restart agrees (Python's ``hash`` of a
    string differs between processes)."""
    red_pool, blue_pool = list(red_pool), list(blue_pool)

    def mapping(agent_id, episode, **kwargs):
        h = zlib.crc32(str(episode.id_).encode())
        kind, pick = h % 4, h // 4
        if kind == 2 and agent_id == "blue" and blue_pool:
            return blue_pool[pick % len(blue_pool)]
        if kind == 3 and agent_id == "red" and red_pool:
            return red_pool[pick % len(red_pool)]
        return agent_id

    return mapping


def plain_mapping(agent_id, episode, **kwargs):
    return agent_id


def build_config(args, runner_resource=None):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    model = {"fcnet_hiddens": [256, 256], "fcnet_activation": "tanh"}
    config = (
        PPOConfig()
        .env_runners(num_env_runners=args.env_runners, num_envs_per_env_runner=args.envs_per_runner,
                     rollout_fragment_length="auto",
                     custom_resources_per_env_runner={runner_resource: 1} if runner_resource else {})
        .training(train_batch_size_per_learner=args.batch, minibatch_size=args.minibatch, num_epochs=args.epochs,
                  lr=3e-4, gamma=0.99, lambda_=0.95, clip_param=0.2, entropy_coeff=0.0)
        .debugging(seed=args.seed)
    )
    bout = bout_config(args)
    if args.single_agent:
        # Gymnasium imports `ringside` before the `:` in every env runner, then builds the native vector env
        # (all bouts of a runner stepped in Rust) from the id's vector_entry_point.
        config = config.environment(single_agent_id(args), env_config=dict(bout, opponent="scripted"))
        config = config.env_runners(gym_env_vectorize_mode="vector_entry_point")
        config = config.rl_module(rl_module_spec=RLModuleSpec(model_config=model))
    else:
        from ray.tune.registry import register_env

        register_env("ringside_selfplay", make_selfplay_env)
        config = config.environment("ringside_selfplay", env_config=bout)
        config = config.multi_agent(policies={"red", "blue"}, policy_mapping_fn=plain_mapping,
                                    policies_to_train=["red", "blue"])
        config = config.rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={
            "red": RLModuleSpec(model_config=model), "blue": RLModuleSpec(model_config=model)}))
    return config


def single_agent_id(args):
    import ringside

    return ringside.DYNAMIC_ENV_ID if args.physics == "dynamic" else ringside.ENV_ID


def bout_config(args):
    """The bouts every run plays: ``--action-mode`` actions, ``--bout-frames`` frames, ``--physics``
    (dynamic: the dynamic id's rewards, which the self-play env takes by hand)."""
    bout = dict(action_mode=args.action_mode, physics=args.physics, max_frames=args.bout_frames)
    if args.policy_model:
        # A path, pickled with the config and opened by every env runner on its own node.
        bout["models"] = {"policy": args.policy_model}
    if args.physics == "dynamic":
        from ringside.dynamic import DYNAMIC_REWARDS

        bout["rewards"] = dict(DYNAMIC_REWARDS)
    return bout


# --- where the env runners run -------------------------------------------------------------------------

def runner_report(env_runner):
    """Runs inside an env runner: the node, the interpreter and where the packages came from."""
    import sys

    import gymnasium
    import numpy
    import ray
    import ringside
    import torch

    return {"node_id": ray.get_runtime_context().get_node_id(), "pid": os.getpid(), "python": sys.executable,
            "cwd": os.getcwd(), "ringside_file": ringside.__file__, "assets": str(ringside.assets_dir()),
            "torch_file": torch.__file__, "numerics": ringside.numerics(),
            "versions": {"ringside": ringside.__version__, "ray": ray.__version__,
                         "gymnasium": gymnasium.__version__, "numpy": numpy.__version__,
                         "torch": torch.__version__}}


# Versions that must agree between the driver and every env runner: the env's code and assets, and what
# pickles spaces, modules and episodes between them (numpy and torch may differ by a patch release).
MUST_MATCH = ("ringside", "ray", "gymnasium")


def check_runners(algo, args, runner_resource, expect_package_under=None):
    """Each env runner's report, with the address and custom resources of its node; stops the run on any of
    :func:`runner_problems`."""
    import ray

    driver = runner_report(None)["versions"]
    nodes = {n["NodeID"]: n for n in ray.nodes() if n.get("Alive")}
    reports = algo.env_runner_group.foreach_env_runner(runner_report, local_env_runner=args.env_runners == 0)
    for i, r in enumerate(reports, start=1):
        node = nodes.get(r["node_id"], {})
        r["node_ip"] = node.get("NodeManagerAddress")
        r["node_resources"] = sorted(k for k in node.get("Resources", {})
                                     if k not in ("CPU", "GPU", "memory", "object_store_memory")
                                     and not k.startswith("node:"))
        print(f"env runner {i}: node {r['node_id'][:12]} at {r['node_ip']} "
              f"({', '.join(r['node_resources']) or 'no custom resource'}), pid {r['pid']}, python {r['python']}, "
              f"cwd {r['cwd']}\n  ringside {r['versions']['ringside']} from {r['ringside_file']}\n"
              f"  assets {r['assets']}\n  torch {r['versions']['torch']} from {r['torch_file']}, numerics "
              f"{r['numerics']['mode']}"
              f"{'' if r['numerics']['reference'] else ' (not the reference bits: bouts differ from other machines)'}",
              flush=True)
    problems = runner_problems(reports, driver, runner_resource, expect_package_under)
    if problems:
        raise SystemExit("\n".join(problems))
    return reports


def runner_problems(reports, driver_versions, runner_resource=None, expect_package_under=None):
    """What is wrong with the env runners' reports: a version of :data:`MUST_MATCH` that differs from the
    driver's (skew between nodes), a runner on a node without the resource it was pinned to, and, with
    ``expect_package_under``, ``ringside`` or its assets found anywhere else."""
    problems = []
    root = os.path.realpath(expect_package_under) if expect_package_under else None
    for i, r in enumerate(reports, start=1):
        where = f"env runner {i} on node {r['node_id'][:12]}"
        skew = [f"{k} {r['versions'][k]} there, {driver_versions[k]} here" for k in MUST_MATCH
                if r["versions"][k] != driver_versions[k]]
        if skew:
            problems.append(f"{where}: versions differ from the driver's: {', '.join(skew)}: install the same "
                            f"ringside wheel and ray[rllib] on every node")
        if runner_resource and runner_resource not in r["node_resources"]:
            problems.append(f"{where}: the node lacks the resource {runner_resource!r} the runner was pinned to")
        for what in ("ringside_file", "assets") if root else ():
            if not os.path.realpath(r[what]).startswith(root + os.sep):
                problems.append(f"{where}: {what} is {r[what]}, not under {root}")
    return problems


def preflight(args):
    """Builds the env once on each node that will hold env runners, before RLlib does: a config that a node
    cannot open (a path only the driver's node has) stops the run here with the node's own error, where
    RLlib would log it and then fail on an empty list of runners."""
    import ray

    if args.env_runners == 0:
        return

    @ray.remote(num_cpus=1, resources={args.runner_resource: 1} if args.runner_resource else {})
    def build(env_config):
        if args.single_agent:
            import gymnasium
            import ringside  # noqa: F401 (registers the id)

            gymnasium.make(single_agent_id(args), **env_config).close()
        else:
            make_selfplay_env(env_config).close()

    config = dict(bout_config(args), opponent="scripted") if args.single_agent else bout_config(args)
    refused = None
    for ref in [build.remote(config) for _ in range(args.env_runners)]:
        try:
            ray.get(ref)  # each one, so that Ray has no unread error left to print
        except ray.exceptions.RayTaskError as e:
            # The cause's message alone: a remote error's text carries the remote traceback before it.
            refused = refused or re.sub(r"^\w+: ", "", str(e.cause).strip().splitlines()[-1])
    if refused:
        raise SystemExit(f"the env cannot be built where the env runners go: {refused}")


# --- league --------------------------------------------------------------------------------------------

class League:
    """Frozen snapshots of both policies, taken every ``every`` iterations, the oldest dropped beyond
    ``size`` a side."""

    def __init__(self, every, size):
        self.every, self.size = every, size
        self.pools = {"red": [], "blue": []}

    def after_iteration(self, algo, iteration):
        if not self.every or iteration % self.every:
            return
        from ray.rllib.core.rl_module.rl_module import RLModuleSpec

        for side in ("red", "blue"):
            snapshot = f"{side}_it{iteration}"
            self.pools[side].append(snapshot)
            learner = algo.get_module(side)
            algo.add_module(module_id=snapshot, module_spec=RLModuleSpec.from_module(learner),
                            new_agent_to_module_mapping_fn=self.mapping(),
                            new_should_module_be_updated=["red", "blue"])
            # add_module gives the snapshot fresh weights; the learner's current ones are copied in, then
            # sent to the env runners.
            algo.set_state({"learner_group": {"learner": {"rl_module": {snapshot: learner.get_state()}}}})
            algo.env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group,
                                               policies=[snapshot], inference_only=True)
            while len(self.pools[side]) > self.size:
                old = self.pools[side].pop(0)
                algo.remove_module(old, new_agent_to_module_mapping_fn=self.mapping(),
                                   new_should_module_be_updated=["red", "blue"])
        print(f"league: frozen {', '.join(self.pools['red'] + self.pools['blue'])}", flush=True)

    def mapping(self):
        return league_mapping(self.pools["red"], self.pools["blue"])


# --- figures -------------------------------------------------------------------------------------------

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
        # Agent steps each module acted in (NaN for a module idle this iteration): a league's snapshots show up here.
        "module_steps": {m: int(v) for m, v in runners.get("num_module_steps_sampled", {}).items() if v == v},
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


def sampling_throughput(algo, args):
    """Env steps per second of sampling alone, all env runners at once with the trained policies (RLlib's own
    sampling timer is a moving average weighted to the first, warm-up iteration, so it is measured here)."""
    group = algo.env_runner_group
    local = args.env_runners == 0
    per_runner = max(1, args.sample_steps // max(1, args.env_runners))
    # One short round first, so that the timed one finds every runner warm.
    group.foreach_env_runner(lambda r: r.sample(num_timesteps=min(per_runner, 100)), local_env_runner=local)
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
        env = gym.make_vec(single_agent_id(args), num_envs=args.envs_per_runner,
                           vectorization_mode="vector_entry_point", opponent="scripted", **bout)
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


# --- evaluation of a saved run -------------------------------------------------------------------------

def load_modules(checkpoint):
    """The learning policies of a checkpoint (``red``/``blue`` or ``default_policy``), read back from disk."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    # RLlib reads a path as a URI: a relative one has no scheme and is refused.
    root = os.path.join(os.path.abspath(checkpoint), MODULE_DIR)
    if not os.path.isdir(root):
        raise SystemExit(f"{checkpoint}: not an RLlib checkpoint of this example (no {MODULE_DIR}/)")
    ids = [m for m in ("red", "blue", "default_policy") if os.path.isdir(os.path.join(root, m))]
    if not ids:
        raise SystemExit(f"{root}: holds none of the modules red, blue, default_policy")
    return {m: RLModule.from_checkpoint(os.path.join(root, m)) for m in ids}


def act(module, obs):
    """The policy's deterministic action (its distribution's mean), clipped to the action box."""
    import numpy as np
    import torch

    with torch.no_grad():
        out = module.forward_inference({"obs": torch.from_numpy(np.asarray(obs, np.float32)[None])})
        dist = module.get_inference_action_dist_cls().from_logits(out["action_dist_inputs"])
        return np.clip(dist.to_deterministic().sample()[0].numpy(), -1.0, 1.0).astype(np.float32)


def play(red, blue, bout, bouts, seed):
    """``bouts`` bouts; ``red``/``blue`` a module or ``"scripted"``. Per seat: mean return, hits landed and
    taken, falls (dynamic: the bout's knockdown was this fighter's)."""
    import numpy as np
    import ringside
    from ringside._common import default_frames_per_step

    seats = {"red": red, "blue": blue}
    env = ringside.Env(red="scripted" if red == "scripted" else "external",
                       blue="scripted" if blue == "scripted" else "external",
                       frames_per_step=default_frames_per_step(bout["action_mode"], None), **bout)
    totals = {s: {"return": [], "hits_landed": [], "hits_taken": [], "falls": []} for s in seats}
    for b in range(bouts):
        obs = env.reset(seed + b)
        ret, landed, taken, fell = np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)
        while True:
            actions = [None if seats[s] == "scripted" else act(seats[s], obs[i]) for i, s in enumerate(seats)]
            obs, rewards, term, trunc, infos = env.step(*actions)
            for i in range(2):
                ret[i] += rewards[i]
                landed[i] += infos[i]["hits_landed"]
                taken[i] += infos[i]["hits_received"]
                fell[i] = fell[i] or infos[i]["reward_knockdown"] < 0
            if term or trunc:
                break
        for i, s in enumerate(seats):
            for k, v in (("return", ret), ("hits_landed", landed), ("hits_taken", taken), ("falls", fell)):
                totals[s][k].append(float(v[i]))
    return {s: {k: float(np.mean(v)) for k, v in t.items()} | {"bouts": bouts}
            for s, t in totals.items() if seats[s] != "scripted"}


def evaluate(checkpoint, args):
    """Each policy of the checkpoint against the scripted boxer (red in the red corner, blue in the blue)
    and, in self-play, red against blue; the same seeds for every match."""
    modules = load_modules(checkpoint)
    task = os.path.join(checkpoint, TASK_FILE)
    if os.path.exists(task):
        with open(task) as f:
            saved = json.load(f)
        # The bouts the policies were trained on, whatever this command line says.
        args = argparse.Namespace(**{**vars(args), **{k: saved[k] for k in TASK_ARGS if k in saved}})
        print(f"task of {checkpoint}: " + ", ".join(f"{k} {saved.get(k)}" for k in TASK_ARGS), flush=True)
    bout = bout_config(args)
    seed = args.eval_seed
    results = {}
    for m, module in modules.items():
        seat = "blue" if m == "blue" else "red"
        pair = {"red": "scripted", "blue": "scripted", seat: module}
        results[f"{m} vs scripted"] = play(pair["red"], pair["blue"], bout, args.eval_bouts, seed)[seat]
    if {"red", "blue"} <= modules.keys():
        both = play(modules["red"], modules["blue"], bout, args.eval_bouts, seed)
        results["red vs blue: red"], results["red vs blue: blue"] = both["red"], both["blue"]
    print(f"evaluation of {checkpoint} ({args.eval_bouts} bouts each, seeds {seed}..{seed + args.eval_bouts - 1}, "
          f"deterministic actions):")
    for name, r in results.items():
        print(f"  {name:<20} return {r['return']:8.2f}   hits landed {r['hits_landed']:5.2f}   "
              f"taken {r['hits_taken']:5.2f}   falls {r['falls']:.2f}", flush=True)
    return results


# --- main ----------------------------------------------------------------------------------------------

def parse_args():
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
    p.add_argument("--action-mode", default="body", choices=["body", "residual", "latent"],
                   help="body: the fighter's own joints; residual/latent: steer the reaction policy")
    p.add_argument("--policy-model", default=None, metavar="DIR",
                   help="the reaction policy that residual/latent actions steer (default: the bundled one); "
                        "every node must have it at this path")
    p.add_argument("--single-agent", action="store_true", help="red alone against the scripted boxer, native vector env")
    p.add_argument("--league", type=int, default=0, metavar="K",
                   help="self-play: freeze both policies every K iterations as opponents (0: no league)")
    p.add_argument("--league-size", type=int, default=4, help="snapshots kept a side")
    p.add_argument("--address", default=None, help="a running Ray cluster (HOST:PORT or 'auto'); default: start a local one")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local cluster (default: Ray's count)")
    p.add_argument("--runner-resource", default=None, metavar="NAME",
                   help="pin every env runner to nodes with this custom resource (ray start --resources)")
    p.add_argument("--compare-on", default=None, metavar="NAME",
                   help="after the run, measure sampling again with the runners on the nodes holding this resource")
    p.add_argument("--compare-rounds", type=int, default=3, help="alternating sampling rounds of --compare-on")
    p.add_argument("--expect-package-under", default=None, metavar="DIR",
                   help="fail unless every env runner imported ringside and found its assets under DIR")
    p.add_argument("--sample-steps", type=int, default=4000, help="env steps of the sampling-only measurement")
    p.add_argument("--checkpoint", default=None, help="save the trained algorithm here at the end")
    p.add_argument("--eval-bouts", type=int, default=0, help="after saving, evaluate the checkpoint over this many bouts")
    p.add_argument("--eval-seed", type=int, default=1000)
    p.add_argument("--evaluate", default=None, metavar="CHECKPOINT", help="only evaluate this checkpoint (no training)")
    p.add_argument("--json", default=None, help="write the per-iteration figures here")
    args = p.parse_args()
    if args.env_runners < 0 or args.iterations < 1:
        p.error("--env-runners must be >= 0 and --iterations >= 1")
    if args.league and args.single_agent:
        p.error("--league is for self-play (two policies); --single-agent trains against the scripted boxer")
    if args.eval_bouts and not (args.checkpoint or args.evaluate):
        p.error("--eval-bouts evaluates the saved checkpoint: give --checkpoint DIR too")
    if args.evaluate:
        args.eval_bouts = args.eval_bouts or 4
    return args


def main():
    args = parse_args()
    # First, so that ringside pins libtorch's numerics before RLlib computes anything with torch.
    pin_numerics()
    if args.evaluate:
        results = evaluate(args.evaluate, args)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"checkpoint": args.evaluate, "evaluation": results}, f, indent=2)
        return

    import ray

    # Every Ray worker pins too, when it starts: an env runner builds its torch module before its env.
    ray.init(address=args.address, num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False,
             runtime_env={"worker_process_setup_hook": pin_numerics})
    preflight(args)
    bare = bare_env_throughput(args)
    print(f"bare env (no RLlib, this process, random actions): {bare['env_steps_per_s']:.0f} env steps/s", flush=True)
    modules = ["default_policy"] if args.single_agent else ["red", "blue"]
    algo = build_config(args, args.runner_resource).build_algo()
    runners = check_runners(algo, args, args.runner_resource, args.expect_package_under)
    league = League(args.league, args.league_size)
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
        frozen = sum(v for m, v in row["module_steps"].items() if m not in modules)
        if frozen:
            print(f"  league: snapshots acted in {frozen} of {sum(row['module_steps'].values())} agent steps "
                  f"({', '.join(f'{m} {v}' for m, v in sorted(row['module_steps'].items()) if m not in modules)})",
                  flush=True)
        league.after_iteration(algo, row["iteration"])
    wall = time.perf_counter() - t0
    sampling = sampling_throughput(algo, args)
    # Iteration 1 includes the env runners' warm-up (libtorch, the bundled capture): the steady figure
    # leaves it out where there is more than one.
    steady = rows[1:] or rows
    summary = {
        "mode": "single_agent_vector_env" if args.single_agent else "selfplay_two_policies",
        "physics": args.physics,
        "action_mode": args.action_mode,
        "env_runners": args.env_runners,
        "envs_per_runner": args.envs_per_runner,
        "runner_resource": args.runner_resource,
        "iterations": args.iterations,
        "league": league.pools if args.league else None,
        "wall_s": wall,
        "steady_env_steps_per_s_training": _mean([r["env_steps_per_s_iteration"] for r in steady]),
        "sampling_only": sampling,
        "bare_env": bare,
        "runners": runners,
        "rows": rows,
    }
    which = "iterations 2+" if len(rows) > 1 else "iteration 1, with the warm-up"
    print(f"{args.env_runners} env runner(s){' on ' + args.runner_resource if args.runner_resource else ''}: "
          f"{_fmt(summary['steady_env_steps_per_s_training'], 0)} env steps/s training ({which}), "
          f"{sampling['env_steps_per_s']:.0f} env steps/s sampling only ({sampling['env_steps']} steps in "
          f"{sampling['seconds']:.1f} s; {sampling['env_steps_per_s'] / bare['env_steps_per_s']:.2f}x the bare env)",
          flush=True)
    if args.checkpoint:
        algo.save_to_path(os.path.abspath(args.checkpoint))
        with open(os.path.join(args.checkpoint, TASK_FILE), "w") as f:
            json.dump({k: getattr(args, k) for k in TASK_ARGS}, f, indent=2)
        print(f"checkpoint: {args.checkpoint}", flush=True)
    if args.compare_on:
        summary["compare"] = compare_placement(args, algo, modules)
    algo.stop()
    if args.checkpoint and args.eval_bouts:
        summary["evaluation"] = evaluate(args.checkpoint, args)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=2)
    ray.shutdown()


def compare_placement(args, algo, modules):
    """The same env runners with the same trained weights, placed on the nodes holding ``--compare-on``
    instead, beside the first placement in the same cluster: sampling only, the two placements taking turns
    (``--compare-rounds``), so that a slow spell of the machine falls on both."""
    import statistics

    other = build_config(args, args.compare_on).build_algo()
    reports = check_runners(other, args, args.compare_on)
    other.set_state({"learner_group": {"learner": {"rl_module": {m: algo.get_module(m).get_state() for m in modules}}}})
    other.env_runner_group.sync_weights(from_worker_or_learner_group=other.learner_group, inference_only=True)
    rounds = {"first": [], "other": []}
    for _ in range(args.compare_rounds):
        rounds["first"].append(sampling_throughput(algo, args)["env_steps_per_s"])
        rounds["other"].append(sampling_throughput(other, args)["env_steps_per_s"])
    other.stop()
    first, second = statistics.median(rounds["first"]), statistics.median(rounds["other"])
    print(f"sampling only, {args.env_runners} env runner(s), median of {args.compare_rounds} alternating rounds: "
          f"on {args.runner_resource or 'the default nodes'} {first:.0f} env steps/s, on {args.compare_on} "
          f"{second:.0f} ({first / second:.2f}x)", flush=True)
    return {"resource": args.compare_on, "rounds_env_steps_per_s": rounds, "median_first": first,
            "median_other": second, "runners": reports}


def _mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def _fmt(x, digits=1):
    return "n/a" if x is None else f"{x:.{digits}f}"


if __name__ == "__main__":
    main()
