"""Decision-map episodes out of collected batches, and the paper's stopping criterion (section "Learning Setting").

"Once the model is capable of reaching the T_cell for 50 episodes consecutively" training stops; a truncated
episode (step limit) or any other end that is not `terminated` breaks the streak.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase


@dataclass(frozen=True)
class Episode:
    steps: int
    reward: float
    success: bool
    t: int  # time index inside the batch where it ended


def finished_episodes(batch: TensorDictBase) -> list[Episode]:
    """Episodes that ended inside `batch` ([time] or [workers, time]), in time order, then worker order."""
    if batch.ndim == 1:
        batch = batch.unsqueeze(0)
    nxt = batch.get("next")
    done = nxt.get("done").squeeze(-1)
    worker, t = torch.nonzero(done, as_tuple=True)
    order = torch.argsort(t * done.shape[0] + worker)
    steps = nxt.get("step_count").squeeze(-1)
    reward = nxt.get("episode_reward").squeeze(-1)
    success = nxt.get("terminated").squeeze(-1)
    return [Episode(int(steps[w, i]), float(reward[w, i]), bool(success[w, i]), i)
            for w, i in zip(worker[order].tolist(), t[order].tolist())]


@dataclass
class EpisodeTracker:
    """Counts episodes, successes and the current success streak."""

    target_streak: int = 50
    episodes: int = 0
    completed: int = 0
    streak: int = 0
    best_streak: int = 0

    def record(self, episode: Episode) -> None:
        self.episodes += 1
        self.completed += int(episode.success)
        self.streak = self.streak + 1 if episode.success else 0
        self.best_streak = max(self.best_streak, self.streak)

    @property
    def solved(self) -> bool:
        return self.streak >= self.target_streak

    def state_dict(self) -> dict:
        return {"episodes": self.episodes, "completed": self.completed, "streak": self.streak,
                "best_streak": self.best_streak}

    def load_state_dict(self, state: dict) -> None:
        for key, value in state.items():
            setattr(self, key, int(value))
