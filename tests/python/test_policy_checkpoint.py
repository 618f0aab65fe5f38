"""A checkpoint written by `ringside train` loads in Python with `safetensors` into the independent
reference (strict names and shapes), with its JSON config and (2, C) normalisation statistics; and the
training CLI rejects bad input with a clear message."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from r2r_reference import VQVAE, Stage2, load_safetensors  # noqa: E402
from rust_examples import example  # noqa: E402

CLI = example("policy_cli")


def synthetic_bout(path, frames=200, fps=30.0):
    """Two fighters from one procedural clip: standing skeleton, bobbing, facing each other 1.6 m apart."""
    rng = np.random.default_rng(0)
    parents = [-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19]
    offs = np.array([[0, 0, 0], [0, .1, 0], [0, .2, 0], [0, .2, 0], [0, .12, 0], [.05, .15, 0], [.13, 0, 0], [.28, 0, 0],
                     [.25, 0, 0], [-.05, .15, 0], [-.13, 0, 0], [-.28, 0, 0], [-.25, 0, 0], [.1, -.05, 0], [0, -.42, 0],
                     [0, -.4, 0], [0, -.05, .12], [-.1, -.05, 0], [0, -.42, 0], [0, -.4, 0], [0, -.05, .12]])
    pos = np.zeros((2, frames, 21, 3))
    rot = np.tile(np.eye(3), (2, frames, 21, 1, 1))
    for f in range(2):
        yaw = 0.0 if f == 0 else np.pi
        R = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
        for t in range(frames):
            root = np.array([0.3 * np.sin(0.05 * t + f), 0.95 + 0.03 * np.sin(0.3 * t), -0.8 if f == 0 else 0.8])
            g = [None] * 21
            for j in range(21):
                a = 0.2 * np.sin(0.1 * t * (1 + 0.1 * j) + f)
                L = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]) if j else R
                if parents[j] < 0:
                    g[j] = L
                    pos[f, t, j] = root
                else:
                    p = parents[j]
                    g[j] = g[p] @ L
                    pos[f, t, j] = pos[f, t, p] + g[p] @ offs[j]
                rot[f, t, j] = g[j]
    np.savez(path, positions=pos.astype(np.float32), rotations=rot.astype(np.float32), fps=np.float64(fps))


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("ckpt")
    data = d / "data"
    data.mkdir()
    synthetic_bout(data / "bout.npz")
    out = d / "model"
    for stage in ["vqvae", "policy"]:
        r = subprocess.run([str(CLI), "train", stage, "--data", str(data), "--preset", "tiny", "--steps", "12",
                            "--eval-every", "6", "--out", str(out), "--device", "cpu", "--json"],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        summary = json.loads(r.stdout)
        assert summary["steps"] == 12 and len(summary["held_out"]) == 2
    return out


def test_checkpoint_loads_with_safetensors(model_dir):
    from safetensors.torch import load_file
    cfg = json.loads((model_dir / "config.json").read_text())
    assert cfg["preset"] == "tiny"
    vq = VQVAE(cfg["vq"])
    vq.load_rust(load_file(str(model_dir / "vqvae.safetensors")))
    assert vq.quantizer.init
    s2 = Stage2(cfg)
    s2.load_state_dict(load_file(str(model_dir / "policy.safetensors")), strict=True)
    for name, dim in [("pose_series", 256), ("oppo_pose", 252), ("root_info", 5), ("ctrl_info", 27)]:
        a = np.load(model_dir / f"{name}.npy")
        assert a.shape == (2, dim) and np.isfinite(a).all() and (a[1] > 0).all()
    with torch.no_grad():
        x = torch.randn(1, 32, 256)
        assert torch.isfinite(vq(x)[0]).all()


def test_train_cli_rejects_bad_input(tmp_path):
    if not CLI.exists():
        pytest.skip("policy_cli not built")
    r = subprocess.run([str(CLI), "train", "vqvae", "--data", str(tmp_path / "none"), "--steps", "1", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "none" in r.stderr
    one = tmp_path / "one"
    one.mkdir()
    np.savez(one / "single.npz", positions=np.zeros((1, 50, 21, 3), np.float32),
             rotations=np.tile(np.eye(3, dtype=np.float32), (1, 50, 21, 1, 1)), fps=np.float64(30))
    r = subprocess.run([str(CLI), "train", "vqvae", "--data", str(one), "--steps", "1", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "single.npz" in r.stderr and "2" in r.stderr
    # Stage 2 without a trained VQ-VAE.
    synthetic_bout(one / "single.npz", frames=80)
    r = subprocess.run([str(CLI), "train", "policy", "--data", str(one), "--steps", "1", "--out", str(tmp_path / "p"), "--preset", "tiny"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "config.json" in r.stderr
    # A bad flag value is refused with the flag's name before anything is made at --out.
    for flag, value in [("--ema", "1"), ("--ema", "nan"), ("--history-noise", "-0.1"), ("--lr", "inf"), ("--lr", "0")]:
        r = subprocess.run([str(CLI), "train", "policy", "--data", str(one), "--steps", "1", "--out", str(tmp_path / "bad"),
                            "--preset", "tiny", f"{flag}={value}"], capture_output=True, text=True)
        assert r.returncode != 0 and flag in r.stderr and value in r.stderr, (flag, value, r.stderr)
        assert not (tmp_path / "bad").exists(), (flag, value)
    # A schedule that would rise, and a resumed run asked for another rate (it keeps its config's), are refused.
    for extra, said in [(["--lr-final", "1"], "--lr-final 1"), (["--lr-final=-1"], "-1"), (["--resume", "--lr", "1e-4"], "--resume")]:
        r = subprocess.run([str(CLI), "train", "policy", "--data", str(one), "--steps", "1", "--out", str(tmp_path / "bad"),
                            "--preset", "tiny", *extra], capture_output=True, text=True)
        assert r.returncode != 0 and said in r.stderr and "--lr" in r.stderr, (extra, r.stderr)
        assert not (tmp_path / "bad").exists(), extra
    # One layer alone is trained only in a fine-tune of stage 2.
    for stage, said in [("policy", "--init"), ("vqvae", "stage 2")]:
        r = subprocess.run([str(CLI), "train", stage, "--data", str(one), "--steps", "1", "--out", str(tmp_path / "bad"),
                            "--preset", "tiny", "--train-only", "network.embed_ring"], capture_output=True, text=True)
        assert r.returncode != 0 and "--train-only" in r.stderr and said in r.stderr, (stage, r.stderr)
        assert not (tmp_path / "bad").exists(), stage


def test_resume_refuses_flags_the_run_was_not_started_with(model_dir, tmp_path):
    import shutil
    run = tmp_path / "run"
    shutil.copytree(model_dir, run)
    data = model_dir.parent / "data"
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    # The fixture's run is the diffusion head without the ring condition; each flag below would build or train
    # another model than the one its checkpoint holds.
    for extra, field in [(["--regression"], "stage2.regression_head"), (["--ring"], "stage2.ring_condition"),
                         (["--head-blocks", "2"], "stage2.head_blocks"), (["--preset", "small"], "preset"),
                         (["--history-noise", "0.3"], "train.history_noise"),
                         (["--train-only", "network.embed_ring"], "train.train_only")]:
        r = subprocess.run([str(CLI), "train", "policy", "--data", str(data), "--steps", "14", "--out", str(run),
                            "--device", "cpu", "--resume", *extra], capture_output=True, text=True)
        assert r.returncode != 0 and extra[0] in r.stderr and field in r.stderr and str(run) in r.stderr, (extra, r.stderr)
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before
    # Flags that agree, or none, resume it.
    r = subprocess.run([str(CLI), "train", "policy", "--data", str(data), "--steps", "14", "--out", str(run),
                        "--device", "cpu", "--resume", "--preset", "tiny", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["steps"] == 14


def test_average_is_the_weighted_mean_of_a_fine_tune_and_its_start(model_dir, tmp_path):
    """`average` (WiSE-FT, model soups), checked with safetensors and torch, not with the code that wrote it."""
    from safetensors.torch import load_file
    data = model_dir.parent / "data"
    tuned = tmp_path / "tuned"  # no --preset: a fine-tune builds its start's networks (tiny here)
    r = subprocess.run([str(CLI), "train", "policy", "--data", str(data), "--steps", "4", "--out", str(tuned),
                        "--init", str(model_dir), "--seed", "5", "--device", "cpu", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "avg"
    r = subprocess.run([str(CLI), "average", str(model_dir), str(tuned), "--weights", "1,3", "--out", str(out), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    said = json.loads(r.stdout)["weight_average_of"]
    assert [i["weight"] for i in said] == [0.25, 0.75]
    a, b, m = (load_file(str(d / "policy.safetensors")) for d in (model_dir, tuned, out))
    assert set(m) == set(a)
    assert any(not torch.equal(a[k], b[k]) for k in a)
    for k in m:
        want = (0.25 * a[k].double() + 0.75 * b[k].double()).to(a[k].dtype)
        assert m[k].dtype == a[k].dtype and torch.allclose(m[k], want, rtol=0, atol=1e-7), k
    Stage2(json.loads((out / "config.json").read_text())).load_state_dict(m, strict=True)
    for f in ["vqvae.safetensors", "pose_series.npy", "root_info.npy"]:
        assert (out / f).read_bytes() == (model_dir / f).read_bytes(), f
    assert json.loads((out / "average.json").read_text())["weight_average_of"] == said
    # Refused, naming what is wrong, and nothing written: an existing --out, a missing model, shares that do not fit.
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    for args, named in [([str(model_dir), str(tuned), "--out", str(out)], "exists already"),
                        ([str(model_dir), str(tmp_path / "missing"), "--out", str(tmp_path / "n")], "missing"),
                        ([str(model_dir), str(tuned), "--weights", "1", "--out", str(tmp_path / "n")], "--weights"),
                        ([str(model_dir), str(tuned), "--weights", "1,nan", "--out", str(tmp_path / "n")], "NaN")]:
        r = subprocess.run([str(CLI), "average", *args], capture_output=True, text=True)
        assert r.returncode != 0 and named in r.stderr, (args, r.stderr)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before and not (tmp_path / "n").exists()
