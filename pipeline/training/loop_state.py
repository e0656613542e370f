"""The training loop's counters and latest figures as one typed record (`LoopState`). The checkpoint stores it as
the JSON component `trainer_state` (a plain dict, as torchrl.checkpoint writes JSON values), so a resumed run and
a run directory written before this class read back the same way."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields


@dataclass
class LoopState:
    frames: int = 0  # env steps collected
    updates: int = 0  # gradient updates made
    batches: int = 0  # collector batches seen
    wall_time: float = 0.0  # seconds of the run so far (a resume continues the count)
    collect_time: float = 0.0  # of which collecting
    learn_time: float = 0.0  # of which learning
    loss: float | None = None  # the last batch's mean loss
    q_mean: float | None = None  # the last batch's mean chosen Q-value
    solved_at_frames: int | None = None  # env steps when the criterion (50 in a row) was first met
    solved_at_updates: int | None = None
    image_effect: dict | None = None  # the latest probe of branch I (pipeline/evaluation/image_effect.py)
    tracker: dict = field(default_factory=dict)  # EpisodeTracker.state_dict() at the last checkpoint
    target_counter: int = 0  # HardUpdate's counter at the last checkpoint
    logger_run_id: str | None = None  # the logger's run, continued on resume

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> LoopState:
        """The record a checkpoint holds; keys it lacks keep their defaults (an earlier canopy's run)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})
