"""Ctrl-C (SIGINT) stops pietra.run and pietra.navigate within a fraction of a second, raising
KeyboardInterrupt; the interrupted run folder keeps only finished units and resumes to the
bytes of an uninterrupted run. Also: run's progress callback, returned paths and threads."""

from __future__ import annotations

import csv
import pathlib
import signal
import subprocess
import sys
import time
from typing import Any, List, Tuple

import pytest

import pietra
from conftest import ROOT, SMOKE

QUICK = str(ROOT / "scenarios" / "quick.toml")

# The child: runs one call, printing each progress report and, on KeyboardInterrupt, the
# monotonic time it was raised (the system-wide clock the parent reads too).
CHILD = r"""
import os, sys, time, pietra
what, args = sys.argv[1], sys.argv[2:]
# The reports on a descriptor of their own: the library's own prints go to fd 1 (now null).
report = os.fdopen(os.dup(1), "w")
os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
def say(*words):
    print(*words, file=report, flush=True)
def progress(phase, done, total):
    say(f"progress {phase} {done} {total}")
try:
    if what == "run":
        r = pietra.run(args[0], args[1], args[2], progress=progress)
        say("finished", len(r.written))
    else:
        say("progress navigate 0 1")
        sc = args[0]
        r = pietra.navigate(sc, 2, (6.0, 6.0), (18.0, 18.0), 0.4)
        say("finished", r["end"])
except KeyboardInterrupt as e:
    say(f"interrupted {time.monotonic():.6f} {e}")
    sys.exit(130)
"""

# Deadline for a child to stop after SIGINT: a hang guard (Ctrl-C is the behaviour under test;
# the measured delays are in docs/python.md), not a speed threshold.
STOP_GUARD_S = 15.0


def _interrupt(args: List[str], when: Any, wait_s: float = 0.0) -> Tuple[float, str]:
    """Starts the child with ``args``, sends SIGINT ``wait_s`` after a progress line satisfies
    ``when``, and returns the delay until KeyboardInterrupt was raised and the child's
    message."""
    p = subprocess.Popen(
        [sys.executable, "-c", CHILD, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=ROOT,
    )
    assert p.stdout is not None
    sent = None
    for line in p.stdout:
        if line.startswith("progress") and sent is None:
            parts = line.split()  # a phase's name may hold spaces ("cvar maps")
            phase, done, total = " ".join(parts[1:-2]), parts[-2], parts[-1]
            if when(phase, int(done), int(total)):
                time.sleep(wait_s)
                p.send_signal(signal.SIGINT)
                sent = time.monotonic()
        elif line.startswith(("interrupted", "finished")):
            break
    assert sent is not None, "the call ended before the signal could be sent"
    try:
        rc = p.wait(timeout=STOP_GUARD_S)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"the child ignored SIGINT for {STOP_GUARD_S} s")
    assert line.startswith("interrupted") and rc == 130, (line, rc)
    caught = float(line.split()[1])
    return caught - sent, line.split(" ", 2)[2]


def _no_half_files(out: pathlib.Path) -> None:
    assert not [p for p in out.rglob("*.tmp")], "a temporary was left behind"


@pytest.fixture(scope="module")
def smoke_reference(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    out = tmp_path_factory.mktemp("ref") / "run"
    pietra.run("run", SMOKE, out)
    return out


def test_sigint_stops_a_smoke_run_mid_navigation_and_the_rerun_equals_an_uninterrupted_one(
    smoke_reference: pathlib.Path, tmp_path: pathlib.Path
) -> None:
    out = tmp_path / "run"
    delay, msg = _interrupt(["run", "run", SMOKE, str(out)], lambda ph, d, t: ph == "trials" and d >= 1 and t == 8)
    assert "stopped" in msg and "resume" in msg, msg
    _no_half_files(out)
    done = list((out / "navigation" / "trials").glob("*"))
    # Eight trials (the six methods and the two references), a file and its sidecar or not.
    assert 0 < len(done) < 8 * 2, f"{len(done)} trial files: the stop was not mid-stage"
    r = pietra.run("run", SMOKE, out)
    for f in ("learning/runs.csv", "navigation/trials.csv", "navigation/summary.csv"):
        assert (out / f).read_bytes() == (smoke_reference / f).read_bytes(), f
    assert out / "navigation" / "trials.csv" in r.written
    print(f"smoke run: KeyboardInterrupt {delay:.3f} s after SIGINT")


def test_sigint_stops_the_quick_suite_during_generate_and_the_folder_resumes(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "quick"
    delay, msg = _interrupt(["run", "run", QUICK, str(out)], lambda ph, d, t: ph == "trials" and d >= 20)
    assert "stopped" in msg, msg
    _no_half_files(out)
    kept = len(list((out / "dataset").glob("map_*.bin")))  # a map's samples: its unit done
    phases: List[Tuple[str, int, int]] = []
    pietra.run("generate", QUICK, out, progress=lambda ph, d, t: phases.append((ph, d, t)))
    with open(out / "timings.csv", newline="") as f:
        note = next(r["note"] for r in csv.DictReader(f) if r["what"] == "maps_and_trials")
    ran = int(note.split()[0])
    assert ran == 150 - 5 * kept < 150, (note, kept)
    assert ("trials", 150, 150) in phases, phases[-3:]
    print(f"quick run: KeyboardInterrupt {delay:.3f} s after SIGINT; {kept} maps kept")


def test_sigint_stops_a_navigation_trial(tmp_path: pathlib.Path) -> None:
    # A slow car (under the stuck speed) on a long time limit: a trial of minutes.
    sc = tmp_path / "slow.toml"
    text = pathlib.Path(SMOKE).read_text()
    sc.write_text(text.replace("time_limit_s = 40.0", "time_limit_s = 900.0\nv_max_mps = 0.15"))
    delay, msg = _interrupt(["navigate", str(sc)], lambda ph, d, t: ph == "navigate", wait_s=2.0)
    assert "stopped" in msg, msg
    print(f"navigate: KeyboardInterrupt {delay:.3f} s after SIGINT")


def test_run_reports_progress_paths_and_threads(smoke_run: pathlib.Path, tmp_path: pathlib.Path) -> None:
    out = tmp_path / "run"
    seen: List[Tuple[str, int, int]] = []
    r = pietra.run("generate", SMOKE, out, threads=1, progress=lambda *a: seen.append(a))
    assert r.stage == "generate" and r.out == out
    assert out / "dataset" / "index.json" in r.written and all(p.is_file() for p in r.written)
    assert ("trials", 9, 9) in seen and ("maps", 3, 3) in seen, seen
    # A second call writes only what it rewrites (the report), and honours its own threads.
    again = pietra.run("generate", SMOKE, out, threads=2)
    assert out / "maps" not in {p.parent for p in again.written}
    with open(out / "timings.csv", newline="") as f:
        note = next(r["note"] for r in csv.DictReader(f) if r["what"] == "maps_and_trials")
    assert note.endswith("on 2 threads"), note
    # An exception in the callback stops the run like Ctrl-C and is raised.
    def boom(phase: str, done: int, total: int) -> None:
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        pietra.run("generate", SMOKE, tmp_path / "other", progress=boom)
