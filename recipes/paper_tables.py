"""The paper's tables and figures: train each algorithm, fly Tests I–X learning online, tabulate over seeds.

    python recipes/paper_tables.py                       # quick preset: minutes, one seed
    python recipes/paper_tables.py preset=full           # the paper's protocol, five seeds (hours)
    python recipes/paper_tables.py tables_only=true root=runs/paper_tables-full-<date>   # re-tabulate

Writes <root>/<algo>-<seed>/ (training run + sequence/NN-<test>/ missions) and <root>/tables/ (Markdown and
CSV tables in the paper's layout, comparison.md against the paper's numbers, routes_<test>.png).
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from pipeline.cli import check_command_line  # noqa: E402
from pipeline.tables_recipe import run_paper_tables  # noqa: E402


@hydra.main(config_path="config", config_name="paper_tables", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_paper_tables(cfg)


if __name__ == "__main__":
    check_command_line("paper_tables")  # hydra's own refusals as one line, exit 2
    main()
