"""pietra from Python: the benchmark's math core on NumPy arrays and its stages.

The functions call the Rust library (the native module ``pietra._pietra``); each takes float32
arrays, works over the last axis (the bins) and raises ``ValueError`` with the library's
one-line message for bad input.

- ``emd2(p, y)``, ``uemd2(beta, y)``, ``upi(beta, y, p_phys, kappa)``,
  ``pi_loss(p, y, p_phys, kappa)``, ``dirichlet_entropy(beta)``: the paper's losses per row.
- ``cvar(pmf, values, alpha, tail="left")``: CVaR of binned PMFs (``"left"``: the low values,
  traction; ``"right"``: the high ones, |roll| and |pitch|).
- ``physics_prior(prior_inputs, scenario, limits=None)``: the physics prior's PMFs
  ``[..., 4, B]`` of the dataset's ``prior_inputs`` ``[..., 18]``.
- ``features(scenario, map_id, poses)``: the features of a map at poses ``[n, 3]``.
- ``navigation_pairs(scenario, map_id, tau_m)``, ``cvar_map(scenario, map_id, alpha, method,
  out=None, limits=None)`` and ``navigate(scenario, map_id, start, goal, alpha, method, pair=0,
  limits=None, out=None)``: the navigation stage's start-goal pairs, a method's CVaR map and one
  of its closed-loop MPPI trials (a learned method's from a run folder ``out``).
- ``run(stage, scenario, out=None, threads=None, shard=None)``: a stage of the command line.
- ``TerrainEnv``: the simulator as a Gymnasium environment, registered as
  ``pietra/RockMap-v0`` and ``pietra/Arena-v0`` (``pietra.env``).
"""

from typing import Optional

import numpy as np

from . import _pietra
from .env import TerrainEnv

import gymnasium as _gym

for _id, _kwargs in (("pietra/RockMap-v0", {}), ("pietra/Arena-v0", {"arena": True})):
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point="pietra.env:TerrainEnv", kwargs=_kwargs)

__version__ = _pietra.__version__

