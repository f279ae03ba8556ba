"""``pietra.TerrainEnv``: the benchmark's rapier car on its maps as a Gymnasium environment.

Registered as ``pietra/RockMap-v0`` (the default rock maps) and ``pietra/Arena-v0`` (the
default vegetation-and-ramp arena); ``gymnasium.make(id, scenario="scenarios/quick.toml")``
takes any scenario file instead. ``pietra.VectorTerrainEnv`` steps many cars in one call.
"""

from __future__ import annotations

import copy
from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from . import _checks, _pietra

#: The endings that terminate an episode (the paper's, and the goal); "time_limit" truncates it.
TERMINAL = ("rollover", "stuck", "left_map", "non_finite", "goal")

Obs = Dict[str, Any]


class ResetNeeded(gym.error.ResetNeeded, ValueError):
    """``step`` before a reset, after a refused reset or after the episode ended."""


def action_spaces(
    limits: Tuple[float, float], normalize: bool
) -> Tuple[spaces.Box, spaces.Box]:
    """(the action space offered, the physical one): speed in m/s and steering in rad up to
    ``limits``; with ``normalize`` the offered one is [-1, 1] (float32), scaled to the limits."""
    v, s = limits
    physical = spaces.Box(low=np.array([-v, -s]), high=np.array([v, s]), dtype=np.float64)
    if not normalize:
        return physical, physical
    return spaces.Box(-1.0, 1.0, (2,), np.float32), physical


def observation_space(patch_shape: Tuple[int, int, int]) -> spaces.Dict:
    """The observation: ``patch`` [3, H, W] float32, ``pose`` [6], ``velocity`` [4] and
    ``goal`` [2] float64."""
    inf = np.inf
    return spaces.Dict(
        {
            "patch": spaces.Box(-inf, inf, patch_shape, np.float32),
            "pose": spaces.Box(-inf, inf, (6,), np.float64),
            "velocity": spaces.Box(-inf, inf, (4,), np.float64),
            "goal": spaces.Box(-inf, inf, (2,), np.float64),
        }
    )


def physical_actions(
    a: npt.NDArray[np.float64], physical: spaces.Box, normalize: bool
) -> npt.NDArray[np.float64]:
    """Checked actions (last axis: speed, steering) in m/s and rad, clipped to the limits."""
    if normalize:
        a = a * physical.high
    return np.clip(a, physical.low, physical.high)


