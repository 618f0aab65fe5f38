"""The Python environments: Gymnasium's and PettingZoo's checkers, the vector env's autoreset, seeding,
rendering, saving, and bad input."""

import json
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode
from pettingzoo.test import parallel_api_test, parallel_seed_test

import ringside
from ringside.gym_env import BoxingEnv


@pytest.mark.parametrize("frames_per_step", [1, 4])
@pytest.mark.parametrize("physics", ["resolve", "dynamic", "detect", "off"])
def test_gymnasium_check_env(frames_per_step, physics):
    env = gym.make("ringside/Boxing-v1", frames_per_step=frames_per_step, physics=physics, max_frames=120)
    check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("frames_per_step", [1, 4])
def test_gymnasium_check_env_against_the_scripted_boxer(frames_per_step):
    env = gym.make("ringside/Boxing-v1", opponent="scripted", frames_per_step=frames_per_step, max_frames=120)
    check_env(env.unwrapped, skip_render_check=False)


def test_the_scripted_opponent_is_seeded_moves_and_works_in_the_vector_env(tmp_path):
    def trajectory(seed, tmp):
        env = BoxingEnv(opponent="scripted", max_frames=60, record=True)
        env.reset(seed=seed)
        for _ in range(60):
            *_, te, tr, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            if te or tr:
                break
        path = tmp / f"bout_{seed}.npz"
        env.save_bout(path)
        with np.load(path) as z:
            meta = json.loads(str(z["metadata"]))
            assert meta["controllers"] == ["external", "scripted"]
            return z["positions"].copy()

    a, b, c = trajectory(3, tmp_path), trajectory(3, tmp_path), trajectory(4, tmp_path)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()
    hips = a[1, :, 0, :]
    assert np.linalg.norm(np.diff(hips, axis=0), axis=1).sum() > 0.1, "the scripted boxer moves"
    envs = gym.make_vec("ringside/Boxing-v1", num_envs=2, vectorization_mode="vector_entry_point",
                        opponent="scripted", max_frames=10)
    obs, _ = envs.reset(seed=0)
    for _ in range(12):
        obs, rew, term, trunc, info = envs.step(np.zeros(envs.action_space.shape, dtype=np.float32))
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
    envs.close()


def test_gymnasium_check_env_against_the_policy():
    env = gym.make("ringside/Boxing-v1", opponent="policy", max_frames=60)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("action_mode,frames_per_step", [
    ("latent", None), ("residual", None), ("sparse", 1), ("sparse", 4)])
def test_gymnasium_check_env_for_every_action_mode(action_mode, frames_per_step):
    env = gym.make("ringside/Boxing-v1", action_mode=action_mode, frames_per_step=frames_per_step, max_frames=60)
    check_env(env.unwrapped, skip_render_check=True)
    e = env.unwrapped
    assert e.action_space.shape == ({"latent": 128, "residual": 128}.get(action_mode) or 27 * frames_per_step,)
    obs, _ = e.reset(seed=1)
    obs2, *_ = e.step(e.action_space.sample())
    assert np.isfinite(obs2).all()


@pytest.mark.parametrize("action_mode", ["latent", "residual", "sparse"])
def test_action_modes_in_the_vector_env_and_pettingzoo(action_mode):
    envs = gym.make_vec("ringside/Boxing-v1", num_envs=3, vectorization_mode="vector_entry_point",
                        opponent="policy", action_mode=action_mode, max_frames=16)
    envs.reset(seed=0)
    for _ in range(20):
        obs, rew, *_ = envs.step(envs.action_space.sample())
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
    envs.close()
    env = ringside.parallel_env(action_mode=action_mode, max_frames=40)
    parallel_api_test(env, num_cycles=20)


