"""A mission: ŝ to ĝ over a sequence of decision maps with the trained policy (sections "Navigability within the
Forest" and "Policy for action control"): ε = 0.05, the action-control correction on, and, when asked, online
learning as in the paper's second phase (Algorithm 1: one mini-batch update after each decision map).

The counters are the paper's table columns: Predictions, Corrections, Random (from the policy's `explored` and
`corrected` flags), Obstacles (blocked moves), Steps and Reward per decision map.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import ExplorationType, set_exploration_type

from envs import Outcome
from envs.navigation import move_vector
from pipeline.env_factory import EnvFactory
from pipeline.replay import NOT_REPLAYED


@dataclass
class MissionReport:
    distance: float
    success: bool = False
    decision_maps: int = 0
    steps: int = 0
    obstacles: int = 0
    predictions: int = 0
    corrections: int = 0
    random: int = 0
    reward: float = 0.0
    updates: int = 0
    wall_time_s: float = 0.0
    start: list[int] = field(default_factory=list)
    goal: list[int] = field(default_factory=list)
    route: list[list[int]] = field(default_factory=list)
    blocked: list[list[int]] = field(default_factory=list)
    steps_per_map: list[int] = field(default_factory=list)
    reward_per_map: list[float] = field(default_factory=list)

    @property
    def steps_avg(self) -> float:
        return float(np.mean(self.steps_per_map)) if self.steps_per_map else 0.0

    @property
    def reward_avg(self) -> float:
        return float(np.mean(self.reward_per_map)) if self.reward_per_map else 0.0

    def row(self) -> dict:
        """The paper's mission-table row (Table test_sizes) plus success."""
        return {"distance_m": self.distance, "success": self.success, "wall_time_s": round(self.wall_time_s, 2),
                "obstacles": self.obstacles, "predictions": self.predictions, "corrections": self.corrections,
                "random": self.random, "steps_avg": round(self.steps_avg, 3), "reward_avg": round(self.reward_avg, 4),
                "decision_maps": self.decision_maps, "steps": self.steps}

    def to_dict(self) -> dict:
        out = asdict(self)
        out.update(steps_avg=self.steps_avg, reward_avg=self.reward_avg)
        return out


def run_mission(env_factory: EnvFactory, policy: TensorDictModuleBase, *, distance: float = 100.0,
                max_decision_maps: int = 60, seed: int = 0, learner=None, replay=None,
                frames: list | None = None) -> MissionReport:
    """Fly one mission; `frames`, when a list, receives the camera frames for a video."""
    if max_decision_maps < 1:
        raise ValueError(f"max_decision_maps must be a positive int; got {max_decision_maps!r}")
    env = env_factory.with_env(random_start=False, mission_distance=float(distance))()
    env.set_seed(seed)
    report = MissionReport(distance=float(distance))
    started = time.perf_counter()
    td = env.reset()
    report.start, report.goal = td["position"].tolist(), td["goal"].tolist()
    report.route.append(report.start)
    map_steps, map_reward = 0, 0.0
    episode: list[TensorDictBase] = []
    with set_exploration_type(ExplorationType.RANDOM):
        while True:
            with torch.no_grad():
                td = policy(td)
            out, td = env.step_and_maybe_reset(td)
            nxt = out["next"]
            outcome = Outcome(int(nxt["outcome"]))
            report.steps += 1
            report.random += int(out["explored"])
            report.corrections += int(out["corrected"])
            report.predictions += int(~out["explored"] & ~out["corrected"])
            map_steps += 1
            map_reward += float(nxt["reward"])
            if outcome is Outcome.BLOCKED:
                report.obstacles += 1
                move = move_vector(int(out["heading"]), int(out["action"]))
                report.blocked.append((nxt["position"].numpy() + move).tolist())
            elif outcome is not Outcome.INVALID:
                report.route.append(nxt["position"].tolist())
            if frames is not None:
                frames.append(nxt["pixels"].numpy())
            episode.append(out.exclude(*NOT_REPLAYED))
            if bool(nxt["done"]):
                report.decision_maps += 1
                report.steps_per_map.append(map_steps)
                report.reward_per_map.append(map_reward)
                map_steps, map_reward = 0, 0.0
                if learner is not None and replay is not None:
                    replay.extend(torch.stack(episode))
                    if len(replay) >= replay._batch_size:
                        learner.update(replay.sample())
                        report.updates += 1
                        policy.eval()
                episode = []
                if bool(nxt["terminated"]) and nxt["position"].tolist() == report.goal:
                    report.success = True
                    break
                if report.decision_maps >= max_decision_maps:
                    break
    report.reward = float(sum(report.reward_per_map))
    report.wall_time_s = time.perf_counter() - started
    env.close()
    return report

