"""Fixtures shared by several test modules."""

from pathlib import Path

import pytest

from envs import ForestEnv

ROOT = Path(__file__).resolve().parents[1]
SMALL_FOREST = dict(mission_distance=30.0, view_distance=15.0)  # a 30 m mission: fast to build, still a real world
# The main recipe cut down to a few seconds: 32 frames, one update per batch, 8-step decision maps.
TINY_TRAINING = ["env.mission_distance=30", "env.view_distance=10", "env.max_steps=8",
                 "collector.frames_per_batch=16", "train.updates_per_batch=1", "train.warmup_frames=16",
                 "train.max_frames=32", "logger=none", "evaluation.max_decision_maps=1", "evaluation.video=false",
                 "evaluation.episodes=2",
                 "run.progress=false"]


@pytest.fixture(scope="module")
def env():
    """One small forest env per test module (building the world and its tiles is the slow part)."""
    e = ForestEnv(**SMALL_FOREST)
    yield e
    e.close()


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory) -> Path:
    """A run directory of the main recipe after a tiny training (config.yaml, checkpoint/, metrics)."""
    from hydra import compose, initialize_config_dir

    from pipeline.training.train import train

    run_dir = tmp_path_factory.mktemp("trained") / "run"
    with initialize_config_dir(str(ROOT / "recipes" / "config"), version_base="1.3"):
        cfg = compose("eddqn_forest", overrides=[*TINY_TRAINING, f"run.dir={run_dir}"])
    train(cfg).close()  # the run directory's lock: other processes may use it now
    return run_dir
