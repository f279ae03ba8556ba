"""Navigation from Python against the navigation stage: the seeded pairs, every method's CVaR
map and closed-loop trial equal the stage's of the same map, pair, alpha and method."""

from __future__ import annotations

import pathlib
from typing import Any, Callable, Dict, List, Tuple
import csv
import json
import shutil

import numpy as np
import pytest

import pietra

from conftest import SMOKE

PRIORS = ("Physics prior", "Uniform prior")


@pytest.fixture(scope="module")
def nav_run(smoke_run: pathlib.Path, tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """The smoke run's navigation stage (every default method), on a copy of the run."""
    out = tmp_path_factory.mktemp("nav") / "run"
    shutil.copytree(smoke_run, out)
    pietra.run("navigate", SMOKE, str(out))
    return out


def rows(path: pathlib.Path) -> List[Dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def same_as_printed(value: float, printed: str) -> bool:
    digits = len(printed.split(".")[1]) if "." in printed else 0
    return f"{value:.{digits}f}" == printed


def test_navigate_is_the_stages_trial_for_every_method(nav_run: pathlib.Path) -> None:
    out = nav_run
    tau = json.loads((out / "dataset" / "index.json").read_text())["tau_unevenness_m"]
    limits = pietra.fitted_limits(out)
    trials = rows(out / "navigation" / "trials.csv")
    assert {"PIETRA", "EVORA", "Physics prior"} <= {r["method"] for r in trials}
    for row in trials:
        m, k, alpha, method = int(row["map"]), int(row["pair"]), float(row["alpha"]), row["method"]
        start, goal = pietra.navigation_pairs(SMOKE, m, tau)[k]
        for got, col in zip([*start, *goal], ("start_x_m", "start_y_m", "goal_x_m", "goal_y_m")):
            assert same_as_printed(got, row[col]), col
        runs = [pietra.navigate(SMOKE, m, start, goal, alpha, method, k, out=str(out))]
        if method in PRIORS:  # a prior needs no run: the scenario's prior with the fitted limits
            runs.append(pietra.navigate(SMOKE, m, start, goal, alpha, method, k, limits))
        stem = method.replace(" ", "-").replace("+", "-")
        log = np.loadtxt(
            out / "navigation" / "logs" / f"{stem}_a{row['alpha']}_m{m:03}_p{k:02}.csv",
            delimiter=",",
            skiprows=1,
            ndmin=2,
        )
        for r in runs:
            assert r["end"] == row["end"] and r["success"] == (row["success"] == "1"), method
            for col in ("duration_s", "path_length_m", "max_roll_deg", "final_distance_m",
                        "ood_fraction"):
                assert same_as_printed(r[col], row[col]), (method, col)
            assert r["log"].shape == log.shape
            # NaN where the source has no weights or no prior values, in both.
            got = np.round(r["log"].astype(np.float64), 4)
            assert np.array_equal(got, log, equal_nan=True), method


def test_cvar_maps_are_the_stages(nav_run: pathlib.Path) -> None:
    out = nav_run
    limit = 30.0  # the smoke scenario's navigation.attitude_limit_deg (the default)
    for row in rows(out / "navigation" / "cvar_maps.csv"):
        m, alpha, method = int(row["map"]), float(row["alpha"]), row["source"]
        c = pietra.cvar_map(SMOKE, m, alpha, method, out=str(out))
        v = c["values"].astype(np.float64).reshape(-1, 4)
        mean = v.mean(axis=0)
        mean[2:] = np.degrees(mean[2:])
        for got, col, tol in zip(mean, ("mean_cvar_psi1", "mean_cvar_psi2", "mean_cvar_roll_deg",
                                        "mean_cvar_pitch_deg"), (5e-5, 5e-5, 5e-4, 5e-4)):
            assert abs(got - float(row[col])) <= tol + 1e-9, (method, col)
        v32, lim = c["values"].reshape(-1, 4), np.float32(np.radians(limit))
        over = np.mean((v32[:, 2] > lim) | (v32[:, 3] > lim))
        assert abs(over - float(row["frac_over_attitude_limit"])) <= 5e-5 + 1e-9, method
        assert abs(c["ood"].mean() - float(row["frac_ood"])) <= 5e-5 + 1e-9, method
        assert c["avoid"] == (method == "EVORA")


def test_navigation_bad_input_raises_value_error(nav_run: pathlib.Path) -> None:
    out = str(nav_run)
    calls: List[Tuple[Callable[[], Any], str]] = [
        (lambda: pietra.navigate(SMOKE, 2, (5, 5), (15, 15), 0.4, "PIETRA"), "needs out"),
        (lambda: pietra.navigate(SMOKE, 2, (5, 5), (15, 15), 0.4, "Magic", out=out), "Magic"),
        (lambda: pietra.navigate(SMOKE, 2, (5, 5), (15, 15), 1.5), "alpha"),
        (lambda: pietra.navigate(SMOKE, 2, (np.nan, 5), (15, 15), 0.4), "start"),
        (lambda: pietra.navigate(SMOKE, 99, (5, 5), (15, 15), 0.4), "map 99"),
        (lambda: pietra.cvar_map(SMOKE, 2, 0.4, out=out, limits={"w_unif": 0.1}), "limits"),
        (lambda: pietra.cvar_map(SMOKE, 2, 0.4, "PIETRA", out="/nonexistent/run"), "index.json"),
        (lambda: pietra.navigation_pairs(SMOKE, 2, -1.0), "tau_m"),
        (lambda: pietra.navigation_pairs(SMOKE, 99, 0.05), "map 99"),
    ]
    for call, needle in calls:
        with pytest.raises(ValueError) as e:
            call()
        msg = str(e.value)
        assert needle in msg and "\n" not in msg, msg