def test_unavailable_action_modes_and_controllers_are_clear_errors():
    with pytest.raises(ValueError, match="unknown action mode"):
        BoxingEnv(action_mode="joystick")
    with pytest.raises(ValueError, match="frames_per_step = 1: action mode `latent`"):
        BoxingEnv(action_mode="latent", frames_per_step=1)
    with pytest.raises(ValueError, match="unknown controller"):
        BoxingEnv(opponent="robot")
    BoxingEnv(opponent="scripted")  # available
    BoxingEnv(opponent="policy")
    with pytest.raises(ValueError, match="frames_per_step"):
        BoxingEnv(frames_per_step=2)
    with pytest.raises(ValueError, match="no/such/model"):
        BoxingEnv(opponent="policy", models={"policy": "no/such/model"})
    with pytest.raises(ValueError, match="is a reactive model"):
        import pathlib
        default = pathlib.Path(__file__).resolve().parents[2] / "assets" / "models" / "default"
        BoxingEnv(action_mode="sparse", models={"sparse": default})
    with pytest.raises(ValueError, match="models: unknown key"):
        BoxingEnv(models={"brain": "x"})
    with pytest.raises(ValueError, match="rewards: unknown reward term .knockout. .hit_landed"):
        BoxingEnv(rewards={"knockout": 1.0})


def test_pettingzoo_parallel_api_and_seed():
    env = ringside.parallel_env(max_frames=200)
    parallel_api_test(env, num_cycles=300)
    parallel_seed_test(lambda: ringside.parallel_env(max_frames=200))


def test_same_seed_same_trajectory_bit_for_bit():
    def run(seed):
        env = BoxingEnv(max_frames=50)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(40):
            obs, r, te, tr, _ = env.step(env.action_space.sample())
            out.append(obs)
            out.append(np.array([r], dtype=np.float32))
            if te or tr:
                break
        return np.concatenate(out)

    a, b, c = run(5), run(5), run(6)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_blend_chunks_changes_only_a_policy_fighter_and_stays_deterministic():
    def run(opponent, blend):
        env = BoxingEnv(opponent=opponent, max_frames=40, blend_chunks=blend)
        obs, _ = env.reset(seed=3)
        out = [obs]
        for _ in range(24):
            obs, r, te, tr, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            out.append(obs)
            if te or tr:
                break
        return np.concatenate(out)

    blended, again, plain = run("policy", True), run("policy", True), run("policy", False)
    assert blended.tobytes() == again.tobytes()
    # The policy opponent's chunks are entered differently, so what red observes of it differs.
    assert blended.tobytes() != plain.tobytes()
    # A replayed opponent is not predicted: the switch does nothing.
    assert run("replay", True).tobytes() == run("replay", False).tobytes()


def test_vector_env_spaces_shapes_and_declared_autoreset():
    envs = gym.make_vec("ringside/Boxing-v1", num_envs=3, vectorization_mode="vector_entry_point", max_frames=5,
                        normalize_observations=False)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.num_envs == 3
    assert envs.single_observation_space.shape == (ringside.OBS_DIM,)
    obs, info = envs.reset(seed=1)
    assert obs.shape == (3, ringside.OBS_DIM) and obs.dtype == np.float32
    assert envs.observation_space.contains(obs)
    actions = np.zeros(envs.action_space.shape, dtype=np.float32)
    for t in range(5):
        obs, rew, term, trunc, info = envs.step(actions)
        assert rew.shape == (3,) and term.shape == (3,) and trunc.shape == (3,)
        assert "_hits_landed" in info
    assert trunc.all(), "max_frames = 5 truncates every bout on its fifth step"
    # NEXT_STEP: the step after the end resets, returns a first observation, reward 0, flags false.
    obs2, rew2, term2, trunc2, _ = envs.step(np.full(envs.action_space.shape, 3.0, dtype=np.float32))
    assert not term2.any() and not trunc2.any()
    assert np.all(rew2 == 0.0)
    assert obs2[:, -1].max() == 0.0, "time in the observation restarts at 0"
    obs3, rew3, *_ = envs.step(actions)
    assert obs3[:, -1].min() > 0.0
    envs.close()


