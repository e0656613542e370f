"""The env every part of canopy builds (`envs.make_env`, the collectors, evaluation, missions): a factory that survives
pickling and spawn, so that the pybullet client is created inside the process that steps."""

from __future__ import annotations

from dataclasses import dataclass, field

from torchrl.envs import InitTracker, RewardSum, StepCounter, Transform

from envs.config import EnvConfig
from envs.forest_env import ForestEnv
from envs.recording import RecordedEnv
from envs.transforms import BlankImage, default_transforms
from envs.weather import Weather, weather_from_name


class WeatherSeededEnv(RecordedEnv):
    """`TransformedEnv.set_seed` seeds only the base env; here the weather's particles follow the same seed, so
    that every collector worker (TorchRL seeds worker i from the run's seed) draws its own particle fields.

    It records the current mission for an exact resume (envs/recording.py)."""

    def set_seed(self, seed: int | None = None, static_seed: bool = False) -> int | None:
        if seed is not None:
            for transform in self.transform:
                if isinstance(transform, Weather):
                    transform.set_seed(int(seed))
        return super().set_seed(seed, static_seed=static_seed)


@dataclass(frozen=True)
class EnvFactory:
    """`EnvFactory(env=EnvConfig(...))()` builds ForestEnv + the paper's image transforms + episode counters
    (with `env.render=false`, `BlankImage` in place of the image transforms).

    `weather` (snow15, snow30, dust15, dust30, fog15, fog30 or none) goes first, on the RGB frame before
    grey-scale; its particles are seeded from `weather_seed`, and again by `env.set_seed` (per worker).
    `extra_transforms` go last (e.g. a DRQN* primer); they are cloned for each env built, so one factory can
    serve many workers. `ForestEnv` connects to pybullet lazily, on its first render, in the worker itself.
    """

    env: EnvConfig = field(default_factory=EnvConfig)
    extra_transforms: tuple[Transform, ...] = ()
    weather: str = "none"
    weather_seed: int = 0

    def __post_init__(self) -> None:
        weather_from_name(self.weather)  # an unknown name fails here, in the main process, with the allowed ones
        if self.weather != "none" and not self.env.render:
            raise ValueError(f"weather={self.weather!r} needs camera frames; env.render=false (grid-only) has none")

    def __call__(self) -> WeatherSeededEnv:
        env = WeatherSeededEnv(ForestEnv(self.env))
        if self.weather != "none":
            env.append_transform(weather_from_name(self.weather, seed=self.weather_seed))
        # Grid-only runs get the pipeline's output for the blank frame directly (the same values, far cheaper).
        for transform in default_transforms() if self.env.render else [BlankImage()]:
            env.append_transform(transform.clone())
        env.append_transform(StepCounter())  # ("next", "step_count"): steps per decision map
        env.append_transform(RewardSum())  # ("next", "episode_reward"): return per decision map
        env.append_transform(InitTracker())  # is_init: where recurrent states restart
        for transform in self.extra_transforms:
            env.append_transform(transform.clone())
        return env

    def with_env(self, weather: str | None = None, **changes) -> EnvFactory:
        """The same factory with EnvConfig fields (and optionally the weather) changed; made grid-only
        (``render=False``) without a weather given, it keeps none: there are no frames to weather."""
        env = self.env.replace(**changes)
        if weather is None:
            weather = self.weather if env.render else "none"
        return EnvFactory(env, self.extra_transforms, weather, self.weather_seed)
