"""Stage 2 (spec §3.2-3.6): condition transformer + diffusion head (`network.*`) and the online decoder
(`decoder.*`), with the training losses of §4.3."""
import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from .diffusion import CosineSchedule


def sinusoidal(max_len, d):
    position = torch.arange(max_len).float().unsqueeze(1)
    div_term = torch.exp(torch.arange(0, d, 2).float() * (-math.log(10000.0) / d))
    pe = torch.zeros(max_len, d)
    pe[:, 0::2] = torch.sin(position * div_term)
    pe[:, 1::2] = torch.cos(position * div_term)
    return pe


def encoder(t):
    layer = nn.TransformerEncoderLayer(t["d_model"], t["heads"], t["ff"], t["dropout"], activation="gelu",
                                       batch_first=True, norm_first=False)
    return nn.TransformerEncoder(layer, t["layers"], enable_nested_tensor=False)


class TimestepEmbedder(nn.Module):
    def __init__(self, d):
        super().__init__()
        self.time_embed = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))


class OutputProcess(nn.Module):
    def __init__(self, d, code):
        super().__init__()
        self.poseFinal = nn.Linear(d, code)


class InputProcess(nn.Module):
    def __init__(self, code, d):
        super().__init__()
        self.poseEmbedding = nn.Linear(code, d)


class ConditionNet(nn.Module):
    def __init__(self, s2, code):
        super().__init__()
        d = s2["condition"]["d_model"]
        self.embed_latent = nn.Linear(code, d)
        self.embed_oppo = nn.Linear(s2["opponent_dim"], d)
        self.embed_ctrl = nn.Linear(s2["ctrl_dim"], d) if s2.get("ctrl_dim") else None
        self.embed_timestep = TimestepEmbedder(d)
        self.mlps = nn.Sequential(nn.Linear(code + d, d))
        self.output_process = OutputProcess(d, code)
        if s2.get("unused_input_process"):
            self.input_process = InputProcess(code, d)
        self.seqTransEncoder = encoder(s2["condition"])
        self.register_buffer("pe", sinusoidal(max(s2["diffusion_steps"], s2["block_size"] + 16), d), persistent=False)
        self.drop = nn.Dropout(s2["condition"]["dropout"])

    def condition(self, latents, oppo, ctrl=None, valid=None):
        L = latents.shape[1]
        tok = self.embed_latent(latents) + self.embed_oppo(oppo)
        if self.embed_ctrl is not None and ctrl is not None:
            tok = tok + self.embed_ctrl(ctrl)
        tok = self.drop(tok + self.pe[:L].unsqueeze(0))
        causal = nn.Transformer.generate_square_subsequent_mask(L)
        pad = None if valid is None else (valid == 0)
        return self.seqTransEncoder(tok, mask=causal, src_key_padding_mask=pad, is_causal=False)

    def temb(self, t):
        return self.embed_timestep.time_embed(self.pe[t])

    def head(self, x_t, t, cond):
        c = cond + self.temb(t).unsqueeze(1)
        return self.output_process.poseFinal(self.mlps(torch.cat([x_t, c], -1)))


class OnlineDecoder(nn.Module):
    def __init__(self, s2, pose_dim, code):
        super().__init__()
        d = s2["decoder"]["d_model"]
        self.embed_pose = nn.Linear(pose_dim, d)
        self.embed_root2oppo = nn.Linear(s2["root_dim"], d)
        self.embed_ctrl = nn.Linear(s2["ctrl_dim"], d) if s2.get("ctrl_dim") else None
        self.embed_latents = nn.Linear(code, d)
        self.pose_head = nn.Linear(d, pose_dim)
        self.root2oppo_head = nn.Linear(d, s2["root_dim"])
        self.seqTransEncoder = encoder(s2["decoder"])
        self.register_buffer("pe", sinusoidal(16, d), persistent=False)
        self.drop = nn.Dropout(s2["decoder"]["dropout"])

    def forward(self, pose, root, ctrl, z_prev, z_new):
        parts = [self.embed_pose(pose), self.embed_root2oppo(root)]
        if self.embed_ctrl is not None and ctrl is not None:
            parts.append(self.embed_ctrl(ctrl))
        parts += [self.embed_latents(z_prev).unsqueeze(1), self.embed_latents(z_new).unsqueeze(1)]
        tok = torch.cat(parts, 1)
        tok = self.drop(tok + self.pe[: tok.shape[1]].unsqueeze(0))
        out = self.seqTransEncoder(tok)
        return self.pose_head(out[:, 0:4]), self.root2oppo_head(out[:, 4:8])


class Stage2(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        s2, code = cfg["stage2"], cfg["vq"]["code_dim"]
        self.network = ConditionNet(s2, code)
        self.decoder = OnlineDecoder(s2, cfg["vq"]["input_dim"], code)
        self.schedule = CosineSchedule(s2["diffusion_steps"])
        self.regression = bool(s2.get("regression_head", False))

    def losses(self, latents, pose, oppo, root, ctrl, mask, pose_mask, t, noise):
        B, Lw, C = latents.shape
        L = Lw - 1
        cond = self.network.condition(latents[:, :L], oppo[:, 0:4 * L:4],
                                      None if ctrl is None else ctrl[:, 0:4 * L:4], mask[:, :L])
        target = latents[:, 1:]
        if self.regression:
            x_t, t = torch.zeros_like(target), torch.zeros(B, dtype=torch.long)
        else:
            x_t = self.schedule.q_sample(target, t, noise)
        x0 = self.network.head(x_t, t, cond)
        diff = (((x0 - target) ** 2).mean(-1) * mask[:, 1:]).mean()
        N = B * L
        fr = lambda x, s: x[:, s:s + 4 * L].reshape(N, 4, x.shape[-1])
        po, ro = self.decoder(fr(pose, 0), fr(root, 0), None if ctrl is None else fr(ctrl, 0),
                              latents[:, :L].reshape(N, C), x0.reshape(N, C))
        pm = pose_mask[:, 4:4 + 4 * L]
        lp = (((po - fr(pose, 4)) ** 2).mean(-1).reshape(B, 4 * L) * pm).mean()
        lr = (((ro - fr(root, 4)) ** 2).mean(-1).reshape(B, 4 * L) * pm).mean()
        return diff + lp + lr, diff, lp, lr
