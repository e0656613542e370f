"""The update of DQN*, DDQN* and EDDQN written against torch alone: two copies of the network, the target by hand,
MSE, Adam, a hard copy every C updates.

Not used in training. It is the oracle that tests/test_reference_update.py holds `Learner.update` (TorchRL's
`DQNLoss` with canopy's `QTargetEstimator`, `HardUpdate`) to, and the baseline benchmarks/learner.py times the
TorchRL path against; what the TorchRL path adds (dropout on for Q(s, a) in train mode, the auxiliary losses, two
parameter groups, bf16 autocast) is left out, so compare with those off.

    y = r + γ (1 - terminated) · max_a' Q̂(s', a')             DQN*   (over the next state's valid moves)
    y = r + γ (1 - terminated) · Q̂(s', argmax_a' Q(s', a'))   DDQN*
    y = r - γ (1 - terminated) · Q̂(s', argmax_a' Q(s', a'))   EDDQN  (Eq. eddqn, as written)
"""

from __future__ import annotations

import copy

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torch import nn

from modules.configs import LearnerConfig

SIGNS = {"dqn": 1.0, "ddqn": 1.0, "eddqn": -1.0}


def network_inputs(td: TensorDictBase) -> list[torch.Tensor]:
    """The torch network's positional inputs, in `NetworkConfig.in_keys()` order: [image,] decision_map[, visits]."""
    return [td[k] for k in ("image", "decision_map", "visits") if k in td.keys()]


class ReferenceUpdate:
    """One algorithm's update on `online` (a `DualBranchTorchNet`), as Algorithm 1 states it."""

    def __init__(self, online: nn.Module, config: LearnerConfig, algo: str = "eddqn") -> None:
        if algo not in SIGNS:
            raise ValueError(f"algo must be one of {', '.join(SIGNS)}; got {algo!r}")
        self.online, self.algo = online, algo
        self.target = copy.deepcopy(online).requires_grad_(False).eval()
        self.optimizer = torch.optim.Adam(online.parameters(), lr=config.lr, betas=config.betas)
        self.gamma = config.gamma
        self.interval = config.target_update_interval
        self.steps = 0

    def loss(self, batch: TensorDictBase) -> torch.Tensor:
        nxt = batch["next"]
        q = self.online(*network_inputs(batch)).gather(-1, batch["action"].unsqueeze(-1))
        with torch.no_grad():
            valid = nxt["action_mask"]
            target = self.target(*network_inputs(nxt))
            if self.algo == "dqn":
                bootstrap = target.masked_fill(~valid, -torch.inf).max(-1, keepdim=True).values
            else:  # the online network picks, in eval mode (no dropout), the target copy evaluates
                training = self.online.training
                self.online.eval()
                chooser = self.online(*network_inputs(nxt)).masked_fill(~valid, -torch.inf)
                self.online.train(training)
                bootstrap = target.gather(-1, chooser.argmax(-1, keepdim=True))
            y = nxt["reward"] + SIGNS[self.algo] * self.gamma * (~nxt["terminated"]) * bootstrap
        return F.mse_loss(q, y)

    def update(self, batch: TensorDictBase) -> torch.Tensor:
        loss = self.loss(batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.steps += 1
        if self.steps % self.interval == 0:
            self.target.load_state_dict(self.online.state_dict())
        return loss.detach()
