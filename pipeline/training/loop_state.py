"""The training loop's counters, episode tracker and latest figures as one typed record (`LoopState`). The
checkpoint stores it as the JSON component `trainer_state` (a plain dict, as torchrl.checkpoint writes JSON
values), so a resumed run and a run directory written before this class read back the same way."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from pipeline.training.episodes import EpisodeTracker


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
    image_effect: dict | None = None  # the latest probe of branch I (modules/image_effect.py)
    tracker: EpisodeTracker = field(default_factory=EpisodeTracker)  # episodes, successes, the streak
    target_counter: int = 0  # HardUpdate's counter at the last checkpoint
    logger_run_id: str | None = None  # the logger's run, continued on resume

    def to_dict(self) -> dict:
        """The checkpoint's JSON record (the tracker as its counters: its target comes from the config)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values["tracker"] = self.tracker.state_dict()
        return values

    @classmethod
    def from_dict(cls, values: dict, success_streak: int) -> LoopState:
        """The record a checkpoint holds, the tracker counting toward `success_streak`; keys it lacks keep their
        defaults (an earlier canopy's run)."""
        names = {f.name for f in fields(cls)} - {"tracker"}
        tracker = EpisodeTracker(success_streak)
        tracker.load_state_dict(values.get("tracker", {}))
        return cls(**{k: v for k, v in values.items() if k in names}, tracker=tracker)
