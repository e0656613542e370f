"""The policy trace: each step agrees with the reward table, the mask and the ε-greedy rule; the summary by hand."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from envs import Outcome, RewardTable
from pipeline.evaluation.policy_trace import EpisodeTrace, TraceStep, trace_episodes

ROOT = Path(__file__).resolve().parents[1]


def _step(position, q, valid, outcome="valid", action=0):
    return TraceStep(episode=0, step=0, position=position, target=(9, 9), q=q, valid=valid, action=action,
                     random=False, corrected=False, reward=0.0, outcome=outcome)


def test_summary_figures_by_hand():
    trace = EpisodeTrace([
        _step((1, 1), (1.0, 2.0, 3.0, 4.0), (True, True, False, False)),  # valid spread 2 - 1 = 1
        _step((2, 1), (-1.0, 0.0, 5.0, -3.0), (True, True, True, True), outcome="revisit"),  # 5 - (-3) = 8
        _step((1, 1), (0.0, 0.0, 0.0, 0.0), (False, False, False, False), outcome="reached"),  # no valid move
    ])
    assert trace.q_spread() == pytest.approx(4.5)
    assert trace.most_visited() == ((1, 1), 2)
    assert trace.success
    assert trace.outcomes == {"valid": 1, "revisit": 1, "reached": 1}
    assert "reached T_cell in 3 steps" in trace.summary(0) and "x2" in trace.summary(0)


def test_trace_steps_follow_the_reward_table_and_the_greedy_rule(trained_run):
    from pipeline.training.agent import load_agent

    _, agent = load_agent(trained_run)
    traces = trace_episodes(agent, episodes=3, epsilon=0.5, seed=1, max_steps=8)
    rewards = RewardTable()
    steps = [s for t in traces for s in t.steps]
    assert len(traces) == 3 and any(s.random for s in steps) and any(not s.random for s in steps)
    for trace in traces:
        assert 1 <= len(trace.steps) <= 8
        assert len(trace.steps) == 8 or trace.success  # an episode stops early only at T_cell
        for s in trace.steps:
            assert s.reward == pytest.approx(rewards(Outcome[s.outcome.upper()]))
            assert len(s.q) == len(s.valid) == 4
            if s.random:  # ε draws among the valid moves only
                assert s.valid[s.action]
            else:  # training: the greedy move, not masked and not corrected (the paper's computer-vision phase)
                assert s.q[s.action] == max(s.q) and not s.corrected


def test_trace_is_reproducible_and_greedy_at_epsilon_zero(trained_run):
    from pipeline.training.agent import load_agent

    _, agent = load_agent(trained_run)
    a = trace_episodes(agent, episodes=2, epsilon=0.0, seed=3, max_steps=6)
    b = trace_episodes(agent, episodes=2, epsilon=0.0, seed=3, max_steps=6)
    assert [t.steps for t in a] == [t.steps for t in b]
    assert not any(s.random for t in a for s in t.steps)
    with pytest.raises(ValueError, match=r"epsilon must be in \[0, 1\]; got 1.5"):
        trace_episodes(agent, epsilon=1.5)


def test_trace_recipe_prints_steps_and_writes_the_csv(trained_run, tmp_path):
    out = tmp_path / "trace.csv"
    recipe = str(ROOT / "recipes" / "trace_policy.py")
    proc = subprocess.run([sys.executable, recipe, f"checkpoint={trained_run}", "episodes=2", "max_steps=5",
                           f"csv={out}"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summaries = [line for line in proc.stdout.splitlines() if line.startswith("episode ")]
    assert len(summaries) == 2
    legend = proc.stdout.splitlines()[0]  # the markers explained before the first step
    assert legend.startswith("legend: ") and all(mark in legend for mark in ("<", "*", "!", "[q]"))
    with open(out) as f:
        rows = list(csv.DictReader(f))
    steps = sum(int(line.split(" in ")[1].split()[0]) for line in summaries)
    assert len(rows) == steps and {r["episode"] for r in rows} == {"0", "1"}
    bad = subprocess.run([sys.executable, recipe, f"checkpoint={trained_run}", "episodes=0"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert bad.returncode == 2 and "error: episodes must be >= 1; got 0" in bad.stderr.splitlines()
    empty = tmp_path / "not-a-run"
    empty.mkdir()
    foreign = subprocess.run([sys.executable, recipe, f"checkpoint={empty}"], capture_output=True, text=True,
                             timeout=300, cwd=ROOT)
    assert foreign.returncode == 2
    assert f"error: checkpoint='{empty}' is not a canopy run directory (no config.yaml in it)" in foreign.stderr
