"""Stage 1 (spec §3.1): T2M-GPT-style conv VQ-VAE with the EMA/reset quantiser."""
import torch
import torch.nn as nn
import torch.nn.functional as F


class ResConvBlock(nn.Module):
    def __init__(self, width, dilation):
        super().__init__()
        self.conv1 = nn.Conv1d(width, width, 3, 1, padding=dilation, dilation=dilation)
        self.conv2 = nn.Conv1d(width, width, 1, 1, 0)

    def forward(self, x):
        return x + self.conv2(F.relu(self.conv1(F.relu(x))))


class Resnet1D(nn.Module):
    def __init__(self, width, depth, growth, reverse=True):
        super().__init__()
        dil = [growth ** d for d in range(depth)]
        if reverse:
            dil = dil[::-1]
        self.model = nn.Sequential(*[ResConvBlock(width, d) for d in dil])

    def forward(self, x):
        return self.model(x)


class Encoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        w = c["width"]
        blocks = [nn.Conv1d(c["input_dim"], w, 3, 1, 1), nn.ReLU()]
        for _ in range(c["down_t"]):
            blocks.append(nn.Sequential(nn.Conv1d(w, w, 4, 2, 1),
                                        Resnet1D(w, c["depth"], c["dilation_growth"], c["reverse_dilation"])))
        blocks.append(nn.Conv1d(w, c["code_dim"], 3, 1, 1))
        self.model = nn.Sequential(*blocks)

    def forward(self, x):
        return self.model(x)


class Decoder(nn.Module):
    def __init__(self, c):
        super().__init__()
        w = c["width"]
        blocks = [nn.Conv1d(c["code_dim"], w, 3, 1, 1), nn.ReLU()]
        for _ in range(c["down_t"]):
            blocks.append(nn.Sequential(Resnet1D(w, c["depth"], c["dilation_growth"], c["reverse_dilation"]),
                                        nn.Upsample(scale_factor=2, mode="nearest"),
                                        nn.Conv1d(w, w, 3, 1, 1)))
        blocks += [nn.Conv1d(w, w, 3, 1, 1), nn.ReLU(), nn.Conv1d(w, c["input_dim"], 3, 1, 1)]
        self.model = nn.Sequential(*blocks)

    def forward(self, x):
        return self.model(x)


class QuantizeEMAReset(nn.Module):
    def __init__(self, nb_code, code_dim, mu):
        super().__init__()
        self.nb_code, self.code_dim, self.mu = nb_code, code_dim, mu
        self.register_buffer("codebook", torch.zeros(nb_code, code_dim))
        self.code_sum = torch.zeros(nb_code, code_dim)
        self.code_count = torch.zeros(nb_code)
        self.init = False

    def _tile(self, x):
        n, d = x.shape
        if n < self.nb_code:
            reps = (self.nb_code + n - 1) // n
            out = x.repeat(reps, 1)
            return out + torch.randn_like(out) * (0.01 / d ** 0.5)
        return x

    def init_codebook(self, x):
        out = self._tile(x)[: self.nb_code]
        self.codebook = out.clone()
        self.code_sum = out.clone()
        self.code_count = torch.ones(self.nb_code)
        self.init = True

    def quantize(self, x):
        kw = self.codebook.t()
        dist = (x ** 2).sum(-1, keepdim=True) - 2 * x @ kw + (kw ** 2).sum(0, keepdim=True)
        return dist.min(-1)[1]

    @torch.no_grad()
    def update_codebook(self, x, idx):
        onehot = torch.zeros(self.nb_code, x.shape[0])
        onehot.scatter_(0, idx.view(1, -1), 1)
        s = onehot @ x
        c = onehot.sum(-1)
        rand = self._tile(x)[: self.nb_code]
        self.code_sum = self.mu * self.code_sum + (1 - self.mu) * s
        self.code_count = self.mu * self.code_count + (1 - self.mu) * c
        usage = (self.code_count.view(-1, 1) >= 1.0).float()
        upd = self.code_sum / self.code_count.view(-1, 1)
        self.codebook = usage * upd + (1 - usage) * rand

    def forward(self, z):  # z (B, C, L)
        b, c, l = z.shape
        x = z.permute(0, 2, 1).reshape(-1, c)
        if self.training and not self.init:
            self.init_codebook(x.detach())
        idx = self.quantize(x)
        xq = F.embedding(idx, self.codebook)  # looked up before the update, as T2M-GPT
        if self.training:
            self.update_codebook(x.detach(), idx)
        commit = F.mse_loss(x, xq.detach())
        xq = x + (xq - x).detach()
        return xq.view(b, l, c).permute(0, 2, 1), idx.view(b, l), commit


class VQVAE(nn.Module):
    """Works on normalised agent features (B, T, 256)."""

    def __init__(self, c):
        super().__init__()
        self.encoder = Encoder(c)
        self.decoder = Decoder(c)
        self.quantizer = QuantizeEMAReset(c["codebook_size"], c["code_dim"], c["ema_decay"])

    def encode_continuous(self, x):
        return self.encoder(x.permute(0, 2, 1)).permute(0, 2, 1)

    def encode(self, x):
        z = self.encode_continuous(x)
        b, l, c = z.shape
        return self.quantizer.quantize(z.reshape(-1, c)).view(b, l)

    def dequantize(self, idx):
        return F.embedding(idx, self.quantizer.codebook)

    def decode(self, z):
        return self.decoder(z.permute(0, 2, 1)).permute(0, 2, 1)

    def forward(self, x):
        zq, idx, commit = self.quantizer(self.encoder(x.permute(0, 2, 1)))
        return self.decoder(zq).permute(0, 2, 1), commit, idx

    def load_rust(self, state):
        sd = {k: v for k, v in state.items() if not k.startswith("quantizer.")}
        missing, unexpected = self.load_state_dict(sd, strict=False)
        missing = [m for m in missing if m != "quantizer.codebook"]
        assert not missing and not unexpected, (missing, unexpected)
        self.quantizer.codebook = state["quantizer.codebook"].clone()
        if "quantizer.code_sum" in state:
            self.quantizer.code_sum = state["quantizer.code_sum"].clone()
            self.quantizer.code_count = state["quantizer.code_count"].clone()
            self.quantizer.init = bool(state["quantizer.initialised"].item() > 0.5)
