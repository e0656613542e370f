"""The main recipe end to end in a subprocess with tiny settings (as TorchRL's and CleanRL's own tests do), resume
after SIGKILL, determinism, and bad input at start."""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RECIPE = ROOT / "recipes" / "eddqn_forest.py"
# Small world and short decision maps so that episodes end often; a couple of updates per batch.
TINY = ["env.mission_distance=30", "env.view_distance=10", "env.max_steps=8", "collector.frames_per_batch=16",
        "train.updates_per_batch=1", "train.warmup_frames=32", "evaluation.max_decision_maps=2",
        "evaluation.video=false", "evaluation.episodes=5", "run.progress=false"]

# For tests of the run's bookkeeping (summary, checkpoint format), not of what the agent sees: rendering the frames
# and the image branch took most of their time.
# A grid-only learner: without the plan prior, whose default (no correction) leaves the Q-loss nothing to train.
GRID_ONLY = ("env.render=false", "algo.image_branch=false", "algo.plan_prior=false")


def run_recipe(*overrides: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, WANDB_MODE="offline", WANDB_SILENT="true", MPLBACKEND="Agg", OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, str(RECIPE), *overrides], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


def error_lines(stderr: str) -> list[str]:
    """The recipe's own error lines (pybullet prints a build banner on import, which is not ours)."""
    assert "Traceback" not in stderr, stderr[-3000:]
    return [line for line in stderr.splitlines() if line.startswith("error:")]


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_recipe_writes_a_consistent_run_directory(tmp_path):
    run_dir = tmp_path / "run"
    proc = run_recipe(*TINY, "train.max_frames=64", f"run.dir={run_dir}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("config.yaml", "metrics.csv", "summary.json", "training_curves.png", "mission_route.png",
                 "mission.json", "checkpoint/manifest.json"):
        assert (run_dir / name).exists(), name
    assert list((run_dir / "wandb").glob("offline-run-*")), "wandb should have written an offline run to sync later"
    rows = read_rows(run_dir / "metrics.csv")
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["env_steps"] == 64  # four batches of 16
    assert len(rows) == summary["episodes"] >= 64 // 8  # every decision map ends within 8 steps
    steps = [int(r["steps"]) for r in rows]
    assert all(1 <= s <= 8 for s in steps)
    assert summary["steps_avg"] == pytest.approx(sum(steps) / len(steps))
    assert summary["completed"] == sum(int(r["success"]) for r in rows)
    assert summary["reward_avg"] == pytest.approx(sum(float(r["reward"]) for r in rows) / len(rows))
    assert [int(r["episode"]) for r in rows] == list(range(1, len(rows) + 1))
    assert summary["updates"] == 3  # updates start once 32 transitions are stored: after batches 2, 3, 4
    assert summary["reached_criterion"] is False and summary["algo"] == "ddqn" and summary["setting"] == "tuned"
    assert summary["precision"] in ("fp32", "bf16")
    # branch I's probe: empty before the first update, then the latest figures on every row (image runs)
    assert rows[0]["image_dq"] == "" and all(r["image_dq"] != "" for r in rows if int(r["updates"]) > 0)
    assert all(0 <= float(r["image_zero"]) <= 1 for r in rows if r["image_zero"])
    effect = summary["image_effect"]
    # the replay's 64 states, not 1 024 draws repeating them
    assert set(effect) == {"foreign", "blank"} and effect["foreign"]["states"] == 64
    assert 0 <= effect["blank"]["action_changed"] <= 1 and effect["blank"]["dead_units"] <= 10
    evaluation = summary["evaluation"]
    assert evaluation["episodes"] == 5 and evaluation["world_seed"] == 1000 and 0 <= evaluation["success_rate"] <= 1
    first = proc.stdout.splitlines()[0]
    assert first.startswith("canopy: training ddqn with the tuned settings; DDQN* is the default: EDDQN's"), first
    streak = 0
    for r in rows:  # the streak column follows the success column
        streak = streak + 1 if r["success"] == "1" else 0
        assert int(r["streak"]) == streak
    mission = json.loads((run_dir / "mission.json").read_text())
    assert mission["mission"] == "F100" and mission["algo"] == "ddqn"  # one schema with recipes/mission.py's
    assert mission["predictions"] + mission["random"] == mission["steps"]
    assert mission["corrections"] <= mission["predictions"]
    assert "run directory:" in proc.stdout


