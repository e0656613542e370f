"""A mission: ŝ to ĝ over a sequence of decision maps with the trained policy (sections "Navigability within the
Forest" and "Policy for action control"): ε = 0.05, the action-control correction on, and, when asked, online
learning as in the paper's second phase (Algorithm 1: one mini-batch update after each decision map).

The counters are the paper's table columns: Predictions (= steps - Random), Corrections (a subset of them),
Random (from the policy's `explored` and `corrected` flags), Obstacles (blocked moves), Steps and Reward per
decision map, Time (simulated flight time; wall time beside it).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import ExplorationType, set_exploration_type
from tqdm import tqdm

from envs import Outcome
from envs.checks import is_number
from envs.config import LOOP_LIMIT, RETARGET_FAILED, RETARGET_STALLED
from envs.factory import EnvFactory
from envs.metrics import flight_spl, path_length, shortest_path_length
from envs.navigation import move_vector
from modules import action_counts
from pipeline.training.replay import NOT_REPLAYED
from pipeline.training.update_step import UpdateStep


@dataclass(frozen=True)
class MissionSpec:
    """One test of the paper's sequence (Tables visibility and test_sequence)."""

    name: str
    distance: float  # ŝ–ĝ distance (m)
    domain: str = "forest"
    weather: str = "none"


MISSIONS = {m.name: m for m in (
    MissionSpec("F100", 100.0), MissionSpec("F400", 400.0),
    MissionSpec("s15", 400.0, weather="snow15"), MissionSpec("d15", 400.0, weather="dust15"),
    MissionSpec("f15", 400.0, weather="fog15"), MissionSpec("s30", 400.0, weather="snow30"),
    MissionSpec("d30", 400.0, weather="dust30"), MissionSpec("f30", 400.0, weather="fog30"),
    MissionSpec("P400", 400.0, domain="plain"), MissionSpec("S400", 400.0, domain="savanna"),
    MissionSpec("P100", 100.0, domain="plain"), MissionSpec("S100", 100.0, domain="savanna"),
)}

TEST_SEQUENCE = ("F100", "F400", "s15", "d15", "f15", "s30", "d30", "f30", "P400", "S400")
"""Tests I–X in the paper's order (Table test_sequence); the model keeps learning from one to the next."""


def mission_spec(name: str) -> MissionSpec:
    if name not in MISSIONS:
        raise ValueError(f"mission must be one of {', '.join(MISSIONS)}; got {name!r}")
    return MISSIONS[name]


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
    sim_time_s: float = 0.0  # simulated flight time (multirotor: physics; computer vision: 1 s per move)
    collisions: int = 0  # contacts with scenery (multirotor mode)
    battery_depleted: bool = False
    out_of_time: bool = False  # the flight budget (`max_flight_time_s`) ran out before ĝ
    path_length: float = 0.0  # metres flown (cell moves)
    shortest_path: float = float("inf")  # A* on the true obstacle grid within T_sa
    spl: float = 0.0  # success weighted by the moves flown, blocked ones included (see `flight_spl`)
    spl_path: float = 0.0  # the same over the cells moved: blocked moves left out (the path-based reading)
    greedy_masked: bool | None = None  # the greedy step's rule (True: over valid moves only, so no correction fires)
    start: list[int] = field(default_factory=list)
    goal: list[int] = field(default_factory=list)
    route: list[list[int]] = field(default_factory=list)
    blocked: list[list[int]] = field(default_factory=list)
    steps_per_map: list[int] = field(default_factory=list)
    optimal_steps_per_map: list[int | None] = field(default_factory=list)  # BFS on the true grid, per map
    reached_per_map: list[bool] = field(default_factory=list)  # T_cell reached (false: a step-limit or loop cut)
    reward_per_map: list[float] = field(default_factory=list)
    truth: np.ndarray | None = field(default=None, repr=False)  # the world's true obstacle grid, for figures

    @property
    def steps_avg(self) -> float:
        return float(np.mean(self.steps_per_map)) if self.steps_per_map else 0.0

    @property
    def failed_maps(self) -> int:
        """Decision maps that ended without reaching T_cell (the step limit or, in missions, the loop limit)."""
        return self.reached_per_map.count(False)

    def per_map_text(self) -> str:
        """Each map's steps against its optimum, `x` marking a map that failed: `11/9 24/16x 10/10`."""
        return " ".join(f"{s}/{'-' if o is None else o}{'' if ok else 'x'}"
                        for s, o, ok in zip(self.steps_per_map, self.optimal_steps_per_map, self.reached_per_map))

    @property
    def reward_avg(self) -> float:
        return float(np.mean(self.reward_per_map)) if self.reward_per_map else 0.0

    def row(self) -> dict:
        """The paper's mission-table row (Table test_sizes) plus success and the path metrics."""
        return {
            "distance_m": self.distance, "success": self.success, "sim_time_s": round(self.sim_time_s, 1),
            "wall_time_s": round(self.wall_time_s, 2), "obstacles": self.obstacles, "predictions": self.predictions,
            "corrections": self.corrections, "random": self.random, "steps_avg": round(self.steps_avg, 3),
            "reward_avg": round(self.reward_avg, 4), "decision_maps": self.decision_maps, "steps": self.steps,
            "collisions": self.collisions, "out_of_time": self.out_of_time,
            "path_length_m": round(self.path_length, 1),
            "shortest_path_m": self.shortest_path, "spl": round(self.spl, 4), "spl_path": round(self.spl_path, 4),
        }

    def to_dict(self) -> dict:
        out = asdict(self)
        out.pop("truth")
        out.update(steps_avg=self.steps_avg, reward_avg=self.reward_avg)
        return out


