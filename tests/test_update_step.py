"""The learning round that training and missions share (pipeline/training/update_step.py): schedules set for the
frame count, the acting copy refreshed, a mission learning as training does."""

from __future__ import annotations

import copy

import pytest
import torch

from pipeline.evaluation.mission import mission_spec
from pipeline.evaluation.protocol import fly
from pipeline.training.agent import build_agent
from pipeline.training.run_config import compose_main
from pipeline.training.update_step import UpdateStep, learner_device

GRID_ONLY = ["env.render=false", "algo.image_branch=false", "algo.plan_prior=false", "learner.lr=0.001",
             "learner.lr_final=0.0001", "learner.lr_decay_frames=1000", "learner.batch_size=8"]


@pytest.fixture(scope="module")
def agent():
    cfg = compose_main(GRID_ONLY)
    agent = build_agent(cfg)
    fly(agent, mission_spec("F100"), mode="computer_vision", max_decision_maps=3, max_steps=20, learn=False)
    return agent


def fill(agent) -> None:
    """Two decision maps' transitions in the replay, from a flight that learns."""
    fly(agent, mission_spec("F100"), mode="computer_vision", max_decision_maps=2, max_steps=20, learn=True)


def test_the_learning_rate_follows_the_frame_count(agent):
    fill(agent)
    step = UpdateStep(agent.learner, agent.replay, agent.learner_cfg, None, learner_device(agent.learner))
    assert step.ready()
    step(500)
    # halfway through the decay: 1e-3 + (1e-4 - 1e-3) * 500 / 1000
    assert agent.learner.optimizer.param_groups[0]["lr"] == pytest.approx(5.5e-4)
    step(5000)
    assert agent.learner.optimizer.param_groups[0]["lr"] == pytest.approx(1e-4)


def test_a_mission_that_learns_uses_the_schedule_at_the_agents_frames(agent):
    agent.frames = 0
    agent.learner.set_lr(1e-3)
    report = fly(agent, mission_spec("F100"), mode="computer_vision", max_decision_maps=2, max_steps=20, learn=True)
    assert report.updates >= 1 and agent.frames == report.steps  # the clock moves with the mission's steps
    # the last update follows the last map's last step: the schedule at frames_before (0) + every step flown
    assert agent.learner.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3 - 9e-4 * min(report.steps / 1000, 1))


def test_the_acting_copy_gets_the_learned_weights(agent):
    fill(agent)
    acting = copy.deepcopy(agent.q_net)
    before = {k: v.clone() for k, v in acting.state_dict().items()}
    step = UpdateStep(agent.learner, agent.replay, agent.learner_cfg, None, learner_device(agent.learner),
                      q_net=agent.q_net, acting_net=acting)
    losses, samples = step(10_000, updates=2)
    assert len(losses) == 2 and len(samples) == 2
    after = acting.state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before)  # it moved
    assert all(torch.equal(after[k], v) for k, v in agent.q_net.state_dict().items())  # to the learner's weights
