"""PyTorch peer of `ringside bench policy`: one policy step of the same network (condition transformer over
the full 15-latent window, the 50 DDIM steps of the affine head on the last position — collapsed into one
affine map like the Rust runtime, or one by one with --stepwise —, online decoder), random weights, eval
mode, no grad. Prints one JSON line with ms per generated frame per fighter."""
import json
import math
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from r2r_reference import bench_args  # noqa: E402
from r2r_reference.network import Stage2  # noqa: E402


def main():
    a, cfg = bench_args.parse(1, [("--stepwise", dict(action="store_true", help="run the 50 DDIM steps one by one instead of collapsed"))])
    torch.manual_seed(0)
    m = Stage2(cfg).eval()
    net, dec, sch = m.network, m.decoder, m.schedule
    code, L, B = cfg["vq"]["code_dim"], cfg["stage2"]["block_size"], a.batch
    steps = cfg["stage2"]["sample_steps"]
    ts = list(range(steps))[::-1]
    with torch.no_grad():
        # The head folded into one affine map (as the Rust runtime does), and temb for the 50 timesteps.
        w1, b1 = net.mlps[0].weight, net.mlps[0].bias
        w2, b2 = net.output_process.poseFinal.weight, net.output_process.poseFinal.bias
        A_t = (w2 @ w1[:, :code]).t().contiguous()
        B_t = (w2 @ w1[:, code:]).t().contiguous()
        c = w2 @ b1 + b2
        temb = [net.temb(torch.tensor([t])) for t in ts]
        # The whole DDIM chain folded into one affine map (as the Rust runtime does by default):
        # x = eps M + (P B) N + k, accumulated in float64.
        Ad, Bd, cd = A_t.double(), B_t.double(), c.double()
        eye = torch.eye(code, dtype=torch.float64)
        M = eye * math.sqrt(1 - sch.alphas_cumprod[ts[0]])
        N = torch.zeros(code, code, dtype=torch.float64)
        k = torch.zeros(1, code, dtype=torch.float64)
        for t, te in zip(ts, temb):
            ab = sch.alphas_cumprod[t]
            abp = sch.alphas_cumprod[t - 1] if t > 0 else 1.0
            r = math.sqrt(1 / ab - 1)
            u = math.sqrt(abp) - math.sqrt(1 - abp) / r
            v = math.sqrt(1 - abp) / (math.sqrt(ab) * r)
            G = Ad * u + eye * v
            M, N, k = M @ G, N @ G + eye * u, k @ G + (te.double() @ Bd + cd) * u
        M, BN, kf = M.float(), (Bd @ N).float(), k.float()
        lat = torch.full((B, L, code), 0.1)
        opp = torch.full((B, L, 252), 0.1)
        pose = torch.full((B, 4, 256), 0.1)
        root = torch.full((B, 4, 5), 0.1)

        def step():
            p = net.condition(lat, opp)[:, -1:]
            if a.stepwise:
                x = torch.randn(B, 1, code) * math.sqrt(1 - sch.alphas_cumprod[ts[0]])
                for t, te in zip(ts, temb):
                    x0 = x @ A_t + ((p + te.unsqueeze(0)) @ B_t + c)
                    x = sch.ddim_step(x, x0, t, t - 1 if t > 0 else None)
            else:
                x = torch.randn(B, 1, code) @ M + p @ BN + kf
            out = dec(pose, root, None, lat[:, -1], x[:, 0])
            return out[0].sum().item()

        step()
        t0 = time.perf_counter()
        for _ in range(a.steps):
            step()
        dt = time.perf_counter() - t0
    print(json.dumps({"ms_per_frame": dt * 1e3 / (a.steps * 4 * B), "threads": a.threads, "batch": B}))


if __name__ == "__main__":
    main()
