"""The hyper-parameters of Table hyper-parameters and Section "Experimental Setup", as one typed config."""

from __future__ import annotations

from dataclasses import dataclass

from modules.precision import PRECISIONS

LOSS_FUNCTIONS = ("l2", "l1", "smooth_l1")  # TorchRL's value losses


@dataclass(frozen=True)
class LearnerConfig:
    """Learning and exploration settings. The defaults are the settings that learn (docs/results.md); where one
    differs from Table hyper-parameters its line names the paper's value, and :meth:`paper` returns them all."""

    gamma: float = 0.95
    """Discount factor γ."""
    lr: float = 1e-3
    """Adam learning rate."""
    betas: tuple[float, float] = (0.9, 0.999)
    """Adam (β1, β2), "the default parameters following those provided in the original papers"."""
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
    greedy_masked: bool = True
    """The greedy action is the best *valid* move (the paper: argmax over all four, invalid ones punished)."""
    mask_next_action: bool = True
    """The next-state argmax of the TD target only considers the next state's valid moves."""
    sequence_length: int = 8
    """DRQN* slice length sampled from the replay memory; not given in the paper."""
    loss_function: str = "l2"
    """Value loss; the paper minimises the MSE."""
    precision: str = "auto"
    """Network passes of the update: ``auto`` (bf16 where the device runs it natively), ``fp32`` or ``bf16``."""

    @classmethod
    def paper(cls, **changes) -> LearnerConfig:
        """Table hyper-parameters as written: N = 800, C = 10, a constant ε = 0.1, an argmax over all four moves."""
        values = dict(buffer_size=800, target_update_interval=10, epsilon_start=0.1, epsilon_anneal_frames=0,
                      greedy_masked=False)
        return cls(**{**values, **changes})

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1]; got {self.gamma}")
        for name in ("epsilon_train", "epsilon_mission", "epsilon_start"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]; got {value}")
        if isinstance(self.epsilon_anneal_frames, bool) or not isinstance(self.epsilon_anneal_frames, int) \
                or self.epsilon_anneal_frames < 0:
            raise ValueError(f"epsilon_anneal_frames must be an int >= 0; got {self.epsilon_anneal_frames!r}")
        if not isinstance(self.greedy_masked, bool):
            raise ValueError(f"greedy_masked must be true or false; got {self.greedy_masked!r}")
        for name in ("batch_size", "buffer_size", "target_update_interval", "sequence_length"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer; got {getattr(self, name)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"learner.precision must be one of {', '.join(PRECISIONS)}; got {self.precision!r}")
        if not self.lr > 0:  # Adam's own check says "Invalid learning rate" without naming the key
            raise ValueError(f"lr must be a positive number; got {self.lr!r}")
        if len(self.betas) != 2 or not all(0.0 <= b < 1.0 for b in self.betas):
            raise ValueError(f"betas must be two numbers in [0, 1); got {list(self.betas)!r}")
        if self.loss_function not in LOSS_FUNCTIONS:
            raise ValueError(f"loss_function must be one of {', '.join(LOSS_FUNCTIONS)}; got {self.loss_function!r}")
