"""A mission from a trained model (sections "Navigability within the Forest" and "Learning Setting", second phase).

    python recipes/mission.py checkpoint=runs/<date>-eddqn-0 mission=F100
    python recipes/mission.py checkpoint=runs/<date>-eddqn-0 mission=F400 mode=computer_vision

Writes a mission directory with mission.json (the paper's table row and more), mission_row.md / .csv,
mission_route.png (the route over the map, obstacles met in red), mission.gif and checkpoint/ (the model after
learning in flight), plus config.yaml, so the directory can seed the next mission. With `learn=false` the flight is
frozen: the networks alone are read (from a protocol test's `model/` too) and no checkpoint is written.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from pipeline.cli.command_line import end_process, exit_status, run_recipe  # noqa: E402
from pipeline.cli.mission_recipe import check_mission_config, fly_mission, prepare_mission  # noqa: E402

CONFIG_DIR = Path(__file__).resolve().parent / "config"


@hydra.main(config_path="config", config_name="mission", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        settings = check_mission_config(cfg)  # every value typed and checked
        job = prepare_mission(settings)  # the agent loaded, the mission directory locked
    except ValueError as err:  # a bad value, a damaged checkpoint, a directory in use: one line, exit 2
        end_process(exit_status(err))
    fly_mission(settings, job)


if __name__ == "__main__":
    run_recipe(main, CONFIG_DIR, "mission")
