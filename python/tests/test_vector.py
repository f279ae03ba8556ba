"""pietra.VectorTerrainEnv against Gymnasium's SyncVectorEnv of single environments (bit for
bit, in every autoreset mode), the vector-env checks Gymnasium's single-env checker makes, and
cloning an environment (get_state / set_state, deepcopy, pickle, cloudpickle)."""

from __future__ import annotations

import copy
import math
import pickle
from typing import Any, Dict, List, Tuple

import cloudpickle  # type: ignore[import-untyped]
import gymnasium as gym
import numpy as np
import numpy.typing as npt
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import pietra
from conftest import SMOKE

Step = Tuple[Any, npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], Dict[str, Any]]


def _sync(n: int, **kwargs: Any) -> SyncVectorEnv:
    mode = kwargs.pop("autoreset_mode", AutoresetMode.NEXT_STEP)
    return SyncVectorEnv(
        [lambda: pietra.TerrainEnv(SMOKE, **kwargs) for _ in range(n)], autoreset_mode=mode
    )


def _actions(n: int, steps: int, seed: int) -> List[npt.NDArray[np.float64]]:
    rng = np.random.default_rng(seed)
    # Fast and hard-steered: trials end (stuck, left the map, time limit) and cars autoreset.
    return [np.column_stack([rng.uniform(-1, 6, n), rng.uniform(-0.6, 0.6, n)]) for _ in range(steps)]


def _same(a: Any, b: Any, what: str) -> None:
    assert data_equivalence(a, b, exact=True), what


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_the_vector_env_equals_n_single_envs_to_the_bit(mode: AutoresetMode) -> None:
    n, steps = 4, 1000  # past the smoke trials' 8 s time limit (800 steps): every car ends once
    ours = pietra.VectorTerrainEnv(n, SMOKE, threads=2, autoreset_mode=mode)
    ref = _sync(n, autoreset_mode=mode)
    assert ours.single_observation_space == ref.single_observation_space
    assert ours.single_action_space == ref.single_action_space
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    assert ours.metadata["autoreset_mode"] == ref.metadata["autoreset_mode"]
    goal = {"goal": (12.0, 12.0)}
    _same(ours.reset(seed=5, options=goal), ref.reset(seed=5, options=goal), "reset")
    ends = 0
    terms = truncs = np.zeros(n, dtype=np.bool_)
    for k, a in enumerate(_actions(n, steps, 1)):
        if mode == AutoresetMode.DISABLED and k and (terms | truncs).any():
            mask = terms | truncs
            o = {"reset_mask": mask, **goal}
            _same(ours.reset(options=dict(o)), ref.reset(options=dict(o)), f"masked reset {k}")
        got: Step = ours.step(a)
        want: Step = ref.step(a)
        for i, what in enumerate(("obs", "rewards", "terminations", "truncations", "infos")):
            _same(got[i], want[i], f"step {k}: {what}")
        terms, truncs = got[2], got[3]
        ends += int((terms | truncs).sum())
    assert ends >= n, f"only {ends} episodes ended: autoreset not exercised"


def test_the_vector_env_passes_gymnasiums_checks() -> None:
    v = pietra.VectorTerrainEnv(3, SMOKE, normalize_actions=True)
    # Reset: the observation in the batched space; equal seeds, equal observations; options.
    o1, info = v.reset(seed=11)
    assert v.observation_space.contains(o1)
    assert set(info) >= {"end", "map", "trial", "split", "time_s", "_map"}
    o2, _ = v.reset(seed=11)
    _same(o1, o2, "seeded reset")
    o3, _ = v.reset(seed=12)
    assert not data_equivalence(o1, o3)
    o4, info4 = v.reset(options={"map": 1, "trial": 2})
    assert list(info4["map"]) == [1, 1, 1] and list(info4["trial"]) == [2, 2, 2]
    # Step: types and spaces; the returned data are not reused.
    v.action_space.seed(0)
    a = v.action_space.sample()
    assert a.dtype == np.float32 and (np.abs(a) <= 1).all()
    obs, r, term, trunc, infos = v.step(a)
    assert v.observation_space.contains(obs)
    assert r.dtype == np.float64 and term.dtype == np.bool_ and trunc.dtype == np.bool_
    assert r.shape == term.shape == trunc.shape == (3,)
    obs2, *_ = v.step(a)
    assert not np.shares_memory(obs["patch"], obs2["patch"])
    # Step determinism: same seed and actions, same data.
    runs = []
    for _ in range(2):
        v.reset(seed=3)
        runs.append([v.step(a) for a in _actions(3, 30, 2)])
    _same(runs[0], runs[1], "step determinism")
    v.close()
    assert v.closed


