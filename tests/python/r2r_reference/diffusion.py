"""Spec §3.4: cosine schedule, q_sample, DDIM (eta 0) as the reference samples and strided."""
import math

import numpy as np
import torch


class CosineSchedule:
    def __init__(self, T=1000):
        self.T = T
        f = lambda s: math.cos((s + 0.008) / 1.008 * math.pi / 2) ** 2
        betas = np.array([min(1 - f((i + 1) / T) / f(i / T), 0.999) for i in range(T)], dtype=np.float64)
        self.alphas_cumprod = np.cumprod(1.0 - betas)

    def q_sample(self, x0, t, noise):
        ab = torch.from_numpy(self.alphas_cumprod).float()[t].view(-1, *([1] * (x0.dim() - 1)))
        return ab.sqrt() * x0 + (1 - ab).sqrt() * noise

    def ddim_step(self, x_t, x0, t, t_prev):
        ab = self.alphas_cumprod[t]
        ab_prev = 1.0 if t_prev is None else self.alphas_cumprod[t_prev]
        eps = (math.sqrt(1.0 / ab) * x_t - x0) / math.sqrt(1.0 / ab - 1.0)
        return x0 * math.sqrt(ab_prev) + math.sqrt(1 - ab_prev) * eps

    def reference_timesteps(self, steps=50):
        return list(range(steps))[::-1]

    def strided_timesteps(self, steps):
        s = max(1, min(steps, self.T))
        if s == 1:
            return [self.T - 1]
        v = sorted({int(math.floor(i * (self.T - 1) / (s - 1) + 0.5)) for i in range(s)})
        return v[::-1]

    def sample(self, model, noise, steps=50, strided=False):
        ts = self.strided_timesteps(steps) if strided else self.reference_timesteps(steps)
        x = math.sqrt(1 - self.alphas_cumprod[ts[0]]) * noise
        for i, t in enumerate(ts):
            x0 = model(x, t)
            if strided:
                prev = ts[i + 1] if i + 1 < len(ts) else None
            else:
                prev = t - 1 if t > 0 else None
            x = self.ddim_step(x, x0, t, prev)
        return x
