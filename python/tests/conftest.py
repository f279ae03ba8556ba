"""Shared by the package's tests: the smoke scenario and its run (generate, learn, export)."""

from __future__ import annotations

import pathlib

import pytest

import pietra

ROOT = pathlib.Path(__file__).resolve().parents[2]
SMOKE = str(ROOT / "scenarios" / "smoke.toml")


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """The smoke suite's generate + learn + export, run through pietra.run."""
    out = tmp_path_factory.mktemp("smoke") / "run"
    for stage in ("generate", "learn", "export"):
        pietra.run(stage, SMOKE, str(out))
    return out
