"""The main job: EDDQN in computer-vision mode on the default forest until 50 consecutive successful decision maps
(or 1 500 episodes), then one F100-style evaluation mission. Every other algorithm is `algo=<name>`.

    python recipes/eddqn_forest.py                              # the paper's EDDQN, embedded defaults
    python recipes/eddqn_forest.py algo=ddqn env.seed=3         # DDQN* on another forest
    python recipes/eddqn_forest.py collector=multi_sync collector.workers=2 logger=csv
    python recipes/eddqn_forest.py resume=runs/<date>-eddqn-0   # continue a killed run
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from pipeline.cli import check_command_line  # noqa: E402
from pipeline.recipe import run_training_recipe  # noqa: E402


@hydra.main(config_path="config", config_name="eddqn_forest", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_training_recipe(cfg)


if __name__ == "__main__":
    check_command_line("eddqn_forest")  # hydra's own refusals as one line, exit 2
    main()