def test_a_car_does_not_depend_on_the_thread_count() -> None:
    results = []
    for threads in (1, 2):
        v = pietra.VectorTerrainEnv(5, SMOKE, threads=threads)
        assert v.fleet.threads == threads
        v.reset(seed=9)
        results.append([v.step(a) for a in _actions(5, 40, 3)])
    _same(results[0], results[1], "1 vs 2 threads")


def test_normalized_actions_are_the_physical_ones_scaled() -> None:
    a, b = pietra.TerrainEnv(SMOKE, normalize_actions=True), pietra.TerrainEnv(SMOKE)
    assert isinstance(a.action_space, gym.spaces.Box) and isinstance(b.action_space, gym.spaces.Box)
    assert a.action_space.low.tolist() == [-1, -1] and a.action_space.dtype == np.float32
    assert a.physical_action_space == b.action_space
    a.reset(seed=1)
    b.reset(seed=1)
    v, s = b.action_space.high
    for k in range(40):
        u = np.array([0.5, math.sin(k / 5)], dtype=np.float32)
        _same(a.step(u), b.step(u.astype(np.float64) * [v, s]), f"step {k}")
    # Beyond [-1, 1] is clipped to the limits, as the physical space's values are.
    _same(a.step(np.array([9.0, -9.0], dtype=np.float32)), b.step([v * 3, -s * 3]), "clipped")


def _drive(env: pietra.TerrainEnv, steps: int) -> List[Any]:
    return [env.step([2.0, 0.3 * math.sin(k / 7)]) for k in range(steps)]


def test_a_restored_state_steps_on_to_the_bit() -> None:
    env = pietra.TerrainEnv(SMOKE)
    env.reset(seed=4, options={"goal": (12.0, 12.0)})
    _drive(env, 60)
    state = env.get_state()
    first = _drive(env, 80)
    env.set_state(state)
    _same(_drive(env, 80), first, "set_state")
    # Another environment of the scenario takes it too; the vector env's cars as well.
    other = pietra.TerrainEnv(SMOKE)
    other.set_state(state)
    _same(_drive(other, 80), first, "another environment")
    v = pietra.VectorTerrainEnv(2, SMOKE)
    v.reset(seed=0)
    v.fleet.set_state(1, state.sim)
    for k in range(80):
        got = v.step(np.array([[1.0, 0.0], [2.0, 0.3 * math.sin(k / 7)]]))
        assert np.array_equal(got[0]["pose"][1], first[k][0]["pose"]), k
    with pytest.raises(ValueError):
        pietra.TerrainEnv(arena=True).set_state(state)
    with pytest.raises(ValueError):
        env.set_state("a state")  # type: ignore[arg-type]


def test_deepcopy_and_pickle_clone_an_environment() -> None:
    env = pietra.TerrainEnv(SMOKE, goal_radius_m=0.5)
    fresh = pickle.loads(pickle.dumps(env))
    assert not fresh.sim.has_episode
    env.reset(seed=7, options={"goal": (10.0, 14.0)})
    _drive(env, 50)
    # cloudpickle (what Gymnasium's AsyncVectorEnv sends environments with) as well as pickle.
    twins = [copy.deepcopy(env), pickle.loads(pickle.dumps(env)), pickle.loads(cloudpickle.dumps(env))]
    want = _drive(env, 60)
    for twin in twins:
        assert twin.goal_radius_m == 0.5
        _same(_drive(twin, 60), want, type(twin).__name__)
    # The generators were cloned too: the next random reset is the same.
    _same(twins[0].reset()[1], env.reset()[1], "the generator")
    # A pickle of another scenario's content is refused.
    state = env.__getstate__()
    state["fingerprint"] += 1
    with pytest.raises(ValueError, match="changed"):
        pietra.TerrainEnv.__new__(pietra.TerrainEnv).__setstate__(state)


def test_gym_make_and_make_vec_offer_the_registered_ids_with_every_argument() -> None:
    env = gym.make("pietra/RockMap-v0", scenario=SMOKE, normalize_actions=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    v = gym.make_vec("pietra/RockMap-v0", num_envs=3, scenario=SMOKE, goal_radius_m=0.5)
    assert isinstance(v.unwrapped, pietra.VectorTerrainEnv) and v.num_envs == 3
    s = gym.make_vec("pietra/Arena-v0", num_envs=2, vectorization_mode="sync")
    assert isinstance(s, SyncVectorEnv)
    _same(v.reset(seed=1), _sync(3, goal_radius_m=0.5).reset(seed=1), "make_vec")
