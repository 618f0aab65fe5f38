"""PyTorch peer of `ringside bench train`: one stage-2 training step of the same networks (the losses of
spec §4.3 on a random batch of the training shapes, backward, `clip_grad_norm_` at the config's clip,
`torch.optim.AdamW` at the config's lr and weight decay), random weights, train mode (dropout on).
Prints one JSON line with ms per step."""
import json
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from r2r_reference import bench_args  # noqa: E402
from r2r_reference.network import Stage2  # noqa: E402


def main():
    a, cfg = bench_args.parse(16)
    tr = cfg["train"]
    torch.manual_seed(0)
    m = Stage2(cfg).train()
    opt = torch.optim.AdamW(m.parameters(), lr=tr["lr"], weight_decay=tr["weight_decay"], eps=1e-8)
    B, Lw, code = a.batch, cfg["stage2"]["block_size"], cfg["vq"]["code_dim"]
    F = 4 * Lw
    ctrl_dim = cfg["stage2"].get("ctrl_dim")
    latents = torch.randn(B, Lw, code)
    pose, oppo, root = torch.randn(B, F, 256), torch.randn(B, F, 252), torch.randn(B, F, 5)
    ctrl = None if ctrl_dim is None else torch.randn(B, F, ctrl_dim)
    mask, pose_mask = torch.ones(B, Lw), torch.ones(B, F)
    T = cfg["stage2"]["diffusion_steps"]

    def step():
        t = torch.randint(0, T, (B,))
        noise = torch.randn(B, Lw - 1, code)
        total = m.losses(latents, pose, oppo, root, ctrl, mask, pose_mask, t, noise)[0]
        opt.zero_grad()
        total.backward()
        torch.nn.utils.clip_grad_norm_(m.parameters(), tr["policy_clip"])
        opt.step()
        return total.item()

    step()
    t0 = time.perf_counter()
    for _ in range(a.steps):
        step()
    dt = time.perf_counter() - t0
    print(json.dumps({"ms_per_step": dt * 1e3 / a.steps, "threads": a.threads, "batch": B}))


if __name__ == "__main__":
    main()
