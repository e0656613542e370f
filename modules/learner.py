"""One learning step of Algorithm 1: loss on a mini-batch, Adam step, hard copy θ → θ̂ every C updates."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorSpec
from torchrl.objectives import HardUpdate

from modules.algorithms import make_loss
from modules.hyperparameters import LearnerConfig
from modules.losses import DQNStarLoss


@dataclass
class Learner:
    """The loss, its Adam optimiser and its target updater, stepped together by :meth:`update`."""

    loss: DQNStarLoss
    optimizer: torch.optim.Optimizer
    target_updater: HardUpdate

    def update(self, batch: TensorDictBase) -> torch.Tensor:
        """Algorithm 1: "Calculate the loss", "Train and update θ", "Every C step, copy θ to θ̂"."""
        loss = self.loss(batch)["loss"]
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.target_updater.step()
        return loss.detach()


def make_learner(
    algo: str,
    q_network: TensorDictModuleBase | None = None,
    *,
    config: LearnerConfig | None = None,
    action_spec: TensorSpec | None = None,
) -> Learner:
    """Loss of ``algo``, Adam(lr, betas) on the online parameters, ``HardUpdate`` every C updates."""
    config = LearnerConfig() if config is None else config
    loss = make_loss(algo, q_network, config=config, action_spec=action_spec)
    optimizer = torch.optim.Adam(loss.parameters(), lr=config.lr, betas=config.betas)
    updater = HardUpdate(loss, value_network_update_interval=config.target_update_interval)
    return Learner(loss, optimizer, updater)
