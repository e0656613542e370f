"""Every bad config value, of any type, is one line naming the key, the value and what is allowed, raised before
a run directory is made; hydra's own refusals are one line too. In-process (fast); tests/test_faults.py and
tests/test_pipeline.py drive a few of them through the recipes' command lines."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = ROOT / "recipes" / "config"


def compose_config(name: str, *overrides: str):
    """What a recipe's command line gives: hydra's composition, its refusals as one line (the main job's
    overrides checked against its typed schema first)."""
    from pipeline.cli.command_line import compose_recipe

    return compose_recipe(CONFIG_DIR, name, overrides)


def main_config(*overrides: str):
    from pipeline.training.run_config import main_config

    return main_config(compose_config("eddqn_forest", *overrides))


@pytest.mark.parametrize("override, message", [
    ("learner.lr=-1", "learner.lr must be a positive number; got -1"),
    ("learner.lr=abc", "learner.lr must be a finite number; got 'abc'"),
    ("learner.lr_final=0.5", "learner.lr_final must be in (0, lr (0.001)] or null; got 0.5"),
    ("learner.weight_average=polyak",
     "learner.weight_average must be null (the last update's weights), ema or swa; got 'polyak'"),
    ("learner.ema_decay=1.0", "learner.ema_decay must be in (0, 1); got 1.0"),
    ("learner.average_start_frames=-5", "learner.average_start_frames must be an int >= 0; got -5"),
    ("learner.prioritized=maybe", "learner.prioritized must be true or false; got 'maybe'"),
    ("learner.priority_alpha=2", "learner.priority_alpha must be in [0, 1]; got 2"),
    ("learner.priority_beta=-0.1", "learner.priority_beta must be in [0, 1]; got -0.1"),
    ("learner.priority_beta_frames=0", "learner.priority_beta_frames must be an int >= 1; got 0"),
    ("algo=drqn100 learner.prioritized=true",
     "learner.prioritized=true needs a feed-forward algorithm (dqn, ddqn, eddqn); algo.name=drqn100 learns on"),
    ("learner.gamma=abc", "learner.gamma must be a finite number; got 'abc'"),
    ("learner.gamma=1.5", "learner.gamma must be in [0, 1]; got 1.5"),
    ("learner.betas=[0.9]", "learner.betas must be a list of 2 values; got [0.9]"),
    ("learner.betas=[0.9,1.0]", "learner.betas must be two numbers in [0, 1)"),
    ("learner.loss_function=l3", "learner.loss_function must be one of l2, l1, smooth_l1; got 'l3'"),
    ("learner.precision=fp8", "learner.precision must be one of auto, fp32, bf16; got 'fp8'"),
    ("learner.batch_size=0", "learner.batch_size must be a positive integer; got 0"),
    ("learner.batch_size=big", "learner.batch_size must be an int; got 'big'"),
    ("learner.epsilon_revisit=0.05", "learner.epsilon_revisit must be in [epsilon_train (0.1), 1] or null; got 0.05"),
    ("learner.epsilon_revisit=abc", "learner.epsilon_revisit must be a finite number (or null); got 'abc'"),
    ("learner.n_steps=0", "learner.n_steps must be a positive integer; got 0"),
    ("algo=drqn100 learner.n_steps=3", "learner.n_steps=3 needs a feed-forward algo; drqn100 replays sequences"),
    ("collector=multi_sync learner.n_steps=3", "learner.n_steps=3 needs collector=single"),
    ("learner.n_steps=32", "learner.n_steps=32 must be below collector.frames_per_batch (32)"),
    ("learner.greedy_masked=maybe", "learner.greedy_masked must be true or false; got 'maybe'"),
    ("+learner.momentum=0.9", "unknown learner option(s) momentum; allowed:"),
    ("env.weather=rain", "env.weather must be one of snow15, snow30, dust15, dust30, fog15, fog30, none, or snow, "
                         "dust or fog with a percentage 0-100 (e.g. fog45), or such names joined by + (a mix drawn "
                         "per decision map, e.g. none+fog15+dust30); got 'rain'"),
    ("env.weather=none+rain", "env.weather must be one of snow15"),
    ("env.weather=3", "env.weather must be a string; got 3"),
    ("env.sense_neighbours=false", "algo.sensed_free=true trusts the neighbours the proximity sensor asks on "
                                   "arrival, and env.sense_neighbours=false asks none: set algo.sensed_free=false"),
    ("env.weather=fog15 env.render=false", "env.weather='fog15' needs camera frames; env.render=false"),
    ("env.domain=jungle", "env.domain must be one of"),
    ("env.max_steps=abc", "env.max_steps must be an int; got 'abc'"),
    ("env.mission_distance=-1", "env.mission_distance must be a positive number; got -1"),
    ("env.world_size=0", "env.world_size must be an int >= 1; got 0"),
    ("env.render=yes", "env.render must be true or false; got 'yes'"),
    ("+env.start=[1,2,3]", "env.start must be a list of 2 values (or null); got [1, 2, 3]"),
    ("+env.rewards.reached=x", "env.rewards.reached must be a finite number; got 'x'"),
    ("+env.colour=red", "unknown env option(s) colour; allowed:"),
    ("collector.workers=0", "collector.workers must be an int >= 1; got 0"),
    ("collector.frames_per_batch=abc", "collector.frames_per_batch must be an int >= 1; got 'abc'"),
    ("+collector.prefetch=2", "unknown collector option(s) prefetch for collector=single; allowed: none"),
    ("collector=multi_async collector.timeout=60",
     "unknown collector option(s) timeout for collector=multi_async; allowed: sync_every, timeout_s"),
    ("train.max_frames=1.5", "train.max_frames must be an int (or null); got 1.5"),
    ("train.max_minutes=abc", "train.max_minutes must be a finite number (or null); got 'abc'"),
    ("train.max_episodes=-3", "train.max_episodes must be an int >= 1; got -3"),
    ("+train.epochs=3", "unknown train option(s) epochs; allowed:"),
    ("evaluation.episodes=-1", "evaluation.episodes must be an int >= 0; got -1"),
    ("evaluation.video=maybe", "evaluation.video must be true or false; got 'maybe'"),
    ("evaluation.world_seed=abc", "evaluation.world_seed must be an int (or null); got 'abc'"),
    ("evaluation.mission_distance=1", "evaluation.mission_distance must be a number of metres >= 2; got 1"),
    ("+evaluation.repeats=2", "unknown evaluation option(s) repeats; allowed:"),
    ("evaluation.loop_limit=0", "evaluation.loop_limit must be null or an int >= 1; got 0"),
    ("evaluation.retarget_failed=2", "evaluation.retarget_failed must be true or false; got 2"),
    ("evaluation.retarget_stalled=2", "evaluation.retarget_stalled must be true or false; got 2"),
    ("env.loop_limit=0", "env.loop_limit must be null or an int >= 1; got 0"),
    ("env.route_memory=global", "env.route_memory must be one of decision_map, mission; got 'global'"),
    ("run.progress=3", "run.progress must be true or false; got 3"),
    ("+run.name=x", "unknown run option(s) name; allowed:"),
    ("logger.mode=live", "logger.mode must be one of offline, online; got 'live'"),
    ("+logger.entity=me", "unknown logger option(s) entity; allowed:"),
    ("algo.map_branch=lstm", "algo.map_branch must be one of"),
    ("algo.image_branch=maybe", "algo.image_branch must be true or false; got 'maybe'"),
    ("algo.image_activation=tanh", "algo.image_activation must be one of relu, prelu, none; got 'tanh'"),
    ("learner.image_lr_scale=0", "learner.image_lr_scale must be in (0, 1]; got 0"),
    ("learner.clutter_weight=-1", "learner.clutter_weight must be a number >= 0; got -1"),
    ("env.sense_ahead=7", "env.sense_ahead must be an int in [0, 5]; got 7"),
    ("env.sense_ahead_noise=[0.6,3]", "env.sense_ahead_noise must be [recall, false positive rate], each in [0, 1]; "
                                      "got [0.6, 3.0]"),
    ("+algo.layers=3", "unknown algo option(s) layers; allowed:"),
    ("+algo.recurrent=true", "algo.recurrent=true contradicts algo.name=ddqn, which is not recurrent"),
    ("algo=drqn100 +algo.recurrent=false", "algo.recurrent=false contradicts algo.name=drqn100, which is recurrent"),
    ("+algo.recurrent=maybe", "algo.recurrent must be true or false (or null); got 'maybe'"),
    ("seed=abc", "seed must be an int; got 'abc'"),
    ("device=tpu", "device must be auto, cpu, cuda or cuda:N; got 'tpu'"),
    ("device=3", "device must be a string; got 3"),
    ("+foo=1", "unknown option(s) foo; allowed:"),
])
def test_a_bad_value_of_any_type_is_one_line_naming_the_key(override, message):
    from pipeline.training.build import validate

    with pytest.raises(ValueError) as err:
        validate(main_config(*override.split()))
    text = str(err.value)
    assert text.startswith(message) and "\n" not in text, text


def test_the_algorithm_implies_recurrent():
    from pipeline.training.agent import agent_config

    assert agent_config(main_config("algo=drqn1000")).recurrent
    assert not agent_config(main_config("algo=eddqn")).recurrent
    # a run saved by an earlier canopy still names it; when it agrees it is accepted
    assert agent_config(main_config("algo=drqn100", "+algo.recurrent=true")).recurrent


def test_the_training_recipe_makes_no_run_directory_for_a_bad_value(tmp_path, capsys):
    from pipeline.cli.command_line import exit_status
    from pipeline.cli.recipe import start_training

    for i, override in enumerate(["env.weather=rain", "collector.workers=0", "learner.gamma=abc"]):
        with pytest.raises(ValueError) as err:
            start_training(compose_config("eddqn_forest", override, "logger=none",
                                          f"run.root={tmp_path / f'root{i}'}", "run.progress=false"))
        assert exit_status(err.value) == 2  # what recipes/eddqn_forest.py exits with
        [line] = [x for x in capsys.readouterr().err.splitlines() if x]
        assert line.startswith("error: ") and override.split("=")[0] in line
        assert not (tmp_path / f"root{i}").exists()


def test_a_run_that_stopped_exits_3_with_one_line(capsys):
    from pipeline.cli.command_line import exit_status
    from pipeline.collection.collector_guard import CollectorError
    from pipeline.training.checkpoint import TrainingDiverged

    assert exit_status(TrainingDiverged("training diverged: the loss became nan at update 3")) == 3
    assert exit_status(CollectorError("collector=ray: worker 1 died")) == 3
    assert capsys.readouterr().err.splitlines() == [
        "error: training diverged: the loss became nan at update 3",
        "error: collector=ray: worker 1 died (the last checkpoint is untouched: continue with resume=<run directory>)"]


@pytest.mark.parametrize("overrides, message", [
    (["train.max_frame=5"], "train.max_frame is not a key of the config; train's keys: checkpoint_every, "),
    (["trian.max_frames=5"], "unknown option(s) trian; allowed: algo, collector, device, env, evaluation,"),
    (["foo=1"], "unknown option(s) foo; allowed: algo,"),
    (["env.render=yes"], "env.render must be true or false; got 'yes'"),  # hydra alone would read a bool
    (["algo=rainbow"], "algo=rainbow is not an option of algo; allowed: ddqn, dqn, drqn100, drqn1000, eddqn"),
    (["learner.gamma=[1"], "no viable alternative at input '[1'"),
])
def test_hydras_refusals_are_one_line(overrides, message):
    from pipeline.cli.command_line import check_command_line

    with pytest.raises(ValueError) as err:
        check_command_line(CONFIG_DIR, "eddqn_forest", overrides)
    assert str(err.value).startswith(message) and "\n" not in str(err.value), str(err.value)


def test_good_overrides_and_hydra_flags_pass_the_command_line_check():
    from pipeline.cli.command_line import check_command_line

    check_command_line(CONFIG_DIR, "eddqn_forest", ["algo=eddqn", "train.max_frames=64", "+env.start=[3,3]"])
    # `+` on a key the schema has sets it (docs/results.md's +env.rewards.visited=-0.04)
    from pipeline.training.config_schema import typed_overrides

    assert typed_overrides("eddqn_forest", ["+env.rewards.visited=-0.04", "+collector.prefetch=2"]) == [
        "env.rewards.visited=-0.04", "+collector.prefetch=2"]
    # a collector option its kind's YAML leaves at its default (collectors.OPTIONS) is set without a +
    assert main_config("collector=multi_async", "collector.timeout_s=60").collector["timeout_s"] == 60
    check_command_line(CONFIG_DIR, "eddqn_forest", ["--cfg", "job"])  # hydra's own flags are left to hydra


@pytest.mark.parametrize("overrides, message", [
    ([], "checkpoint is required: add checkpoint=runs/<run> on the command line"),
    (["checkpoint=r", "seed=abc"], "seed must be an int; got 'abc'"),
    (["checkpoint=r", "mode=fly"], "mode must be one of computer_vision, multirotor; got 'fly'"),
    (["checkpoint=r", "max_decision_maps=0"], "max_decision_maps must be an int >= 1; got 0"),
    (["checkpoint=r", "max_steps=0"], "max_steps must be null or an int >= 1; got 0"),
    (["checkpoint=r", "loop_limit=0"], "loop_limit must be null or an int >= 1; got 0"),
    (["checkpoint=r", "retarget_failed=maybe"], "retarget_failed must be true or false; got 'maybe'"),
    (["checkpoint=r", "retarget_stalled=maybe"], "retarget_stalled must be true or false; got 'maybe'"),
    (["checkpoint=r", "learn=sometimes"], "learn must be true or false; got 'sometimes'"),
    (["checkpoint=r", "route_memory=global"],
     "route_memory must be null or one of decision_map, mission; got 'global'"),
    (["checkpoint=r", "mission=F999"], "mission must be one of"),
    (["checkpoint=r", "+speed=3"], "unknown option(s) speed; allowed:"),
])
def test_a_bad_mission_value_is_one_line_naming_the_key(overrides, message):
    from pipeline.cli.mission_recipe import check_mission_config

    with pytest.raises(ValueError) as err:
        check_mission_config(compose_config("mission", *overrides))
    assert str(err.value).startswith(message) and "\n" not in str(err.value), str(err.value)


@pytest.mark.parametrize("name, overrides, message", [
    ("q_value_decay", ["learner.lr=fast"], "learner.lr must be a finite number; got 'fast'"),
    ("q_value_decay", ["learner.gamma=2"], "learner.gamma must be in [0, 1]; got 2"),
    ("q_value_decay", ["rounds=0"], "rounds must be an int >= 1; got 0"),
    ("q_value_decay", ["next_state=other"], "next_state must be one of shuffled, same; got 'other'"),
    ("q_value_decay", ["+run.name=x"], "unknown run option(s) name; allowed: dir, root"),
    ("trace_policy", ["checkpoint=r", "episodes=abc"], "episodes must be an int; got 'abc'"),
    ("trace_policy", [], "checkpoint is required: add checkpoint=runs/<run> on the command line"),
    ("paper_tables", ["preset.mission.max_decision_maps=abc"],
     "preset.mission.max_decision_maps must be an int; got 'abc'"),
    ("paper_tables", ["preset.weather_draws=-1"], "preset.weather_draws must be an int >= 0; got -1"),
    ("paper_tables", ["preset=standard", "preset.mission.max_flight_time_s=-5"],
     "preset.mission.max_flight_time_s must be a positive number of seconds or null; got -5.0"),
    ("paper_tables", ["launcher.mem_gb=lots"], "launcher.mem_gb must be an int; got 'lots'"),
])
def test_every_recipes_bad_value_is_one_line_naming_the_key(name, overrides, message):
    from pipeline.cli.schemas import QValueDecaySettings, TablesSettings, TraceSettings
    from pipeline.training.config_schema import typed

    root = {"q_value_decay": QValueDecaySettings, "trace_policy": TraceSettings, "paper_tables": TablesSettings}[name]
    with pytest.raises(ValueError) as err:
        typed(root, compose_config(name, *overrides), required={"checkpoint": "runs/<run>"})
    assert str(err.value).startswith(message) and "\n" not in str(err.value), str(err.value)
