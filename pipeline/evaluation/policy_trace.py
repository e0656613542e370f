"""A step-by-step trace of what a trained agent does on decision-map episodes: Q-values, mask, action, reward.

The first thing to look at when a run does not reach the criterion (docs/results.md): whether the greedy policy
walks into m̂'s border, oscillates between route cells, or heads for T_cell, and how far apart its Q-values are.
Acting only: nothing is learned and the checkpoint is not touched.
"""

from __future__ import annotations

import csv
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch

from envs import Action, Outcome
from modules import make_policy
from modules.image_effect import per_state_effect
from pipeline.training.agent import Agent


@dataclass(frozen=True)
class TraceStep:
    episode: int
    step: int
    position: tuple[int, int]  # the UAV's cell before the move
    target: tuple[int, int]  # T_cell
    q: tuple[float, ...]  # Q-value of each action, in Action order
    valid: tuple[bool, ...]  # the action mask (moves into P_a or P_r)
    action: int  # the action executed
    random: bool  # drawn by ε
    corrected: bool  # replaced by the action-control correction
    reward: float
    outcome: str  # Outcome name of the move: valid, revisit, blocked, invalid, reached
    image_dq: float | None = None  # largest |ΔQ| over the moves with a blank frame instead of the camera's
    image_decides: bool | None = None  # the greedy valid move changes with a blank frame


@dataclass
class EpisodeTrace:
    steps: list[TraceStep] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return bool(self.steps) and self.steps[-1].outcome == Outcome.REACHED.name.lower()

    @property
    def outcomes(self) -> Counter:
        return Counter(s.outcome for s in self.steps)

    def most_visited(self) -> tuple[tuple[int, int], int]:
        """The cell the UAV stood on most often, and how often (a loop shows as a count near half the steps)."""
        return Counter(s.position for s in self.steps).most_common(1)[0]

    def q_spread(self) -> float:
        """Mean over steps of max − min Q among the valid actions: how decided the network is."""
        gaps = [max(v) - min(v) for v in ([q for q, ok in zip(s.q, s.valid) if ok] for s in self.steps) if v]
        return sum(gaps) / len(gaps) if gaps else 0.0

    def summary(self, index: int) -> str:
        counts = ", ".join(f"{name} {n}" for name, n in sorted(self.outcomes.items()))
        cell, visits = self.most_visited()
        random = sum(s.random for s in self.steps)
        decided = [s.image_decides for s in self.steps if s.image_decides is not None]
        image = f"; the frame decides {sum(decided)} of {len(decided)} moves" if decided else ""
        return (f"episode {index}: {'reached T_cell' if self.success else 'did not reach T_cell'} in "
                f"{len(self.steps)} steps ({counts}); most-visited cell {cell} x{visits}; "
                f"{len(self.steps) - random} greedy / {random} random; mean Q spread {self.q_spread():.3f}{image}")


def trace_episodes(agent: Agent, *, episodes: int = 3, epsilon: float | None = None, correction: bool = False,
                   seed: int = 0, max_steps: int | None = None) -> list[EpisodeTrace]:
    """`episodes` decision-map episodes of `agent` in computer-vision mode (ε: the training value by default)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1; got {episodes}")
    epsilon = agent.learner_cfg.epsilon_train if epsilon is None else float(epsilon)
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must be in [0, 1]; got {epsilon}")
    factory = agent.env_factory.with_env(mode="computer_vision")
    if max_steps is not None:
        factory = factory.with_env(max_steps=int(max_steps))
    env = factory()
    policy = make_policy(agent.q_net, epsilon=epsilon, correction=correction,
                         greedy_masked=agent.learner_cfg.greedy_masked, action_spec=agent.action_spec)
    torch.manual_seed(seed)
    env.set_seed(seed)
    traces = []
    try:
        with torch.no_grad():
            for episode in range(episodes):
                rollout = env.rollout(factory.env.max_steps, policy, break_when_any_done=True)
                effect = per_state_effect(agent.q_net, rollout, "blank")
                traces.append(EpisodeTrace([_step(episode, t, rollout[t], None if effect is None else
                                                  (float(effect[0][t]), bool(effect[1][t])))
                                            for t in range(rollout.shape[0])]))
    finally:
        env.close()
    return traces


def _step(episode: int, t: int, td, image: tuple[float, bool] | None) -> TraceStep:
    return TraceStep(
        episode=episode, step=t,
        position=tuple(int(v) for v in td["position"].tolist()),
        target=tuple(int(v) for v in td["target_cell"].tolist()),
        q=tuple(round(float(v), 4) for v in td["action_value"].reshape(-1).tolist()),
        valid=tuple(bool(v) for v in td["action_mask"].tolist()),
        action=int(td["action"]), random=bool(td["explored"]), corrected=bool(td["corrected"]),
        reward=round(float(td["next", "reward"]), 4),
        outcome=Outcome(int(td["next", "outcome"])).name.lower(),
        image_dq=None if image is None else round(image[0], 4), image_decides=None if image is None else image[1])


LEGEND = ("legend: each move's Q-value; the move taken is marked < (greedy), * (random, an ε-draw) or ! (replaced "
          "by the action-control correction); [q] is a move outside the action mask (invalid); then the outcome, "
          "the reward and, with an image branch, the largest |dQ| a blank frame makes (# where it changes the "
          "greedy move)")


def format_trace(traces: list[EpisodeTrace]) -> str:
    """The legend, then one line per step (the executed action marked: < greedy, * random, ! corrected; invalid
    moves' Q in brackets) and a summary line per episode."""
    names = [a.name.lower() for a in Action]
    head = f"{'ep':>2} {'t':>3}  {'cell':>10} {'T_cell':>10}  " + " ".join(f"{n:>9}" for n in names)
    lines = [LEGEND]
    for index, trace in enumerate(traces):
        lines.append(head)
        for s in trace.steps:
            qs = []
            for a, (q, ok) in enumerate(zip(s.q, s.valid)):
                text = f"{q:.3f}" if ok else f"[{q:.3f}]"
                mark = ("*" if s.random else "!" if s.corrected else "<") if a == s.action else " "
                qs.append(f"{text:>8}{mark}")
            image = "" if s.image_dq is None else f"  dQ {s.image_dq:.3f}{'#' if s.image_decides else ''}"
            lines.append(f"{s.episode:>2} {s.step:>3}  {str(s.position):>10} {str(s.target):>10}  {' '.join(qs)}  "
                         f"{s.outcome:<8} {s.reward:+.2f}{image}")
        lines.append(trace.summary(index))
        lines.append("")
    return "\n".join(lines)


def write_trace_csv(traces: list[EpisodeTrace], path: Path) -> None:
    rows = [asdict(s) for trace in traces for s in trace.steps]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
