"""What a resume needs from a single-process collector to continue as if it had never stopped.

The env's state in the middle of a mission (the global map M, the route, the decision map, the counters, the
weather's particles) is not a set of tensors one could save. What *is* small and exact is how it came about:
`RecordedEnv` (envs/recording.py) keeps the episode generator's state as it was just before the current mission
began (the env's RNG, world clock, mission count, the weather's RNGs) and every reset, seed and action since.
Put back that state, replay those events, and the env is where it was: every step is a pure function of the state
and the action (computer-vision mode: teleports, renders of a static world at a given clock).

`CollectorState` is the checkpoint component of TorchRL's single-process `Collector`: that record, plus the
collector's carrier (the observation, step count, episode return and any recurrent state the next policy step
reads) and its frame and trajectory counters. Loading replays the env, checks that the replayed observation is
the carrier's (so a drift between this record and the env fails loudly instead of diverging quietly) and swaps
the carrier in. With it, a run killed at a checkpoint and resumed writes the same metrics.csv as a run that was
never killed, the episode in progress included.

The record is as long as the current mission: a decision map or a few with `random_start` (training's
default), but with chained missions (`env.random_start=false`) a mission lasts until ĝ is reached, and a
resume then replays (and renders, unless grid-only) every step since it began.

Multi-process collectors (multi_sync, multi_async, distributed, ray) are not covered: their envs live in other
processes, and a resumed run starts fresh workers, seeded from the run's seed, whose episodes in progress are
dropped; such a resume continues the learner exactly but not the data it would have collected.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDict

from envs.recording import RecordedEnv


class CollectorState:
    """Checkpoint component of a single-process TorchRL `Collector` over a `RecordedEnv` (see module docstring)."""

    def __init__(self, collector) -> None:
        if not isinstance(collector.env, RecordedEnv):
            raise TypeError(f"CollectorState needs a RecordedEnv; got {type(collector.env).__name__}")
        self.collector = collector

    def state_dict(self) -> dict[str, Any]:
        c = self.collector
        return {"carrier": {k: v.clone() for k, v in c._carrier.flatten_keys("/").items()},
                "frames": int(c._frames), "iter": int(c._iter), "traj_pool": c._traj_pool.state_dict(),
                "env": c.env.record()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        c = self.collector
        carrier = TensorDict(dict(state["carrier"]), batch_size=c._carrier.batch_size).unflatten_keys("/")
        lacking = sorted(map(str, set(c._carrier.keys(True, True)) - set(carrier.keys(True, True))))
        if lacking:  # a carrier after a rollout also holds the last policy outputs; a fresh one only the env's
            raise ValueError(f"the checkpoint's collector carrier lacks {', '.join(lacking)}: it was written by "
                             "another env or policy")
        replayed = c.env.replay(state["env"])
        # The env's own observation (and the image made of it), not what primers hold for the policy.
        for key in [*c.env.base_env.observation_spec.keys(True, True), "image"]:
            if key in carrier.keys(True, True) and key in replayed.keys(True, True) \
                    and not torch.equal(replayed.get(key), carrier.get(key)):
                raise ValueError(f"the env replayed from the checkpoint does not reach the saved observation "
                                 f"({key!r} differs): the env changed since the checkpoint was written")
        if c._carrier.device is not None:
            carrier = carrier.to(c._carrier.device)
        c._carrier = carrier
        c._frames, c._iter = int(state["frames"]), int(state["iter"])
        c._traj_pool.load_state_dict(state["traj_pool"])
