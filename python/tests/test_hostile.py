"""Hostile input at every public entry of the package: any memory layout gives the C-order
answer, every wrong type, dtype, shape, sign or range is a one-line ValueError (never a
TypeError, OverflowError, IndexError or PanicException), and the environments keep Gymnasium's
semantics after refused calls."""

from __future__ import annotations

import math
import pathlib
import threading
from typing import Any, Callable, Dict, List, Tuple

import numpy as np
import numpy.typing as npt
import pytest

import pietra
from conftest import SMOKE

Call = Callable[..., Any]

# Values no argument accepts, whatever its type: a function must refuse each with ValueError.
JUNK: List[Any] = [object(), b"bytes", {"a": 1}, {1, 2}, lambda: 0]
INTS_BAD: List[Any] = [-1, 1.7, True, "2", 2**70, float("nan"), None, np.float64(1.0)]
REALS_BAD: List[Any] = ["0.4", True, None, [0.4], 1j, np.array([0.4, 0.5])]


def _pmfs(n: int, b: int, seed: int = 0) -> npt.NDArray[np.float32]:
    v = np.random.default_rng(seed).random((n, b)) + 0.01
    out: npt.NDArray[np.float32] = (v / v.sum(axis=1, keepdims=True)).astype(np.float32)
    return out


def _prior_inputs(n: int) -> npt.NDArray[np.float32]:
    rng = np.random.default_rng(3)
    x = np.zeros((n, 18), dtype=np.float32)
    x[:, 0:4] = rng.random((n, 4)) * 0.5
    x[:, 4:8] = rng.random((n, 4)) * 0.3
    x[:, 8:12] = rng.random((n, 4)) * 0.2
    x[:, 12:16] = [1.5, 1.5, 2.3, 2.3]
    r = rng.random(n)
    x[:, 16], x[:, 17] = 1 - r, r
    return x


def _expect_value_error(f: Call, *args: Any, **kwargs: Any) -> str:
    with pytest.raises(ValueError) as e:
        f(*args, **kwargs)
    msg = str(e.value)
    assert msg and "\n" not in msg, msg
    return msg


# ---- the math functions: layouts ----------------------------------------------------------

# (function, the arguments: arrays first, then scalars). Each array is [rows, B] and valid.
P, Y, Q = _pmfs(6, 12, 0), _pmfs(6, 12, 1), _pmfs(6, 12, 2)
BETA = (np.random.default_rng(4).random((6, 12)) * 3 + 0.2).astype(np.float32)
MATH: List[Tuple[str, Call, List[npt.NDArray[Any]], List[Any]]] = [
    ("emd2", pietra.emd2, [P, Y], []),
    ("uemd2", pietra.uemd2, [BETA, Y], []),
    ("upi", pietra.upi, [BETA, Y, Q], [0.3]),
    ("pi_loss", pietra.pi_loss, [P, Y, Q], [0.3]),
    ("dirichlet_entropy", pietra.dirichlet_entropy, [BETA], []),
    ("cvar", lambda p, a: pietra.cvar(p, np.linspace(0, 1, 12), a), [P], [0.4]),
    ("physics_prior", lambda x: pietra.physics_prior(x, SMOKE), [_prior_inputs(6)], []),
]


def _layouts(a: npt.NDArray[Any]) -> Dict[str, npt.NDArray[Any]]:
    """The same values in other memory layouts and dtypes."""
    big = np.zeros((a.shape[0] * 2, a.shape[1] + 3), dtype=np.float32)
    big[::2, 1:-2] = a
    layouts: Dict[str, Any] = {
        "fortran": np.asfortranarray(a),
        "transposed view": np.ascontiguousarray(a.T).T,
        "strided view": big[::2, 1:-2],
        "reversed rows": a[::-1][::-1],
        "float64": a.astype(np.float64),
        "big-endian": a.astype(">f4"),
        "read-only": np.frombuffer(a.tobytes(), dtype=np.float32).reshape(a.shape),
        "list": a.tolist(),
    }
    return layouts