__all__ = [
    "TerrainEnv",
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


def _f32(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32)


def emd2(p, y) -> np.ndarray:
    """Squared Earth Mover's distance between PMFs over the last axis (eq. emd2)."""
    return _pietra.emd2(_f32(p), _f32(y))


def uemd2(beta, y) -> np.ndarray:
    """The expected EMD2 to ``y`` under Dirichlet(``beta``), in closed form (eq. uemd2_def)."""
    return _pietra.uemd2(_f32(beta), _f32(y))


def upi(beta, y, p_phys, kappa: float) -> np.ndarray:
    """The UPI loss (eq. upi): ``UEMD2(beta, y) + kappa * UEMD2(beta, p_phys)``."""
    return _pietra.upi(_f32(beta), _f32(y), _f32(p_phys), float(kappa))


def pi_loss(p, y, p_phys, kappa: float) -> np.ndarray:
    """The PI baseline's loss: ``EMD2(p, y) + kappa * EMD2(p, p_phys)``."""
    return _pietra.pi_loss(_f32(p), _f32(y), _f32(p_phys), float(kappa))


def dirichlet_entropy(beta) -> np.ndarray:
    """The entropy of Dirichlet(``beta``) per row (NatPN's regulariser)."""
    return _pietra.dirichlet_entropy(_f32(beta))


def cvar(pmf, values, alpha: float, tail: str = "left") -> np.ndarray:
    """CVaR at ``alpha`` of binned PMFs over the bin ``values`` (one per bin)."""
    return _pietra.cvar(_f32(pmf), _f32(values), float(alpha), tail)


def physics_prior(prior_inputs, scenario: str, limits: Optional[dict] = None) -> np.ndarray:
    """The physics prior's PMFs ``[..., 4, B]`` of ``prior_inputs`` ``[..., 18]``.

    The bins and the prior come from the scenario file; ``limits`` replaces any of its four
    numbers (``s_max_linear_deg``, ``s_max_angular_deg``, ``h_max_m``, ``w_unif``), for
    example with a run's fitted ones (``fitted_limits(out)``).
    """
    return _pietra.physics_prior(_f32(prior_inputs), str(scenario), limits)


def features(scenario: str, map_id: int, poses) -> np.ndarray:
    """The features ``[n, 3, H, W]`` of map ``map_id`` (generated or a user map) at ``poses`` ``[n, 3]``.

    A pose is (x m, y m, yaw rad); the features are computed as the dataset computes a
    sample's (elevation relative to the footprint mean, vegetation flag, vegetation height).
    """
    return _pietra.features(str(scenario), int(map_id), np.asarray(poses, dtype=np.float64))


def navigation_pairs(scenario: str, map_id: int, tau_m: float) -> np.ndarray:
    """The start-goal pairs ``[pairs_per_map, 2, 2]`` (start, goal; x, y in m) of map ``map_id``.

    They are the pairs ``pietra navigate`` draws there; ``tau_m`` is the run's ID threshold
    (``tau_unevenness_m`` in ``<out>/dataset/index.json``), which bounds how uneven an end may be.
    """
    return _pietra.navigation_pairs(str(scenario), int(map_id), float(tau_m))


def cvar_map(
    scenario: str,
    map_id: int,
    alpha: float,
    method: str = "Physics prior",
    out: Optional[str] = None,
    limits: Optional[dict] = None,
) -> dict:
    """The CVaR map of a navigation method on map ``map_id`` at risk level ``alpha``.

    With ``out`` (a run folder of the scenario) any of its navigation methods (``"PIETRA"``,
    ``"EVORA"``, a user model's name, ...), built as ``pietra navigate`` builds it there (the
    run's map, fitted prior and selected models); without, ``"Physics prior"`` (``limits``
    replacing its numbers) or ``"Uniform prior"``. Returns ``values`` ``[ny, nx, n_yaw, 4]``
    float32 (CVaR of psi1, psi2, abs roll, abs pitch; angles in rad), ``ood`` ``[ny, nx,
    n_yaw]`` bool, ``cell_m`` and ``avoid`` (whether the method's planner avoids OOD cells).
    """
    return _pietra.cvar_map(
        str(scenario), int(map_id), float(alpha), str(method),
        None if out is None else str(out), limits,
    )


def navigate(
    scenario: str,
    map_id: int,
    start,
    goal,
    alpha: float,
    method: str = "Physics prior",
    pair: int = 0,
    limits: Optional[dict] = None,
    out: Optional[str] = None,
) -> dict:
    """One closed-loop trial of the navigation stage.

    MPPI drives the car from ``start`` to ``goal`` (x, y in m) on map ``map_id`` with the CVaR
    map of ``method`` at risk level ``alpha`` (``cvar_map``'s: with a run folder ``out`` any of
    the scenario's navigation methods, without it a prior with ``limits``); ``pair`` picks the
    planner's noise stream as the stage's pair index does. Returns ``end``, ``success``,
    ``duration_s``, ``path_length_m``, ``max_roll_deg``, ``max_pitch_deg``,
    ``final_distance_m``, ``ood_fraction`` and ``log`` ``[steps, 10]`` (t, x, y, z, roll,
    pitch, yaw, speed, commanded speed, commanded steering), as the stage's trial of the same
    map, pair, alpha and method.
    """
    sx, sy = (float(v) for v in start)
    gx, gy = (float(v) for v in goal)
    return _pietra.navigate(
        str(scenario), int(map_id), (sx, sy), (gx, gy), float(alpha), str(method), int(pair),
        limits, None if out is None else str(out),
    )


def fitted_limits(out: str) -> dict:
    """The physics prior's four numbers a run used (``<out>/learning/priors.csv``)."""
    import csv
    import os

    path = os.path.join(str(out), "learning", "priors.csv")
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["method"] == "Physics prior":
                keys = ("s_max_linear_deg", "s_max_angular_deg", "h_max_m", "w_unif")
                return {k: float(row[k]) for k in keys}
    raise ValueError(f"{path}: has no Physics prior row")


def run(
    stage: str,
    scenario: str,
    out: Optional[str] = None,
    threads: Optional[int] = None,
    shard: Optional[str] = None,
) -> None:
    """Runs ``pietra <stage> --scenario <scenario> [--out <out>]`` as the command line does.

    Progress goes to stderr and the files to ``out`` (default ``results/<scenario name>``);
    bad input raises ``ValueError`` with the command's one-line message. ``threads`` applies
    to the first call of a process (the thread pool is made once).
    """
    args = [stage, "--scenario", str(scenario)]
    if out is not None:
        args += ["--out", str(out)]
    if threads is not None:
        args += ["--threads", str(threads)]
    if shard is not None:
        args += ["--shard", str(shard)]
    _pietra.run_args(args)
