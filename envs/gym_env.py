"""`UAVForestGymEnv`: the same core as a gymnasium env (`gymnasium.make("UAVForest-v0")`)."""

from __future__ import annotations

from dataclasses import asdict

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.config import EnvConfig
from envs.core import CLUTTER_STRIPS, NavigationCore
from envs.navigation import MAP_SIZE, WEDGE_SHAPE, Action

# Keys the policy reads go in the observation; the bookkeeping ones go in `info`.
INFO_FIELDS = ("position", "target_cell", "goal", "heading", "outcome", "sim_time", "collisions", "battery")


class UAVForestGymEnv(gym.Env):
    """Dict observation (pixels, depth, clutter, decision_map, visits, ahead_occupancy, action_mask,
    target_distance), Discrete(4) actions."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None, **overrides) -> None:
        config = config or EnvConfig()
        self.config = config.replace(**overrides) if overrides else config
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be one of None, 'rgb_array'; got {render_mode!r}")
        self.render_mode = render_mode
        self.core = NavigationCore(self.config)
        cfg = self.config
        self.observation_space = spaces.Dict(
            pixels=spaces.Box(0, 255, (cfg.height, cfg.width, 3), dtype=np.uint8),
            depth=spaces.Box(0.0, cfg.view_distance, (cfg.height, cfg.width), dtype=np.float32),
            decision_map=spaces.Box(-1.0, 1.0, (MAP_SIZE, MAP_SIZE), dtype=np.float32),
            clutter=spaces.Box(0.0, 1.0, (CLUTTER_STRIPS,), dtype=np.float32),
            visits=spaces.Box(0.0, 1e6, (MAP_SIZE, MAP_SIZE), dtype=np.float32),  # entries per cell
            ahead_occupancy=spaces.Box(-1.0, 1.0, WEDGE_SHAPE, dtype=np.float32),  # the camera wedge's labels
            action_mask=spaces.Box(0, 1, (len(Action),), dtype=np.int8),
            target_distance=spaces.Box(0.0, 2.0 * MAP_SIZE, (len(Action),), dtype=np.float32),
        )
        self.action_space = spaces.Discrete(len(Action))
        self._last: dict[str, np.ndarray] | None = None

    def _split(self, obs: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict]:
        self._last = obs
        info = {k: obs[k] for k in INFO_FIELDS}
        observation = {k: obs[k] for k in self.observation_space.spaces}
        observation["action_mask"] = observation["action_mask"].astype(np.int8)
        return observation, info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.core.seed(seed)
        return self._split(self.core.reset())

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an int in [0, {len(Action)}); got {action!r}")
        obs, reward, terminated, truncated, step_info = self.core.step(int(action))
        observation, info = self._split(obs)
        info.update({k: v for k, v in asdict(step_info).items() if k != "outcome"})
        return observation, float(reward), bool(terminated), bool(truncated), info

    def render(self):
        return None if self._last is None else self._last["pixels"]

    def close(self) -> None:
        self.core.close()