def test_vector_env_is_deterministic_and_matches_its_threads():
    def run(threads):
        envs = gym.make_vec("ringside/Boxing-v1", num_envs=4, vectorization_mode="vector_entry_point",
                            max_frames=20, threads=threads)
        obs, _ = envs.reset(seed=11)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(30):
            obs, rew, *_ = envs.step(rng.uniform(-1, 1, envs.action_space.shape).astype(np.float32))
            out += [obs, rew[:, None].astype(np.float32)]
        return np.concatenate(out, axis=1)

    assert run(1).tobytes() == run(2).tobytes() == run(1).tobytes()


def test_render_and_save_bout(tmp_path):
    env = BoxingEnv(render_mode="rgb_array", record=True, max_frames=30)
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    img = env.render()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    # Both fighters' colours are on the picture.
    red = ((img[..., 0] > 120) & (img[..., 2] < 90)).sum()
    blue = ((img[..., 2] > 120) & (img[..., 0] < 90)).sum()
    assert red > 200 and blue > 200, (red, blue)
    path = tmp_path / "bout.npz"
    env.save_bout(path)
    with np.load(path) as z:
        assert z["positions"].shape == (2, 11, 21, 3)
        assert z["penetration_before"].shape == (10, 3)
        meta = json.loads(str(z["metadata"]))
        assert meta["controllers"] == ["external", "replay"]


def test_bad_input_raises_clear_python_exceptions():
    env = BoxingEnv(max_frames=2, action_mode="pose")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="expected shape"):
        env.step(np.zeros(10, dtype=np.float32))
    with pytest.raises(TypeError, match="dtype"):
        env.step(np.array(["jab"] * 256))
    bad = np.zeros(256, dtype=np.float32)
    bad[3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        env.step(bad)
    ok = np.zeros(256, dtype=np.float64)  # float64 is cast
    env.step(ok)
    env.step(ok)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(ok)
    raw = ringside.Env()
    with pytest.raises(RuntimeError, match="before reset"):
        raw.step(np.zeros(raw.action_dim, dtype=np.float32), None)
    with pytest.raises(ValueError, match="physics"):
        BoxingEnv(physics="rigid")
    with pytest.raises(ValueError, match="assist.*dynamic"):
        BoxingEnv(assist=0.5)
    with pytest.raises(ValueError, match="agent_assist"):
        BoxingEnv(physics="dynamic", assist=float("nan"))


def test_the_assist_holds_a_simulated_body_up_and_without_it_the_body_falls():
    """Physics "dynamic": the agent standing still (zero body action) 2 m from the replayed capture; with the
    default assist it stays up for 5 s, without it the body falls and the knockdown rule ends the bout."""
    heads = {}
    for assist in (1.0, 0.0):
        env = BoxingEnv(physics="dynamic", assist=assist, action_mode="body", max_frames=150, start_distance=2.0)
        env.reset(seed=0)
        for _ in range(150):
            _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            if terminated or truncated:
                break
        heads[assist] = (terminated, info)
    assert not heads[1.0][0], heads[1.0][1]
    assert heads[0.0][0] and heads[0.0][1]["termination"] == "knockdown", heads[0.0][1]


@pytest.mark.parametrize("action_mode", ["body", "residual"])
def test_the_dynamic_id_passes_gymnasium_s_and_sb3_s_checkers(action_mode):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("ringside/BoxingDynamic-v0", action_mode=action_mode, max_frames=120)
    assert env.observation_space.shape == (ringside.OBS_DIM + ringside.BODY_STATE_DIM,)
    check_env(env.unwrapped, skip_render_check=False)
    sb3_check_env(gym.make("ringside/BoxingDynamic-v0", action_mode=action_mode, max_frames=120).unwrapped, warn=True)


def test_the_dynamic_id_s_defaults_vector_env_and_refusals():
    env = gym.make("ringside/BoxingDynamic-v0", max_frames=60, rewards={"range": 0.0})
    kwargs = env.unwrapped._kwargs
    assert kwargs["physics"] == "dynamic" and kwargs["opponent"] == "scripted"
    assert kwargs["rewards"] == {"hit_gate_ns": 2.0, "hit_cap_ns": 10.0, "range": 0.0}, "rewards merge into the defaults"
    with pytest.raises(ValueError, match="Boxing-v1"):
        gym.make("ringside/BoxingDynamic-v0", physics="resolve")
    envs = gym.make_vec("ringside/BoxingDynamic-v0", num_envs=2, vectorization_mode="vector_entry_point", max_frames=8)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, ringside.OBS_DIM + ringside.BODY_STATE_DIM)
    envs.unwrapped.set_assist(0.5)
    for _ in range(10):
        obs, rew, term, trunc, info = envs.step(np.zeros(envs.action_space.shape, dtype=np.float32))
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
    with pytest.raises(ValueError, match="agent_assist"):
        envs.unwrapped.set_assist(-1.0)
    envs.close()
    # The assist in use is in the observation (raw: body weights), the agent's own.
    single = gym.make("ringside/BoxingDynamic-v0", max_frames=60, assist=0.3).unwrapped
    single.reset(seed=0)
    assert single.raw_observation()[ringside.OBS_DIM + 78] == pytest.approx(0.3)
    single.set_assist(0.1)
    single.step(np.zeros(single.action_space.shape, dtype=np.float32))
    assert single.raw_observation()[ringside.OBS_DIM + 78] == pytest.approx(0.1)


