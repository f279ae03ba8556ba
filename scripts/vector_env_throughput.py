#!/usr/bin/env python3
"""Environment steps per second of pietra.VectorTerrainEnv against Gymnasium's SyncVectorEnv of
single pietra.TerrainEnv environments, for several numbers of cars, on one machine in one run.

    python3 scripts/vector_env_throughput.py [SCENARIO] [--steps K] [--envs 1,2,4,...]

Each arm resets with seed 0 and then steps K times with the same seeded random actions (cars
autoreset as their episodes end); an env step is one car advanced one physics step, so a row's
rate is N * K / wall time (the best of three repetitions, the two arms interleaved). Prints a Markdown table headed by the
CPU model and the thread count; both arms produce the same observations (tests/test_vector.py).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Callable, List

import numpy as np
from gymnasium.vector import SyncVectorEnv

import pietra


def cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "an unknown CPU"


def rate_once(make: Callable[[], object], n: int, steps: int) -> float:
    env = make()
    env.reset(seed=0)  # type: ignore[attr-defined]
    rng = np.random.default_rng(1)
    acts = [np.column_stack([rng.uniform(0, 2, n), rng.uniform(-0.4, 0.4, n)]) for _ in range(steps)]
    t0 = time.perf_counter()
    for a in acts:
        env.step(a)  # type: ignore[attr-defined]
    wall = time.perf_counter() - t0
    env.close()  # type: ignore[attr-defined]
    return n * steps / wall


def rates(makers: List[Callable[[], object]], n: int, steps: int) -> List[float]:
    """The best of three repetitions per arm, the arms interleaved (a drift of the machine's
    speed hits both)."""
    best = [0.0] * len(makers)
    for _ in range(3):
        for k, make in enumerate(makers):
            best[k] = max(best[k], rate_once(make, n, steps))
    return best


def main(argv: List[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="scenarios/smoke.toml")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--envs", default="1,2,4,8,16,32")
    a = ap.parse_args(argv)
    try:
        counts = [int(x) for x in a.envs.split(",")]
    except ValueError:
        print(f"error: --envs {a.envs!r}: give counts like 1,2,4", file=sys.stderr)
        return 2
    if a.steps < 1 or not counts or min(counts) < 1:
        print("error: --steps and every count of --envs must be at least 1", file=sys.stderr)
        return 2
    threads = os.cpu_count() or 1
    print(f"{cpu()}, {threads} threads; scenario {a.scenario}, {a.steps} steps per arm\n")
    print("| cars | VectorTerrainEnv (steps/s) | SyncVectorEnv of TerrainEnv (steps/s) | ratio |")
    print("|---|---|---|---|")
    for n in counts:
        ours, sync = rates(
            [
                lambda: pietra.VectorTerrainEnv(n, a.scenario),
                lambda: SyncVectorEnv([lambda: pietra.TerrainEnv(a.scenario) for _ in range(n)]),
            ],
            n,
            a.steps,
        )
        print(f"| {n} | {ours:,.0f} | {sync:,.0f} | {ours / sync:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
