"""One learning step of Algorithm 1: loss on a mini-batch, Adam step, hard copy θ → θ̂ every C updates. Its
settings, `LearnerConfig` (Table hyper-parameters as one typed config), live in modules/configs.py."""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorSpec
from torchrl.objectives import HardUpdate

from modules.algorithms import make_loss, make_q_network
from modules.configs import LOSS_FUNCTIONS, WEIGHT_AVERAGES, LearnerConfig  # noqa: F401  (re-exported)
from modules.host_memory import keep_freed_memory
from modules.losses import DQNStarLoss
from modules.precision import autocast, float_outputs, resolve_precision, use_channels_last
from modules.q_network import image_branch_of


@dataclass
class Learner:
    """The loss, its Adam optimiser and its target updater, stepped together by :meth:`update`.

    ``precision`` is the resolved one (``"fp32"`` or ``"bf16"``, see :mod:`modules.precision`) and
    ``device_type`` the device kind the loss lives on (``"cpu"``, ``"cuda"``), which autocast needs.
    """

    loss: DQNStarLoss
    optimizer: torch.optim.Optimizer
    target_updater: HardUpdate
    precision: str = "fp32"
    device_type: str = "cpu"

    def autocast(self) -> AbstractContextManager:
        """The context the network passes of :meth:`update` run in: bf16 autocast, or nothing for fp32."""
        return autocast(self.precision, self.device_type)

    def set_lr(self, lr: float) -> None:
        """Set Adam's learning rate (the train loop follows ``LearnerConfig.lr_at`` with it)."""
        for group in self.optimizer.param_groups:
            group["lr"] = lr * group.get("lr_scale", 1.0)

    def update(self, batch: TensorDictBase) -> torch.Tensor:
        """Algorithm 1: "Calculate the loss", "Train and update θ", "Every C step, copy θ to θ̂".

        Under bf16 only the forward passes (Q(s, a) and the two next-state passes of the target) are autocast;
        the network's outputs come back fp32, so the target, the MSE, backward's parameter gradients and Adam
        are fp32.
        """
        with self.autocast():
            loss = self.loss(batch)["loss"]
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self.target_updater.step()
        return loss.detach()


def _param_groups(loss: torch.nn.Module, q_network: torch.nn.Module, config: LearnerConfig) -> list[dict]:
    """One Adam group, or two when branch I learns at ``config.image_lr_scale`` × lr (its ``lr_scale`` key is what
    `Learner.set_lr` multiplies by)."""
    image = image_branch_of(q_network)
    params = list(loss.parameters())
    if image is None or config.image_lr_scale == 1:
        return [{"params": params}]
    ids = {id(p) for p in image.parameters()}
    return [{"params": [p for p in params if id(p) not in ids]},
            {"params": [p for p in params if id(p) in ids], "lr": config.lr * config.image_lr_scale,
             "lr_scale": config.image_lr_scale}]


def make_learner(
    algo: str,
    q_network: TensorDictModuleBase | None = None,
    *,
    config: LearnerConfig | None = None,
    action_spec: TensorSpec | None = None,
    device: torch.device | str | None = None,
    channels_last: bool | None = None,
) -> Learner:
    """Loss of ``algo``, Adam(lr, betas) on the online parameters, ``HardUpdate`` every C updates.

    ``device``: where the loss (online and target networks) lives; it is moved there, and ``config.precision``
    ``auto`` is resolved for it (default: the device of ``q_network``'s parameters). Move the learner elsewhere
    later and its autocast no longer matches: pass the final device here. With bf16, and in fp32 on a CPU when
    the network has the image branch, the conv weights are stored channels_last (``channels_last=None``;
    ``True`` / ``False`` force it either way); with bf16 the outputs are also cast to fp32 (a forward hook).
    ``q_network`` is shared with the policy, so acting gets both too. Building a learner also keeps freed host memory
    in the process (:func:`modules.host_memory.keep_freed_memory`: fewer page faults per update, same values).
    """
    keep_freed_memory()
    config = LearnerConfig() if config is None else config
    q_network = make_q_network(algo) if q_network is None else q_network
    if device is None:
        device = next(q_network.parameters(), torch.empty(0)).device
    device = torch.device(device)
    precision = resolve_precision(config.precision, device)
    if precision == "bf16":
        float_outputs(q_network)
    if channels_last is None:
        # channels_last pays for the 84×84 image branch: on CPUs without native bf16 fp32 updates and acting are
        # ~1.45× faster with it (benchmarks/learner.py); the map-only network's 10×10 convs are left as they are.
        channels_last = precision == "bf16" or (device.type == "cpu" and "image" in list(q_network.in_keys))
    if channels_last:
        use_channels_last(q_network)  # before the loss clones θ̂, so that the target copy is channels_last too
    loss = make_loss(algo, q_network, config=config, action_spec=action_spec).to(device)
    # foreach: one kernel per step over all parameters instead of one per tensor (torch's CUDA default, not its CPU
    # one); the same arithmetic, bit for bit, and 5-10 ms less per update on 2 CPU cores for the map-only network.
    optimizer = torch.optim.Adam(_param_groups(loss, q_network, config), lr=config.lr, betas=config.betas,
                                 foreach=True)
    updater = HardUpdate(loss, value_network_update_interval=config.target_update_interval)
    return Learner(loss, optimizer, updater, precision=precision, device_type=device.type)
