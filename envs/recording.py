"""An env that records how it came to be where it is, so that a resume can put it back exactly.

The env's state in the middle of a mission is not a set of tensors one could save; `RecordedEnv` keeps the episode
generator's state as it was just before the current mission began (the env's RNG, world clock, mission count, the
weather's RNGs) and every reset, seed and action since, and `replay` rebuilds the env from that record (every step is
a pure function of the state and the action). pipeline/training/env_replay.py saves the record with the collector's
carrier (`CollectorState`).
"""

from __future__ import annotations

import copy
from typing import Any

import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import step_mdp

from envs.weather import Weather

RESET, STEP, SEED = 0, 1, 2  # event kinds of the record


class RecordedEnv(TransformedEnv):
    """A TransformedEnv over a `ForestEnv` that records what happened since the current mission began."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._mission_start: dict[str, Any] | None = None
        self._events: list[tuple[int, int]] = []

    # --- recording --------------------------------------------------------------------------------------------
    def _weathers(self) -> list[Weather]:
        return [t for t in self.transform if isinstance(t, Weather)]

    def _snapshot(self) -> dict[str, Any]:
        core = self.base_env.core
        return {"rng": copy.deepcopy(core.rng.bit_generator.state), "time": float(core.time),
                "missions": int(core.missions),
                "weather": [copy.deepcopy(w._rng.bit_generator.state) for w in self._weathers()]}

    def _reset(self, tensordict=None, **kwargs):
        before, missions = self._snapshot(), self.base_env.core.missions
        out = super()._reset(tensordict, **kwargs)
        if self.base_env.core.missions != missions:  # this reset began a mission: the record starts over
            self._mission_start, self._events = before, []
        self._events.append((RESET, 0))
        return out

    def _step(self, tensordict):
        self._events.append((STEP, int(tensordict.get("action"))))
        return super()._step(tensordict)

    def set_seed(self, seed: int | None = None, static_seed: bool = False) -> int | None:
        if seed is not None:
            self._events.append((SEED, int(seed)))
        return super().set_seed(seed, static_seed=static_seed)

    def record(self) -> dict[str, Any]:
        """The state before the current mission and the events since (a plain, weights_only-loadable dict)."""
        return {"mission_start": copy.deepcopy(self._mission_start),
                "events": torch.tensor(self._events, dtype=torch.int64).reshape(-1, 2)}

    # --- replaying --------------------------------------------------------------------------------------------
    def replay(self, record: dict[str, Any]):
        """Rebuild the env from `record`; returns the last observation (the next policy step's input)."""
        start = record["mission_start"]
        if start is None:
            raise ValueError("the checkpoint's env record has no mission start")
        core = self.base_env.core
        core.rng.bit_generator.state = start["rng"]
        core.time, core.missions = float(start["time"]), int(start["missions"])
        core.navigator, core._mission_over = None, True  # the next reset begins a mission, as it did then
        weathers = self._weathers()
        if len(weathers) != len(start["weather"]):
            raise ValueError(f"the checkpoint's env had {len(start['weather'])} weather transform(s); this one "
                             f"has {len(weathers)}")
        for weather, state in zip(weathers, start["weather"]):
            weather._rng.bit_generator.state = state
            weather._state = None  # the next reset draws a fresh field from that generator
        td = None
        for kind, value in record["events"].tolist():
            if kind == RESET:
                td = self.reset()
            elif kind == SEED:
                self.set_seed(int(value))
            else:
                if td is None:
                    raise ValueError("the checkpoint's env record steps before any reset")
                td = step_mdp(self.step(td.set("action", torch.tensor(int(value)))), keep_other=True)
        if td is None:
            raise ValueError("the checkpoint's env record holds no reset")
        return td
