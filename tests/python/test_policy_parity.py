"""Parity of every ringside-policy module's forward with the independent PyTorch implementation in
tests/python/r2r_reference (spec §3-§4): the Rust example `parity_dump` writes seeded weights (safetensors)
and its outputs on seeded inputs; this test loads the same weights into the reference and compares.
Eval mode (no dropout). Tolerance: 1e-4 absolute, or relative to the output's scale where it exceeds 1."""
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

TOL = 1e-4


def dump(tmp, preset, sparse=False):
    exe = example("parity_dump")
    args = [str(exe), str(tmp), preset] + (["sparse"] if sparse else [])
    done = subprocess.run(args, capture_output=True, text=True)
    # The panic message (a full disk, a missing library) is the useful part of a failure; show it.
    assert done.returncode == 0, f"{' '.join(args)} exited {done.returncode}:\n{done.stderr[-4000:]}"
    cfg = json.loads((tmp / "config.json").read_text())
    return cfg, load_safetensors(tmp / "io.safetensors")


def close(name, a, b, report):
    a, b = a.detach().float(), b.detach().float()
    assert a.shape == b.shape, (name, a.shape, b.shape)
    err = (a - b).abs().max().item()
    scale = max(1.0, b.abs().max().item())
    report[name] = err
    assert err <= TOL * scale, f"{name}: max |rust - torch| = {err:.3g} (scale {scale:.3g})"


@pytest.fixture(scope="module", params=[("small", False), ("small", True), ("paper", False)],
                ids=["small", "small-sparse", "paper"])
def dumped(request, tmp_path_factory):
    preset, sparse = request.param
    tmp = tmp_path_factory.mktemp(f"parity_{preset}_{sparse}")
    cfg, io = dump(tmp, preset, sparse)
    torch.manual_seed(0)
    vq = VQVAE(cfg["vq"]).eval()
    vq.load_rust(load_safetensors(tmp / "vqvae.safetensors"))
    s2 = Stage2(cfg).eval()
    missing, unexpected = s2.load_state_dict(load_safetensors(tmp / "policy.safetensors"), strict=True), None
    return cfg, io, vq, s2


def test_vqvae_encode_decode(dumped):
    cfg, io, vq, _ = dumped
    rep = {}
    with torch.no_grad():
        x = io["vq.x"]
        close("vq.z_e", io["vq.z_e"], vq.encode_continuous(x), rep)
        idx = vq.encode(x)
        # Indices must agree exactly.
        assert torch.equal(idx.float(), io["vq.indices"]), "VQ code indices differ"
        close("vq.dequant", io["vq.dequant"], vq.dequantize(idx), rep)
        close("vq.decoded", io["vq.decoded"], vq.decode(vq.dequantize(idx)), rep)
        recon, commit, _ = vq(x)
        close("vq.recon", io["vq.recon"], recon, rep)
        close("vq.commit", io["vq.commit"], commit, rep)
    print(rep)


def test_vqvae_ema_reset_update(dumped):
    cfg, io, vq, _ = dumped
    q = vq.quantizer
    q.codebook = io["vq.ema_codebook_before"].clone()
    q.code_sum = q.codebook.clone()
    q.code_count = torch.ones(q.nb_code)
    q.init = True
    vq.train()
    try:
        with torch.no_grad():
            z = vq.encoder(io["vq.ema_x"].permute(0, 2, 1))
            zq, idx, _ = q(z)
    finally:
        vq.eval()
    assert torch.equal(idx.float(), io["vq.ema_indices"])
    rep = {}
    # The straight-through latents use the codebook from before the update (T2M-GPT order).
    close("vq.ema_zq", io["vq.ema_zq"], zq, rep)
    close("vq.ema_codebook_after", io["vq.ema_codebook_after"], q.codebook, rep)
    # The update both moved live codes and reset dead ones.
    assert (io["vq.ema_codebook_after"] - io["vq.ema_codebook_before"]).abs().max() > 1e-3


def test_condition_transformer_and_head(dumped):
    cfg, io, _, s2 = dumped
    rep = {}
    net = s2.network
    ctrl = io.get("s2.ctrl")
    with torch.no_grad():
        cond = net.condition(io["s2.latents"], io["s2.oppo"], ctrl)
        close("s2.cond", io["s2.cond"], cond, rep)
        cm = net.condition(io["s2.latents"], io["s2.oppo"], ctrl, io["s2.valid"])
        close("s2.cond_masked", io["s2.cond_masked"], cm, rep)
        t = io["s2.t"].long()
        close("s2.temb", io["s2.temb"], net.temb(t), rep)
        x0 = net.head(io["s2.x_t"], t, cond)
        close("s2.x0", io["s2.x0"], x0, rep)
        close("s2.x0_fused", io["s2.x0_fused"], x0, rep)
    print(rep)


def test_ddim_step_and_sampling_loops(dumped):
    cfg, io, _, s2 = dumped
    rep = {}
    net, sch = s2.network, s2.schedule
    with torch.no_grad():
        x0 = io["s2.x0"][0]
        close("s2.ddim_step", io["s2.ddim_step"], sch.ddim_step(io["s2.x_t"][0], x0, 37, 36), rep)
        cond = io["s2.cond"]
        B = cond.shape[0]
        model = lambda x, t: net.head(x, torch.full((B,), t, dtype=torch.long), cond)
        close("s2.sample_ref", io["s2.sample_ref"], sch.sample(model, io["s2.noise"], 50, strided=False), rep)
        close("s2.sample_strided", io["s2.sample_strided"], sch.sample(model, io["s2.noise"], 25, strided=True), rep)
    print(rep)


def test_online_decoder(dumped):
    cfg, io, _, s2 = dumped
    rep = {}
    with torch.no_grad():
        po, ro = s2.decoder(io["dec.pose"], io["dec.root"], io.get("dec.ctrl"), io["dec.z_prev"], io["dec.z_new"])
        close("dec.pose_out", io["dec.pose_out"], po, rep)
        close("dec.root_out", io["dec.root_out"], ro, rep)
    print(rep)


def test_stage2_losses(dumped):
    cfg, io, _, s2 = dumped
    rep = {}
    with torch.no_grad():
        tot, d, p, r = s2.losses(io["loss.latents"], io["loss.pose"], io["loss.oppo"], io["loss.root"],
                                 io.get("loss.ctrl"), io["loss.mask"], io["loss.pose_mask"],
                                 io["loss.t"].long(), io["loss.noise"])
        close("loss.total", io["loss.total"], tot, rep)
        close("loss.diff", io["loss.diff"], d, rep)
        close("loss.pose", io["loss.pose_loss"], p, rep)
        close("loss.root", io["loss.root_loss"], r, rep)
    print(rep)
