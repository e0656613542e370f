"""One test of the paper's evaluation protocol (Tables test_sequence and visibility) flown by a trained agent that
keeps learning online, as the paper's models do through Tests I–X: `fly` is the mission, `write_report` its
mission directory. The sequence itself, resumable test by test, is pipeline/evaluation/jobs.py;
recipes/mission.py flies one test on its own.

The tables are built from the mission directories afterwards (pipeline/evaluation/reports.py), never from live
objects.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import torch

from modules import make_policy
from pipeline.evaluation.mission import (
    LOOP_LIMIT,
    RETARGET_FAILED,
    RETARGET_STALLED,
    MissionReport,
    MissionSpec,
    run_mission,
)
from pipeline.evaluation.plots import route_map, write_gif
from pipeline.training.agent import MODEL_DIR, Agent
from pipeline.training.checkpoint import TrainCheckpoint
from pipeline.training.run_config import to_yaml
from pipeline.training.run_dir import atomic_write


def fly(agent: Agent, spec: MissionSpec, *, mode: str = "multirotor", seed: int = 0, learn: bool = True,
        correction: bool = True, max_decision_maps: int = 400, max_steps: int | None = None,
        loop_limit: int | None = LOOP_LIMIT, retarget_failed: bool = RETARGET_FAILED,
        retarget_stalled: bool = RETARGET_STALLED, epsilon: float | None = None,
        route_memory: str | None = None, frames: list | None = None, progress: bool = False,
        max_flight_time_s: float | None = None) -> MissionReport:
    """One mission of `spec` with `agent`, which keeps learning when `learn` (its learner and replay change).

    `max_steps`, `loop_limit`, `retarget_failed` and `retarget_stalled` end and follow a failed or stalled decision
    map (see `run_mission`);
    `epsilon` overrides the agent's `learner.epsilon_mission` (the paper's 0.05), `route_memory` its
    `env.route_memory` (which route m̂ shows: envs.navigation); None keeps the run's. `max_flight_time_s`: the
    flight budget (see `run_mission`)."""
    changes = {"mode": mode, "domain": spec.domain}
    if max_steps is not None:
        changes["max_steps"] = int(max_steps)
    if route_memory is not None:
        changes["route_memory"] = str(route_memory)
    factory = agent.env_factory.with_env(weather=spec.weather, **changes)
    epsilon = agent.learner_cfg.epsilon_mission if epsilon is None else float(epsilon)
    policy = make_policy(agent.q_net, epsilon=epsilon, correction=correction,
                         greedy_masked=agent.learner_cfg.greedy_masked, action_spec=agent.action_spec)
    torch.manual_seed(seed)
    update = agent.update_step() if learn else None
    report = run_mission(factory, policy, distance=spec.distance, max_decision_maps=max_decision_maps, seed=seed,
                         update=update, frames_before=agent.frames, frames=frames, progress=progress,
                         label=f"mission {spec.name}", loop_limit=loop_limit, retarget_failed=retarget_failed,
                         retarget_stalled=retarget_stalled,
                         max_flight_time_s=max_flight_time_s)
    report.greedy_masked = agent.learner_cfg.greedy_masked
    if learn:
        agent.frames += report.steps
    return report


def write_mission_json(path: Path, report: MissionReport, mission: str, algo: str,
                       agent_frames: int | None = None) -> None:
    """mission.json, one schema wherever a mission is flown (a test of the sequence, recipes/mission.py, the
    training recipe's evaluation mission): the mission's name, the algorithm, the env steps the agent has learned
    from by the mission's end (`agent_frames`: the schedules' clock, read back by `load_agent`), then
    `MissionReport.to_dict()`. Written atomically: a mission directory with mission.json holds a finished mission."""
    head = {"mission": mission, "algo": algo, **({} if agent_frames is None else {"agent_frames": agent_frames})}
    atomic_write(Path(path), json.dumps({**head, **report.to_dict()}, indent=2) + "\n")


def write_report(report: MissionReport, spec: MissionSpec, agent: Agent, out: Path, frames: list | None,
                 save_checkpoint: bool = True, model: bool = False) -> None:
    """checkpoint/ (weights and replay: what the next mission continues from), with `model` model/ (the weights
    alone, sealed the same way), mission_row.{md,csv}, mission_route.png, mission.gif, config.yaml, and last
    mission.json, the mark that the mission's directory is complete."""
    out.mkdir(parents=True, exist_ok=True)
    if save_checkpoint:
        agent.checkpoint(out / "checkpoint").save()
    if model:
        TrainCheckpoint(out / MODEL_DIR, agent.algo, loss=agent.learner.loss, optimizer=agent.learner.optimizer).save()
    row = {"mission": spec.name, "method": agent.algo, **report.row()}
    with open(out / "mission_row.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(row))
        writer.writeheader()
        writer.writerow(row)
    header = "| " + " | ".join(row) + " |\n|" + "---|" * len(row) + "\n"
    (out / "mission_row.md").write_text(header + "| " + " | ".join(str(v) for v in row.values()) + " |\n")
    route_map(report, report.truth, out / "mission_route.png", title=f"{spec.name} ({agent.algo})")
    if frames:
        write_gif(frames[:900], out / "mission.gif")
    (out / "config.yaml").write_text(to_yaml(agent.config))
    write_mission_json(out / "mission.json", report, spec.name, agent.algo, agent.frames)
