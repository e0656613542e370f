"""What recipes/paper_tables.py does: for each algorithm and seed, train, then Tests I–X; then the tables."""

from __future__ import annotations

import datetime as dt
import time
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from modules import check_algo
from pipeline.evaluation.mission import mission_spec
from pipeline.evaluation.protocol import run_sequence
from pipeline.evaluation.reports import build_tables
from pipeline.training.agent import load_agent


@dataclass(frozen=True)
class TableRun:
    """One training run of the tables: an algorithm, a seed, its run directory and the main recipe's overrides."""

    algo: str
    seed: int
    run_dir: Path
    overrides: list[str]


@dataclass(frozen=True)
class TablesPlan:
    """The checked config: where everything goes, the tests to fly and the training runs (none: tables only)."""

    root: Path
    tests: list[str]
    runs: list[TableRun]


def plan_paper_tables(cfg: DictConfig) -> TablesPlan:
    """The runs `cfg` asks for, every algorithm and test name checked first (a ValueError of one line)."""
    preset = cfg.preset
    algos = [check_algo(str(a)) for a in cfg.algos]
    tests = [mission_spec(str(t)).name for t in cfg.tests]
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    root = Path(cfg.root) if cfg.root else Path("runs") / f"paper_tables-{preset.name}-{stamp}"
    runs = []
    if not cfg.tables_only:
        for seed in preset.seeds:
            for algo in algos:
                run_dir = root / f"{algo}-{seed}"
                overrides = [f"algo={algo}", f"seed={seed}", f"run.dir={run_dir}",
                             f"run.progress={str(bool(cfg.progress)).lower()}", "evaluation.video=false",
                             "evaluation.max_decision_maps=1", *preset.train_overrides]
                runs.append(TableRun(algo, int(seed), run_dir, overrides))
    return TablesPlan(root, tests, runs)


def fly_tests(cfg: DictConfig, plan: TablesPlan, run: TableRun, trained_s: float) -> None:
    """Tests I–X with the agent `run` trained, learning online from one to the next (evaluation/protocol.py)."""
    preset = cfg.preset
    _, agent = load_agent(run.run_dir)
    print(f"[{run.algo} seed {run.seed}] trained in {trained_s:.0f} s; flying Tests I–X", flush=True)
    run_sequence(agent, run.run_dir / "sequence", tests=plan.tests, mode=str(preset.mode), seed=run.seed,
                 max_decision_maps=int(preset.max_decision_maps), max_steps=preset.max_steps,
                 bars=bool(cfg.progress), progress=lambda name, r, a=run.algo: print(
                     f"  {a} {name}: {'success' if r.success else 'failed'}, {r.decision_maps} "
                     f"maps, {r.steps} steps, sim {r.sim_time_s:.0f} s, wall {r.wall_time_s:.0f} s",
                     flush=True))


def print_tables(root: Path, started: float) -> None:
    """Build every table the runs under `root` allow (pipeline/evaluation/reports.py) and print them."""
    written = build_tables(root)
    print(f"tables in {root / 'tables'} ({len(written)} files) after {time.perf_counter() - started:.0f} s:")
    for path in written:
        print(path.read_text())
