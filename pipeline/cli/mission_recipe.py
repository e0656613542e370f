"""What recipes/mission.py does once hydra has composed its config: load, fly (learning online), report, save."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from pipeline.cli.schemas import MissionSettings
from pipeline.evaluation.mission import MissionReport, MissionSpec, mission_spec
from pipeline.evaluation.protocol import fly, write_report
from pipeline.training.agent import AGENT_COMPONENTS, Agent, load_agent
from pipeline.training.config_schema import typed
from pipeline.training.run_dir import RunDirectory


def check_mission_config(cfg: DictConfig) -> MissionSettings:
    """recipes/config/mission.yaml, composed, as its typed record, before the checkpoint is read."""
    return typed(MissionSettings, cfg, required={"checkpoint": "runs/<run>"})


@dataclass
class MissionJob:
    """A checked mission config with what it needs: the agent, and its mission directory (locked, still empty)."""

    spec: MissionSpec
    agent: Agent
    out: Path
    directory: RunDirectory


def prepare_mission(cfg: MissionSettings) -> MissionJob:
    """Load the agent and lock the mission directory; a ValueError of one line otherwise."""
    spec = mission_spec(cfg.mission)
    # A frozen flight needs the networks alone (an image run's replay is about a gigabyte).
    run, agent = load_agent(cfg.checkpoint, AGENT_COMPONENTS if cfg.learn else ("loss",))
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(cfg.out) if cfg.out else run.path / "missions" / f"{spec.name}-{stamp}"
    mission_dir = RunDirectory.create("", "", 0, explicit=str(out), key="out")  # this process's, locked
    return MissionJob(spec, agent, out, mission_dir)


def fly_mission(cfg: MissionSettings, job: MissionJob) -> MissionReport:
    """Fly the mission (learning in flight when `cfg.learn`), write its directory and print the table row."""
    spec, agent, out = job.spec, job.agent, job.out
    try:
        frames: list | None = [] if cfg.video else None
        report = fly(agent, spec, mode=cfg.mode, seed=cfg.seed, learn=cfg.learn, correction=cfg.correction,
                     max_decision_maps=cfg.max_decision_maps, max_steps=cfg.max_steps, loop_limit=cfg.loop_limit,
                     retarget_failed=cfg.retarget_failed, retarget_stalled=cfg.retarget_stalled,
                     route_memory=cfg.route_memory, frames=frames,
                     progress=cfg.progress, max_flight_time_s=cfg.max_flight_time_s)
        write_report(report, spec, agent, out, frames, save_checkpoint=cfg.learn)  # frozen: nothing new to save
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
