"""ε-greedy over the valid actions (Section "Policy Setting", Eq. epsilon, and Algorithm 1).

Algorithm 1 explores when ``μ < ε`` ("select a random action a from PA", the possible actions in
P_a ∪ P_r) and otherwise takes ``argmax_a q(s_t, m̂_t, a; θ)``. Eq. (epsilon) has the two cases swapped
(argmax when ``μ ≤ ε``), which would explore 90 % of the time at ε = 0.1; Algorithm 1 is followed here.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import TensorSpec
from torchrl.modules import EGreedyModule

_NOT_DRAWN = -1
"""An action no Categorical spec can draw; marks the steps where EGreedyModule kept the greedy action."""


class ValidEGreedyModule(EGreedyModule):
    """TorchRL's ``EGreedyModule`` at a constant ε, drawing random actions among the masked-valid ones,
    that also writes ``explored_key`` (bool, the action's shape): the per-step "Random" counter.

    ``EGreedyModule`` does not expose which steps it replaced, and a random draw may equal the greedy
    action, so the greedy action is swapped for a sentinel before the draw and restored where the sentinel
    survives. The spec is cloned because ``EGreedyModule`` writes the current mask into it in place, which
    would otherwise leak into the env's own ``action_spec``. Draws use torch's generator (seeded by the run).
    """

    def __init__(
        self,
        spec: TensorSpec,
        epsilon: float = 0.1,
        *,
        action_key: NestedKey = "action",
        action_mask_key: NestedKey = "action_mask",
        explored_key: NestedKey = "explored",
    ) -> None:
        super().__init__(
            spec.clone(),
            eps_init=epsilon,
            eps_end=epsilon,
            action_key=action_key,
            action_mask_key=action_mask_key,
        )
        self.explored_key = explored_key
        self.out_keys = [action_key, explored_key]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        greedy = tensordict.get(self.action_key)
        tensordict.set(self.action_key, torch.full_like(greedy, _NOT_DRAWN))
        super().forward(tensordict)
        drawn = tensordict.get(self.action_key)
        explored = drawn != _NOT_DRAWN
        tensordict.set(self.action_key, torch.where(explored, drawn, greedy))
        tensordict.set(self.explored_key, explored)
        return tensordict
