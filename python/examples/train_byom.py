#!/usr/bin/env python3
"""Train a small traversability model on `pietra export`'s dataset and write it as ONNX.

    python3 python/examples/train_byom.py EXPORT_DIR OUT.onnx [--evidential] [--epochs N]

EXPORT_DIR is the folder `pietra export` writes (`<out>/export`); the model trains on
`dataset/train.npz`, keeps the epoch of lowest validation EMD2 on `dataset/val.npz`, and is
exported with the contract's names (docs/byom.md): input `features` f32 [N, 3, H, W], raw, as in
the npz; output `pmf` f32 [N, 4, B]; with --evidential also `log_evidence` f32 [N, 4], which
pietra combines with its physics prior as PIETRA's posterior does. Needs torch, numpy and onnx.
"""
import argparse
import json
import os
import warnings

import numpy as np
import torch
from torch import nn


class ByomNet(nn.Module):
    """A small convolutional encoder over the patch, four 12-bin heads, optionally a
    per-parameter log evidence (here a plain output head, not a density)."""

    def __init__(self, channels, h, w, n_bins, mean, std, evidential):
        super().__init__()
        self.register_buffer("mean", torch.from_numpy(mean))
        self.register_buffer("std", torch.from_numpy(std))
        self.encoder = nn.Sequential(
            nn.Conv2d(channels, 16, 3, padding=1), nn.ReLU(),
            nn.Conv2d(16, 16, 3, padding=1), nn.ReLU(),
            nn.AdaptiveAvgPool2d((4, 4)), nn.Flatten(),
            nn.Linear(16 * 16, 64), nn.ReLU(),
        )
        self.heads = nn.Linear(64, 4 * n_bins)
        self.evidence = nn.Linear(64, 4) if evidential else None
        self.n_bins = n_bins

    def forward(self, features):
        z = self.encoder((features - self.mean) / self.std)
        pmf = torch.softmax(self.heads(z).reshape(-1, 4, self.n_bins), dim=-1)
        if self.evidence is None:
            return pmf
        return pmf, self.evidence(z)


def emd2(pmf, onehot):
    """Squared earth mover's distance between PMFs on one ordered grid, per parameter."""
    return ((torch.cumsum(pmf, -1) - torch.cumsum(onehot, -1)) ** 2).sum(-1)


def onehot_targets(d, meta):
    """One-hot bins of the targets `[n, 4, B]`: pietra's bins (`dataset.json`'s lo, hi, n;
    bin floor((v - lo) / width), clamped to the grid)."""
    t = d["targets"].astype(np.float64)
    n = t.shape[0]
    nb = meta["bins"][0]["n"]
    out = np.zeros((n, 4, nb), np.float32)
    for k, b in enumerate(meta["bins"]):
        width = (b["hi"] - b["lo"]) / b["n"]
        idx = np.clip(np.floor((t[:, k] - b["lo"]) / width), 0, b["n"] - 1)
        idx = np.nan_to_num(idx).astype(np.int64)
        out[np.arange(n), k, idx] = 1.0
    return torch.from_numpy(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("export_dir")
    ap.add_argument("out_onnx")
    ap.add_argument("--evidential", action="store_true")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.manual_seed(a.seed)
    meta = json.load(open(os.path.join(a.export_dir, "dataset", "dataset.json")))
    tr = np.load(os.path.join(a.export_dir, "dataset", "train.npz"))
    va = np.load(os.path.join(a.export_dir, "dataset", "val.npz"))
    x_tr = torch.from_numpy(tr["features"].astype(np.float32))
    x_va = torch.from_numpy(va["features"].astype(np.float32))
    y_tr, y_va = onehot_targets(tr, meta), onehot_targets(va, meta)
    m_tr = torch.from_numpy(tr["mask"].astype(np.float32))
    m_va = torch.from_numpy(va["mask"].astype(np.float32))
    _, c, h, w = x_tr.shape
    mean = x_tr.mean(0).numpy()
    std = np.maximum(x_tr.std(0).numpy(), 1e-6)
    net = ByomNet(c, h, w, meta["bins"][0]["n"], mean, std, a.evidential)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)

    def loss_of(x, y, m):
        out = net(x)
        pmf = out[0] if a.evidential else out
        err = (emd2(pmf, y) * m).sum() / m.sum().clamp(min=1)
        if a.evidential:
            # The evidence head learns to be high where the heads are right (a simple
            # stand-in for a density): regress log n toward -log(EMD2).
            target = (-torch.log(emd2(pmf, y).detach() + 1e-3)).clamp(-5, 10)
            err = err + 0.01 * (((out[1] - target) ** 2) * m).sum() / m.sum().clamp(min=1)
        return err

    best, best_state = float("inf"), None
    n = x_tr.shape[0]
    for epoch in range(a.epochs):
        net.train()
        perm = torch.randperm(n)
        for i in range(0, n, 256):
            b = perm[i:i + 256]
            opt.zero_grad()
            loss_of(x_tr[b], y_tr[b], m_tr[b]).backward()
            opt.step()
        net.eval()
        with torch.no_grad():
            v = loss_of(x_va, y_va, m_va).item()
        if v < best:
            best, best_state = v, {k: t.clone() for k, t in net.state_dict().items()}
        print(f"epoch {epoch + 1}: validation loss {v:.4f}")
    net.load_state_dict(best_state)
    net.eval()
    outputs = ["pmf", "log_evidence"] if a.evidential else ["pmf"]
    axes = {"features": {0: "N"}, **{o: {0: "N"} for o in outputs}}
    with warnings.catch_warnings():
        # The TorchScript exporter needs nothing beyond torch and onnx (dynamo needs onnxscript).
        warnings.simplefilter("ignore")
        torch.onnx.export(net, (x_va[:2],), a.out_onnx, input_names=["features"],
                          output_names=outputs, dynamic_axes=axes, opset_version=17,
                          dynamo=False)
    print(f"wrote {a.out_onnx} (best validation loss {best:.4f})")


if __name__ == "__main__":
    main()
