"""Missions from a trained model: the recipe end to end, the counters, online learning, the updated checkpoint."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]


def test_an_agent_read_for_frozen_flights_has_the_same_networks_and_no_replay(trained_run):
    from pipeline.training.agent import load_agent

    _, whole = load_agent(trained_run)
    _, networks = load_agent(trained_run, components=("loss",))
    saved, read = whole.q_net.state_dict(), networks.q_net.state_dict()
    assert saved.keys() == read.keys() and all(torch.equal(saved[k], read[k]) for k in saved)
    assert len(whole.replay) > 0 and len(networks.replay) == 0


def test_mission_learns_online_and_its_counters_add_up(trained_run):
    from pipeline.evaluation.mission import mission_spec
    from pipeline.evaluation.protocol import fly
    from pipeline.training.agent import load_agent

    _, agent = load_agent(trained_run)
    before = {k: v.clone() for k, v in agent.q_net.state_dict().items()}
    report = fly(agent, mission_spec("F100"), mode="computer_vision", max_decision_maps=3, max_steps=10)
    assert report.decision_maps == 3 and len(report.steps_per_map) == 3 and sum(report.steps_per_map) == report.steps
    assert report.predictions + report.random == report.steps
    assert report.corrections <= report.predictions
    assert report.obstacles == len(report.blocked)
    assert report.reward == pytest.approx(sum(report.reward_per_map))
    assert report.updates == 3  # Algorithm 1: one mini-batch update after each decision map
    after = agent.q_net.state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before), "the model should have learned in flight"
    assert report.sim_time_s == pytest.approx(report.steps)  # computer-vision mode: 1 s per move
    assert report.shortest_path >= 138  # ŝ and ĝ sit ~70 cells apart along each axis: ~140 moves at least
    assert report.spl == 0.0 and not report.success
    # Each map's optimum (BFS on the true grid inside m̂ ∩ T_sa from where the map began) is a lower bound on the
    # steps of any map that reached its T_cell, and no map of a solvable mission needs more than m̂'s 100 cells.
    optima = report.optimal_steps_per_map
    assert len(optima) == 3 and all(isinstance(o, int) and 1 <= o < 100 for o in optima)
    solved = [(s, o) for s, o, ok in zip(report.steps_per_map, optima, report.reached_per_map, strict=True) if ok]
    assert all(s >= o for s, o in solved)
    # Only reaching T_cell pays (+1); every move of a map cut short cost at least a free cell's 0.04.
    assert all(r <= -0.04 * s + 1e-6 for s, r, ok in
               zip(report.steps_per_map, report.reward_per_map, report.reached_per_map, strict=True) if not ok)
    assert json.loads(json.dumps(report.to_dict()))["optimal_steps_per_map"] == optima


def test_a_missions_epsilon_can_be_overridden(trained_run):
    from pipeline.evaluation.mission import mission_spec
    from pipeline.evaluation.protocol import fly
    from pipeline.training.agent import load_agent

    _, agent = load_agent(trained_run)
    assert agent.learner_cfg.epsilon_mission == 0.05  # the paper's, from the run's config
    every = fly(agent, mission_spec("F100"), mode="computer_vision", learn=False, max_decision_maps=2, max_steps=8,
                epsilon=1.0)
    none = fly(agent, mission_spec("F100"), mode="computer_vision", learn=False, max_decision_maps=2, max_steps=8,
               epsilon=0.0)
    assert every.random == every.steps and every.predictions == 0
    assert none.random == 0 and none.predictions == none.steps


def test_mission_recipe_writes_a_report_and_an_updated_checkpoint(trained_run, tmp_path):
    out = tmp_path / "mission"
    env = dict(os.environ, MPLBACKEND="Agg", OMP_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, str(ROOT / "recipes" / "mission.py"), f"checkpoint={trained_run}",
                           "mission=F100", "mode=computer_vision", "max_decision_maps=2", "max_steps=6",
                           f"out={out}"], capture_output=True, text=True, timeout=300, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for name in ("mission.json", "mission_row.md", "mission_row.csv", "mission_route.png", "mission.gif",
                 "config.yaml", "checkpoint/manifest.json"):
        assert (out / name).exists(), name
    report = json.loads((out / "mission.json").read_text())
    assert report["mission"] == "F100" and report["algo"] == "ddqn" and report["decision_maps"] == 2
    # The mission directory seeds the next mission: it loads like a run directory.
    from pipeline.training.agent import load_agent

    _, agent = load_agent(out)
    assert agent.algo == "ddqn"  # the main recipe's default


def test_a_frozen_mission_flies_from_a_protocol_tests_model_and_writes_no_checkpoint(trained_run, tmp_path):
    """A protocol test's directory keeps the weights alone (model/): `learn=false` flies the model it left."""
    import shutil

    from pipeline.cli.mission_recipe import check_mission_config, fly_mission, prepare_mission
    from pipeline.training.agent import load_agent
    from pipeline.training.checkpoint import TrainCheckpoint
    from tests.test_config_errors import compose_config

    _, agent = load_agent(trained_run)
    test_dir = tmp_path / "sequence" / "01-F100"
    test_dir.mkdir(parents=True)
    shutil.copy(trained_run / "config.yaml", test_dir / "config.yaml")
    TrainCheckpoint(test_dir / "model", agent.algo, loss=agent.learner.loss, optimizer=agent.learner.optimizer).save()
    args = (f"checkpoint={test_dir}", "mission=F100", "mode=computer_vision", "max_decision_maps=2", "max_steps=6",
            "video=false", "progress=false")
    with pytest.raises(ValueError, match=r"holds the weights alone \(model/, a protocol test's\): fly it with "
                                         "learn=false"):
        prepare_mission(check_mission_config(compose_config("mission", *args, f"out={tmp_path / 'learning'}")))
    out = tmp_path / "frozen"
    settings = check_mission_config(compose_config("mission", *args, "learn=false", f"out={out}"))
    job = prepare_mission(settings)
    saved, read = agent.q_net.state_dict(), job.agent.q_net.state_dict()
    assert all(torch.equal(saved[k], read[k]) for k in saved) and len(job.agent.replay) == 0
    report = fly_mission(settings, job)
    assert report.decision_maps == 2 and report.updates == 0
    assert (out / "mission.json").is_file() and not (out / "checkpoint").exists()


