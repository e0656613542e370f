"""The paper's tables and figures: train each algorithm, fly Tests I–X learning online, tabulate over seeds.

    python recipes/paper_tables.py                       # quick preset: minutes, one seed
    python recipes/paper_tables.py preset=full           # the paper's protocol, five seeds (hours)
    python recipes/paper_tables.py tables_only=true root=runs/paper_tables-full-<date>   # re-tabulate

Writes <root>/<algo>-<seed>/ (training run + sequence/NN-<test>/ missions) and <root>/tables/ (Markdown and
CSV tables in the paper's layout, comparison.md against the paper's numbers, routes_<test>.png).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import hydra
from hydra import compose
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from pipeline.cli.command_line import check_command_line, end_process, exit_status  # noqa: E402
from pipeline.cli.tables_recipe import fly_tests, plan_paper_tables, print_tables  # noqa: E402
from pipeline.training.train import train  # noqa: E402

CONFIG_DIR = Path(__file__).resolve().parent / "config"


@hydra.main(config_path="config", config_name="paper_tables", version_base="1.3")
def main(cfg: DictConfig) -> None:
    started = time.perf_counter()
    try:
        plan = plan_paper_tables(cfg)  # algorithms and tests checked; one training run per seed and algorithm
    except ValueError as err:
        end_process(exit_status(err))
    for run in plan.runs:  # none with tables_only=true
        t0 = time.perf_counter()
        try:  # the main recipe's config, from the same search path as this one
            t = train(compose("eddqn_forest", overrides=run.overrides))
        except ValueError as err:  # a bad preset override or a run directory in use: one line, exit 2
            end_process(exit_status(err))
        try:
            fly_tests(cfg, plan, run, time.perf_counter() - t0)
        finally:
            t.close()
    print_tables(plan.root, started)


if __name__ == "__main__":
    try:
        check_command_line(CONFIG_DIR, "paper_tables")  # hydra's own refusals as one line, exit 2
    except ValueError as err:
        end_process(exit_status(err))
    main()
