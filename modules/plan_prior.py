"""The Q-network's plan prior (`NetworkConfig.plan_prior`): Q(s, a) = the return of following the free-space plan
after move a + a learned correction.

Why: trained by the TD loss alone, the network does not follow the distances its own distance plane hands it (the
planner over its camera's predictions flies F100 at 0.85, the network holding them at 0.64-0.71; docs/results.md,
"What the camera's predictions are worth to a planner"). So the plan is made part of the Q-value, as residual
policy learning does for a controller (Silver et al. 2018, Johannink et al. 2019): the network starts as the planner
over its map (and its camera's predictions, with ``camera_map``) and learns where leaving the plan pays, e.g. a
trunk the map does not show, a revisit's penalty, a target the wedge says is walled off.

The prior is not learned: it is the return that the reward table and γ give a move into a cell ``d`` moves from
T_cell when the rest of the route is flown as planned, d - 1 more valid moves and then the reach:

    Q_plan(d) = valid · (1 - γ^d) / (1 - γ) + γ^d · reached

(d = 0: the move reaches T_cell, ``reached``; with the defaults, valid -0.04, reached 1, γ 0.95: 1.8 · 0.95^d - 0.8).
What it leaves out (a trunk that the map does not show, where the planned route meets one, a revisit's penalty) is
what the learned correction is for. The revisit's penalty is left out on purpose: charged on the move's cell (the
first version, 53f8016) it outweighs the discounted difference between routes when T_cell is far (0.21 against
1.8 · γ^d · (1 - γ²) for a route two moves longer), so the network walked long detours to avoid its own track:
F100 SPL 0.707 with it, 0.856 without, the same trained network (docs/results.md).
"""

from __future__ import annotations

import torch
from torch import nn

from modules.configs import LearnerConfig

ROUTE_TIE_BREAK = 0.01
"""What the prior takes off a move onto the route (`NetworkConfig.plan_tie_break`): half the least difference the
prior makes between two distances (Q_plan(29) - Q_plan(30) = 1.8 · 0.95^29 · 0.05 = 0.020 with the defaults), so it
decides between moves the plan rates alike and never against a shorter route."""


class PlanReturn(nn.Module):
    """``Q_plan(d)`` of the module docstring, for distances read off the network's distance plane (scaled as the
    plane is: 0.1 per move, so ``d = 10 · value``; unreachable reads 30 moves)."""

    PLANE_SCALE = 10.0  # moves per unit of the distance plane (`modules.q_network.MapPlanes`)

    # valid and reached default to the reward table's (envs.navigation.RewardTable; modules do not import envs).
    def __init__(self, gamma: float = LearnerConfig.gamma, valid: float = -0.04, reached: float = 1.0) -> None:
        super().__init__()
        if not 0.0 <= gamma < 1.0:
            raise ValueError(f"the plan prior needs learner.gamma in [0, 1); got {gamma}")
        self.gamma, self.valid, self.reached = float(gamma), float(valid), float(reached)

    def forward(self, plane_at_moves: torch.Tensor) -> torch.Tensor:
        """``plane_at_moves``: the distance plane at each move's cell."""
        discount = torch.pow(torch.as_tensor(self.gamma, dtype=plane_at_moves.dtype, device=plane_at_moves.device),
                             plane_at_moves * self.PLANE_SCALE)
        return self.valid * (1.0 - discount) / (1.0 - self.gamma) + discount * self.reached

    @classmethod
    def of(cls, gamma: float, rewards) -> PlanReturn:
        """The prior of a run: its ``learner.gamma`` and its ``env.rewards`` (`envs.navigation.RewardTable`)."""
        return cls(gamma, rewards.valid, rewards.reached)

    def extra_repr(self) -> str:
        return f"gamma={self.gamma}, valid={self.valid}, reached={self.reached}"
