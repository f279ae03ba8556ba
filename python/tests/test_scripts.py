"""The repository's helper scripts on small made-up run folders: `selected_points.py` picks the
harness's selection and rewrites a scenario's points (a scenario the library then loads),
`compare_runs.py` sets two runs' tables side by side, `schedule_outcome.py` compares a sweep's
selections, and `paired_tasks.py` counts and tests paired navigation tasks."""

from __future__ import annotations

import pathlib
from typing import Any, List, Tuple
import csv
import shutil
import subprocess
import sys

import pytest

import pietra

from conftest import ROOT

SCRIPTS = ROOT / "scripts"
COLUMNS = ["method", "lr", "kappa", "w_ent", "seed", "val_error", "schedule"]


def script(name: str, *args: Any) -> "subprocess.CompletedProcess[str]":
    return subprocess.run(
        [sys.executable, str(SCRIPTS / name), *map(str, args)], capture_output=True, text=True
    )


def write_runs(path: pathlib.Path, points: List[Tuple[str, str, str, str, str, float]]) -> None:
    """runs.csv with 5 seeds per (method, lr, kappa, w_ent, schedule, val_error) point."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for m, lr, k, e, sch, v in points:
            for seed in range(5):
                w.writerow([m, lr, k, e, seed, v + 0.001 * (seed - 2), sch])


# paper_selected.toml's points and their mean validation errors, each with a worse point beside.
PAPER_POINTS = [
    ("PIETRA", "1e-3", "0.1", "1e-4", "joint", 0.14217),
    ("PIETRA", "1e-4", "0.1", "1e-5", "heads_first_whitened", 0.02778),
    ("EVORA", "1e-3", "0", "1e-3", "joint", 0.02644),
    ("PI", "1e-4", "0.1", "0e0", "joint", 0.12727),
    ("PI", "1e-3", "1", "0e0", "joint", 0.02727),
    ("Vanilla", "1e-4", "0", "0e0", "joint", 0.02667),
    ("UPI", "1e-3", "0.1", "1e-5", "joint", 0.02726),
    ("PP", "1e-3", "0", "1e-3", "joint", 0.17107),
    ("PP", "1e-4", "0", "1e-5", "heads_first_whitened", 0.02670),
]


def test_selected_points_rewrites_paper_selected_as_it_is(tmp_path: pathlib.Path) -> None:
    runs = tmp_path / "runs.csv"
    write_runs(runs, PAPER_POINTS)
    target = tmp_path / "paper_selected.toml"
    shutil.copy(ROOT / "scenarios" / "paper_selected.toml", target)
    r = script("selected_points.py", runs, "--write", target)
    assert r.returncode == 0, r.stderr
    assert target.read_text() == (ROOT / "scenarios" / "paper_selected.toml").read_text()


def test_a_heads_first_selection_is_written_and_the_scenario_loads(tmp_path: pathlib.Path) -> None:
    points = [p for p in PAPER_POINTS if p[0] != "PP"] + [
        ("PP", "1e-4", "0", "1e-5", "joint", 0.22),
        ("PP", "1e-4", "0", "1e-5", "heads_first_whitened", 0.02670),
    ]
    runs = tmp_path / "runs.csv"
    write_runs(runs, points)
    target = tmp_path / "quick.toml"
    shutil.copy(ROOT / "scenarios" / "quick.toml", target)
    r = script("selected_points.py", runs, "--write", target)
    assert r.returncode == 0, r.stderr
    text = target.read_text()
    pp = text[text.index('method = "PP"') :]
    assert pp.startswith('method = "PP"\nlr = 1e-4\nw_ent = 1e-5\nschedule = "heads_first_whitened"\n')
    # PI and Vanilla have one schedule: their points name none (the library refuses one).
    pi = text[text.index('method = "PI"') :].split("\n\n")[0]
    assert "schedule" not in pi and "lr = 1e-3" in pi
    assert text.count("[[learning.points]]") == 6
    # Every other line is kept: quick's own settings and comments.
    for line in (ROOT / "scenarios" / "quick.toml").read_text().splitlines():
        if line.startswith(("#", "[")) and "learning.points" not in line:
            assert line in text
    # The library loads the rewritten scenario (it refuses bad points with ValueError).
    pietra.TerrainEnv(target)


def test_selected_points_refuses_bad_input(tmp_path: pathlib.Path) -> None:
    assert script("selected_points.py").returncode == 2
    r = script("selected_points.py", tmp_path / "missing.csv")
    assert r.returncode == 2 and "missing.csv" in r.stderr
    runs = tmp_path / "runs.csv"
    write_runs(runs, PAPER_POINTS)
    plain = tmp_path / "plain.toml"
    plain.write_text("[scenario]\nname = \"x\"\n")
    r = script("selected_points.py", runs, "--write", plain)
    assert r.returncode == 2 and "no [[learning.points]]" in r.stderr
    assert plain.read_text() == "[scenario]\nname = \"x\"\n"


def table(dir_: pathlib.Path, rows: List[List[Any]]) -> None:
    (dir_ / "learning").mkdir(parents=True)
    cols = ["method", "overall_mean", "overall_std", "id_mean", "id_std", "ood_mean", "ood_std",
            "seeds_learned", "n_seeds"]
    with open(dir_ / "learning" / "table1.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows(rows)


def test_compare_runs_sets_the_tables_side_by_side(tmp_path: pathlib.Path) -> None:
    now, before = tmp_path / "now", tmp_path / "before"
    table(now, [["PIETRA", 0.5431, 0.002, 0.15, 0.006, 0.547, 0.002, 5, 5],
                ["Physics prior", 0.552, 0, 0.274, 0, 0.555, 0, "nan", 0]])
    table(before, [["PIETRA", 0.5502, 0.006, 0.248, 0.058, 0.553, 0.005, 1, 5]])
    r = script("compare_runs.py", now, before)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[2] == ("| PIETRA | 0.543 +- 0.002 | 0.150 +- 0.006 | 0.547 +- 0.002 | 5 / 5 "
                        "| 0.550 +- 0.006 | 0.248 +- 0.058 | 0.553 +- 0.005 | 1 / 5 |")
    assert lines[3] == "| Physics prior | 0.552 | 0.274 | 0.555 | - | - | - | - | - |"
    assert script("compare_runs.py", tmp_path / "none", before).returncode == 2
    assert script("compare_runs.py", now, before, "table3").returncode == 2


def test_schedule_outcome_compares_the_joint_selection_with_the_whole_one(tmp_path: pathlib.Path) -> None:
    d = tmp_path / "learning"
    d.mkdir()
    # PIETRA: joint's mean 0.3 (one seed at the prior), heads first 0.2; Vanilla has no schedule.
    runs = [("PIETRA", "joint", 0, 0.1, 1), ("PIETRA", "joint", 1, 0.5, 0),
            ("PIETRA", "heads_first", 0, 0.2, 1), ("PIETRA", "heads_first", 1, 0.2, 1),
            ("Vanilla", "joint", 0, 0.3, "nan"), ("Vanilla", "joint", 1, 0.3, "nan")]
    for name, cols in (("runs.csv", ["val_error"]), ("evidence.csv", ["val_error", "learned"])):
        with open(d / name, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["method", "lr", "kappa", "w_ent", "seed"] + cols + ["schedule"])
            for m, sch, seed, v, learned in runs:
                w.writerow([m, "1e-3", "0.5", "1e-5", seed, v] + [learned] * (len(cols) - 1) + [sch])
    r = script("schedule_outcome.py", tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[2] == ("| PIETRA | lr 1e-3, kappa 0.5, w_ent 1e-5, joint | 0.30000 | 1 / 2 "
                        "| lr 1e-3, kappa 0.5, w_ent 1e-5, heads_first | 0.20000 | 2 / 2 | -33.3 % |")
    assert lines[3] == ("| Vanilla | lr 1e-3, kappa 0.5, w_ent 1e-5 | 0.30000 | - "
                        "| lr 1e-3, kappa 0.5, w_ent 1e-5 | 0.30000 | - | +0.0 % |")
    assert script("schedule_outcome.py", tmp_path / "none").returncode == 2


def trials(dir_: pathlib.Path, rows: List[List[Any]]) -> None:
    (dir_ / "navigation").mkdir(parents=True)
    with open(dir_ / "navigation" / "trials.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "alpha", "map", "pair", "success", "end"])
        w.writerows(rows)


def test_paired_tasks_counts_the_discordant_tasks_and_tests_them(tmp_path: pathlib.Path) -> None:
    # 12 tasks (2 alphas x 2 maps x 3 pairs): PIETRA solves all, the prior the first 2, PI none.
    tasks = [(a, m, p) for a in ("0.4", "0.8") for m in (20, 21) for p in range(3)]
    rows = []
    for i, (a, m, p) in enumerate(tasks):
        rows += [["PIETRA", a, m, p, 1, "goal"], ["Physics prior", a, m, p, int(i < 2), "stuck"]]
    rows += [["PI", a, m, p, 0, "stuck"] for a, m, p in tasks[:6]]
    trials(tmp_path, rows)
    r = script("paired_tasks.py", tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    # 10 discordant tasks, all PIETRA's: p = 2 / 2^10. PI drove only half the tasks.
    assert lines[2] == "| PIETRA | Physics prior | 12 | 10 | 0 | 2 | 0.002 |"
    assert lines[3] == "| PIETRA | PI | 6 | 6 | 0 | 0 | 0.031 |"
    assert len(lines) == 4  # the default pairs the run lacks a method of are skipped
    r = script("paired_tasks.py", tmp_path, "PI,Physics prior")
    assert r.stdout.splitlines()[2] == "| PI | Physics prior | 6 | 0 | 2 | 0 | 0.5 |"
    r = script("paired_tasks.py", tmp_path, "PIETRA,EVORA")
    assert r.returncode == 2 and "no method 'EVORA'" in r.stderr and r.stdout == ""
    assert script("paired_tasks.py", tmp_path / "none").returncode == 2
    assert script("paired_tasks.py").returncode == 2
