"""One learning step of Algorithm 1: loss on a mini-batch, Adam step, hard copy θ → θ̂ every C updates; and its
settings, the hyper-parameters of Table hyper-parameters and Section "Experimental Setup" as one typed config."""

from __future__ import annotations

from contextlib import AbstractContextManager
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import TensorSpec
from torchrl.objectives import HardUpdate

from modules.algorithms import make_loss, make_q_network
from modules.host_memory import keep_freed_memory
from modules.losses import DQNStarLoss
from modules.precision import PRECISIONS, autocast, float_outputs, resolve_precision, use_channels_last
from modules.q_network import image_branch_of

LOSS_FUNCTIONS = ("l2", "l1", "smooth_l1")  # TorchRL's value losses
WEIGHT_AVERAGES = (None, "ema", "swa")  # LearnerConfig.weight_average


@dataclass(frozen=True)
class LearnerConfig:
    """Learning and exploration settings. The defaults are the settings that learn (docs/results.md); where one
    differs from Table hyper-parameters its line names the paper's value, and :meth:`paper` returns them all."""

    gamma: float = 0.95
    """Discount factor γ."""
    lr: float = 1e-3
    """Adam learning rate."""
    lr_final: float | None = None
    """Adam's learning rate after ``lr_decay_frames`` training frames, reached linearly from ``lr`` and kept after
    (``None``: ``lr`` throughout, the paper). A departure from the paper, off by default: a constant rate leaves the
    last checkpoint one draw of a policy that keeps moving (docs/results.md)."""
    lr_decay_frames: int = 30_000
    """Training frames over which the learning rate goes from ``lr`` to ``lr_final``."""
    betas: tuple[float, float] = (0.9, 0.999)
    """Adam (β1, β2), "the default parameters following those provided in the original papers"."""
    clutter_weight: float = 1.0
    """Weight of the auxiliary loss that asks branch I's features for the env's ``clutter`` (free depth per strip
    of the frame; `modules.losses.DQNStarLoss`); 0: none, the paper's. A departure from the paper: with it the
    trained models' routes get longer when their camera is turned off (docs/results.md, "Does the camera
    matter?"). Unused by a network without branch I (grid-only runs)."""
    image_lr_scale: float = 0.1
    """Branch I's learning rate as a share of ``lr`` (1: one rate for the whole network, the paper's). Adam moves
    every weight by ~lr per update whatever its gradient, and branch I's gradients are tiny while the map alone
    explains the returns: at lr 1e-3 its third conv stage is 100 % zeros within 50 updates and never recovers
    (docs/results.md, "Does the camera matter?"). A departure from the paper."""
    batch_size: int = 32
    """Mini-batch size (for DRQN*: transitions per batch, i.e. num_slices · sequence_length)."""
    buffer_size: int = 20_000
    """Replay memory size N (the paper: 800, about 30 decision maps: the replay then forgets all but the last few)."""
    target_update_interval: int = 100
    """C: θ̂ is a hard copy of θ every C updates (Algorithm 1, last line; the paper: 10)."""
    epsilon_train: float = 0.1
    """ε while training (computer-vision mode)."""
    epsilon_mission: float = 0.05
    """ε in missions (multirotor mode), "reduced exploration rate"."""
    epsilon_start: float = 1.0
    """ε at the first training frame, annealed linearly to ``epsilon_train`` (the paper: a constant 0.1)."""
    epsilon_anneal_frames: int = 10_000
    """Training frames over which ε goes from ``epsilon_start`` to ``epsilon_train``; 0 keeps ε constant."""
    epsilon_revisit: float | None = None
    """ε in training steps that follow a revisit (``None``: ``epsilon_train`` there too, the paper). A departure
    from the paper, off by default: a rocking greedy policy then tries the other ways out of a dead end."""
    greedy_masked: bool = True
    """The greedy action is the best *valid* move (the paper: argmax over all four, invalid ones punished)."""
    mask_next_action: bool = True
    """The next-state argmax of the TD target only considers the next state's valid moves."""
    prioritized: bool = False
    """Prioritised replay (Schaul et al. 2016, proportional): transitions drawn in proportion to their last TD error
    and their loss weighted back by importance weights (``pipeline.training.prioritized_replay``). A departure from
    the paper's uniform replay, off by default."""
    priority_alpha: float = 0.3
    """With ``prioritized``: the exponent of TorchRL's priority, the *squared* TD error (0.3: ``|δ| ** 0.6``, as
    Schaul et al.; 0: uniform)."""
    priority_beta: float = 0.4
    """With ``prioritized``: the importance-weight exponent at the first frame, annealed linearly to 1 over
    ``priority_beta_frames`` (Schaul et al.: 0.4 → 1)."""
    priority_beta_frames: int = 30_000
    """Training frames over which the importance-weight exponent goes from ``priority_beta`` to 1."""
    n_steps: int = 1
    """n-step TD targets (TorchRL's ``MultiStepTransform`` on the replay): rewards over n steps, then γ^n·v(s_{t+n})
    (1: TD(0), the paper's)."""
    sequence_length: int = 8
    """DRQN* slice length sampled from the replay memory; not given in the paper."""
    loss_function: str = "l2"
    """Value loss; the paper minimises the MSE."""
    precision: str = "auto"
    """Network passes of the update: ``auto`` (bf16 where the device runs it natively), ``fp32`` or ``bf16``."""
    weight_average: str | None = None
    """The weights a training run ends with: ``None`` the last update's (the paper); ``"ema"`` an exponential moving
    average of θ over the updates (``ema_decay``); ``"swa"`` the plain mean of θ over the updates from
    ``average_start_frames`` on (torch's ``AveragedModel``, Izmailov et al. 2018). A departure from the paper, off by
    default: the last update's weights are one draw of a policy that keeps moving (docs/results.md)."""
    average_start_frames: int = 0
    """Training frames collected before the average takes its first update."""
    ema_decay: float = 0.998
    """With ``weight_average="ema"``: the old average's share at each update (a horizon of ~1/(1 − decay) updates)."""

    def priority_beta_at(self, frames: int) -> float:
        """The importance-weight exponent once ``frames`` training frames have been collected (``priority_beta``)."""
        return _linear(self.priority_beta, 1.0, frames, self.priority_beta_frames)

    def lr_at(self, frames: int) -> float:
        """The learning rate once ``frames`` training frames have been collected (see ``lr_final``)."""
        return self.lr if self.lr_final is None else _linear(self.lr, self.lr_final, frames, self.lr_decay_frames)

    @classmethod
    def paper(cls, **changes) -> LearnerConfig:
        """Table hyper-parameters as written: N = 800, C = 10, a constant ε = 0.1, an argmax over all four moves,
        one learning rate for the whole network, no auxiliary loss."""
        values = dict(buffer_size=800, target_update_interval=10, epsilon_start=0.1, epsilon_anneal_frames=0,
                      greedy_masked=False, image_lr_scale=1.0, clutter_weight=0.0)
        return cls(**{**values, **changes})

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1]; got {self.gamma}")
        for name in ("epsilon_train", "epsilon_mission", "epsilon_start", "priority_alpha", "priority_beta"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]; got {value}")
        if self.epsilon_revisit is not None and not self.epsilon_train <= self.epsilon_revisit <= 1.0:
            raise ValueError(f"epsilon_revisit must be in [epsilon_train ({self.epsilon_train}), 1] or null; "
                             f"got {self.epsilon_revisit}")
        for name, minimum in (("epsilon_anneal_frames", 0), ("lr_decay_frames", 1), ("average_start_frames", 0),
                              ("priority_beta_frames", 1)):
            value = getattr(self, name)  # frame counts: ints (a bool is no count)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an int >= {minimum}; got {value!r}")
        for name in ("greedy_masked", "prioritized"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false; got {getattr(self, name)!r}")
        for name in ("batch_size", "buffer_size", "target_update_interval", "sequence_length", "n_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer; got {getattr(self, name)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"learner.precision must be one of {', '.join(PRECISIONS)}; got {self.precision!r}")
        if not self.lr > 0:  # Adam's own check says "Invalid learning rate" without naming the key
            raise ValueError(f"lr must be a positive number; got {self.lr!r}")
        if isinstance(self.clutter_weight, bool) or not self.clutter_weight >= 0:
            raise ValueError(f"clutter_weight must be a number >= 0; got {self.clutter_weight!r}")
        if isinstance(self.image_lr_scale, bool) or not 0 < self.image_lr_scale <= 1:
            raise ValueError(f"image_lr_scale must be in (0, 1]; got {self.image_lr_scale!r}")
        if self.weight_average not in WEIGHT_AVERAGES:
            raise ValueError(f"weight_average must be null (the last update's weights), ema or swa; "
                             f"got {self.weight_average!r}")
        if not 0.0 < self.ema_decay < 1.0:
            raise ValueError(f"ema_decay must be in (0, 1); got {self.ema_decay!r}")
        if self.lr_final is not None and not 0 < self.lr_final <= self.lr:
            raise ValueError(f"lr_final must be in (0, lr ({self.lr})] or null; got {self.lr_final!r}")
        if len(self.betas) != 2 or not all(0.0 <= b < 1.0 for b in self.betas):
            raise ValueError(f"betas must be two numbers in [0, 1); got {list(self.betas)!r}")
        if self.loss_function not in LOSS_FUNCTIONS:
            raise ValueError(f"loss_function must be one of {', '.join(LOSS_FUNCTIONS)}; got {self.loss_function!r}")


def _linear(start: float, end: float, frames: int, over: int) -> float:
    """From ``start`` at frame 0 to ``end`` at frame ``over``, then ``end``."""
    return start + (end - start) * min(frames / over, 1.0)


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