def test_the_assist_schedule_anneals_the_agent_s_assist_over_training():
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor

    from ringside.dynamic import DYNAMIC_REWARDS
    from ringside.sb3 import AssistSchedule, BoxingSB3VecEnv, assist_at

    assert assist_at(0.0) == 1.0 and assist_at(0.4) == pytest.approx(0.5) and assist_at(0.8) == 0.0 and assist_at(1.0) == 0.0
    assert assist_at(0.5, start=0.6, end=0.2, until=0.5) == pytest.approx(0.2)
    env = VecMonitor(BoxingSB3VecEnv(n_envs=2, physics="dynamic", rewards=DYNAMIC_REWARDS, frames_per_step=4,
                                     max_frames=40, normalize_observations=False))
    schedule = AssistSchedule(total_timesteps=96, start=1.0, end=0.0, until=0.5)
    seen = []

    class Watch(BaseCallback):  # the agent's assist as its raw observation shows it, every step
        def _on_step(self):
            seen.append(float(self.locals["new_obs"][0, ringside.OBS_DIM + 78]))
            return True

    model = PPO("MlpPolicy", env, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=96, callback=[schedule, Watch()])
    assert schedule.assist == 0.0
    assert seen[0] == 1.0 and seen[-1] == 0.0, seen
    assert all(a >= b - 1e-6 for a, b in zip(seen, seen[1:])), seen


def test_pettingzoo_s_tests_pass_on_the_simulated_bodies():
    from pettingzoo.test import api_test
    from pettingzoo.utils import parallel_to_aec

    parallel_api_test(ringside.parallel_env(physics="dynamic", max_frames=60), num_cycles=60)
    parallel_seed_test(lambda: ringside.parallel_env(physics="dynamic", max_frames=60))
    api_test(parallel_to_aec(ringside.parallel_env(physics="dynamic", max_frames=60)), num_cycles=30)
    par = ringside.parallel_env(physics="dynamic", max_frames=60, normalize_observations=False)
    par.reset(seed=0)
    par.set_assist(0.5)
    obs, *_ = par.step({a: np.zeros(par.action_space(a).shape, dtype=np.float32) for a in par.agents})
    assert [obs[a][ringside.OBS_DIM + 78] for a in ("red", "blue")] == [0.5, 0.5]
    assert pickle.loads(pickle.dumps(par))._kwargs["assist"] == 0.5


