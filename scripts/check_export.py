#!/usr/bin/env python3
"""Checks a `pietra export` folder from Python: every model loads into PietraNet with
load_state_dict (strict) and reproduces the harness's own test PMFs (predictions/*.npz).

    python3 scripts/check_export.py results/smoke/export

Needs numpy, torch and safetensors. Prints the largest absolute PMF difference per model and
exits 1 when one exceeds 1e-5.
"""
import json
import sys
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file

root = Path(sys.argv[1] if len(sys.argv) > 1 else "results/smoke/export")
sys.path.insert(0, str(root))
from pietra_model import PietraNet  # noqa: E402

test = np.load(root / "dataset" / "test.npz")
x = torch.from_numpy(test["features"])
prior = torch.from_numpy(test["prior_pmf"])
worst = 0.0
for side in sorted((root / "models").glob("*.json")):
    cfg = json.loads(side.read_text())
    net = PietraNet(cfg)
    net.load_state_dict(load_file(side.with_suffix(".safetensors")))
    with torch.no_grad():
        pmf = net(x, prior).numpy()
    want = np.load(root / "predictions" / f"{cfg['method']}.npz")["pmf"]
    diff = float(np.abs(pmf - want).max())
    worst = max(worst, diff)
    print(f"{cfg['method']:8s} {pmf.shape} max |torch - pietra| = {diff:.3g}")
sys.exit(0 if worst <= 1e-5 else 1)
