"""The main job: DDQN* in computer-vision mode on the default forest past 50 consecutive successful decision maps
(to at least `train.min_frames`, or 1 500 episodes), a greedy evaluation on an unseen forest, then one F100-style
mission. The file keeps the paper's name; DDQN* is the default because EDDQN's target (Eq. eddqn) does not learn
to navigate (docs/results.md). Every other algorithm is `algo=<name>`.

    python recipes/eddqn_forest.py                              # DDQN*, the embedded defaults
    python recipes/eddqn_forest.py algo=eddqn settings=paper    # the paper's EDDQN as written
    python recipes/eddqn_forest.py algo=dqn env.seed=3          # DQN* on another forest
    python recipes/eddqn_forest.py collector=multi_sync collector.workers=2 logger=csv
    python recipes/eddqn_forest.py resume=runs/<date>-ddqn-0    # continue a killed run
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from pipeline.cli.command_line import RUN_ERRORS, end_process, exit_status, run_recipe  # noqa: E402
from pipeline.training.run_config import main_config  # noqa: E402

CONFIG_DIR = Path(__file__).resolve().parent / "config"


@hydra.main(config_path="config", config_name="eddqn_forest", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        config = main_config(cfg)  # typed and range-checked here, so that a bad value is refused before torch loads
        from pipeline.cli.recipe import report_training, start_training

        t = start_training(config)  # train to the criterion (or a cap); summary.json, checkpoint/
    except RUN_ERRORS as err:  # one line: exit 2 for a bad config, 3 when the run stopped (a worker, a NaN)
        end_process(exit_status(err))
    try:
        report_training(t)  # curves, the evaluation mission, the summary lines
    finally:
        t.close()


if __name__ == "__main__":
    run_recipe(main, CONFIG_DIR, "eddqn_forest")
