"""ε-greedy over the valid actions (Section "Policy Setting", Eq. epsilon, and Algorithm 1).

Algorithm 1 explores when ``μ < ε`` ("select a random action a from PA", the possible actions in
P_a ∪ P_r) and otherwise takes ``argmax_a q(s_t, m̂_t, a; θ)``. Eq. (epsilon) has the two cases swapped
(argmax when ``μ ≤ ε``), which would explore 90 % of the time at ε = 0.1; Algorithm 1 is followed here.

The paper keeps ε = 0.1 from the first step; by default training anneals it from 1.0 over the first frames
(TorchRL's ``EGreedyModule`` schedule), because a fresh network's greedy moves fill the replay with the same
few loops (docs/results.md).

``epsilon_revisit`` (off by default, a departure from the paper) raises ε in the steps that follow a revisit
(the last move entered a route cell of this m̂ again): a greedy policy that rocks between two cells of a dead
end then tries the other ways out more often in training, so that the replay holds what follows them.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import TensorSpec
from torchrl.modules import EGreedyModule

from modules.configs import LearnerConfig

_NOT_DRAWN = -1
"""An action no Categorical spec can draw; marks the steps where EGreedyModule kept the greedy action."""


class ValidEGreedyModule(EGreedyModule):
    """TorchRL's ``EGreedyModule`` drawing random actions among the masked-valid ones, that also writes
    ``explored_key`` (bool, the action's shape): the per-step "Random" counter.

    ε is constant (``epsilon``) unless ``anneal_frames > 0``: then it goes linearly from ``epsilon_start`` to
    ``epsilon`` over the first ``anneal_frames`` frames *this module acts on*, counted in ``forward``. Counting
    where the acting happens keeps the schedule right in every collector worker (each holds its own copy; give
    each ``anneal_frames / workers``) without sending ε with the weights; ``eps`` is a buffer, so a resumed
    policy can be put back with :meth:`step`.

    ``EGreedyModule`` does not expose which steps it replaced, and a random draw may equal the greedy
    action, so the greedy action is swapped for a sentinel before the draw and restored where the sentinel
    survives. The spec is cloned because ``EGreedyModule`` writes the current mask into it in place, which
    would otherwise leak into the env's own ``action_spec``. Draws use torch's generator (seeded by the run).
    """

    def __init__(
        self,
        spec: TensorSpec,
        epsilon: float = LearnerConfig.epsilon_train,
        *,
        action_key: NestedKey = "action",
        action_mask_key: NestedKey = "action_mask",
        explored_key: NestedKey = "explored",
        epsilon_start: float | None = None,
        anneal_frames: int = 0,
        epsilon_revisit: float | None = None,
        outcome_key: NestedKey = "outcome",
        revisit_code: int | None = None,
    ) -> None:
        start = epsilon if epsilon_start is None or anneal_frames == 0 else epsilon_start
        if start < epsilon:
            raise ValueError(f"epsilon_start ({start}) must be >= epsilon ({epsilon}): ε only decreases")
        if epsilon_revisit is not None and not epsilon <= epsilon_revisit <= 1:
            raise ValueError(f"epsilon_revisit must be in [epsilon ({epsilon}), 1] or null; got {epsilon_revisit}")
        if epsilon_revisit is not None and revisit_code is None:  # the env's Outcome.REVISIT, from its caller
            raise ValueError("epsilon_revisit needs revisit_code: the outcome code of a revisit (envs.Outcome.REVISIT)")
        super().__init__(
            spec.clone(),
            eps_init=float(start),
            eps_end=float(epsilon),
            annealing_num_steps=max(int(anneal_frames), 1),
            action_key=action_key,
            action_mask_key=action_mask_key,
        )
        self.anneal = anneal_frames > 0
        self.explored_key = explored_key
        self.out_keys = [action_key, explored_key]
        self.epsilon_revisit = epsilon_revisit
        self.outcome_key, self.revisit_code = outcome_key, revisit_code
        if epsilon_revisit is not None:
            self.in_keys = [*self.in_keys, outcome_key]

    def step(self, frames: int = 1) -> None:
        """Advance the schedule by ``frames`` (closed form of ``EGreedyModule.step``'s per-frame loop)."""
        decrement = (self.eps_init - self.eps_end) * frames / self.annealing_num_steps
        self.eps.data.copy_(torch.maximum(self.eps_end, self.eps - decrement))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self.anneal:
            self.step(tensordict.numel())
        greedy = tensordict.get(self.action_key)
        tensordict.set(self.action_key, torch.full_like(greedy, _NOT_DRAWN))
        super().forward(tensordict)
        drawn = tensordict.get(self.action_key)
        if self.epsilon_revisit is not None:
            drawn = self._redraw_after_revisits(tensordict, drawn)
        explored = drawn != _NOT_DRAWN
        tensordict.set(self.action_key, torch.where(explored, drawn, greedy))
        tensordict.set(self.explored_key, explored)
        return tensordict

    def _redraw_after_revisits(self, tensordict: TensorDictBase, drawn: torch.Tensor) -> torch.Tensor:
        """A second draw where the last move was a revisit and the first kept the greedy action, at the rate
        that makes those steps explore with probability ``max(ε, epsilon_revisit)`` in all:
        1 − (1 − ε)(1 − p) = ε_r gives p = (ε_r − ε) / (1 − ε). TorchRL's draw (mask included) does it, at p."""
        eps = float(self.eps)
        revisit = tensordict.get(self.outcome_key) == self.revisit_code
        if eps >= self.epsilon_revisit or eps >= 1.0 or not bool(revisit.any()):
            return drawn
        p = (self.epsilon_revisit - eps) / (1.0 - eps)
        tensordict.set(self.action_key, torch.full_like(drawn, _NOT_DRAWN))
        self.eps.data.fill_(p)
        try:
            super().forward(tensordict)
        finally:
            self.eps.data.fill_(eps)
        second = tensordict.get(self.action_key)
        return torch.where((drawn == _NOT_DRAWN) & revisit.reshape(drawn.shape), second, drawn)
