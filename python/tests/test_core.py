"""The Python package against the Rust library: the smoke run's exported dataset, the math
functions' closed forms and invariants, and bad input raising ValueError."""

from __future__ import annotations

import pathlib
from typing import Any, Callable

import numpy as np
import numpy.typing as npt
import pytest

import pietra

from conftest import SMOKE


def test_physics_prior_equals_the_exported_datasets_to_the_bit(smoke_run: pathlib.Path) -> None:
    limits = pietra.fitted_limits(smoke_run)
    for split in ("train", "val", "test"):
        d = np.load(smoke_run / "export" / "dataset" / f"{split}.npz")
        got = pietra.physics_prior(d["prior_inputs"], SMOKE, limits)
        assert got.shape == d["prior_pmf"].shape
        assert np.array_equal(got, d["prior_pmf"]), split
    # The scenario's own numbers are another prior (the fit moved the slope limits).
    own = pietra.physics_prior(d["prior_inputs"], SMOKE)
    assert not np.array_equal(own, d["prior_pmf"])


def test_features_at_the_samples_poses_equal_the_exported_ones(smoke_run: pathlib.Path) -> None:
    d = np.load(smoke_run / "export" / "dataset" / "train.npz")
    rows = np.nonzero(d["map_id"] == 0)[0]
    poses = d["pose"][rows][:, [0, 1, 5]].astype(np.float64)
    got = pietra.features(SMOKE, 0, poses)
    assert got.shape == d["features"][rows].shape
    assert np.array_equal(got, d["features"][rows])
    with pytest.raises(ValueError, match=r"\[n, 3\]"):
        pietra.features(SMOKE, 0, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="map 99"):
        pietra.features(SMOKE, 99, poses)


def test_run_writes_the_clis_files_and_refuses_bad_input(smoke_run: pathlib.Path, tmp_path: pathlib.Path) -> None:
    assert (smoke_run / "learning" / "runs.csv").exists()
    with pytest.raises(ValueError, match="--threads"):
        pietra.run("learn", SMOKE, str(tmp_path / "x"), threads=0)
    with pytest.raises(ValueError, match="no_such.toml"):
        pietra.run("generate", str(tmp_path / "no_such.toml"), str(tmp_path / "y"))
    with pytest.raises(ValueError):
        pietra.run("fly", SMOKE, str(tmp_path / "z"))
    assert not (tmp_path / "x").exists()


def _pmfs(rng: np.random.Generator, n: int, b: int) -> npt.NDArray[np.float32]:
    v = rng.random((n, b), dtype=np.float32) + 0.01
    out: npt.NDArray[np.float32] = (v / v.sum(axis=1, keepdims=True)).astype(np.float32)
    return out


def test_emd2_is_the_squared_distance_of_the_cdfs() -> None:
    rng = np.random.default_rng(0)
    p, y = _pmfs(rng, 50, 12), _pmfs(rng, 50, 12)
    want = ((np.cumsum(p, 1, dtype=np.float64) - np.cumsum(y, 1, dtype=np.float64)) ** 2).sum(1)
    assert np.allclose(pietra.emd2(p, y), want, rtol=1e-6, atol=1e-7)
    assert np.all(pietra.emd2(p, p) == 0)
    # Any leading shape: [5, 10, 12] gives [5, 10].
    assert pietra.emd2(p.reshape(5, 10, 12), y.reshape(5, 10, 12)).shape == (5, 10)


def test_uemd2_matches_monte_carlo_and_upi_is_the_weighted_sum() -> None:
    rng = np.random.default_rng(1)
    beta = (rng.random((4, 12)) * 5 + 0.5).astype(np.float32)
    y = _pmfs(rng, 4, 12)
    draws = rng.dirichlet(beta[0], size=200_000)
    mc = ((np.cumsum(draws, 1) - np.cumsum(y[0])) ** 2).sum(1)
    got = pietra.uemd2(beta, y)
    assert abs(got[0] - mc.mean()) < 4 * mc.std() / np.sqrt(len(mc))
    p_phys = _pmfs(rng, 4, 12)
    want = got + 0.3 * pietra.uemd2(beta, p_phys)
    assert np.allclose(pietra.upi(beta, y, p_phys, 0.3), want, rtol=1e-6)
    p = beta / beta.sum(1, keepdims=True)
    want = pietra.emd2(p, y) + 0.3 * pietra.emd2(p, p_phys)
    assert np.allclose(pietra.pi_loss(p, y, p_phys, 0.3), want, rtol=1e-6)


def test_dirichlet_entropy_of_the_flat_dirichlet_is_minus_log_gamma_b() -> None:
    from math import lgamma

    b = 12
    got = pietra.dirichlet_entropy(np.ones((1, b), dtype=np.float32))
    assert abs(got[0] - (-lgamma(b))) < 1e-4


def test_cvar_tails_and_limits() -> None:
    values = np.linspace(0.0, 1.0, 12, dtype=np.float32)
    one_hot = np.zeros((1, 12), dtype=np.float32)
    one_hot[0, 7] = 1.0
    for tail in ("left", "right"):
        assert pietra.cvar(one_hot, values, 0.3, tail)[0] == pytest.approx(values[7])
    flat = np.full((1, 12), 1 / 12, dtype=np.float32)
    mean = float((flat * values).sum())
    assert pietra.cvar(flat, values, 1.0, "left")[0] == pytest.approx(mean, abs=1e-6)
    assert pietra.cvar(flat, values, 0.25, "left")[0] < mean < pietra.cvar(flat, values, 0.25, "right")[0]


@pytest.mark.parametrize(
    "call, needle",
    [
        (lambda: pietra.emd2(np.ones((2, 12)), np.ones((2, 11))), "must be equal"),
        (lambda: pietra.emd2(np.full((1, 4), 0.5), np.full((1, 4), 0.25)), "sum to 1"),
        (lambda: pietra.uemd2(-np.ones((1, 4)), np.full((1, 4), 0.25)), "> 0"),
        (lambda: pietra.upi(np.ones((1, 4)), np.full((1, 4), 0.25), np.full((1, 4), 0.25), -1), "kappa"),
        (lambda: pietra.dirichlet_entropy(np.array([[1.0, np.nan]])), "finite"),
        (lambda: pietra.cvar(np.full((1, 4), 0.25), np.arange(4), 0.5, "middle"), "tail"),
        (lambda: pietra.cvar(np.full((1, 4), 0.25), np.arange(3), 0.5), "one value per bin"),
        (lambda: pietra.cvar(np.full((1, 4), 0.25), np.arange(4), 1.5), "alpha"),
        (lambda: pietra.emd2(np.ones((2, 0)), np.ones((2, 0))), "at least one bin"),
        (lambda: pietra.physics_prior(np.zeros((3, 17)), SMOKE), "last axis of 18"),
        (lambda: pietra.physics_prior(np.zeros((3, 18)), SMOKE, {"s_max": 3.0}), "unknown key"),
        (lambda: pietra.physics_prior(np.zeros((3, 18)), SMOKE, {"w_unif": 2.0}), "w_unif"),
        (lambda: pietra.physics_prior(np.zeros((3, 18)), "nowhere.toml"), "nowhere.toml"),
    ],
)
def test_bad_input_raises_value_error_with_one_line(call: Callable[[], Any], needle: str) -> None:
    with pytest.raises(ValueError) as e:
        call()
    msg = str(e.value)
    assert needle in msg and "\n" not in msg, msg