def test_killed_run_resumes_from_its_last_checkpoint(tmp_path):
    run_dir = tmp_path / "run"
    env = dict(os.environ, WANDB_MODE="offline", WANDB_SILENT="true", MPLBACKEND="Agg", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, str(RECIPE), *TINY, "logger=none", "train.checkpoint_every=1",
                             "train.max_frames=100000", f"run.dir={run_dir}"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = run_dir / "checkpoint" / "manifest.json"
    deadline = time.time() + 240
    while time.time() < deadline and not (manifest.exists() and len(read_rows(run_dir / "metrics.csv")) >= 4):
        time.sleep(0.5)
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert manifest.exists(), "the run should have checkpointed before it was killed"
    frames_at_kill = int(read_rows(run_dir / "metrics.csv")[-1]["frames"])

    resumed = run_recipe(f"resume={run_dir}", f"train.max_frames={frames_at_kill + 48}")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    rows = read_rows(run_dir / "metrics.csv")
    assert [int(r["episode"]) for r in rows] == list(range(1, len(rows) + 1))  # no gap, no duplicate
    frames = [int(r["frames"]) for r in rows]
    assert frames == sorted(frames)
    assert summary["episodes"] == len(rows)
    assert summary["env_steps"] >= frames_at_kill + 48 - 16
    assert summary["updates"] > 0


def test_resume_refuses_a_foreign_checkpoint_and_changes_nothing(tmp_path):
    run_dir = tmp_path / "run"
    assert run_recipe(*TINY, *GRID_ONLY, "logger=none", "train.max_frames=32", "evaluation.episodes=0",
                      f"run.dir={run_dir}").returncode == 0
    manifest = run_dir / "checkpoint" / "manifest.json"
    manifest.write_text(json.dumps({"format": "torchrl.checkpoint", "metadata": {"format": "someone-else"}}))
    sealed = json.loads((run_dir / "checkpoint" / "checksums.json").read_text())  # a sound file, foreign content
    sealed["files"]["manifest.json"] = {"size": manifest.stat().st_size,
                                        "sha256": hashlib.sha256(manifest.read_bytes()).hexdigest()}
    (run_dir / "checkpoint" / "checksums.json").write_text(json.dumps(sealed))
    before = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    proc = run_recipe(f"resume={run_dir}")
    assert proc.returncode == 2
    [line] = error_lines(proc.stderr)
    assert "is not a canopy training checkpoint" in line
    assert before == {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}


def compose_config(*overrides: str):
    """The main job's config with `overrides`, typed (pipeline.training.run_config.MainConfig)."""
    from pipeline.training.run_config import compose_main

    return compose_main(list(overrides))


@pytest.mark.parametrize("override, message", [
    ("env.domain=jungle", "env.domain must be one of"),
    ("learner.gamma=1.5", "learner.gamma must be in [0, 1]; got 1.5"),
    ("train.max_episodes=-3", "train.max_episodes must be an int >= 1; got -3"),
    ("+learner.momentum=0.9", "unknown learner option(s) momentum; allowed:"),
    ("env.world_size=0", "env.world_size must be an int >= 1; got 0"),
    ("train.min_frames=-1", "train.min_frames must be an int >= 0; got -1"),
    ("collector.workers=0", "collector.workers must be an int >= 1; got 0"),
    ("device=tpu", "device must be auto, cpu, cuda or cuda:N; got 'tpu'"),
])
def test_bad_values_are_named_before_anything_is_built(override, message):
    from pipeline.training.build import validate

    with pytest.raises(ValueError) as err:
        validate(compose_config(*override.split()))
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_a_run_checks_its_device_agent_and_collector_once(tmp_path, monkeypatch):
    """`validate` checks each node once; `build` goes on with what it returned (issue 45: nothing checked twice)."""
    import pipeline.collection.collectors as collectors
    import pipeline.training.build as build_module

    calls = {"resolve_device": 0, "agent_config": 0, "check_collector": 0}

    def counted(module, name):
        original = getattr(module, name)

        def wrapper(*args, **kwargs):
            calls[name] += 1
            return original(*args, **kwargs)
        monkeypatch.setattr(module, name, wrapper)

    for name in calls:
        counted(build_module, name)
    monkeypatch.setattr(collectors, "check_collector", build_module.check_collector)  # make_collector's own check
    t = build_module.build(compose_config(*TINY, *GRID_ONLY, "logger=none", f"run.dir={tmp_path / 'run'}"))
    try:
        assert t.collector is not None and t.config.collector["kind"] == "single"
    finally:
        t.collector.shutdown()
        t.close()
    assert calls == {"resolve_device": 1, "agent_config": 1, "check_collector": 1}


def test_same_seed_gives_identical_metrics(tmp_path):
    from pipeline.training.train import train

    def metrics(name: str) -> list[dict]:
        t = train(compose_config(*TINY, "logger=none", "train.max_frames=48", f"run.dir={tmp_path / name}"))
        return [{k: v for k, v in r.items() if k != "wall_time"} for r in t.run.read_metrics()]

    first, second = metrics("a"), metrics("b")
    assert len(first) >= 6 and first == second


def test_min_frames_keeps_training_past_the_criterion(tmp_path):
    from pipeline.training.train import train

    # A streak of one is first reached at frame 17 (grid-only, 30-step maps, seed 3), before the first update
    # (warm-up 32 frames), so on any CPU; min_frames makes the run go on to 224 frames and stop at the first batch
    # after that where the streak stands (or at the 400-frame cap).
    t = train(compose_config(*TINY, "env.render=false", "algo.image_branch=false", "env.max_steps=30",
                             "seed=3", "logger=none", "train.success_streak=1", "train.min_frames=224",
                             "train.max_frames=400", "evaluation.episodes=0", f"run.dir={tmp_path / 'run'}"))
    summary = t.run.read_summary()
    assert summary["reached_criterion"] and summary["env_steps_to_criterion"] < 224
    assert 224 <= summary["env_steps"] <= 400
    assert summary["env_steps"] == 400 or int(t.run.read_metrics()[-1]["streak"]) >= 1


def test_a_run_capped_before_any_episode_ends_still_writes_its_summary(tmp_path):
    # 16 frames of 100-step decision maps: no episode finishes, so there is no average to print.
    run_dir = tmp_path / "run"
    proc = run_recipe(*TINY, *GRID_ONLY, "env.max_steps=100", "train.max_frames=16", "evaluation.episodes=0",
                      "evaluation.max_decision_maps=1", "logger=none", f"run.dir={run_dir}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["episodes"] == 0 and summary["steps_avg"] is None and "evaluation" not in summary
    assert "steps avg -, reward avg -" in proc.stdout


def test_the_first_line_says_when_the_q_loss_trains_nothing():
    from pipeline.cli.recipe import PLAN_ONLY, first_line

    assert first_line(compose_config()).endswith(PLAN_ONLY)  # the default: the plan prior with no correction
    for learns in ("algo.plan_residual=1", "algo.plan_prior=false", "settings=paper"):
        assert PLAN_ONLY not in first_line(compose_config(learns)), learns
    assert PLAN_ONLY in first_line(compose_config("algo=eddqn"))  # EDDQN then flies as DDQN* does: said


def test_the_camera_trains_across_the_papers_weathers_by_default_and_grid_only_in_none():
    from envs import WeatherMix, weather_from_name
    from pipeline.training.agent import agent_config, env_factory
    from pipeline.training.run_config import TRAINING_WEATHER

    config = compose_config()
    assert config.env.weather == TRAINING_WEATHER  # auto, resolved: what the run's config.yaml keeps
    mix = weather_from_name(TRAINING_WEATHER)
    assert isinstance(mix, WeatherMix) and mix.weathers.count(("none", 0.0)) == 2 and len(mix.weathers) == 8
    assert {f"{k}{round(i * 100)}" for k, i in mix.weathers} - {"none0"} == {"snow15", "snow30", "dust15", "dust30",
                                                                           "fog15", "fog30"}
    factory = env_factory(agent_config(config))
    assert factory.weather == TRAINING_WEATHER and factory.with_env(seed=3).weather == TRAINING_WEATHER
    assert factory.with_env(render=False).weather == "none"  # a planner's grid-only flights: no frames to weather
    assert compose_config("env.render=false", "algo.image_branch=false").env.weather == "none"  # no frames to weather
    assert compose_config("env.weather=fog15").env.weather == "fog15"


def test_settings_paper_is_the_papers_tables_and_the_constructors():
    # settings=paper is written once (pipeline.training.run_config.PAPER_SETTINGS, hydra's `settings` group); the
    # numbers below are the paper's, read from its Table hyper-parameters and Table network_structure.
    from envs import EnvConfig
    from modules import LearnerConfig, NetworkConfig

    config = compose_config("settings=paper")
    learner = config.learner
    assert (learner.buffer_size, learner.target_update_interval, learner.batch_size) == (800, 10, 32)
    assert (learner.epsilon_start, learner.epsilon_train, learner.epsilon_anneal_frames) == (0.1, 0.1, 0)
    assert learner.greedy_masked is False and learner.image_lr_scale == 1.0 and learner.clutter_weight == 0.0
    assert learner == LearnerConfig.paper()
    network = config.algo.network()
    assert network.map_branch == "dense" and network.image_activation == "relu"
    assert not (network.visit_plane or network.uav_readout or network.distance_plane or network.camera_map)
    assert network == NetworkConfig.paper()  # the table, nothing added
    assert config.setting == "paper" and config.train.min_frames == 0  # the first 50 in a row stops it
    assert config.evaluation.loop_limit is None and config.evaluation.retarget_failed is False
    assert config.env.env() == EnvConfig(reachable_target=False, sense_neighbours=False, route_memory="mission")
    assert config.env.weather == "none"  # the paper trains in clear weather
    # an override after it wins, as on any command line
    assert compose_config("settings=paper", "learner.buffer_size=5000").learner.buffer_size == 5000


def _yaml_values(node, prefix=""):
    """Every leaf `key: value` of a YAML tree, dotted."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _yaml_values(value, f"{prefix}{key}.")
    else:
        yield prefix[:-1], node


def test_each_default_is_written_once_in_its_dataclass():
    # Every recipe's defaults live in its dataclasses (the schemas registered in hydra's ConfigStore); the YAML
    # tree holds the config groups and their choices, and repeats no default (settings=paper is run_config.py's).
    import yaml
    from omegaconf import OmegaConf

    import pipeline.cli.schemas  # noqa: F401  (registers the other recipes' schemas)
    from envs import EnvConfig
    from modules import LearnerConfig, NetworkConfig
    from pipeline.collection.collectors import OPTIONS
    from pipeline.training.config_schema import SCHEMAS
    from pipeline.training.run_config import TRAINING_WEATHER, MainConfig

    config = compose_config()
    assert config.algo.network() == NetworkConfig() and config.env.env() == EnvConfig()
    assert config.learner == LearnerConfig()
    # the group choices (algo=ddqn, logger=wandb), and env.weather's auto as main_config resolves it
    assert config == MainConfig(algo=config.algo, logger=config.logger,
                                env=dataclasses.replace(MainConfig().env, weather=TRAINING_WEATHER))

    config_dir = ROOT / "recipes" / "config"
    repeated = []
    for path in sorted(config_dir.rglob("*.yaml")):
        group = path.parent.name if path.parent != config_dir else None
        root = SCHEMAS["paper_tables" if group == "preset" else path.stem if group is None else "eddqn_forest"]
        defaults = dict(_yaml_values(OmegaConf.to_container(OmegaConf.structured(root))))
        tree = yaml.safe_load(path.read_text()) or {}
        tree.pop("defaults", None), tree.pop("hydra", None)
        if group is not None:
            tree = {group: tree}
        for key, value in _yaml_values(tree):
            if defaults.get(key, MISSING_MARK) == value:
                repeated.append(f"{path.relative_to(config_dir)}: {key}")
        if group == "collector":  # the kinds' options: their defaults are collectors.OPTIONS
            options = OPTIONS[tree["collector"].get("kind", "single")]
            repeated += [f"{path.name}: {k}" for k, v in tree["collector"].items() if k in options and options[k] == v]
    assert not repeated, repeated


MISSING_MARK = object()


def test_no_signature_writes_a_learner_default_again():
    # A function's default for a LearnerConfig field is the dataclass's own attribute (LearnerConfig.gamma), not
    # the number typed a second time; a different value (a loss's weight 0, None: off) is another meaning.
    import ast
    from dataclasses import fields

    from modules import LearnerConfig

    defaults = {f.name: getattr(LearnerConfig(), f.name) for f in fields(LearnerConfig)}
    defaults["epsilon"] = LearnerConfig().epsilon_train
    copies = []
    for path in sorted(p for pkg in ("envs", "modules", "pipeline") for p in (ROOT / pkg).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            args = node.args
            positional = args.posonlyargs + args.args
            pairs = [*zip(positional[len(positional) - len(args.defaults):], args.defaults),
                     *((a, d) for a, d in zip(args.kwonlyargs, args.kw_defaults) if d is not None)]
            copies += [f"{path.relative_to(ROOT)}:{node.lineno} {node.name}({arg.arg}={default.value})"
                       for arg, default in pairs
                       if arg.arg in defaults and isinstance(default, ast.Constant)
                       and default.value is not None and not isinstance(default.value, bool)
                       and default.value == defaults[arg.arg]]
    assert not copies, copies


def test_the_python_api_builds_the_main_jobs_network_and_policy():
    import inspect

    from modules import LearnerConfig, NetworkConfig, make_policy, make_q_network

    net = make_q_network("ddqn")
    assert list(net.in_keys) == ["image", "decision_map", "visits"]  # the visit plane is on, as in the main job
    assert net.module.encoder.network == NetworkConfig() and NetworkConfig().uav_readout
    policy = make_policy(net)
    assert float(policy[1].eps) == pytest.approx(LearnerConfig().epsilon_train)
    assert inspect.signature(make_policy).parameters["greedy_masked"].default is LearnerConfig().greedy_masked is True


def test_a_resumed_run_continues_its_wandb_run_and_its_csv_logger(tmp_path):
    run_dir = tmp_path / "run"
    assert run_recipe(*TINY, *GRID_ONLY, "evaluation.episodes=0", "train.max_frames=32",
                      f"run.dir={run_dir}").returncode == 0
    resumed = run_recipe(f"resume={run_dir}", "train.max_frames=64")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    runs = sorted(p.name for p in (run_dir / "wandb").glob("offline-run-*"))
    assert len(runs) == 2 and len({name.rsplit("-", 1)[1] for name in runs}) == 1, runs  # one wandb run id
    assert json.loads((run_dir / "summary.json").read_text())["env_steps"] == 64


def test_training_curves_draw_a_success_line_for_a_short_run(tmp_path):
    from pipeline.evaluation.plots import rolling_mean, training_curves

    assert rolling_mean([1, 0, 1, 1], 50).tolist() == pytest.approx([1, 0.5, 2 / 3, 0.75])
    assert rolling_mean([1, 0, 1, 1], 2).tolist() == pytest.approx([1, 0.5, 0.5, 1])
    rows = [dict(episode=i + 1, reward=-1.0, steps=8, success=i % 2, streak=i % 2) for i in range(12)]
    assert training_curves(rows, tmp_path / "curves.png").stat().st_size > 0
