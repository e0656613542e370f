"""Prioritised replay (Schaul et al. 2016, proportional variant): TorchRL's ``PrioritizedSampler`` with its two
segment trees replaced by flat torch tensors.

Why by hand: TorchRL keeps the priorities in sum and min segment trees compiled into its C++ extension, and
torchrl 0.15.0's extension does not load against torch 2.13 (an undefined ``torch::autograd::_wrap_outputs``), so
``PrioritizedSampler()`` and ``TensorDictPrioritizedReplayBuffer()`` raise "SumSegmentTreeFp32 is not available".
Everything else is the library's: new transitions at the maximum priority seen, the ``(p + eps) ** alpha``
transform, importance weights ``(p_i / p_min) ** -beta`` under ``"priority_weight"`` (which ``DQNLoss`` applies),
and ``TensorDictReplayBuffer.update_tensordict_priority`` from the loss's ``"td_error"``. Only the trees' five
operations are re-implemented, over one tensor each: a sum (or min) and a cumulative-sum search are O(N) per
mini-batch, ~0.7 ms more than uniform sampling at N = 20 000 (``benchmarks/learner.py --part replay``) against
30–300 ms for the update itself.

The sampler draws its masses from the replay buffer's ``torch.Generator`` (without one the library falls back to
numpy's global RNG) and its state is plain tensors, so a run's sampling repeats from its seed and a checkpoint
resumes it exactly.
"""

from __future__ import annotations

from typing import Any

import torch
from torchrl._utils import logger as torchrl_logger
from torchrl.data.replay_buffers.samplers import PrioritizedSampler


class FlatTree:
    """One value per replay slot with the interface of TorchRL's ``SumSegmentTree`` / ``MinSegmentTree``."""

    def __init__(self, capacity: int, reduction: str) -> None:
        if reduction not in ("sum", "min"):
            raise ValueError(f"reduction must be sum or min; got {reduction!r}")
        self.reduction = reduction
        # fp64: the cumulative sum over 20 000 priorities keeps ~1e-12 relative error instead of fp32's ~1e-3
        self.values = torch.full((capacity,), 0.0 if reduction == "sum" else float("inf"), dtype=torch.float64)

    def __len__(self) -> int:
        return len(self.values)

    def __getitem__(self, index) -> torch.Tensor:
        # fp32 out, as the library's Fp32 trees give: the importance weights then keep the loss in fp32
        return self.values[torch.as_tensor(index, dtype=torch.long)].float()

    def __setitem__(self, index, value) -> None:
        self.values[torch.as_tensor(index, dtype=torch.long)] = torch.as_tensor(value, dtype=torch.float64)

    def query(self, start: int, end: int) -> float:
        """The sum (or min) over slots ``[start, end)``."""
        part = self.values[int(start):int(end)]
        return float(part.sum() if self.reduction == "sum" else part.min())

    def scan_lower_bound(self, mass) -> torch.Tensor:
        """For each mass, the first slot whose running sum exceeds it (a draw proportional to the values: slot i
        holds the masses in ``[sum(v[:i]), sum(v[:i + 1]))``, so an empty slot is never drawn)."""
        mass = torch.as_tensor(mass, dtype=torch.float64)
        return torch.searchsorted(torch.cumsum(self.values, 0), mass, right=True)


class FlatPrioritizedSampler(PrioritizedSampler):
    """``PrioritizedSampler`` over :class:`FlatTree` s; its masses come from the replay buffer's ``generator``.

    ``alpha`` is the exponent of TorchRL's priority, which ``DQNLoss`` writes as the *squared* TD error: alpha 0.3
    samples in proportion to ``|δ| ** 0.6``, Schaul et al.'s proportional setting. ``beta`` is the importance-weight
    exponent (annealed by the train loop, see ``LearnerConfig.priority_beta_at``).
    """

    def __init__(self, max_capacity: int, alpha: float, beta: float, *, eps: float = 1e-8) -> None:
        torchrl_logger.disabled = True  # its "C++ binaries failed to import" warning is about the trees replaced here
        try:
            super().__init__(max_capacity, alpha, beta, eps=eps)
        finally:
            torchrl_logger.disabled = False

    def _init(self) -> None:
        self._sum_tree = FlatTree(self._max_capacity, "sum")
        self._min_tree = FlatTree(self._max_capacity, "min")
        self._max_priority = None

    def state_dict(self) -> dict[str, Any]:
        """Tensors and numbers only (checkpoints load with ``weights_only=True``)."""
        max_priority, max_index = self._max_priority
        return {"alpha": self._alpha, "beta": self._beta, "eps": self._eps,
                "sum": self._sum_tree.values.clone(), "min": self._min_tree.values.clone(),
                "max_priority": None if max_priority is None else float(max_priority),
                "max_index": None if max_index is None else int(max_index),
                "rng": None if self._rng is None else self._rng.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if len(state["sum"]) != self._max_capacity:
            raise ValueError(f"the saved priorities cover {len(state['sum'])} slots; this replay has "
                             f"{self._max_capacity} (learner.buffer_size)")
        self._alpha, self._beta, self._eps = state["alpha"], state["beta"], state["eps"]
        self._sum_tree.values.copy_(state["sum"])
        self._min_tree.values.copy_(state["min"])
        self._max_priority = None if state["max_priority"] is None else (
            torch.tensor(state["max_priority"]), torch.tensor(state["max_index"]))
        if state["rng"] is not None and self._rng is not None:
            self._rng.set_state(state["rng"])
