"""What the protocol's tests share: a tiny job (grid-only, 96 frames, two short computer-vision missions) and the
tables recipe run in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from pipeline.evaluation.jobs import MissionRules, ProtocolJob

REPO = Path(__file__).resolve().parents[1]
# Grid-only (no rendering), 96 frames of training, two computer-vision missions of at most 2 decision maps.
TINY = ("env.render=false", "algo.image_branch=false", "train.max_frames=96", "train.min_frames=0",
        "train.warmup_frames=32", "train.checkpoint_every=1", "evaluation.episodes=0", "logger=none")
RULES = MissionRules(mode="computer_vision", max_decision_maps=2, max_steps=20)


def tiny_job(root: Path, algo: str = "ddqn", seed: int = 0, tests=("F100", "P100"), extra=()) -> ProtocolJob:
    return ProtocolJob(str(root), algo, seed, (*TINY, *extra), tuple(tests), RULES)


def files_of(job: ProtocolJob) -> dict[str, bytes]:
    return {str(p.relative_to(job.run_dir)): p.read_bytes() for p in sorted(job.run_dir.rglob("mission.json"))}


def paper_tables(*overrides: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "recipes" / "paper_tables.py"), *overrides],
                          capture_output=True, text=True, timeout=300, env=dict(os.environ, MPLBACKEND="Agg"))


def error_lines(proc: subprocess.CompletedProcess) -> list[str]:
    return [line for line in proc.stderr.splitlines() if line.startswith("error:")]