def test_ppo_example_smoke_run():
    import pathlib
    import subprocess
    import sys

    repo = pathlib.Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, str(repo / "examples" / "ppo.py"), "--updates", "2", "--smoke", "--json"],
                         check=True, capture_output=True, text=True, timeout=300)
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["updates"] == 2
    for key in ("zero_action_return", "noise_return", "trained_policy_return"):
        assert np.isfinite(summary[key]), (key, summary)


def test_careless_use_is_a_clear_error_not_silently_ignored(tmp_path):
    # Saving without recording would write a bout of 0 frames.
    env = BoxingEnv(max_frames=4)
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="record=True"):
        env.save_bout(tmp_path / "empty.npz")
    assert not list(tmp_path.iterdir())
    # reset() takes no options: an unknown one is an error, None and {} are fine.
    with pytest.raises(ValueError, match="takes none"):
        env.reset(seed=0, options={"start_distance": 3.0})
    env.reset(seed=0, options={})
    par = ringside.parallel_env()
    with pytest.warns(UserWarning, match="takes none"):
        par.reset(seed=0, options={"x": 1})
    vec = gym.make_vec("ringside/Boxing-v1", num_envs=2, vectorization_mode="vector_entry_point", max_frames=4)
    with pytest.raises(ValueError, match="takes none"):
        vec.reset(seed=0, options={"x": 1})
    # The native vector env: a thread count past the documented cap, and a step before reset.
    with pytest.raises(ValueError, match="at most 256"):
        ringside.VecEnv(2, threads=100000)
    native = ringside.VecEnv(2, threads=1)
    with pytest.raises(RuntimeError, match="before reset"):
        native.step(np.zeros((2, 1, native.action_dim), dtype=np.float32))
    native.reset(0)
    native.step(np.zeros((2, 1, native.action_dim), dtype=np.float32))


def test_a_recorded_dynamic_bout_can_carry_the_targets_its_bodies_tracked(tmp_path):
    def saved(**kwargs):
        env = BoxingEnv(opponent="scripted", physics="dynamic", max_frames=12, record=True, **kwargs)
        env.reset(seed=1)
        for _ in range(12):
            *_, te, tr, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
            if te or tr:
                break
        path = tmp_path / f"bout_{len(kwargs)}.npz"
        env.save_bout(path)
        return dict(np.load(path))

    plain = saved()
    assert "target_positions" not in plain and "target_rotations" not in plain
    z = saved(record_targets=True)
    assert z["target_positions"].shape == z["positions"].shape
    assert z["target_rotations"].shape == z["rotations"].shape
    assert np.array_equal(z["target_positions"][:, 0], z["positions"][:, 0]), "frame 0 is the starting pose"
    lag = np.linalg.norm(z["target_positions"][1, 1:] - z["positions"][1, 1:], axis=-1).max()
    assert lag > 1e-3, "the scripted boxer's simulated body lags what it proposed"


def test_a_policy_opponent_in_dynamic_is_fed_back_contact_by_default_and_body_on_request():
    with pytest.raises(ValueError, match="feedback: unknown policy feedback `lag`"):
        BoxingEnv(opponent="policy", physics="dynamic", feedback="lag")
    runs = []
    for kw in ({}, {"feedback": "contact"}, {"feedback": "body"}):
        env = ringside.Env(red="external", blue="policy", physics="dynamic", max_frames=8, **kw)
        env.reset(2)
        obs = [env.step(np.zeros(env.action_dim, dtype=np.float32), None)[0] for _ in range(8)]
        runs.append(np.concatenate([np.asarray(o).ravel() for o in obs]))
    assert np.array_equal(runs[0], runs[1]), "contact is the default"
    assert not np.array_equal(runs[1], runs[2]), "the policy's history, and so its bout, depends on the feedback"