@pytest.mark.parametrize("name, f, arrays, scalars", MATH, ids=[m[0] for m in MATH])
def test_every_layout_and_dtype_gives_the_c_order_answer(
    name: str, f: Call, arrays: List[npt.NDArray[Any]], scalars: List[Any]
) -> None:
    want = np.asarray(f(*arrays, *scalars))
    assert want.shape[0] == 6 and np.all(np.isfinite(want)), name
    for k in range(len(arrays)):
        for layout, alt in _layouts(arrays[k]).items():
            args = list(arrays)
            args[k] = alt
            got = np.asarray(f(*args, *scalars))
            assert np.array_equal(got, want), (name, k, layout)
    # Any leading shape: [2, 3, B] rows give [2, 3, ...] answers.
    got = np.asarray(f(*[a.reshape(2, 3, a.shape[1]) for a in arrays], *scalars))
    assert got.shape[:2] == (2, 3) and np.array_equal(got.reshape(want.shape), want), name
    # Every array in Fortran order at once, and rows permuted: the rows' answers permute.
    fortran = [np.asfortranarray(a) for a in arrays]
    assert np.array_equal(np.asarray(f(*fortran, *scalars)), want)
    perm = np.array([3, 0, 5, 1, 4, 2])
    got = np.asarray(f(*[np.asfortranarray(a[perm]) for a in arrays], *scalars))
    assert np.array_equal(got, want[perm]), name


@pytest.mark.parametrize("name, f, arrays, scalars", MATH, ids=[m[0] for m in MATH])
def test_arrays_of_the_wrong_kind_are_refused(
    name: str, f: Call, arrays: List[npt.NDArray[Any]], scalars: List[Any]
) -> None:
    a = arrays[0]
    bad: Dict[str, Any] = {
        "complex": a.astype(np.complex64),
        "bool": a > 0.1,
        "strings": a.astype(str),
        "objects": np.array([object()] * a.shape[1]),
        "ragged": [[0.5, 0.5], [1.0]],
        "masked": np.ma.masked_array(a, mask=np.eye(*a.shape, dtype=np.bool_)),
        "beyond float32": a.astype(np.float64) * 1e300,
        "0-d": np.float32(0.5),
        "empty last axis": np.zeros((3, 0), dtype=np.float32),
        "nan": np.where(np.eye(*a.shape, dtype=np.bool_), np.nan, a),
    }
    if name != "dirichlet_entropy":  # any number of bins is a Dirichlet
        bad["wrong width"] = a[:, :-1]
    for what, value in bad.items():
        _expect_value_error(f, value, *arrays[1:], *scalars)
    for junk in JUNK:
        _expect_value_error(f, junk, *arrays[1:], *scalars)
    if scalars:
        for junk in REALS_BAD + JUNK + [float("nan"), float("inf"), -1.0]:
            _expect_value_error(f, *arrays, junk)


def test_the_physics_prior_refuses_inputs_outside_their_ranges() -> None:
    x = _prior_inputs(4)
    for col, value, needle in [
        (16, 1.5, "dirt_ratio"),
        (17, 3.0, "vegetation_ratio"),
        (0, -0.2, "slope_rad_w1"),
        (2, 1e30, "slope_rad_w3"),
        (9, -1.0, "veg_height_m_w2"),
        (13, 0.0, "pair_dist_m_d23"),
        (5, np.inf, "finite"),
    ]:
        bad = x.copy()
        bad[2, col] = value
        msg = _expect_value_error(pietra.physics_prior, bad, SMOKE)
        assert needle in msg and "row 2" in msg, msg
    bad = x.copy()
    bad[1, 16:18] = [0.7, 0.7]
    assert "must be 1" in _expect_value_error(pietra.physics_prior, bad, SMOKE)
    # Every valid row's PMFs are PMFs.
    p = pietra.physics_prior(x, SMOKE)
    assert p.shape == (4, 4, 12) and np.allclose(p.sum(-1), 1, atol=1e-5) and (p >= 0).all()
    for limits in [{"w_unif": "0.1"}, {1: 0.1}, ["w_unif"], {"w_unif": float("nan")}]:
        _expect_value_error(pietra.physics_prior, x, SMOKE, limits)
    for scenario in [None, 3, b"smoke.toml", "\0x.toml"]:
        _expect_value_error(pietra.physics_prior, x, scenario)
    assert np.array_equal(pietra.physics_prior(x, pathlib.Path(SMOKE)), p)


def test_cvar_refuses_bad_values_tail_and_alpha() -> None:
    values = np.linspace(0, 1, 12)
    for tail in ["middle", None, 1, b"left"]:
        _expect_value_error(pietra.cvar, P, values, 0.4, tail)
    for alpha in [0.0, -0.1, 1.5, float("nan")]:
        _expect_value_error(pietra.cvar, P, values, alpha)
    for v in [values[:-1], values.reshape(3, 4), np.array([np.nan] * 12)]:
        _expect_value_error(pietra.cvar, P, v, 0.4)


# ---- features, pairs, CVaR maps, navigation -------------------------------------------------


