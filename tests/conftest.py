"""Fixtures shared by several test modules, and how the suite shares the machine's cores.

README's test command runs the modules on two pytest-xdist workers (`-n 2 --dist loadfile`: a module's tests and
its module fixtures stay on one worker). Each worker then runs torch on one thread, and so do the processes it
starts: two workers of two threads each on two cores make torch's OpenMP barriers wait for descheduled threads
(5-10x slower, docs/results.md). Modules go out longest first (the learning test, the longest by far, starts at
once on one worker), so that no long module is left running alone at the end; xdist would otherwise reorder them by
their number of tests, which put the one-test learning module last.
"""

import os
from pathlib import Path

import pytest
import torch

from envs import ForestEnv

# Longest first (learning ~360 s on one worker of `-n 2` on 2 cores; collectors, faults, pipeline 150-280 s each
# in a serial run; the protocol's modules and the mission 30-120 s); the rest follow in their own order.
LONGEST_MODULES = ("test_learning.py", "test_collectors.py", "test_faults.py", "test_pipeline.py",
                   "test_protocol_jobs.py", "test_protocol_launchers.py", "test_protocol_archive.py",
                   "test_policy_trace.py", "test_mission.py")


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False  # keep the order below (pytest-xdist >= 3.6 sorts by test count)
    if os.environ.get("PYTEST_XDIST_WORKER"):
        torch.set_num_threads(1)
        os.environ["OMP_NUM_THREADS"] = "1"  # the collectors' worker processes, subprocess tests


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest keep their order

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
    from pipeline.training.run_config import compose_main
    from pipeline.training.train import train

    run_dir = tmp_path_factory.mktemp("trained") / "run"
    train(compose_main([*TINY_TRAINING, f"run.dir={run_dir}"])).close()  # the lock: other processes may use it now
    return run_dir
