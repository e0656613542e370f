"""Prioritised replay (`learner.prioritized`): TorchRL's PrioritizedSampler over flat tensors, numbers by hand."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from modules import LearnerConfig
from pipeline.training.checkpoint import CheckpointError
from pipeline.training.prioritized_replay import FlatTree
from pipeline.training.replay import make_replay_buffer
from tests.test_pipeline import GRID_ONLY, TINY, compose_config


def _filled(values: list[float]) -> FlatTree:
    tree = FlatTree(len(values), "sum")
    tree[torch.arange(len(values))] = torch.tensor(values)
    return tree


def test_the_flat_tree_sums_and_finds_the_slot_of_each_mass():
    tree = _filled([1.0, 2.0, 3.0, 4.0])
    assert tree.query(0, 4) == 10.0 and tree.query(1, 3) == 5.0
    # slot i holds the masses [sum(v[:i]), sum(v[:i+1])): [0, 1) [1, 3) [3, 6) [6, 10)
    assert tree.scan_lower_bound([0.0, 0.99, 1.0, 2.5, 3.0, 9.99]).tolist() == [0, 0, 1, 1, 2, 3]
    empty_first = _filled([0.0, 2.0, 0.0, 3.0])
    assert empty_first.scan_lower_bound([0.0, 1.99, 2.0]).tolist() == [1, 1, 3]  # an empty slot is never drawn
    low = FlatTree(3, "min")
    low[torch.tensor([0, 1])] = torch.tensor([5.0, 2.0])
    assert low.query(0, 2) == 2.0  # slot 2 was never written: not the min
    with pytest.raises(ValueError, match="reduction must be sum or min; got 'max'"):
        FlatTree(3, "max")


def _replay(alpha: float, seed: int = 0):
    replay = make_replay_buffer(8, 4, priority=(alpha, 1.0), seed=seed)
    replay.extend(TensorDict({"x": torch.arange(4.0)}, batch_size=[4]))
    errors = TensorDict({"index": torch.arange(4), "td_error": torch.tensor([[1.0], [4.0], [9.0], [16.0]])}, [4])
    replay.update_tensordict_priority(errors)  # what the train loop does with the loss's squared TD errors
    return replay


def test_transitions_are_drawn_by_their_td_error_and_weighted_back():
    replay = _replay(alpha=0.5)  # p = (δ²)^0.5 = |δ| = 1, 2, 3, 4
    draws = torch.cat([replay.sample()["index"] for _ in range(5000)])
    share = torch.bincount(draws, minlength=4) / len(draws)
    assert torch.allclose(share, torch.tensor([0.1, 0.2, 0.3, 0.4]), atol=0.015), share
    batch = replay.sample()
    # importance weights (p_i / p_min)^-β with β = 1: 1, 1/2, 1/3, 1/4
    expected = 1.0 / (batch["index"].float() + 1.0)
    assert torch.allclose(batch["priority_weight"], expected, atol=1e-5) and batch["priority_weight"].dtype == \
        torch.float32
    replay.extend(TensorDict({"x": torch.tensor([9.0])}, batch_size=[1]))
    assert replay.sampler._sum_tree[torch.tensor([4])].item() == pytest.approx(4.0)  # a new one at the max seen


def test_sampling_repeats_from_the_seed_and_from_a_saved_state():
    a, b, other = _replay(1.0, seed=3), _replay(1.0, seed=3), _replay(1.0, seed=4)
    first = [a.sample()["index"] for _ in range(20)]
    assert all(torch.equal(x, b.sample()["index"]) for x in first)
    assert not all(torch.equal(x, other.sample()["index"]) for x in first)
    state = a.sampler.state_dict()
    ahead = [a.sample()["index"] for _ in range(10)]
    restored = make_replay_buffer(8, 4, priority=(0.2, 0.2), seed=99)
    restored.sampler.load_state_dict(state)  # alpha, beta, priorities and the generator all come back
    assert restored.sampler.alpha == 1.0 and restored.sampler.beta == 1.0
    restored.extend(TensorDict({"x": torch.arange(4.0)}, batch_size=[4]))  # storage content, as ReplayState
    restored.sampler.load_state_dict(state)  # does it
    assert all(torch.equal(x, restored.sample()["index"]) for x in ahead)
    with pytest.raises(ValueError, match="the saved priorities cover 8 slots; this replay has 16"):
        make_replay_buffer(16, 4, priority=(1.0, 1.0)).sampler.load_state_dict(state)


def test_the_importance_exponent_anneals_to_one():
    config = LearnerConfig(prioritized=True, priority_beta=0.4, priority_beta_frames=30_000)
    assert [config.priority_beta_at(f) for f in (0, 15_000, 30_000, 60_000)] == pytest.approx([0.4, 0.7, 1.0, 1.0])


def test_a_prioritized_run_learns_from_its_priorities_and_resumes_into_the_uninterrupted_run(tmp_path):
    from pipeline.training.train import train

    def run(name: str, frames: int, *extra: str, prioritized: bool = True):
        changes = [f"train.max_frames={frames}", f"learner.prioritized={str(prioritized).lower()}"]
        t = train(compose_config(*TINY, *GRID_ONLY, "logger=none", "evaluation.episodes=0", "train.checkpoint_every=2",
                                 f"run.dir={tmp_path / name}", *changes, *extra), changes)
        t.close()
        return t, [{k: v for k, v in r.items() if k != "wall_time"} for r in t.run.read_metrics()]

    whole, whole_metrics = run("whole", 128)
    priorities = whole.agent.replay.sampler._sum_tree.values[:len(whole.agent.replay)]
    assert len(set(priorities.tolist())) > len(priorities) // 2  # the updates set them; new ones start at the max
    assert whole.agent.replay.sampler.beta == pytest.approx(0.4 + 0.6 * 128 / 30_000, abs=0.01)
    run("split", 64)
    resumed, resumed_metrics = run("split", 128, f"resume={tmp_path / 'split'}")
    assert resumed_metrics == whole_metrics
    assert torch.equal(resumed.agent.replay.sampler._sum_tree.values, whole.agent.replay.sampler._sum_tree.values)
    run("uniform", 64, prioritized=False)
    with pytest.raises(CheckpointError, match=r"^the checkpoint's replay has no priorities \(it was saved with "
                                              r"learner.prioritized=false\); resume it with"):
        run("uniform", 128, f"resume={tmp_path / 'uniform'}")