def test_features_pairs_maps_and_navigate_refuse_bad_arguments() -> None:
    poses = np.array([[8.0, 8.0, 0.3], [10.0, 12.0, -1.0]])
    f = pietra.features(SMOKE, 0, poses)
    assert np.array_equal(pietra.features(SMOKE, 0, np.asfortranarray(poses)), f)
    assert np.array_equal(pietra.features(SMOKE, np.int64(0), poses.tolist()), f)
    for p in [poses[0], poses[:, :2], np.array([[np.nan, 1, 2]]), "poses", poses.astype(complex)]:
        _expect_value_error(pietra.features, SMOKE, 0, p)
    for m in INTS_BAD + [99]:
        _expect_value_error(pietra.features, SMOKE, m, poses)
    for m in INTS_BAD + [99]:
        _expect_value_error(pietra.navigation_pairs, SMOKE, m, 0.05)
    for tau in REALS_BAD + [float("nan"), -1.0]:
        _expect_value_error(pietra.navigation_pairs, SMOKE, 2, tau)
    for alpha in REALS_BAD + [0.0, 2.0]:
        _expect_value_error(pietra.cvar_map, SMOKE, 2, alpha)
    for method in ["PIETRA", None, 3]:
        _expect_value_error(pietra.cvar_map, SMOKE, 2, 0.4, method)
    start, goal = (5.0, 5.0), (15.0, 15.0)
    for s in [(1.0,), (1.0, 2.0, 3.0), np.array([[1.0, 2.0]]), (np.nan, 1.0), "ab", (-50.0, 5.0)]:
        _expect_value_error(pietra.navigate, SMOKE, 2, s, goal, 0.4)
        _expect_value_error(pietra.navigate, SMOKE, 2, start, s, 0.4)
    for pair in INTS_BAD:
        _expect_value_error(pietra.navigate, SMOKE, 2, start, goal, 0.4, "Physics prior", pair)
    _expect_value_error(pietra.navigate, SMOKE, 2, start, goal, 0.4, "Physics prior", 0, {"w_unif": 2.0})
    _expect_value_error(pietra.fitted_limits, "/nonexistent/run")
    _expect_value_error(pietra.fitted_limits, 3)


