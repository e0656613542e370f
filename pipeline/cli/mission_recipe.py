"""What recipes/mission.py does once hydra has composed its config: load, fly (learning online), report, save."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from envs.checks import check_int
from envs.config import MODES
from envs.navigation import ROUTE_MEMORIES
from pipeline.evaluation.mission import MissionReport, MissionSpec, mission_spec
from pipeline.evaluation.protocol import fly, write_report
from pipeline.training.agent import Agent, load_agent
from pipeline.training.config_check import check_config
from pipeline.training.run_dir import RunDirectory

MISSION_KEYS = {"checkpoint": str, "mission": str, "mode": str, "seed": int, "learn": bool, "correction": bool,
                "max_decision_maps": int, "max_steps": int | None, "loop_limit": int | None,
                "retarget_failed": bool, "route_memory": str | None, "video": bool, "out": str | None,
                "progress": bool}  # recipes/config/mission.yaml


def check_mission_config(cfg: DictConfig) -> None:
    """Every value of recipes/config/mission.yaml, before the checkpoint is read."""
    check_config(cfg, MISSION_KEYS, required={"checkpoint": "runs/<run>"})
    if cfg.mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}; got {cfg.mode!r}")
    check_int("max_decision_maps", cfg.max_decision_maps, 1)
    check_int("max_steps", cfg.max_steps, 1, nullable=True)
    check_int("loop_limit", cfg.loop_limit, 1, nullable=True)
    if cfg.route_memory is not None and cfg.route_memory not in ROUTE_MEMORIES:
        raise ValueError(f"route_memory must be null or one of {', '.join(ROUTE_MEMORIES)}; got {cfg.route_memory!r}")
    mission_spec(str(cfg.mission))


@dataclass
class MissionJob:
    """A checked mission config with what it needs: the agent, and its mission directory (locked, still empty)."""

    spec: MissionSpec
    agent: Agent
    out: Path
    directory: RunDirectory


def prepare_mission(cfg: DictConfig) -> MissionJob:
    """Check the config, load the agent and lock the mission directory; a ValueError of one line otherwise."""
    check_mission_config(cfg)
    spec = mission_spec(str(cfg.mission))
    run, agent = load_agent(cfg.checkpoint)
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(cfg.out) if cfg.out else run.path / "missions" / f"{spec.name}-{stamp}"
    mission_dir = RunDirectory.create("", "", 0, explicit=str(out), key="out")  # this process's, locked
    return MissionJob(spec, agent, out, mission_dir)


def fly_mission(cfg: DictConfig, job: MissionJob) -> MissionReport:
    """Fly the mission (learning in flight when `cfg.learn`), write its directory and print the table row."""
    spec, agent, out = job.spec, job.agent, job.out
    try:
        frames: list | None = [] if cfg.video else None
        report = fly(agent, spec, mode=str(cfg.mode), seed=int(cfg.seed), learn=bool(cfg.learn),
                     correction=bool(cfg.correction), max_decision_maps=int(cfg.max_decision_maps),
                     max_steps=cfg.max_steps, loop_limit=cfg.loop_limit,
                     retarget_failed=bool(cfg.retarget_failed), route_memory=cfg.route_memory, frames=frames,
                     progress=bool(cfg.progress))
        write_report(report, spec, agent, out, frames)
    except BaseException:
        job.directory.release()
        job.directory.discard_if_unused()
        raise
    job.directory.release()
    print(f"mission {spec.name} ({agent.algo}, {cfg.mode}): {'success' if report.success else 'failed'}; "
          f"{report.decision_maps} decision maps, {report.steps} steps, sim time {report.sim_time_s:.0f} s, "
          f"wall {report.wall_time_s:.0f} s")
    print((out / "mission_row.md").read_text(), end="")
    print(f"mission directory: {out}")
    return report
