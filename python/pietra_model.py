"""PIETRA's evidential network in PyTorch: loads the weights that `pietra export` writes.

    import json, torch
    from safetensors.torch import load_file
    from pietra_model import PietraNet
    cfg = json.load(open("models/PIETRA.json"))
    net = PietraNet(cfg)
    net.load_state_dict(load_file("models/PIETRA.safetensors"))
    pmf = net(features, prior_pmf)  # [n, C, H, W], [n, 4, B] -> [n, 4, B]

The arithmetic is the harness's (MATH.md): features normalised with the training split's
statistics, an MLP encoder to the latent z, four decoders with a softmax each, a radial flow
giving log q(z), and for the evidential methods the Dirichlet posterior
beta = B * prior + exp(clamp(log q + log N + log s_k, -30, 30)) * p, whose mean is returned.
"""

import math

import torch
import torch.nn.functional as F
from torch import nn


class Mlp(nn.Module):
    """Linear layers with ReLU between them (none after the last)."""

    def __init__(self, sizes):
        super().__init__()
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))

    def forward(self, x):
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i < len(self.layers) - 1:
                x = F.relu(x)
        return x


class RadialFlow(nn.Module):
    """NatPN's radial flow: log q(z) of the latent."""

    def __init__(self, dim, layers):
        super().__init__()
        self.z0 = nn.Parameter(torch.zeros(layers, dim))
        self.a = nn.Parameter(torch.zeros(layers))
        self.b = nn.Parameter(torch.zeros(layers))

    def log_prob(self, z):
        d = z.shape[1]
        alpha = F.softplus(self.a)
        beta = F.softplus(self.b) - alpha
        logdet = torch.zeros(z.shape[0], dtype=z.dtype)
        for l in range(self.z0.shape[0]):
            diff = z - self.z0[l]
            r = diff.square().sum(1, keepdim=True).sqrt()
            h = 1.0 / (alpha[l] + r)
            bh = beta[l] * h
            z = z + diff * bh
            one_bh = bh + 1.0
            logdet = logdet + (one_bh.log() * (d - 1) + (one_bh - bh * h * r).log()).squeeze(1)
        return -0.5 * (z.square().sum(1) + d * math.log(2 * math.pi)) + logdet


class PietraNet(nn.Module):
    """The network of one exported model; `cfg` is its JSON sidecar."""

    def __init__(self, cfg):
        super().__init__()
        net = cfg["net"]
        d, b = net["latent_dim"], net["n_bins"]
        self.encoder = Mlp([net["n_features"], *net["encoder_hidden"], d])
        self.decoders = nn.ModuleList(Mlp([d, net["decoder_hidden"], b]) for _ in range(4))
        self.flow = RadialFlow(d, net["flow_layers"])
        self.scaler = Mlp([d, net["scaler_hidden"], 4])
        self.register_buffer("norm_mean", torch.zeros(net["n_features"]))
        self.register_buffer("norm_std", torch.ones(net["n_features"]))
        self.prior = cfg["prior"]  # "physics", "uniform" or "none"
        self.evidence_scales = cfg["evidence_scales"]
        self.log_budget = cfg["log_budget"]

    def forward(self, features, prior_pmf=None):
        """Expected PMFs [n, 4, B] of (linear traction, angular traction, |roll|, |pitch|) for
        raw features [n, C, H, W]; `prior_pmf` [n, 4, B] (the npz's `prior_pmf`) for PIETRA."""
        x = (features.reshape(features.shape[0], -1) - self.norm_mean) / self.norm_std
        z = self.encoder(x)
        probs = torch.stack([F.softmax(dec(z), dim=1) for dec in self.decoders], dim=1)
        if self.prior == "none":
            return probs
        b = probs.shape[2]
        log_n = (self.flow.log_prob(z) + self.log_budget)[:, None].expand(-1, 4)
        if self.evidence_scales:
            log_n = log_n + F.logsigmoid(self.scaler(z))
        log_n = log_n.clamp(-30.0, 30.0)
        if self.prior == "physics":
            if prior_pmf is None:
                raise ValueError("this model's prior is the physics prior: pass prior_pmf")
            p0 = prior_pmf
        else:
            p0 = torch.full_like(probs, 1.0 / b)
        beta = p0 * b + probs * log_n.exp()[..., None]
        return beta / beta.sum(2, keepdim=True)