def test_run_refuses_bad_arguments_before_writing(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "x"
    cases: List[Dict[str, Any]] = [
        {"stage": "fly"},
        {"stage": 3},
        {"threads": 0},
        {"threads": -1},
        {"threads": 1.5},
        {"threads": 10_000},
        {"shard": "3/2"},
        {"shard": 3},
        {"progress": "not callable"},
        {"scenario": tmp_path / "nowhere.toml"},
        {"out": 3},
    ]
    for kwargs in cases:
        args: Dict[str, Any] = {"stage": "generate", "scenario": SMOKE, "out": str(out), **kwargs}
        _expect_value_error(pietra.run, **args)
    assert not out.exists()


# ---- the environment --------------------------------------------------------------------


def test_actions_of_the_wrong_shape_or_type_are_refused_before_clipping() -> None:
    env = pietra.TerrainEnv(SMOKE)
    env.reset(seed=0, options={"map": 0, "trial": 0})
    for a in [[1.0], np.float64(0.3), 0.3, [[1.0, 0.1]], [1.0, 0.1, 0.0], "ab", [1.0, "x"],
              [1.0, np.nan], [np.inf, 0.0], np.array([1.0, 0.1], dtype=complex), None, [True, False]]:
        _expect_value_error(env.step, a)
    obs, *_ = env.step(np.array([1.0, 0.1], dtype=np.float32))
    assert env.observation_space.contains(obs)


def test_reset_options_are_checked_and_a_refused_reset_needs_a_reset() -> None:
    env = pietra.TerrainEnv(SMOKE)
    env.reset(seed=0, options={"map": 0, "trial": 0})
    env.step([1.0, 0.0])
    for options in [
        {"mapp": 2}, {"map": 1.7}, {"map": -1}, {"map": 99}, {"map": True}, {"map": "1"},
        {"map": 1, "trial": 99}, {"trial": 2**70}, {"goal": (np.nan, 1.0)}, {"goal": (1.0,)},
        {"goal": 3.0}, {"goal": (1e6, 1.0)}, {"goal": "here"}, "map=1", [("map", 1)],
    ]:
        _expect_value_error(env.reset, options=options)
        # The old episode does not go on: a step needs a reset, and says so.
        with pytest.raises(pietra.ResetNeeded):
            env.step([1.0, 0.0])
        with pytest.raises(ValueError):
            env.step([1.0, 0.0])
    for seed in [-1, 1.5, "1", 2**70]:
        _expect_value_error(env.reset, seed=seed)
    obs, info = env.reset(options={"map": np.int64(1), "trial": np.uint8(2)})
    assert (info["map"], info["trial"]) == (1, 2)


def test_steps_after_the_end_are_refused_and_the_goal_ends_the_episode() -> None:
    env = pietra.TerrainEnv(SMOKE)
    obs, _ = env.reset(options={"map": 0, "trial": 0})
    x, y, yaw = obs["pose"][0], obs["pose"][1], obs["pose"][5]
    env.reset(options={"map": 0, "trial": 0, "goal": (x + 1.5 * math.cos(yaw), y + 1.5 * math.sin(yaw))})
    for _ in range(1000):
        obs, r, term, trunc, info = env.step([1.0, 0.0])
        if term or trunc:
            break
    assert info["end"] == "goal" and term and not trunc
    for _ in range(2):
        with pytest.raises(pietra.ResetNeeded):
            env.step([1.0, 0.0])
    env.reset()
    env.step([1.0, 0.0])


def test_simulator_methods_refuse_out_of_range_ids() -> None:
    env = pietra.TerrainEnv(SMOKE, render_mode="rgb_array")
    sim = env.sim
    for m in [99, 3]:
        _expect_value_error(sim.split, m)
        _expect_value_error(sim.trial_sinusoid, m, 0)
    _expect_value_error(sim.trial_sinusoid, 0, 99)
    for call in [sim.patch, sim.heights, sim.state, sim.episode, sim.get_state, sim.record]:
        _expect_value_error(call)
    with pytest.raises(pietra.ResetNeeded):
        env.render()
    # The native layer refuses bad ids and numbers the same way.
    for bad in [-1, 1.5, True, "0", 2**70]:
        _expect_value_error(sim.split, bad)
        _expect_value_error(sim.reset, 0, bad)
    _expect_value_error(sim.reset, 0, 0, None, "1")
    sim.reset(0, 0)
    for bad in ["1", None, True]:
        _expect_value_error(sim.step, bad, 0.0)


def test_an_environment_steps_from_another_thread() -> None:
    env = pietra.TerrainEnv(SMOKE)
    env.reset(seed=2)
    errors: List[BaseException] = []

    def drive() -> None:
        try:
            for _ in range(20):
                env.step([1.0, 0.1])
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    t = threading.Thread(target=drive)
    t.start()
    t.join()
    assert not errors, errors
    assert env.sim.time_s == pytest.approx(20 * env.sim.dt_s)


def test_constructor_arguments_are_checked() -> None:
    single: List[Dict[str, Any]] = [
        {"scenario": 3}, {"scenario": "nowhere.toml"}, {"arena": "yes"}, {"render_mode": "human"},
        {"goal_radius_m": 0.0}, {"goal_radius_m": np.nan}, {"goal_radius_m": "1"},
        {"normalize_actions": 1},
    ]
    for kwargs in single:
        _expect_value_error(pietra.TerrainEnv, **kwargs)
    vector: List[Dict[str, Any]] = [
        {"num_envs": 0}, {"num_envs": -1}, {"num_envs": 2.0}, {"num_envs": 2, "threads": 0},
        {"num_envs": 2, "autoreset_mode": "Sometimes"}, {"num_envs": 2, "scenario": 3},
    ]
    for kwargs in vector:
        _expect_value_error(pietra.VectorTerrainEnv, **kwargs)


def test_the_vector_environment_refuses_bad_actions_seeds_and_masks() -> None:
    v = pietra.VectorTerrainEnv(3, SMOKE)
    with pytest.raises(pietra.ResetNeeded):
        v.step(np.zeros((3, 2)))
    v.reset(seed=0)
    for a in [np.zeros((2, 2)), np.zeros(6), np.zeros((3, 2, 1)), [[1.0, "x"]] * 3,
              np.full((3, 2), np.nan), np.zeros((3, 2), dtype=complex)]:
        _expect_value_error(v.step, a)
    for seed in [[1, 2], -1, "3", [1, 2, -3]]:
        _expect_value_error(v.reset, seed=seed)
    for mask in [np.ones(2, dtype=bool), np.zeros(3, dtype=bool), [True, True, True], np.ones(3)]:
        _expect_value_error(v.reset, options={"reset_mask": mask})
    _expect_value_error(v.reset, options={"map": 99})
    _expect_value_error(v.reset, options={"mapp": 1})
    _expect_value_error(v.fleet.get_state, 5)
