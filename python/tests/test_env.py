"""pietra.TerrainEnv: Gymnasium's checker, determinism, bad input, and a rollout of the
sinusoidal policy equal to the trial `pietra generate` ran for the same map and spawn."""

from __future__ import annotations

import pathlib
from typing import Any, List
import csv
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pietra
from conftest import SMOKE


@pytest.mark.parametrize("env_id", ["pietra/RockMap-v0", "pietra/Arena-v0"])
def test_gymnasiums_checker_passes(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped)
    check_env(gym.make(env_id, normalize_actions=True).unwrapped)
    obs, info = env.reset(seed=3)
    assert isinstance(env.observation_space, gym.spaces.Dict)
    assert obs["patch"].shape == env.observation_space["patch"].shape
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


def _rollout(env: pietra.TerrainEnv, seed: int, actions: List[Any]) -> List[Any]:
    obs, _ = env.reset(seed=seed)
    out: List[Any] = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info["end"]))
        if term or trunc:
            break
    return out


def test_the_same_seed_gives_the_same_trajectory_to_the_bit() -> None:
    actions = [np.array([1.0, 0.3 * math.sin(0.05 * i)]) for i in range(300)]
    a = _rollout(pietra.TerrainEnv(SMOKE), 11, actions)
    b = _rollout(pietra.TerrainEnv(SMOKE), 11, actions)
    assert len(a) == len(b)
    for x, y in zip(a[1:], b[1:]):
        for k in x[0]:
            assert np.array_equal(x[0][k], y[0][k]), k
        assert x[1:] == y[1:]


def test_a_goal_gives_progress_as_reward_and_ends_on_arrival() -> None:
    env = pietra.TerrainEnv(SMOKE)
    obs, _ = env.reset(options={"map": 0, "trial": 0})
    x, y, yaw = obs["pose"][0], obs["pose"][1], obs["pose"][5]
    goal = (x + 1.5 * math.cos(yaw), y + 1.5 * math.sin(yaw))
    obs, _ = env.reset(options={"map": 0, "trial": 0, "goal": goal})
    total, end = 0.0, None
    for _ in range(1000):
        obs, r, term, trunc, info = env.step([1.0, 0.0])
        total += r
        if term or trunc:
            end = info["end"]
            break
    assert end == "goal", end
    assert total == pytest.approx(1.5 - math.hypot(*obs["goal"]), abs=1e-9)


def test_bad_input_raises_value_error() -> None:
    env = pietra.TerrainEnv(SMOKE)
    with pytest.raises(ValueError, match="reset"):
        env.sim.step(1.0, 0.0)
    with pytest.raises(ValueError, match="map 99 does not exist"):
        env.reset(options={"map": 99})
    with pytest.raises(ValueError, match="trial"):
        env.reset(options={"map": 0, "trial": 10_000})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step([float("nan"), 0.0])
    with pytest.raises(ValueError, match="nowhere.toml"):
        pietra.TerrainEnv("nowhere.toml")


def test_a_python_rollout_of_the_sinusoid_is_the_generate_trial(smoke_run: pathlib.Path) -> None:
    env = pietra.TerrainEnv(SMOKE)
    d = np.load(smoke_run / "export" / "dataset" / "train.npz")
    with open(smoke_run / "dataset" / "episodes.csv", newline="") as f:
        episodes = list(csv.DictReader(f))
    checked = 0
    for ep in episodes[:3]:
        m, t = int(ep["map"]), int(ep["trial"])
        speed, amp, period, phase = env.sim.trial_sinusoid(m, t)
        assert math.degrees(amp) == pytest.approx(float(ep["steer_amplitude_deg"]), abs=1e-3)
        env.reset(options={"map": m, "trial": t})
        poses, patches, end, steps = [], [], None, 0
        while end is None:
            ts = env.sim.time_s
            obs, _, term, trunc, info = env.step([speed, amp * math.sin(math.tau * ts / period + phase)])
            steps += 1
            poses.append(obs["pose"].astype(np.float32))
            patches.append(obs["patch"])
            end = info["end"] if (term or trunc) else None
        assert end == ep["end_reason"] and steps == int(ep["steps"]), (ep, end, steps)
        rows = np.nonzero((d["map_id"] == m) & (d["trial"] == t))[0]
        assert len(rows) == int(ep["n_samples"]) > 0
        # A sample at time t is the step log's entry round(t / dt) - 1 (its first entry is at dt).
        dt = float(np.float32(env.sim.dt_s))
        for i in rows:
            k = round(float(d["t_s"][i]) / dt) - 1
            assert np.array_equal(poses[k], d["pose"][i]), (m, t, k)
            assert np.array_equal(patches[k], d["features"][i]), (m, t, k)
            checked += 1
    assert checked > 0


def test_the_collection_example_runs() -> None:
    import pathlib
    import subprocess
    import sys

    example = pathlib.Path(__file__).resolve().parents[1] / "examples" / "collect_in_env.py"
    o = subprocess.run([sys.executable, str(example), SMOKE], capture_output=True, text=True)
    assert o.returncode == 0, o.stderr
    assert "steps collected" in o.stdout, o.stdout


def test_a_scenarios_user_map_is_driven_and_featured_from_its_file(tmp_path: pathlib.Path) -> None:
    # A 20 m tilted plane with a ripple, as a CSV grid (first row: the northern edge).
    n, cell = 101, 0.2
    x = np.arange(n) * cell
    grid = 0.05 * x[None, :] + 0.1 * np.sin(x[:, None])
    np.savetxt(tmp_path / "mine.csv", grid[::-1], delimiter=",", fmt="%.6f")
    scenario = tmp_path / "user.toml"
    scenario.write_text(
        open(SMOKE).read()
        + '\n[[user_map]]\npath = "mine.csv"\ncell_m = 0.2\nheight_scale_m = 1.0\nsplit = "test"\n'
    )
    env = pietra.TerrainEnv(str(scenario))
    assert env.sim.n_maps == 4 and env.sim.split(3) == "test"
    obs, info = env.reset(seed=1, options={"map": 3, "trial": 0})
    heights, got_cell = env.sim.heights()
    assert got_cell == cell
    expected = np.loadtxt(tmp_path / "mine.csv", delimiter=",")[::-1].astype(np.float32)
    assert np.array_equal(heights, expected)
    for _ in range(20):
        obs, *_ = env.step([1.0, 0.1])
    x, y, _, _, _, yaw = np.asarray(obs["pose"], dtype=np.float32).astype(np.float64)
    patch = pietra.features(str(scenario), 3, np.array([[x, y, yaw]]))[0]
    assert np.array_equal(patch, obs["patch"])
    # A user map that does not load is the library's one-line error.
    (tmp_path / "mine.csv").unlink()
    with pytest.raises(ValueError, match="mine.csv"):
        pietra.TerrainEnv(str(scenario)).reset(options={"map": 3})
