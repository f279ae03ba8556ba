"""``pietra.VectorTerrainEnv``: N cars of one scenario as a Gymnasium ``VectorEnv``, stepped in
one native call across threads with the GIL released.

Car ``i`` behaves bit for bit as ``TerrainEnv`` ``i`` of a ``gymnasium.vector.SyncVectorEnv``
of N environments with the same arguments, seeds, options and actions: the same spaces,
observations, rewards, endings and infos (``autoreset_mode`` as Gymnasium's, next-step by
default).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _checks, _pietra
from .env import TERMINAL, Obs, ResetNeeded, action_spaces, observation_space, physical_actions


class VectorTerrainEnv(VectorEnv):
    """``num_envs`` cars on a scenario's maps (``TerrainEnv``'s arguments otherwise).

    Args:
        num_envs: the number of cars (at least 1).
        scenario, arena, goal_radius_m, normalize_actions: as ``TerrainEnv``'s.
        threads: worker threads that step the cars (None: all cores). Results do not depend
            on it.
        autoreset_mode: Gymnasium's ``AutoresetMode`` (or its value): ``NEXT_STEP`` (the
            default), ``SAME_STEP`` or ``DISABLED``.

    ``reset(seed=s)`` seeds car ``i`` with ``s + i`` (a list gives one seed per car);
    ``options`` (``map``, ``trial``, ``goal``, and Gymnasium's ``reset_mask``) apply to every
    car reset. ``step(actions)`` takes ``[num_envs, 2]`` (speed m/s, steering rad, or [-1, 1]
    with ``normalize_actions``).
    """

    def __init__(
        self,
        num_envs: int,
        scenario: Optional[_checks.PathLike] = None,
        arena: bool = False,
        goal_radius_m: float = 1.0,
        normalize_actions: bool = False,
        threads: Optional[int] = None,
        autoreset_mode: Union[str, AutoresetMode] = AutoresetMode.NEXT_STEP,
    ) -> None:
        n = _checks.index(num_envs, "num_envs")
        radius = _checks.real(goal_radius_m, "goal_radius_m")
        if not (0.0 < radius < float("inf")):
            raise ValueError(f"goal_radius_m must be finite and above 0, got {goal_radius_m}")
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be an AutoresetMode, got {autoreset_mode!r}") from None
        self.fleet = _pietra.Fleet(
            n,
            _checks.optional_path(scenario, "scenario"),
            _checks.flag(arena, "arena"),
            None if threads is None else _checks.index(threads, "threads"),
        )
        self.num_envs = n
        self.goal_radius_m = radius
        self.normalize_actions = _checks.flag(normalize_actions, "normalize_actions")
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.single_action_space, self.physical_action_space = action_spaces(
            self.fleet.limits, self.normalize_actions
        )
        self.action_space = batch_space(self.single_action_space, n)
        self.single_observation_space = observation_space(self.fleet.patch_shape)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._rngs: List[Optional[np.random.Generator]] = [None] * n
        self._ready = np.zeros(n, dtype=np.bool_)
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._splits: Dict[int, str] = {}

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            rng, _ = seeding.np_random()
            self._rngs[i] = rng
        return rng

    def _reset_car(
        self, i: int, seed: Optional[int], m: Optional[int], t: Optional[int],
        goal: Optional[Tuple[float, float]],
    ) -> Dict[str, Any]:
        """Resets car ``i`` as ``TerrainEnv.reset`` does; returns its info."""
        self._ready[i] = False
        if seed is not None:
            self._rngs[i], _ = seeding.np_random(seed)
        rng = self._rng(i)
        if m is None:
            m = int(rng.integers(self.fleet.n_maps))
        if t is None:
            t = int(rng.integers(self.fleet.trials_per_map))
        self.fleet.reset(i, m, t, goal, self.goal_radius_m)
        self._ready[i] = True
        return self._info(i)

    def _info(self, i: int) -> Dict[str, Any]:
        m, t, end, time_s = self.fleet.episode(i)
        return {"end": end, "time_s": time_s, "map": m, "trial": t, "split": self._split(m)}

    def _split(self, m: int) -> str:
        split = self._splits.get(m)
        if split is None:
            split = self._splits[m] = self.fleet.split(m)
        return split

    def _all_infos(self) -> Dict[str, Any]:
        """Every car's info, batched as ``VectorEnv._add_info`` of each car's would batch it."""
        maps, trials, ends, times = self.fleet.episodes()
        n = self.num_envs
        end = np.full(n, None, dtype=object)
        end[:] = ends
        split = np.full(n, None, dtype=object)
        split[:] = [self._split(m) for m in maps]
        infos: Dict[str, Any] = {}
        for key, value in (
            ("end", end), ("time_s", np.array(times, dtype=float)),
            ("map", np.array(maps, dtype=int)), ("trial", np.array(trials, dtype=int)),
            ("split", split),
        ):
            infos[key], infos[f"_{key}"] = value, np.ones(n, dtype=np.bool_)
        return infos

    def _obs(self, o: Tuple[Any, Any, Any, Any]) -> Obs:
        return {"patch": o[0], "pose": o[1], "velocity": o[2], "goal": o[3]}

    def reset(
        self,
        *,
        seed: Optional[Union[int, Sequence[Optional[int]]]] = None,
        options: Optional[Dict[str, Any]] = None,
    ) -> Tuple[Obs, Dict[str, Any]]:
        n = self.num_envs
        seeds = self._seeds(seed)
        opts = dict(options or {})
        mask = self._reset_mask(opts.pop("reset_mask", None))
        m, t, goal = _checks.reset_options(opts)
        for k, v in (("map", m), ("trial", t)):
            limit = self.fleet.n_maps if k == "map" else self.fleet.trials_per_map
            if v is not None and v >= limit:
                raise ValueError(f"{k} {v} does not exist (the scenario has {limit})")
        infos: Dict[str, Any] = {}
        for i in range(n):
            if mask[i]:
                self._ready[i] = False
        for i in range(n):
            if mask[i]:
                infos = self._add_info(infos, self._reset_car(i, seeds[i], m, t, goal), i)
                self._autoreset[i] = False
        return self._obs(self.fleet.observations()), infos

    def _seeds(self, seed: Any) -> List[Optional[int]]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (list, tuple)):
            if len(seed) != n:
                raise ValueError(f"seed: a list of {len(seed)} seeds for {n} cars")
            return [None if s is None else _checks.index(s, f"seed[{i}]") for i, s in enumerate(seed)]
        s = _checks.index(seed, "seed")
        return [s + i for i in range(n)]

    def _reset_mask(self, mask: Any) -> npt.NDArray[np.bool_]:
        n = self.num_envs
        if mask is None:
            return np.ones(n, dtype=np.bool_)
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},)")
        if not mask.any():
            raise ValueError("options['reset_mask'] resets no car")
        return mask

    def step(
        self, actions: Any
    ) -> Tuple[Obs, npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_], Dict[str, Any]]:
        n = self.num_envs
        a = physical_actions(
            _checks.actions(actions, (n, 2)), self.physical_action_space, self.normalize_actions
        )
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        restart = self._autoreset.copy() if next_step else np.zeros(n, dtype=np.bool_)
        idle = np.flatnonzero(~restart & ~self._ready)
        if idle.size:
            raise ResetNeeded(
                f"car {int(idle[0])}: call reset() before step() (after a refused reset, or"
                " with autoreset_mode DISABLED once its episode ended: options['reset_mask'])"
            )
        for i in np.flatnonzero(restart):
            self._reset_car(int(i), None, None, None, None)
        o, rewards, ends = self.fleet.step(a, ~restart)
        terms = np.array([e in TERMINAL for e in ends], dtype=np.bool_)
        truncs = np.array([e == "time_limit" for e in ends], dtype=np.bool_)
        ended = terms | truncs
        self._ready &= ~ended
        obs = self._obs(o)
        finals: Dict[str, Any] = {}
        if self.autoreset_mode == AutoresetMode.SAME_STEP and ended.any():
            for i in np.flatnonzero(ended):
                final = {k: v[i] for k, v in obs.items()}
                finals = self._add_info(finals, {"final_obs": final, "final_info": self._info(int(i))}, int(i))
                self._reset_car(int(i), None, None, None, None)
            obs = self._obs(self.fleet.observations())
        self._autoreset = ended
        return obs, rewards, terms, truncs, {**finals, **self._all_infos()}

    def close_extras(self, **kwargs: Any) -> None:
        pass
