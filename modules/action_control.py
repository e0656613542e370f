"""The action-control correction (Section "Policy for action control", Algorithm 1, correction step).

"If exploiting == True and a_t ∉ PA: select action a from PA that is closest to T_cell". PA are the moves
that stay in P_a ∪ P_r (``action_mask``); "closest to T_cell" is the argmin of ``target_distance`` (the
distance from the cell each move leads to, to T_cell) over those moves. Ties go to the lowest action index
(forward first). The paper switches it off in the computer-vision training and on in multirotor missions.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey


class ActionControl(TensorDictModuleBase):
    """Void an exploited action outside P_a ∪ P_r and take the valid move closest to T_cell instead.

    Writes ``corrected_key`` (bool, the action's shape) — the per-step "Corrections" counter — and leaves
    steps alone that explored (``explored_key``; missing means none explored), whose actions are valid by
    construction, or that have no valid move at all. With ``enabled=False`` it only writes
    ``corrected = False``, so the counters exist in both phases.
    """

    def __init__(
        self,
        enabled: bool = True,
        *,
        action_key: NestedKey = "action",
        action_mask_key: NestedKey = "action_mask",
        target_distance_key: NestedKey = "target_distance",
        explored_key: NestedKey = "explored",
        corrected_key: NestedKey = "corrected",
    ) -> None:
        super().__init__()
        self.enabled = enabled
        self.action_key = action_key
        self.action_mask_key = action_mask_key
        self.target_distance_key = target_distance_key
        self.explored_key = explored_key
        self.corrected_key = corrected_key
        self.in_keys = [action_key, action_mask_key, target_distance_key]
        self.out_keys = [action_key, corrected_key]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get(self.action_key)
        if not self.enabled:
            tensordict.set(self.corrected_key, torch.zeros_like(action, dtype=torch.bool))
            return tensordict
        mask = tensordict.get(self.action_mask_key)
        explored = tensordict.get(self.explored_key, None)
        if explored is None:
            explored = torch.zeros_like(action, dtype=torch.bool)
        outside = ~mask.gather(-1, action.unsqueeze(-1)).squeeze(-1)
        corrected = outside & ~explored & mask.any(-1)
        distance = tensordict.get(self.target_distance_key).masked_fill(~mask, float("inf"))
        tensordict.set(self.action_key, torch.where(corrected, distance.argmin(-1), action))
        tensordict.set(self.corrected_key, corrected)
        return tensordict


def action_counts(
    tensordict: TensorDictBase,
    *,
    explored_key: NestedKey = "explored",
    corrected_key: NestedKey = "corrected",
) -> dict[str, int]:
    """The paper's table columns over a batch of steps: Predictions, Corrections, Random.

    Random counts ε-draws; Predictions counts the steps where the model chose (every step that did not
    explore), so Predictions + Random = steps; Corrections counts the predictions that the correction voided
    and replaced, a subset of Predictions (the paper's tables list Corrections ≤ Predictions).
    """
    explored = tensordict.get(explored_key)
    corrected = tensordict.get(corrected_key)
    return {
        "predictions": int((~explored).sum()),
        "corrections": int(corrected.sum()),
        "random": int(explored.sum()),
    }