class TerrainEnv(gym.Env[Obs, npt.NDArray[Any]]):
    """The car on one of a scenario's maps, one physics step (``dt_s``) per ``step``.

    Args:
        scenario: a scenario file (str or path); None: the library's default rock maps.
        arena: without ``scenario``, the shipped arena (``scenarios/arena.toml``).
        render_mode: None or ``"rgb_array"``.
        goal_radius_m: the distance (m, > 0) at which a goal counts as reached.
        normalize_actions: offer actions in [-1, 1] (float32), scaled to the physical limits.

    - ``reset(seed=..., options={"map": K, "trial": T, "goal": (x, y)})`` places the car at
      spawn pose T of map K exactly as ``pietra generate`` does (both drawn from the
      environment's generator when not given; a goal must lie on the map). With a goal, the
      reward is the progress toward it (the decrease of the distance, m) and reaching it
      (``goal_radius_m``) ends the episode with ``info["end"] == "goal"``; without one the
      reward is 0 (data collection). Unknown option keys, non-integer ids and non-finite goals
      raise ``ValueError``; a refused reset leaves the environment needing a reset.
    - ``step(action)``: ``action`` of shape (2,): speed (m/s) and steering (rad), clipped to
      the physical limits (``physical_action_space``); with ``normalize_actions`` in [-1, 1].
      Refused (``ResetNeeded``, a ``ValueError``) before a reset and once the episode ended.
    - The observation: ``patch`` (the features under the car, ``[3, H, W]`` float32, as the
      dataset computes them), ``pose`` (x, y, z in m; roll, pitch, yaw in rad), ``velocity``
      (body-frame forward, left, up in m/s; map-frame yaw rate in rad/s), ``goal`` (goal minus
      position in m, zeros without one).
    - ``terminated`` on rollover, stuck, left the map, a non-finite state or the goal;
      ``truncated`` at the scenario's time limit; ``info["end"]`` names the ending.
    - ``get_state()`` / ``set_state(s)`` copy and restore the whole episode (physics contacts
      and the generator included); ``copy.deepcopy`` and ``pickle`` clone the environment (a
      pickle holds the scenario's path and replays the episode's actions).
    - ``render()`` (``render_mode="rgb_array"``): the map's heights in grey, the car in red,
      the goal in green.
    """

    metadata: Dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        scenario: Optional[_checks.PathLike] = None,
        arena: bool = False,
        render_mode: Optional[str] = None,
        goal_radius_m: float = 1.0,
        normalize_actions: bool = False,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._args = (
            _checks.optional_path(scenario, "scenario"),
            _checks.flag(arena, "arena"),
            render_mode,
            _checks.real(goal_radius_m, "goal_radius_m"),
            _checks.flag(normalize_actions, "normalize_actions"),
        )
        if not (0.0 < self._args[3] < float("inf")):
            raise ValueError(f"goal_radius_m must be finite and above 0, got {goal_radius_m}")
        self.sim = _pietra.Simulator(self._args[0], self._args[1])
        self.render_mode = render_mode
        self.goal_radius_m = self._args[3]
        self.normalize_actions = self._args[4]
        self.action_space, self.physical_action_space = action_spaces(
            self.sim.limits, self.normalize_actions
        )
        self.observation_space = observation_space(self.sim.patch_shape)
        self._ready = False
        self._goal: Optional[Tuple[float, float]] = None

    def _observation(self, o: Tuple[Any, Any, Any, Any]) -> Obs:
        return {"patch": o[0], "pose": o[1], "velocity": o[2], "goal": o[3]}

    def _info(self) -> Dict[str, Any]:
        m, t, end, time_s = self.sim.episode()
        return {"end": end, "time_s": time_s, "map": m, "trial": t, "split": self.sim.split(m)}

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[Obs, Dict[str, Any]]:
        self._ready = False
        if seed is not None:
            seed = _checks.index(seed, "seed")
        map_id, trial, goal = _checks.reset_options(options)
        super().reset(seed=seed)
        if map_id is None:
            map_id = int(self.np_random.integers(self.sim.n_maps))
        if trial is None:
            trial = int(self.np_random.integers(self.sim.trials_per_map))
        obs = self.sim.reset(map_id, trial, goal, self.goal_radius_m)
        self._ready, self._goal = True, goal
        return self._observation(obs), self._info()

    def step(
        self, action: Any
    ) -> Tuple[Obs, float, bool, bool, Dict[str, Any]]:
        a = physical_actions(
            _checks.actions(action, (2,)), self.physical_action_space, self.normalize_actions
        )
        if not self._ready:
            raise ResetNeeded("call reset() before step() (after a refused reset or the episode's end too)")
        obs, reward, end = self.sim.step(float(a[0]), float(a[1]))
        if end is not None:
            self._ready = False
        terminated = end in TERMINAL
        truncated = end == "time_limit"
        return self._observation(obs), float(reward), terminated, truncated, self._info()

    def get_state(self) -> "TerrainEnvState":
        """A copy of the episode's whole state (the simulator's and the generator's)."""
        if not self.sim.has_episode:
            raise ResetNeeded("call reset() before get_state()")
        return TerrainEnvState(
            self.sim.get_state(), copy.deepcopy(dict(self.np_random.bit_generator.state)),
            self._ready, self._goal,
        )

    def set_state(self, state: "TerrainEnvState") -> None:
        """Restores a state from ``get_state`` of an environment of the same scenario."""
        if not isinstance(state, TerrainEnvState):
            raise ValueError(f"state must come from get_state(), got {type(state).__name__}")
        self.sim.set_state(state.sim)
        self.np_random.bit_generator.state = copy.deepcopy(state.rng)
        self._ready, self._goal = state.ready, state.goal

    def __deepcopy__(self, memo: Dict[int, Any]) -> "TerrainEnv":
        twin = TerrainEnv(*self._args)
        if self._np_random is not None:
            twin.np_random.bit_generator.state = copy.deepcopy(self.np_random.bit_generator.state)
        if self.sim.has_episode:
            twin.set_state(self.get_state())
        return twin

    def __getstate__(self) -> Dict[str, Any]:
        state: Dict[str, Any] = {"args": self._args, "fingerprint": self.sim.fingerprint}
        if self._np_random is not None:
            state["rng"] = self.np_random.bit_generator.state
        if self.sim.has_episode:
            state["episode"] = self.sim.record()
            state["ready"] = self._ready
        return state

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self.__init__(*state["args"])  # type: ignore[misc]
        if self.sim.fingerprint != state["fingerprint"]:
            raise ValueError(
                f"scenario {state['args'][0]!r} changed since the environment was pickled"
            )
        if "rng" in state:
            self.np_random.bit_generator.state = state["rng"]
        if "episode" in state:
            m, t, goal, radius, acts = state["episode"]
            self.sim.replay(m, t, goal, radius, acts)
            self._ready, self._goal = state["ready"], goal

    def render(self) -> Optional[npt.NDArray[np.uint8]]:
        if self.render_mode != "rgb_array":
            return None
        if not self.sim.has_episode:
            raise ResetNeeded("call reset() before render()")
        h, cell = self.sim.heights()
        lo, hi = float(h.min()), float(h.max())
        grey = ((h - lo) / max(hi - lo, 1e-6) * 200 + 30).astype(np.uint8)
        img = np.repeat(grey[::-1, :, None], 3, axis=2)

        def dot(x: float, y: float, colour: Tuple[int, int, int]) -> None:
            i, j = int(round(y / cell)), int(round(x / cell))
            r = max(2, int(0.3 / cell))
            ii, jj = img.shape[0] - 1 - i, j
            img[max(ii - r, 0) : ii + r + 1, max(jj - r, 0) : jj + r + 1] = colour

        if self._goal is not None:
            dot(self._goal[0], self._goal[1], (40, 200, 60))
        x, y = self.sim.state()["position"][:2]
        dot(x, y, (220, 40, 40))
        return img


class TerrainEnvState:
    """An episode's state from ``TerrainEnv.get_state`` (opaque; ``set_state`` restores it)."""

    __slots__ = ("sim", "rng", "ready", "goal")

    def __init__(
        self, sim: _pietra.EnvState, rng: Dict[str, Any], ready: bool,
        goal: Optional[Tuple[float, float]],
    ) -> None:
        self.sim, self.rng, self.ready, self.goal = sim, rng, ready, goal
