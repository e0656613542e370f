"""UAV navigation environments: procedural worlds, the paper's grid method, TorchRL and gymnasium faces."""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING

import gymnasium

if TYPE_CHECKING:
    from envs.config import EnvConfig

_EXPORTS = {
    "MODES": "envs.config", "EnvConfig": "envs.config",
    "NavigationCore": "envs.core",
    "EnvFactory": "envs.factory",
    "ForestEnv": "envs.forest_env",
    "UAVForestGymEnv": "envs.gym_env",
    **dict.fromkeys(["Action", "Navigator", "Outcome", "RewardTable", "SearchArea", "search_area_m2"],
                    "envs.navigation"),
    **dict.fromkeys(["BlankImage", "ResizeImage", "default_transforms"], "envs.transforms"),
    **dict.fromkeys(["WEATHER_NAMES", "Weather", "WeatherMix", "weather_from_name"], "envs.weather"),
    **dict.fromkeys(["DOMAINS", "World", "make_world"], "envs.worlds"),
}
"""Where each name of the package lives: imported on first use (PEP 562), so that reading a config (envs.config)
does not load torch, torchrl and pybullet; a bad value on the command line is refused before they load."""


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif importlib.util.find_spec(f"envs.{name}") is not None:  # a submodule, as after the eager imports of old
        value = importlib.import_module(f"envs.{name}")
    else:
        raise AttributeError(f"module 'envs' has no attribute {name!r}")
    globals()[name] = value
    return value


GYM_ID = "UAVForest-v0"
if GYM_ID not in gymnasium.registry:
    gymnasium.register(GYM_ID, entry_point="envs.gym_env:UAVForestGymEnv")


def make_env(config: EnvConfig | None = None, transforms: bool = True, weather: str = "none", **overrides):
    """The env the pipeline trains on (`EnvFactory`: ForestEnv, the paper's image transforms, episode counters, the
    weather when named); a bare `ForestEnv` with `transforms=False`. Keyword arguments override `config`'s fields."""
    from envs.config import EnvConfig
    from envs.factory import EnvFactory
    from envs.forest_env import ForestEnv

    config = (EnvConfig() if config is None else config).replace(**overrides)
    if not transforms:
        return ForestEnv(config)
    return EnvFactory(config, weather=weather, weather_seed=int(config.seed))()


__all__ = [
    "DOMAINS", "GYM_ID", "MODES", "Action", "EnvConfig", "EnvFactory", "ForestEnv", "NavigationCore", "Navigator",
    "Outcome",
    "BlankImage", "ResizeImage", "RewardTable", "SearchArea", "UAVForestGymEnv", "WEATHER_NAMES", "Weather",
    "WeatherMix", "World",
    "default_transforms", "make_env", "make_world", "search_area_m2", "weather_from_name",
]
