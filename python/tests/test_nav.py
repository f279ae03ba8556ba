"""Navigation from Python against the navigation stage: the seeded pairs and a prior's
closed-loop trial equal the stage's trials of the same map, pair, alpha and method."""

import csv
import json
import pathlib
import shutil

import numpy as np
import pytest

import pietra

from conftest import SMOKE

PRIORS = ["Physics prior", "Uniform prior"]


@pytest.fixture(scope="module")
def prior_nav(smoke_run, tmp_path_factory):
    """The smoke run's navigation stage with the two priors as its methods, on a copy."""
    base = tmp_path_factory.mktemp("nav")
    out = base / "run"
    shutil.copytree(smoke_run, out)
    text = pathlib.Path(SMOKE).read_text()
    assert "[navigation]\n" in text
    methods = ", ".join(f'"{m}"' for m in PRIORS)
    scenario = base / "nav.toml"
    scenario.write_text(text.replace("[navigation]\n", f"[navigation]\nmethods = [{methods}]\n", 1))
    pietra.run("navigate", str(scenario), str(out))
    return str(scenario), out


def test_navigate_is_the_stages_trial(prior_nav):
    scenario, out = prior_nav
    tau = json.loads((out / "dataset" / "index.json").read_text())["tau_unevenness_m"]
    limits = pietra.fitted_limits(out)
    with open(out / "navigation" / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["method"] for r in rows) == PRIORS
    for row in rows:
        m, k, alpha = int(row["map"]), int(row["pair"]), float(row["alpha"])
        pairs = pietra.navigation_pairs(scenario, m, tau)
        assert pairs.shape[1:] == (2, 2)
        start, goal = pairs[k]
        for got, col in zip([*start, *goal], ("start_x_m", "start_y_m", "goal_x_m", "goal_y_m")):
            assert f"{got:.3f}" == row[col], col
        r = pietra.navigate(scenario, m, start, goal, alpha, row["method"], k, limits)
        assert r["end"] == row["end"] and r["success"] == (row["success"] == "1")
        for col in ("duration_s", "path_length_m", "max_roll_deg", "final_distance_m"):
            digits = len(row[col].split(".")[1])
            assert f"{r[col]:.{digits}f}" == row[col], col
        stem = row["method"].replace(" ", "-")
        log = np.loadtxt(
            out / "navigation" / "logs" / f"{stem}_a{row['alpha']}_m{m:03}_p{k:02}.csv",
            delimiter=",",
            skiprows=1,
            ndmin=2,
        )
        assert r["log"].shape == log.shape
        assert np.array_equal(np.round(r["log"].astype(np.float64), 4), log)


def test_navigation_bad_input_raises_value_error(prior_nav):
    scenario, _ = prior_nav
    calls = [
        (lambda: pietra.navigate(scenario, 2, (5, 5), (15, 15), 0.4, "PIETRA"), "Physics prior"),
        (lambda: pietra.navigate(scenario, 2, (5, 5), (15, 15), 1.5), "alpha"),
        (lambda: pietra.navigate(scenario, 2, (np.nan, 5), (15, 15), 0.4), "start"),
        (lambda: pietra.navigate(scenario, 99, (5, 5), (15, 15), 0.4), "map 99"),
        (lambda: pietra.navigation_pairs(scenario, 2, -1.0), "tau_m"),
        (lambda: pietra.navigation_pairs(scenario, 99, 0.05), "map 99"),
    ]
    for call, needle in calls:
        with pytest.raises(ValueError) as e:
            call()
        msg = str(e.value)
        assert needle in msg and "\n" not in msg, msg
