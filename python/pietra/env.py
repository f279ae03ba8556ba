"""``pietra.TerrainEnv``: the benchmark's rapier car on its maps as a Gymnasium environment.

Registered as ``pietra/RockMap-v0`` (the default rock maps) and ``pietra/Arena-v0`` (the
default vegetation-and-ramp arena); ``gymnasium.make(id, scenario="scenarios/quick.toml")``
takes any scenario file instead.
"""

import math
from typing import Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _pietra

#: The endings that terminate an episode (the paper's, and the goal); "time_limit" truncates it.
TERMINAL = ("rollover", "stuck", "left_map", "non_finite", "goal")


class TerrainEnv(gym.Env):
    """The car on one of a scenario's maps, one physics step (``dt_s``) per ``step``.

    - ``reset(seed=..., options={"map": K, "trial": T, "goal": (x, y)})`` places the car at
      spawn pose T of map K exactly as ``pietra generate`` does (both drawn from the
      environment's generator when not given). With a goal, the reward is the progress toward
      it (the decrease of the distance, m) and reaching it (``goal_radius_m``) ends the episode
      with ``info["end"] == "goal"``; without one the reward is 0 (data collection).
    - ``step(action)``: ``action = [speed m/s, steering rad]``, clipped to ``action_space``.
    - The observation: ``patch`` (the features under the car, ``[3, H, W]``, as the dataset
      computes them), ``pose`` (x, y, z in m; roll, pitch, yaw in rad), ``velocity``
      (body-frame forward, left, up in m/s; map-frame yaw rate in rad/s), ``goal`` (x, y, or
      NaN without one).
    - ``terminated`` on rollover, stuck, left the map, a non-finite state or the goal;
      ``truncated`` at the scenario's time limit; ``info["end"]`` names the ending.
    - ``render()`` (``render_mode="rgb_array"``): the map's heights in grey, the car in red,
      the goal in green.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        scenario: Optional[str] = None,
        arena: bool = False,
        render_mode: Optional[str] = None,
        goal_radius_m: float = 1.0,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.sim = _pietra.Simulator(scenario, arena)
        self.render_mode = render_mode
        self.goal_radius_m = float(goal_radius_m)
        v, s = self.sim.limits
        self.action_space = spaces.Box(
            low=np.array([-v, -s]), high=np.array([v, s]), dtype=np.float64
        )
        c, h, w = self.sim.patch_shape
        inf = np.inf
        self.observation_space = spaces.Dict(
            {
                "patch": spaces.Box(-inf, inf, (c, h, w), np.float32),
                "pose": spaces.Box(-inf, inf, (6,), np.float64),
                "velocity": spaces.Box(-inf, inf, (4,), np.float64),
                "goal": spaces.Box(-inf, inf, (2,), np.float64),
            }
        )
        self._goal = None
        self._distance = None

    def _observation(self):
        s = self.sim.state()
        goal = np.zeros(2)
        if self._goal is not None:
            goal = np.array(self._goal) - np.array(s["position"][:2])
        return {
            "patch": self.sim.patch(),
            "pose": np.array(s["position"] + s["rpy"], dtype=np.float64),
            "velocity": np.array(s["velocity"] + s["angular_velocity"][2:], dtype=np.float64),
            "goal": goal,
        }

    def _goal_distance(self):
        x, y = self.sim.state()["position"][:2]
        return math.hypot(self._goal[0] - x, self._goal[1] - y)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = dict(options or {})
        map_id = options.get("map")
        if map_id is None:
            map_id = int(self.np_random.integers(self.sim.n_maps))
        trial = options.get("trial")
        if trial is None:
            trial = int(self.np_random.integers(self.sim.trials_per_map))
        self.map_id, self.trial = int(map_id), int(trial)
        self.sim.reset(self.map_id, self.trial)
        goal = options.get("goal")
        self._goal = None if goal is None else (float(goal[0]), float(goal[1]))
        self._distance = None if self._goal is None else self._goal_distance()
        return self._observation(), self._info(None)

    def _info(self, end):
        return {
            "end": end,
            "time_s": self.sim.time_s,
            "map": self.map_id,
            "trial": self.trial,
            "split": self.sim.split(self.map_id),
        }

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), self.action_space.low, self.action_space.high)
        end = self.sim.step(float(a[0]), float(a[1]))
        reward = 0.0
        if self._goal is not None:
            d = self._goal_distance()
            reward, self._distance = self._distance - d, d
            if end is None and d <= self.goal_radius_m:
                end = "goal"
        terminated = end in TERMINAL
        truncated = end == "time_limit"
        return self._observation(), float(reward), terminated, truncated, self._info(end)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        h, cell = self.sim.heights()
        lo, hi = float(h.min()), float(h.max())
        grey = ((h - lo) / max(hi - lo, 1e-6) * 200 + 30).astype(np.uint8)
        img = np.repeat(grey[::-1, :, None], 3, axis=2)

        def dot(x, y, colour):
            i, j = int(round(y / cell)), int(round(x / cell))
            r = max(2, int(0.3 / cell))
            ii, jj = img.shape[0] - 1 - i, j
            img[max(ii - r, 0) : ii + r + 1, max(jj - r, 0) : jj + r + 1] = colour

        if self._goal is not None:
            dot(self._goal[0], self._goal[1], (40, 200, 60))
        x, y = self.sim.state()["position"][:2]
        dot(x, y, (220, 40, 40))
        return img
