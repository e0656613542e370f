"""A non-editable install (`pip install .`) runs every recipe: the hydra config tree is package data of `recipes`,
and nothing looks for files beside a checkout. The install goes into a temporary target (no dependencies: those
of the running interpreter serve), and the recipes run from outside the repository."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECIPES = ("eddqn_forest", "mission", "paper_tables", "q_value_decay", "trace_policy")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("site")
    build = tmp_path_factory.mktemp("src")
    # a copy of the sources, so that the build's own files (build/, *.egg-info) stay out of the checkout
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.split()
    for name in files:
        if (ROOT / name).is_file():
            (build / name).parent.mkdir(parents=True, exist_ok=True)
            (build / name).write_bytes((ROOT / name).read_bytes())
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                           "--target", str(target), str(build)], capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        pytest.skip(f"pip could not build the package here: {proc.stderr[-500:]}")
    return target


def run_installed(target: Path, cwd: Path, recipe: str, *overrides: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(target), MPLBACKEND="Agg", WANDB_MODE="offline", OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", f"recipes.{recipe}", *overrides], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_installed_package_holds_every_recipe_and_its_config(installed):
    for recipe in RECIPES:
        assert (installed / "recipes" / f"{recipe}.py").is_file()
        assert (installed / "recipes" / "config" / f"{recipe}.yaml").is_file()
    assert (installed / "recipes" / "config" / "algo" / "ddqn.yaml").is_file()


COMPOSE_EACH = """
import importlib, os, sys
from hydra import compose, initialize_config_dir
for name in sys.argv[1:]:
    recipe = importlib.import_module(f"recipes.{name}")  # its imports, from the installed packages
    assert recipe.CONFIG_DIR.is_relative_to(os.environ["PYTHONPATH"]), recipe.CONFIG_DIR
    with initialize_config_dir(str(recipe.CONFIG_DIR), version_base="1.3"):
        print(name, sorted(compose(name)))
"""


def test_every_installed_recipe_imports_and_composes_its_config_outside_the_checkout(installed, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(installed), OMP_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", COMPOSE_EACH, *RECIPES], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert [line.split()[0] for line in proc.stdout.splitlines()] == list(RECIPES)


def test_the_installed_main_recipe_trains_and_refuses_bad_values_in_one_line(installed, tmp_path):
    proc = run_installed(installed, tmp_path, "eddqn_forest", "train.max_frames=32", "env.render=false",
                         "algo.image_branch=false", "evaluation.episodes=0", "evaluation.video=false",
                         "evaluation.max_decision_maps=1", "env.mission_distance=30", "env.max_steps=8",
                         "logger=none", "run.progress=false", f"run.dir={tmp_path / 'run'}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / "run" / "metrics.csv").is_file() and (tmp_path / "run" / "mission.json").is_file()
    bad = run_installed(installed, tmp_path, "eddqn_forest", "algo=rainbow")
    assert bad.returncode == 2
    assert [line for line in bad.stderr.splitlines() if line.startswith("error:")] == [
        "error: algo=rainbow is not an option of algo; allowed: ddqn, dqn, drqn100, drqn1000, eddqn"]
