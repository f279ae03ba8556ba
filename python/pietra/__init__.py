"""pietra from Python: the benchmark's math core on NumPy arrays, its stages, and its simulator.

The functions call the Rust library (the native module ``pietra._pietra``). Arrays may have any
memory layout (C, Fortran, strided views) and any real dtype; they are read in logical (index)
order as float32 (float64 for poses and points), the bins on the last axis. Bad input (a wrong
type, dtype, shape or range, an unknown option, a scenario that does not load) raises
``ValueError`` with a one-line message naming what is wrong; an internal failure raises
``RuntimeError``. The GIL is released while the library computes, and Ctrl-C stops the long
calls (``run``, ``navigate``, ``cvar_map``) within a fraction of a second.

- ``emd2``, ``uemd2``, ``upi``, ``pi_loss``, ``dirichlet_entropy``: the paper's losses per row.
- ``cvar``: CVaR of binned PMFs; ``physics_prior``: the physics prior's PMFs.
- ``features``, ``navigation_pairs``, ``cvar_map``, ``navigate``: a map's features, the
  navigation stage's start-goal pairs, a method's CVaR map and one closed-loop MPPI trial.
- ``run``: a stage of the command line; returns a ``RunResult``.
- ``TerrainEnv`` (``pietra/RockMap-v0``, ``pietra/Arena-v0``) and ``VectorTerrainEnv``: the
  simulator as Gymnasium environments.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import pathlib
from typing import Any, Callable, Dict, Mapping, Optional, SupportsIndex, Tuple

import gymnasium as _gym
import numpy as np
import numpy.typing as npt

from . import _checks, _pietra
from ._checks import PathLike
from .env import ResetNeeded, TerrainEnv, TerrainEnvState
from .vector import VectorTerrainEnv

# `gymnasium.make` gives a TerrainEnv, `gymnasium.make_vec` a VectorTerrainEnv (or, with
# vectorization_mode="sync" or "async", Gymnasium's own vector of TerrainEnvs).
for _id, _kwargs in (("pietra/RockMap-v0", {}), ("pietra/Arena-v0", {"arena": True})):
    if _id not in _gym.registry:
        _gym.register(
            id=_id,
            entry_point="pietra.env:TerrainEnv",
            vector_entry_point="pietra.vector:VectorTerrainEnv",
            kwargs=_kwargs,
        )

__version__: str = _pietra.__version__

__all__ = [
    "TerrainEnv",
    "TerrainEnvState",
    "VectorTerrainEnv",
    "ResetNeeded",
    "RunResult",
    "emd2",
    "uemd2",
    "upi",
    "pi_loss",
    "dirichlet_entropy",
    "cvar",
    "physics_prior",
    "fitted_limits",
    "features",
    "navigation_pairs",
    "cvar_map",
    "navigate",
    "run",
]

F32 = npt.NDArray[np.float32]


def _f32(a: Any, name: str) -> F32:
    return _checks.array(a, name, np.float32)


def emd2(p: npt.ArrayLike, y: npt.ArrayLike) -> F32:
    """Squared Earth Mover's distance between PMFs over the last axis (eq. emd2).

    Args:
        p, y: PMFs ``[..., B]`` of one shape (each row non-negative, summing to 1).

    Returns:
        ``[...]`` float32: ``sum_k (CDF_p(k) - CDF_y(k))**2`` per row.
    """
    return _pietra.emd2(_f32(p, "p"), _f32(y, "y"))


def uemd2(beta: npt.ArrayLike, y: npt.ArrayLike) -> F32:
    """The expected EMD2 to ``y`` under Dirichlet(``beta``), in closed form (eq. uemd2_def).

    Args:
        beta: concentrations ``[..., B]``, each finite and > 0.
        y: target PMFs ``[..., B]``, the shape of ``beta``.

    Returns:
        ``[...]`` float32.
    """
    return _pietra.uemd2(_f32(beta, "beta"), _f32(y, "y"))


def upi(beta: npt.ArrayLike, y: npt.ArrayLike, p_phys: npt.ArrayLike, kappa: float) -> F32:
    """The UPI loss (eq. upi): ``UEMD2(beta, y) + kappa * UEMD2(beta, p_phys)``.

    Args:
        beta: concentrations ``[..., B]`` (> 0); ``y``, ``p_phys``: PMFs of that shape.
        kappa: the physics weight, finite and >= 0.

    Returns:
        ``[...]`` float32.
    """
    k = _checks.real(kappa, "kappa")
    return _pietra.upi(_f32(beta, "beta"), _f32(y, "y"), _f32(p_phys, "p_phys"), k)


def pi_loss(p: npt.ArrayLike, y: npt.ArrayLike, p_phys: npt.ArrayLike, kappa: float) -> F32:
    """The PI baseline's loss: ``EMD2(p, y) + kappa * EMD2(p, p_phys)``.

    Args:
        p, y, p_phys: PMFs ``[..., B]`` of one shape.
        kappa: the physics weight, finite and >= 0.

    Returns:
        ``[...]`` float32.
    """
    k = _checks.real(kappa, "kappa")
    return _pietra.pi_loss(_f32(p, "p"), _f32(y, "y"), _f32(p_phys, "p_phys"), k)


def dirichlet_entropy(beta: npt.ArrayLike) -> F32:
    """The entropy (nats) of Dirichlet(``beta``) per row (NatPN's regulariser).

    Args:
        beta: concentrations ``[..., B]``, each finite and > 0.

    Returns:
        ``[...]`` float32.
    """
    return _pietra.dirichlet_entropy(_f32(beta, "beta"))


def cvar(pmf: npt.ArrayLike, values: npt.ArrayLike, alpha: float, tail: str = "left") -> F32:
    """CVaR at level ``alpha`` of binned PMFs: the mean of the worst ``alpha`` of the mass.

    Args:
        pmf: PMFs ``[..., B]``.
        values: the bins' values ``[B]``, increasing.
        alpha: the risk level, in (0, 1].
        tail: ``"left"`` (the low values: traction) or ``"right"`` (the high ones: abs roll
            and abs pitch).

    Returns:
        ``[...]`` float32, in the units of ``values``.
    """
    a = _checks.real(alpha, "alpha")
    t = _checks.text(tail, "tail")
    return _pietra.cvar(_f32(pmf, "pmf"), _f32(values, "values"), a, t)


def physics_prior(
    prior_inputs: npt.ArrayLike, scenario: PathLike, limits: Optional[Mapping[str, float]] = None
) -> F32:
    """The physics prior's PMFs ``[..., 4, B]`` of ``prior_inputs`` ``[..., 18]``.

    Args:
        prior_inputs: the dataset's prior inputs (``dataset.json`` names them): four absolute
            slopes in [0, pi/2] rad, four heights (m), four vegetation heights (>= 0 m), four
            wheel-pair distances (> 0 m), and the dirt and vegetation shares of the footprint
            (each in [0, 1], summing to 1). Every value finite.
        scenario: the scenario file whose bins and ``[prior]`` are used.
        limits: replaces any of the prior's four numbers (``s_max_linear_deg``,
            ``s_max_angular_deg``, ``h_max_m``, ``w_unif``), for example with a run's fitted
            ones (``fitted_limits(out)``).

    Returns:
        ``[..., 4, B]`` float32: psi1..psi4's PMFs.
    """
    x = _f32(prior_inputs, "prior_inputs")
    return _pietra.physics_prior(x, _checks.path(scenario, "scenario"), _checks.limits(limits))


def features(scenario: PathLike, map_id: SupportsIndex, poses: npt.ArrayLike) -> F32:
    """The features ``[n, 3, H, W]`` float32 of map ``map_id`` at ``poses``.

    Args:
        scenario: the scenario file.
        map_id: a generated map, or one of the scenario's ``[[user_map]]``s after them.
        poses: ``[n, 3]`` (x m, y m, yaw rad), finite.

    Returns:
        ``[n, 3, H, W]``: elevation relative to the footprint mean (m), vegetation flag,
        vegetation height (m), as the dataset computes a sample's.
    """
    p = _checks.array(poses, "poses", np.float64)
    if p.ndim != 2:
        raise ValueError(f"poses must be [n, 3] (x, y, yaw), has shape {p.shape}")
    return _pietra.features(
        _checks.path(scenario, "scenario"), _checks.index(map_id, "map_id"), p
    )


def navigation_pairs(scenario: PathLike, map_id: SupportsIndex, tau_m: float) -> npt.NDArray[np.float64]:
    """The start-goal pairs ``[pairs_per_map, 2, 2]`` (start, goal; x, y in m) of map ``map_id``.

    Args:
        scenario: the scenario file.
        map_id: a map of the scenario.
        tau_m: the run's ID threshold (``tau_unevenness_m`` in ``<out>/dataset/index.json``),
            finite and >= 0, which bounds how uneven an end may be.

    Returns:
        The pairs ``pietra navigate`` draws there, float64.
    """
    return _pietra.navigation_pairs(
        _checks.path(scenario, "scenario"),
        _checks.index(map_id, "map_id"),
        _checks.real(tau_m, "tau_m"),
    )


def cvar_map(
    scenario: PathLike,
    map_id: SupportsIndex,
    alpha: float,
    method: str = "Physics prior",
    out: Optional[PathLike] = None,
    limits: Optional[Mapping[str, float]] = None,
) -> Dict[str, Any]:
    """The CVaR map of a navigation method on map ``map_id`` at risk level ``alpha`` in (0, 1].

    With ``out`` (a run folder of the scenario) any of its navigation methods (``"PIETRA"``,
    ``"EVORA"``, a user model's name, ...), built as ``pietra navigate`` builds it there (the
    run's map, fitted prior and selected models); without, ``"Physics prior"`` (``limits``
    replacing its numbers) or ``"Uniform prior"``.

    Returns:
        ``values`` ``[ny, nx, n_yaw, 4]`` float32 (CVaR of psi1, psi2, abs roll, abs pitch;
        angles in rad), ``ood`` ``[ny, nx, n_yaw]`` bool, ``cell_m`` (float) and ``avoid``
        (bool: whether the method's planner avoids OOD cells).
    """
    return _pietra.cvar_map(
        _checks.path(scenario, "scenario"),
        _checks.index(map_id, "map_id"),
        _checks.real(alpha, "alpha"),
        _checks.text(method, "method"),
        _checks.optional_path(out, "out"),
        _checks.limits(limits),
    )


def navigate(
    scenario: PathLike,
    map_id: SupportsIndex,
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    alpha: float,
    method: str = "Physics prior",
    pair: SupportsIndex = 0,
    limits: Optional[Mapping[str, float]] = None,
    out: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """One closed-loop trial of the navigation stage.

    MPPI drives the car from ``start`` to ``goal`` (x, y in m, on the map) on map ``map_id``
    with the CVaR map of ``method`` at risk level ``alpha`` (``cvar_map``'s: with a run folder
    ``out`` any of the scenario's navigation methods, without it a prior with ``limits``);
    ``pair`` (>= 0) picks the planner's noise stream as the stage's pair index does.

    Returns:
        ``end`` (str), ``success`` (bool), ``duration_s``, ``path_length_m``,
        ``max_roll_deg``, ``max_pitch_deg``, ``final_distance_m``, ``ood_fraction`` (floats)
        and ``log`` ``[steps, 10]`` float32 (t, x, y, z, roll, pitch, yaw, speed, commanded
        speed, commanded steering), as the stage's trial of the same map, pair, alpha and
        method.
    """
    return _pietra.navigate(
        _checks.path(scenario, "scenario"),
        _checks.index(map_id, "map_id"),
        _checks.point(start, "start"),
        _checks.point(goal, "goal"),
        _checks.real(alpha, "alpha"),
        _checks.text(method, "method"),
        _checks.index(pair, "pair"),
        _checks.limits(limits),
        _checks.optional_path(out, "out"),
    )


def fitted_limits(out: PathLike) -> Dict[str, float]:
    """The physics prior's four numbers a run used (``<out>/learning/priors.csv``)."""
    path = os.path.join(_checks.path(out, "out"), "learning", "priors.csv")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise ValueError(f"{path}: cannot read ({e.strerror}): run `pietra learn` first") from None
    keys = ("s_max_linear_deg", "s_max_angular_deg", "h_max_m", "w_unif")
    for row in rows:
        if row.get("method") == "Physics prior":
            try:
                return {k: float(row[k]) for k in keys}
            except (KeyError, TypeError, ValueError):
                raise ValueError(f"{path}: the Physics prior row lacks one of {keys}") from None
    raise ValueError(f"{path}: has no Physics prior row")


@dataclasses.dataclass(frozen=True)
class RunResult:
    """What ``run`` did: the stage, its run folder and the files it wrote there (sorted;
    files it reused are not listed)."""

    stage: str
    out: pathlib.Path
    written: Tuple[pathlib.Path, ...]


def _snapshot(out: pathlib.Path) -> Dict[pathlib.Path, Tuple[int, int, int]]:
    """Every file under ``out`` (not the hidden ones: locks, temporaries) with its inode,
    size and modification time."""
    files: Dict[pathlib.Path, Tuple[int, int, int]] = {}
    for root, dirs, names in os.walk(out):
        dirs[:] = [d for d in dirs if not d.startswith(".")]
        for name in names:
            if not name.startswith("."):
                p = pathlib.Path(root, name)
                try:
                    st = p.stat()
                except OSError:
                    continue
                files[p] = (st.st_ino, st.st_size, st.st_mtime_ns)
    return files


def run(
    stage: str,
    scenario: PathLike,
    out: Optional[PathLike] = None,
    threads: Optional[SupportsIndex] = None,
    shard: Optional[str] = None,
    progress: Optional[Callable[[str, int, int], Any]] = None,
) -> RunResult:
    """Runs ``pietra <stage> --scenario <scenario> [--out <out>]`` as the command line does.

    Args:
        stage: ``generate``, ``learn``, ``navigate``, ``run``, ``report`` or ``export``.
        scenario: the scenario file.
        out: the run folder (default ``results/<scenario name>``).
        threads: worker threads for this call (1 to 256; default all cores). Results do not
            depend on it.
        shard: ``K/N`` or ``slurm`` (``generate``, ``learn``, ``navigate``).
        progress: called as ``progress(phase, done, total)`` from this thread as a phase's
            counts change (an exception it raises stops the run, as Ctrl-C does).

    Progress bars go to stderr and the files to ``out``. Bad input raises ``ValueError`` with
    the command's one-line message (nothing is written). Ctrl-C raises ``KeyboardInterrupt``
    within a fraction of a second: the finished units (maps, trainings, trials) are kept and a
    second call resumes from them.
    """
    st = _checks.text(stage, "stage")
    args = [st, "--scenario", _checks.path(scenario, "scenario")]
    if out is not None:
        args += ["--out", _checks.path(out, "out")]
    if threads is not None:
        args += ["--threads", str(_checks.index(threads, "threads"))]
    if shard is not None:
        args += ["--shard", _checks.text(shard, "shard")]
    if progress is not None and not callable(progress):
        raise ValueError(f"progress must be callable, got {progress!r}")
    folder = _pietra.out_of_args(args)
    root = pathlib.Path(folder) if folder is not None else None
    before = _snapshot(root) if root is not None else {}
    _pietra.run_args(args, progress)
    after = _snapshot(root) if root is not None else {}
    written = tuple(sorted(p for p, s in after.items() if before.get(p) != s))
    return RunResult(st, root if root is not None else pathlib.Path("."), written)
