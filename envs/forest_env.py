"""`ForestEnv`: the UAV navigation task as a native TorchRL `EnvBase` over `NavigationCore`."""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from envs.config import EnvConfig
from envs.core import CLUTTER_STRIPS, NavigationCore
from envs.navigation import MAP_SIZE, WEDGE_SHAPE, Action, Outcome, SearchArea


class ForestEnv(EnvBase):
    """UAV navigation over decision maps in a procedurally generated world, in computer-vision mode (teleports)
    or multirotor mode (quadrotor physics), after `config.mode`.

    Args:
        config: an `EnvConfig`; keyword arguments override its fields (`ForestEnv(seed=3, max_steps=50)`).
        device: where the TensorDicts live (simulation runs on the CPU regardless).

    Keys are documented in docs/architecture.md. The env accepts any of the four actions; the ones outside
    `action_mask` are the hard constraints of the paper and are punished, not refused. Compose
    `torchrl.envs.ActionMask()` to make `rand_action` respect the mask.
    """

    batch_locked = True

    def __init__(self, config: EnvConfig | None = None, device: torch.device | str = "cpu", **overrides) -> None:
        config = (config or EnvConfig()).replace(**overrides) if overrides else (config or EnvConfig())
        super().__init__(device=device, batch_size=torch.Size([]))
        self.config = config
        self.core = NavigationCore(config)
        self._make_specs()

    def _make_specs(self) -> None:
        cfg, size = self.config, self.core.world.size
        cell = lambda: Bounded(0, size - 1, shape=(2,), dtype=torch.int64, device=self.device)  # noqa: E731
        self.observation_spec = Composite(
            pixels=Bounded(0, 255, shape=(cfg.height, cfg.width, 3), dtype=torch.uint8, device=self.device),
            depth=Bounded(0.0, cfg.view_distance, shape=(cfg.height, cfg.width), dtype=torch.float32,
                          device=self.device),
            clutter=Bounded(0.0, 1.0, shape=(CLUTTER_STRIPS,), dtype=torch.float32, device=self.device),
            decision_map=Bounded(-1.0, 1.0, shape=(MAP_SIZE, MAP_SIZE), dtype=torch.float32, device=self.device),
            # Entries into each m̂ cell in this decision map (how often a route cell was visited; the visit plane).
            visits=Unbounded(shape=(MAP_SIZE, MAP_SIZE), dtype=torch.float32, device=self.device),
            # What the camera's view wedge holds (1 blocked, 0 free, -1 no label): the occupancy head's labels.
            ahead_occupancy=Bounded(-1.0, 1.0, shape=WEDGE_SHAPE, dtype=torch.float32, device=self.device),
            action_mask=Binary(n=len(Action), dtype=torch.bool, device=self.device),
            target_distance=Unbounded(shape=(len(Action),), dtype=torch.float32, device=self.device),
            position=cell(),
            target_cell=cell(),
            goal=cell(),
            heading=Categorical(4, shape=(), dtype=torch.int64, device=self.device),
            outcome=Categorical(len(Outcome), shape=(), dtype=torch.int64, device=self.device),
            # Mission telemetry (envs/modes.py): simulated time since take-off (s), scenery contacts, charge left.
            sim_time=Unbounded(shape=(), dtype=torch.float32, device=self.device),
            collisions=Unbounded(shape=(), dtype=torch.int64, device=self.device),
            battery=Bounded(0.0, 1.0, shape=(), dtype=torch.float32, device=self.device),
            device=self.device,
        )
        self.action_spec = Categorical(len(Action), shape=(), dtype=torch.int64, device=self.device)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32, device=self.device)
        self.full_done_spec = Composite(
            done=Categorical(2, shape=(1,), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, shape=(1,), dtype=torch.bool, device=self.device),
            truncated=Categorical(2, shape=(1,), dtype=torch.bool, device=self.device),
            device=self.device,
        )

    def _observation(self, obs: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        # from_numpy shares the arrays' memory (as as_tensor would) at a tenth of its cost per key; the core hands
        # out fresh arrays each step, except the grid-only blank frame, which no transform writes into.
        if self.device.type == "cpu":
            return {k: torch.from_numpy(np.asarray(v)) for k, v in obs.items()}
        return {k: torch.as_tensor(v, device=self.device) for k, v in obs.items()}

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        out = self._observation(self.core.reset())
        false = torch.zeros(1, dtype=torch.bool, device=self.device)
        out.update(done=false, terminated=false.clone(), truncated=false.clone())
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        if action.numel() != 1 or action.is_floating_point():
            raise ValueError(f"action must be one int in [0, {len(Action)}) (a Categorical(4) value); "
                             f"got {action.tolist()!r}")
        obs, reward, terminated, truncated, _ = self.core.step(int(action.item()))
        out = self._observation(obs)
        out.update(
            reward=torch.tensor([reward], dtype=torch.float32, device=self.device),
            terminated=torch.tensor([terminated], device=self.device),
            truncated=torch.tensor([truncated], device=self.device),
            done=torch.tensor([terminated or truncated], device=self.device),
        )
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    @property
    def search_area(self) -> SearchArea:
        """T_sa of the current mission (after a reset)."""
        return self.core.navigator.area

    @property
    def blocked(self) -> np.ndarray:
        """The world's true obstacle grid, for metrics and figures (the agent learns obstacles only by sensing)."""
        return self.core.blocked

    def map_optimum(self) -> int | None:
        """Fewest moves from the UAV to T_cell through truly free cells of m̂ ∩ T_sa (BFS on the true grid; None
        when none reaches it): the reference for a decision map's steps, which only the generator can know."""
        nav = self.core.navigator
        return nav.steps_to(nav.target, ~self.core.blocked)

    def _set_seed(self, seed: int | None) -> None:
        self.core.seed(self.config.seed if seed is None else int(seed))

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.core.close()
        super().close(raise_if_closed=raise_if_closed)
