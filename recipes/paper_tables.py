"""The paper's evaluation with trained agents: one resumable job per (algorithm, seed) trains, then flies Tests
I–X in the paper's order learning online; the tables are built from whatever has finished.

    python recipes/paper_tables.py                              # quick preset: a smoke run, minutes
    python recipes/paper_tables.py preset=standard              # tuned settings, 5 algorithms x 3 seeds (hours)
    python recipes/paper_tables.py preset=standard seeds=[0] algos=[ddqn,eddqn]
    python recipes/paper_tables.py preset=paper                 # settings=paper and the paper's mission rule
    python recipes/paper_tables.py preset=standard launcher.name=ray launcher.address=auto   # a Ray cluster
    python recipes/paper_tables.py preset=standard launcher.name=submitit launcher.slurm_partition=cpu  # Slurm
    python recipes/paper_tables.py preset=standard tables_only=true                          # tables now
    python recipes/paper_tables.py preset=standard archive=docs/protocol/standard    # results kept in the repo

The same command run again skips finished jobs and tests and continues killed ones. Writes
runs/paper_tables-<preset>/ (protocol.json, <algo>-<seed>/ with sequence/NN-<test>/, jobs/, tables/).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from pipeline.cli.command_line import end_process, exit_status, run_recipe  # noqa: E402
from pipeline.cli.tables_recipe import (  # noqa: E402
    plan_protocol,
    print_status,
    print_tables,
    run_protocol,
    tables_settings,
)

CONFIG_DIR = Path(__file__).resolve().parent / "config"


@hydra.main(config_path="config", config_name="paper_tables", version_base="1.3")
def main(cfg: DictConfig) -> None:
    started = time.perf_counter()
    try:
        protocol = plan_protocol(tables_settings(cfg))  # every value typed and checked; nothing written
    except ValueError as err:
        end_process(exit_status(err))
    if not protocol.tables_only:
        statuses = run_protocol(protocol)
        print_status(statuses)
    print_tables(protocol.root, started, protocol.archive, [job.name for job in protocol.jobs()])


if __name__ == "__main__":
    run_recipe(main, CONFIG_DIR, "paper_tables")
