"""The agent learns to navigate: DDQN* in grid-only mode reaches the paper's criterion within a fixed budget.

This is the project's learning regression test, the way Tianshou's tests train CartPole to a threshold: the main
recipe's defaults (reachable T_cell, neighbour sensing, the conv map branch with the visit and distance planes,
read at the UAV's cell as well, annealed ε over valid moves, a 20 000-transition replay, C = 100) with the image
branch off and no rendering, on the default forest. Measured on 2 AMD EPYC cores at one torch thread, as README's
parallel test command runs it (tests/conftest.py; docs/results.md, "A network that plans over its map"): seed 0
reaches 50 consecutive successful decision maps after 10 887 frames (10 701 before `algo.distance_plane`, 20 857 on
average over three seeds before `algo.uav_readout`), then trains on to 20 000 frames (the main job goes on to
30 000), where its greedy policy succeeds on 99 % of an unseen forest's maps (100 maps, path ratio 1.07; 99.5 % and
1.14 at 30 000, a third more frames for the suite's longest test).
Other CPUs round differently (bf16 on AMX), so the budget leaves room. A change that breaks learning anywhere on the
path (env, network, loss, replay, collector, loop) fails here.
"""

from pathlib import Path

from hydra import compose, initialize_config_dir

from pipeline.evaluation.greedy import evaluate_training
from pipeline.training.run_config import main_config
from pipeline.training.train import train

CONFIG_DIR = Path(__file__).resolve().parents[1] / "recipes" / "config"

# Without the plan prior: an untrained network with it already is the planner (tests/test_plan_prior.py), and this
# test holds that Q-learning itself learns.
GRID_ONLY = ["env.render=false", "algo.image_branch=false", "algo.plan_prior=false", "logger=none",
             "run.progress=false", "evaluation.episodes=100", "evaluation.max_decision_maps=1",
             "evaluation.video=false"]
FRAME_BUDGET = 18_000  # to the first 50 in a row; seed 0 needs 10 887 on one thread (without the readout: ~20 000)
MIN_FRAMES = 20_000  # then on to here and the next streak: enough for the unseen forest (the main job: 30 000)
FRAME_CAP = 22_000


def test_grid_only_ddqn_reaches_the_criterion_and_generalises(tmp_path):
    with initialize_config_dir(str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("eddqn_forest", overrides=[*GRID_ONLY, "seed=0", f"train.min_frames={MIN_FRAMES}",
                                                 f"train.max_frames={FRAME_CAP}",
                                                 f"run.dir={tmp_path / 'run'}"])
    t = train(main_config(cfg))
    evaluate_training(t)
    summary = t.run.read_summary()
    assert summary["algo"] == "ddqn"
    assert summary["reached_criterion"], f"best streak {summary['best_streak']} in {summary['env_steps']} frames"
    assert summary["env_steps_to_criterion"] <= FRAME_BUDGET
    evaluation = summary["evaluation"]  # the greedy policy (ε = 0) on forest seed 1000, never trained on
    assert evaluation["success_rate"] >= 0.9, evaluation
    assert 1.0 <= evaluation["path_ratio"] <= 1.3, evaluation
