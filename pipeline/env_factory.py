"""Env factories that survive pickling and spawn: the pybullet client is created inside the process that steps."""

from __future__ import annotations

from dataclasses import dataclass, field

from torchrl.envs import InitTracker, RewardSum, StepCounter, Transform, TransformedEnv

from envs import EnvConfig, ForestEnv, default_transforms


@dataclass(frozen=True)
class EnvFactory:
    """`EnvFactory(env=EnvConfig(...))()` builds ForestEnv + the paper's image transforms + episode counters.

    `extra_transforms` go last (e.g. a DRQN* primer); they are cloned for each env built, so one factory can
    serve many workers. `ForestEnv` connects to pybullet lazily, on its first render, in the worker itself.
    """

    env: EnvConfig = field(default_factory=EnvConfig)
    extra_transforms: tuple[Transform, ...] = ()

    def __call__(self) -> TransformedEnv:
        env = TransformedEnv(ForestEnv(self.env), default_transforms())
        env.append_transform(StepCounter())  # ("next", "step_count"): steps per decision map
        env.append_transform(RewardSum())  # ("next", "episode_reward"): return per decision map
        env.append_transform(InitTracker())  # is_init: where recurrent states restart
        for transform in self.extra_transforms:
            env.append_transform(transform.clone())
        return env

    def with_env(self, **changes) -> EnvFactory:
        return EnvFactory(self.env.replace(**changes), self.extra_transforms)
