"""UAV navigation environments: procedural worlds, the paper's grid method, TorchRL and gymnasium faces."""

from __future__ import annotations

import gymnasium

from envs.config import MODES, EnvConfig
from envs.core import NavigationCore
from envs.factory import EnvFactory
from envs.forest_env import ForestEnv
from envs.gym_env import UAVForestGymEnv
from envs.navigation import Action, Navigator, Outcome, RewardTable, SearchArea, search_area_m2
from envs.transforms import BlankImage, ResizeImage, default_transforms
from envs.weather import WEATHER_NAMES, Weather, weather_from_name
from envs.worlds import DOMAINS, World, make_world

GYM_ID = "UAVForest-v0"
if GYM_ID not in gymnasium.registry:
    gymnasium.register(GYM_ID, entry_point="envs.gym_env:UAVForestGymEnv")


def make_env(config: EnvConfig | None = None, transforms: bool = True, weather: str = "none", **overrides):
    """The env the pipeline trains on (`EnvFactory`: ForestEnv, the paper's image transforms, episode counters, the
    weather when named); a bare `ForestEnv` with `transforms=False`. Keyword arguments override `config`'s fields."""
    config = (EnvConfig() if config is None else config).replace(**overrides)
    if not transforms:
        return ForestEnv(config)
    return EnvFactory(config, weather=weather, weather_seed=int(config.seed))()


__all__ = [
    "DOMAINS", "GYM_ID", "MODES", "Action", "EnvConfig", "EnvFactory", "ForestEnv", "NavigationCore", "Navigator",
    "Outcome",
    "BlankImage", "ResizeImage", "RewardTable", "SearchArea", "UAVForestGymEnv", "WEATHER_NAMES", "Weather", "World",
    "default_transforms", "make_env", "make_world", "search_area_m2", "weather_from_name",
]