def check_flight_budget(key: str, value) -> None:
    """A flight budget (`max_flight_time_s`) is a positive number of simulated seconds, or None for none."""
    if value is not None and not (is_number(value) and value > 0):
        raise ValueError(f"{key} must be a positive number of seconds or null; got {value!r}")


def flight_time(step: TensorDictBase, steps: int) -> float:
    """Simulated seconds flown so far: the physics clock in multirotor mode, one second a move otherwise."""
    return float(step.get("sim_time", torch.tensor(float(steps))))


def run_mission(env_factory: EnvFactory, policy: TensorDictModuleBase, *, distance: float = 100.0,
                max_decision_maps: int = 60, seed: int = 0, update: UpdateStep | None = None,
                frames_before: int = 0, frames: list | None = None, progress: bool = False,
                label: str | None = None, loop_limit: int | None = LOOP_LIMIT,
                retarget_failed: bool = RETARGET_FAILED, retarget_stalled: bool = RETARGET_STALLED,
                max_flight_time_s: float | None = None) -> MissionReport:
    """Fly one mission; `frames`, when a list, receives the camera frames for a video.

    `loop_limit`, `retarget_failed` and `retarget_stalled` are the mission's rules for a failed or stalled decision
    map (see `LOOP_LIMIT` and `RETARGET_STALLED`).
    `max_flight_time_s` is a flight budget: the mission fails (`out_of_time`) when a decision map ends past that
    much simulated flight time (multirotor: physics time; computer vision: 1 s a move), as a battery would end it.

    With `update` (pipeline/training/update_step.py, training's own learning round), each finished decision map
    goes to the replay and one mini-batch update follows, with the schedules at `frames_before` (the agent's env
    steps before the mission) plus the mission's steps. `progress` draws a bar over the decision maps (a 400 m
    multirotor mission takes minutes), named `label` (default `mission F<distance>`).
    """
    if max_decision_maps < 1:
        raise ValueError(f"max_decision_maps must be a positive int; got {max_decision_maps!r}")
    check_flight_budget("max_flight_time_s", max_flight_time_s)
    env = env_factory.with_env(random_start=False, mission_distance=float(distance), loop_limit=loop_limit,
                               retarget_failed=retarget_failed, retarget_stalled=retarget_stalled)()
    env.set_seed(seed)
    report = MissionReport(distance=float(distance))
    started = time.perf_counter()
    td = env.reset()
    report.start, report.goal = td["position"].tolist(), td["goal"].tolist()
    report.route.append(report.start)
    forest = env.base_env
    map_optimum = forest.map_optimum()
    map_steps, map_reward = 0, 0.0
    episode: list[TensorDictBase] = []
    bar = tqdm(total=max_decision_maps, desc=label or f"mission F{distance:.0f}", unit="map",
               disable=not progress, dynamic_ncols=True)
    with bar, set_exploration_type(ExplorationType.RANDOM):
        while True:
            with torch.no_grad():
                td = policy(td)
            out, td = env.step_and_maybe_reset(td)
            nxt = out["next"]
            outcome = Outcome(int(nxt["outcome"]))
            report.steps += 1
            for column, count in action_counts(out).items():  # predictions, corrections (a subset), random
                setattr(report, column, getattr(report, column) + count)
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
                bar.update(1)
                bar.set_postfix(steps=report.steps, obstacles=report.obstacles)
                report.steps_per_map.append(map_steps)
                report.optimal_steps_per_map.append(map_optimum)
                report.reached_per_map.append(bool(nxt["terminated"]))
                report.reward_per_map.append(map_reward)
                map_steps, map_reward = 0, 0.0
                if update is not None:
                    update.replay.extend(torch.stack(episode))
                    if update.ready():
                        report.updates += len(update(frames_before + report.steps)[0])
                        policy.eval()  # act without dropout (the loss switches modes for its own passes)
                episode = []
                if bool(nxt["terminated"]) and nxt["position"].tolist() == report.goal:
                    report.success = True
                    break
                if report.decision_maps >= max_decision_maps:
                    break
                if bool(nxt.get("battery", torch.ones(())) <= 0):
                    report.battery_depleted = True
                    break
                if max_flight_time_s is not None and flight_time(nxt, report.steps) >= max_flight_time_s:
                    report.out_of_time = True
                    break
                map_optimum = forest.map_optimum()  # of the decision map generated where this one ended
    report.reward = float(sum(report.reward_per_map))
    report.wall_time_s = time.perf_counter() - started
    report.sim_time_s = flight_time(nxt, report.steps)
    report.collisions = int(nxt.get("collisions", torch.zeros((), dtype=torch.int64)))
    report.path_length = path_length(report.route)
    area = forest.search_area
    report.shortest_path = shortest_path_length(forest.blocked, report.start, report.goal,
                                                (area.x0, area.y0, area.x1, area.y1))
    report.spl, report.spl_path = flight_spl(report.success, report.shortest_path, report.steps, report.path_length)
    report.truth = forest.blocked
    env.close()
    return report

