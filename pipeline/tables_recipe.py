"""What recipes/paper_tables.py does: for each algorithm and seed, train, then Tests I–X; then the tables."""

from __future__ import annotations

import datetime as dt
import sys
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig

from modules import check_algo
from pipeline.agent import load_agent
from pipeline.mission import mission_spec
from pipeline.protocol import run_sequence
from pipeline.reports import build_tables
from pipeline.train import train

CONFIG_DIR = Path(__file__).resolve().parents[1] / "recipes" / "config"


def compose_training(overrides: list[str]) -> DictConfig:
    """The main recipe's config with `overrides`, inside a running hydra app (same search path) or not."""
    if GlobalHydra.instance().is_initialized():
        return compose("eddqn_forest", overrides=overrides)
    with initialize_config_dir(str(CONFIG_DIR), version_base="1.3"):
        return compose("eddqn_forest", overrides=overrides)


def run_paper_tables(cfg: DictConfig) -> int:
    preset = cfg.preset
    try:
        algos = [check_algo(str(a)) for a in cfg.algos]
        tests = [mission_spec(str(t)).name for t in cfg.tests]
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    root = Path(cfg.root) if cfg.root else Path("runs") / f"paper_tables-{preset.name}-{stamp}"
    started = time.perf_counter()
    if not cfg.tables_only:
        for seed in preset.seeds:
            for algo in algos:
                run_dir = root / f"{algo}-{seed}"
                overrides = [f"algo={algo}", f"seed={seed}", f"run.dir={run_dir}",
                             f"run.progress={str(bool(cfg.progress)).lower()}", "evaluation.video=false",
                             "evaluation.max_decision_maps=1", *preset.train_overrides]
                t0 = time.perf_counter()
                try:
                    t = train(compose_training(overrides))
                except ValueError as err:  # a bad preset override or a run directory in use: one line
                    print(f"error: {err}", file=sys.stderr)
                    sys.exit(2)
                try:
                    _, agent = load_agent(run_dir)
                    print(f"[{algo} seed {seed}] trained in {time.perf_counter() - t0:.0f} s; flying Tests I–X",
                          flush=True)
                    run_sequence(agent, run_dir / "sequence", tests=tests, mode=str(preset.mode), seed=int(seed),
                                 max_decision_maps=int(preset.max_decision_maps), max_steps=preset.max_steps,
                                 bars=bool(cfg.progress), progress=lambda name, r, a=algo: print(
                                     f"  {a} {name}: {'success' if r.success else 'failed'}, {r.decision_maps} "
                                     f"maps, {r.steps} steps, sim {r.sim_time_s:.0f} s, wall {r.wall_time_s:.0f} s",
                                     flush=True))
                finally:
                    t.close()
    written = build_tables(root)
    print(f"tables in {root / 'tables'} ({len(written)} files) after {time.perf_counter() - started:.0f} s:")
    for path in written:
        print(path.read_text())
    return 0
