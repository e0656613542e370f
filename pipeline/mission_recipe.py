"""What recipes/mission.py does once hydra has composed its config: load, fly (learning online), report, save."""

from __future__ import annotations

import csv
import datetime as dt
import json
import sys
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from envs.config import MODES
from modules import make_policy
from pipeline.agent import Agent, load_agent
from pipeline.config_check import check_config
from pipeline.mission import MissionReport, MissionSpec, mission_spec, run_mission
from pipeline.plots import route_map, write_gif
from pipeline.run_dir import RunDirectory


def fly(agent: Agent, spec: MissionSpec, *, mode: str = "multirotor", seed: int = 0, learn: bool = True,
        correction: bool = True, max_decision_maps: int = 400, max_steps: int | None = None,
        frames: list | None = None, progress: bool = False) -> MissionReport:
    """One mission of `spec` with `agent`, which keeps learning when `learn` (its learner and replay change)."""
    changes = {"mode": mode, "domain": spec.domain}
    if max_steps is not None:
        changes["max_steps"] = int(max_steps)
    factory = agent.env_factory.with_env(weather=spec.weather, **changes)
    policy = make_policy(agent.q_net, epsilon=agent.learner_cfg.epsilon_mission, correction=correction,
                         greedy_masked=agent.learner_cfg.greedy_masked, action_spec=agent.action_spec)
    torch.manual_seed(seed)
    return run_mission(factory, policy, distance=spec.distance, max_decision_maps=max_decision_maps, seed=seed,
                       learner=agent.learner if learn else None, replay=agent.replay if learn else None,
                       sequence_length=agent.sequence_length, frames=frames, progress=progress,
                       label=f"mission {spec.name}")


def write_report(report: MissionReport, spec: MissionSpec, agent: Agent, out: Path, frames: list | None,
                 save_checkpoint: bool = True) -> None:
    """mission.json, mission_row.{md,csv}, mission_route.png, mission.gif, config.yaml and the updated checkpoint."""
    out.mkdir(parents=True, exist_ok=True)
    row = {"mission": spec.name, "method": agent.algo, **report.row()}
    (out / "mission.json").write_text(json.dumps({"mission": spec.name, "algo": agent.algo, **report.to_dict()},
                                                 indent=2) + "\n")
    with open(out / "mission_row.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(row))
        writer.writeheader()
        writer.writerow(row)
    header = "| " + " | ".join(row) + " |\n|" + "---|" * len(row) + "\n"
    (out / "mission_row.md").write_text(header + "| " + " | ".join(str(v) for v in row.values()) + " |\n")
    route_map(report, report.truth, out / "mission_route.png", title=f"{spec.name} ({agent.algo})")
    if frames:
        write_gif(frames[:900], out / "mission.gif")
    (out / "config.yaml").write_text(OmegaConf.to_yaml(agent.cfg, resolve=True))
    if save_checkpoint:
        agent.checkpoint(out / "checkpoint").save()


MISSION_KEYS = {"checkpoint": str, "mission": str, "mode": str, "seed": int, "learn": bool, "correction": bool,
                "max_decision_maps": int, "max_steps": int | None, "video": bool, "out": str | None,
                "progress": bool}  # recipes/config/mission.yaml


def check_mission_config(cfg: DictConfig) -> None:
    """Every value of recipes/config/mission.yaml, before the checkpoint is read."""
    check_config(cfg, MISSION_KEYS, required={"checkpoint": "runs/<run>"})
    if cfg.mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}; got {cfg.mode!r}")
    if cfg.max_decision_maps < 1:
        raise ValueError(f"max_decision_maps must be an int >= 1; got {cfg.max_decision_maps!r}")
    if cfg.max_steps is not None and cfg.max_steps < 1:
        raise ValueError(f"max_steps must be null or an int >= 1; got {cfg.max_steps!r}")
    mission_spec(str(cfg.mission))


def run_mission_recipe(cfg: DictConfig) -> int:
    try:
        check_mission_config(cfg)
        spec = mission_spec(str(cfg.mission))
        run, agent = load_agent(cfg.checkpoint)
        stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        out = Path(cfg.out) if cfg.out else run.path / "missions" / f"{spec.name}-{stamp}"
        mission_dir = RunDirectory.create("", "", 0, explicit=str(out), key="out")  # this process's, locked
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    try:
        frames: list | None = [] if cfg.video else None
        report = fly(agent, spec, mode=str(cfg.mode), seed=int(cfg.seed), learn=bool(cfg.learn),
                     correction=bool(cfg.correction), max_decision_maps=int(cfg.max_decision_maps),
                     max_steps=cfg.max_steps, frames=frames, progress=bool(cfg.progress))
        write_report(report, spec, agent, out, frames)
    except BaseException:
        mission_dir.release()
        mission_dir.discard_if_unused()
        raise
    mission_dir.release()
    print(f"mission {spec.name} ({agent.algo}, {cfg.mode}): {'success' if report.success else 'failed'}; "
          f"{report.decision_maps} decision maps, {report.steps} steps, sim time {report.sim_time_s:.0f} s, "
          f"wall {report.wall_time_s:.0f} s")
    print((out / "mission_row.md").read_text(), end="")
    print(f"mission directory: {out}")
    return 0
