"""The hyper-parameters of Table hyper-parameters and Section "Experimental Setup", as one typed config."""

from __future__ import annotations

from dataclasses import dataclass

from modules.precision import PRECISIONS


@dataclass(frozen=True)
class LearnerConfig:
    """Learning and exploration settings; defaults are the paper's (Table hyper-parameters)."""

    gamma: float = 0.95
    """Discount factor γ."""
    lr: float = 1e-3
    """Adam learning rate."""
    betas: tuple[float, float] = (0.9, 0.999)
    """Adam (β1, β2), "the default parameters following those provided in the original papers"."""
    batch_size: int = 32
    """Mini-batch size (for DRQN*: transitions per batch, i.e. num_slices · sequence_length)."""
    buffer_size: int = 800
    """Replay memory size N."""
    target_update_interval: int = 10
    """C: the target network θ̂ is a hard copy of θ every C updates (Algorithm 1, last line)."""
    epsilon_train: float = 0.1
    """ε while training (computer-vision mode)."""
    epsilon_mission: float = 0.05
    """ε in missions (multirotor mode), "reduced exploration rate"."""
    mask_next_action: bool = True
    """The next-state argmax of the TD target only considers the next state's valid moves."""
    sequence_length: int = 8
    """DRQN* slice length sampled from the replay memory; not given in the paper."""
    loss_function: str = "l2"
    """Value loss; the paper minimises the MSE."""
    precision: str = "auto"
    """Network passes of the update: ``auto`` (bf16 where the device runs it natively), ``fp32`` or ``bf16``."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1]; got {self.gamma}")
        for name in ("epsilon_train", "epsilon_mission"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]; got {value}")
        for name in ("batch_size", "buffer_size", "target_update_interval", "sequence_length"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer; got {getattr(self, name)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"learner.precision must be one of {', '.join(PRECISIONS)}; got {self.precision!r}")