def test_unknown_mission_is_named(trained_run):
    proc = subprocess.run([sys.executable, str(ROOT / "recipes" / "mission.py"), f"checkpoint={trained_run}",
                           "mission=F999"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2
    assert any(line.startswith("error: mission must be one of F100, F400") for line in proc.stderr.splitlines())


class OutAndBack(torch.nn.Module):
    """A policy that loops: the first valid move, then straight back, forever (the two-cell loop of docs/results.md)."""

    def __init__(self):
        super().__init__()
        self.back = None

    def forward(self, td):
        mask = td["action_mask"]
        if self.back is not None and bool(mask[self.back]):
            action, self.back = self.back, None
        else:
            action = int(torch.nonzero(mask)[0])
            self.back = {0: 1, 1: 0, 2: 3, 3: 2}[action]
        td["action"] = torch.tensor(action)
        td["explored"], td["corrected"] = torch.tensor(False), torch.tensor(False)
        return td


@pytest.mark.parametrize("rules, steps", [
    (dict(), [6, 6, 6]),  # the mission defaults: the start cell's 4th entry ends each map
    (dict(loop_limit=None, retarget_failed=False), [100, 100, 100]),  # the paper's rule: the step limit
])
def test_a_mission_cuts_a_looping_decision_map_short(rules, steps):
    from envs import EnvConfig
    from envs.factory import EnvFactory
    from pipeline.evaluation.mission import run_mission

    factory = EnvFactory(EnvConfig(render=False))
    report = run_mission(factory, OutAndBack(), distance=100.0, max_decision_maps=3, **rules)
    assert report.steps_per_map == steps and not report.success
    assert report.reached_per_map == [False] * 3 and report.failed_maps == 3
    assert report.per_map_text().split() == [f"{s}/{o}x" for s, o in zip(steps, report.optimal_steps_per_map)]
    assert report.route[0] == report.route[-1]  # every map ended back where the mission started


def test_a_flight_budget_ends_the_mission_where_a_battery_would():
    from envs import EnvConfig
    from envs.factory import EnvFactory
    from pipeline.evaluation.mission import run_mission

    factory = EnvFactory(EnvConfig(render=False))
    # The paper's rule: each looping map runs to the 100-step limit, 100 s of computer-vision flight (1 s a move).
    # A 150 s budget lets the first map end at 100 s and ends the mission with the second, at 200 s.
    report = run_mission(factory, OutAndBack(), distance=100.0, max_decision_maps=5, loop_limit=None,
                         retarget_failed=False, max_flight_time_s=150.0)
    assert report.decision_maps == 2 and report.steps == 200 and report.sim_time_s == 200.0
    assert report.out_of_time and not report.success and report.spl == 0.0
    assert report.row()["out_of_time"] is True
    with pytest.raises(ValueError, match=r"max_flight_time_s must be a positive number of seconds or null; got 0"):
        run_mission(factory, OutAndBack(), max_flight_time_s=0)
