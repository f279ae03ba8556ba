"""Collect drives with your own policy in pietra's simulator and fit a model on them.

    python python/examples/collect_in_env.py [scenario.toml]

A random-steering policy drives episodes on the scenario's training maps in
``pietra.TerrainEnv``; every step gives the features under the car and the linear traction it
realised (forward speed / commanded speed, psi1 as the dataset defines it, clipped to [0, 1]).
A least-squares fit of psi1 on simple patch statistics then shows the loop end to end; with
PyTorch installed, put your network there instead.
"""

from __future__ import annotations

import sys
from typing import List, Tuple

import numpy as np
import numpy.typing as npt

import pietra


def collect(
    env: pietra.TerrainEnv, episodes: int, rng: np.random.Generator
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    x: List[List[float]] = []
    y: List[float] = []
    for e in range(episodes):
        obs, info = env.reset(seed=int(rng.integers(1 << 31)))
        if info["split"] != "train":
            continue
        speed, steer = 1.5, 0.0
        while True:
            steer = float(np.clip(steer + rng.normal(0, 0.02), -0.5, 0.5))
            obs, _, term, trunc, info = env.step([speed, steer])
            p = obs["patch"]
            # Features: mean, spread and slope along the heading of the elevation channel.
            elev = p[0]
            x.append([1.0, float(elev.std()), float(elev[-1].mean() - elev[0].mean()), float(p[1].mean())])
            y.append(float(np.clip(obs["velocity"][0] / speed, 0.0, 1.0)))
            if term or trunc:
                break
    return np.array(x), np.array(y)


def main() -> None:
    scenario = sys.argv[1] if len(sys.argv) > 1 else None
    env = pietra.TerrainEnv(scenario)
    rng = np.random.default_rng(0)
    x, y = collect(env, 6, rng)
    w, *_ = np.linalg.lstsq(x, y, rcond=None)
    err = float(np.sqrt(np.mean((x @ w - y) ** 2)))
    print(f"{len(y)} steps collected; psi1 ~ {np.round(w, 3)} (RMS error {err:.3f})")


if __name__ == "__main__":
    main()
