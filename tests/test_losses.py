"""TD targets of DQN*, DDQN* and EDDQN worked out by hand (Eqs. ddqn, eddqn), DRQN* on sequences, the learner."""

import csv
import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import LazyTensorStorage, SliceSampler, TensorDictReplayBuffer
from torchrl.envs.utils import step_mdp

from modules import (
    DDQNStarLoss,
    DQNStarLoss,
    DRQNet,
    EDDQNLoss,
    LearnerConfig,
    NetworkConfig,
    make_learner,
    make_loss,
    make_policy,
    make_q_network,
)

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater:UserWarning")
PLAIN = NetworkConfig(visit_plane=False, uav_readout=False, camera_map=False,
                      plan_prior=False)  # the conv branch on m̂ and the frame, nothing added

T, F = True, False
GAMMA = 0.5
# Q(s) = W[:, s] for one-hot states s0, s1, s2: a table, so every target below is arithmetic.
ONLINE = torch.tensor(
    [
        # s0    s1   s2
        [10.0, 1.0, 0.0],
        [10.0, 3.0, 0.0],
        [10.0, 2.0, 0.0],
        [10.0, 0.0, 0.0],
    ]
)
TARGET = torch.tensor(
    [
        [0.0, 5.0, 100.0],
        [0.0, 1.0, 100.0],
        [0.0, 4.0, 100.0],
        [0.0, 7.0, 100.0],
    ]
)


def _table_loss(cls: type[DQNStarLoss], **kwargs) -> DQNStarLoss:
    table = TensorDictModule(nn.Linear(3, 4, bias=False), in_keys=["obs"], out_keys=["action_value"])
    loss = cls(table, gamma=GAMMA, **kwargs)
    table.module.weight.data.copy_(ONLINE)
    (target_weight,) = loss.target_value_network_params.values(True, True)
    target_weight.data.copy_(TARGET)
    return loss


def _batch() -> TensorDict:
    s0, s1, s2 = torch.eye(3)
    all_valid = [T, T, T, T]
    return TensorDict(
        obs=torch.stack([s0, s0, s0, s0]),
        action=torch.tensor([0, 1, 2, 3]),
        # Transition A took move 0 although it was invalid (no correction in the CV phase): its Q-value is
        # still the raw 10, not a masked -inf.
        action_mask=torch.tensor([[F, T, T, T], all_valid, all_valid, all_valid]),
        next=TensorDict(
            obs=torch.stack([s1, s1, s2, s1]),
            # B: moves 1 and 3 are invalid in s'.
            action_mask=torch.tensor([all_valid, [T, F, T, F], all_valid, all_valid]),
            reward=torch.tensor([[-0.04], [-0.25], [1.0], [-0.04]]),
            # C reached the goal (terminated); D was truncated by the step limit (bootstraps as usual).
            done=torch.tensor([[F], [F], [T], [T]]),
            terminated=torch.tensor([[F], [F], [T], [F]]),
            batch_size=[4],
        ),
        batch_size=[4],
    )


# y by hand, gamma = 0.5; Q_online(s1) = [1, 3, 2, 0], Q_target(s1) = [5, 1, 4, 7], s2 is terminal.
#   A, D: DQN*  -0.04 + 0.5 * max[5, 1, 4, 7] = 3.46
#         DDQN* argmax Q_online(s1) = 1 -> -0.04 + 0.5 * Q_target(s1, 1) = 0.46;  EDDQN -0.04 - 0.5 = -0.54
#   B (masked, valid {0, 2}): DQN* -0.25 + 0.5 * max[5, 4] = 2.25
#         DDQN* argmax over [1, 2] -> move 2 -> -0.25 + 0.5 * 4 = 1.75;  EDDQN -0.25 - 2 = -2.25
#   C:    y = r = 1.0 for all (the 100s of the terminal state are cut)
MASKED_TARGETS = {
    DQNStarLoss: [3.46, 2.25, 1.0, 3.46],
    DDQNStarLoss: [0.46, 1.75, 1.0, 0.46],
    EDDQNLoss: [-0.54, -2.25, 1.0, -0.54],
}
# B with an argmax over all moves: DQN* -0.25 + 0.5 * 7 = 3.25; DDQN* move 1 -> -0.25 + 0.5 * 1 = 0.25;
# EDDQN -0.25 - 0.5 = -0.75.
UNMASKED_B = {DQNStarLoss: 3.25, DDQNStarLoss: 0.25, EDDQNLoss: -0.75}


@pytest.mark.parametrize("cls", [DQNStarLoss, DDQNStarLoss, EDDQNLoss])
def test_targets_by_hand_with_masked_next_action(cls):
    loss = _table_loss(cls)
    batch = _batch()
    out = loss(batch)
    y = torch.tensor(MASKED_TARGETS[cls])
    expected_td_error = (10.0 - y) ** 2  # Q_online(s0, a) = 10 for every a
    torch.testing.assert_close(batch["td_error"].squeeze(-1), expected_td_error)
    torch.testing.assert_close(out["loss"], expected_td_error.mean())


@pytest.mark.parametrize("cls", [DQNStarLoss, DDQNStarLoss, EDDQNLoss])
def test_targets_by_hand_with_unmasked_next_action(cls):
    loss = _table_loss(cls, mask_next_action=False)
    batch = _batch()
    loss(batch)
    y = torch.tensor(MASKED_TARGETS[cls])
    y[1] = UNMASKED_B[cls]
    torch.testing.assert_close(batch["td_error"].squeeze(-1), (10.0 - y) ** 2)


def test_eddqn_is_ddqn_with_the_bootstrap_subtracted():
    batch = _batch()
    ddqn = _table_loss(DDQNStarLoss).value_estimator.value_estimate(batch.clone())
    eddqn = _table_loss(EDDQNLoss).value_estimator.value_estimate(batch.clone())
    reward = batch["next", "reward"]
    torch.testing.assert_close(eddqn - reward, -(ddqn - reward))


def test_gradient_flows_through_the_online_network_only():
    loss = _table_loss(EDDQNLoss)
    optimizer = torch.optim.SGD(loss.parameters(), lr=0.1)
    loss(_batch())["loss"].backward()
    (weight,) = loss.value_network_params.values(True, True)
    assert weight.grad[:, 0].abs().sum() > 0  # s0 is the only current state
    assert torch.equal(weight.grad[:, 1:], torch.zeros(4, 2))  # s1, s2 only appear as next states
    optimizer.step()
    (target_weight,) = loss.target_value_network_params.values(True, True)
    assert torch.equal(target_weight, TARGET)


def test_hard_target_copy_every_c_updates():
    config = LearnerConfig(target_update_interval=3, lr=0.1)
    table = TensorDictModule(nn.Linear(3, 4, bias=False), in_keys=["obs"], out_keys=["action_value"])
    learner = make_learner("ddqn", table, config=config)
    (online,) = learner.loss.value_network_params.values(True, True)
    (target,) = learner.loss.target_value_network_params.values(True, True)
    initial = target.detach().clone()
    for _ in range(2):
        learner.update(_batch())
    assert torch.equal(target, initial)  # two updates: not copied yet
    learner.update(_batch())
    assert torch.equal(target, online.detach())  # the third update copies θ to θ̂
    learner.update(_batch())
    assert not torch.equal(target, online.detach())


def test_the_learning_rate_decays_linearly_over_frames_to_lr_final_and_stays():
    config = LearnerConfig(lr=1e-3, lr_final=1e-4, lr_decay_frames=30_000)
    # 1e-3 + (1e-4 - 1e-3) * f / 30 000: a quarter of the way (7 500 frames) is 1e-3 - 2.25e-4.
    assert [config.lr_at(f) for f in (0, 7_500, 30_000, 90_000)] == pytest.approx([1e-3, 7.75e-4, 1e-4, 1e-4])
    assert LearnerConfig().lr_at(90_000) == 1e-3  # lr_final null: the paper's constant rate
    table = TensorDictModule(nn.Linear(3, 4, bias=False), in_keys=["obs"], out_keys=["action_value"])
    learner = make_learner("ddqn", table, config=config)
    learner.set_lr(config.lr_at(7_500))
    assert [g["lr"] for g in learner.optimizer.param_groups] == pytest.approx([7.75e-4])
    with pytest.raises(ValueError, match=r"lr_final must be in \(0, lr \(0.001\)\] or null; got 0.01"):
        LearnerConfig(lr_final=0.01)
    with pytest.raises(ValueError, match="lr_decay_frames must be an int >= 1; got 0"):
        LearnerConfig(lr_final=1e-4, lr_decay_frames=0)


def test_paper_preset_is_the_table_and_defaults_differ_only_where_measured():
    config = LearnerConfig.paper()
    assert (config.gamma, config.lr, config.betas, config.batch_size) == (0.95, 1e-3, (0.9, 0.999), 32)
    assert (config.buffer_size, config.target_update_interval) == (800, 10)
    assert (config.epsilon_train, config.epsilon_mission, config.mask_next_action) == (0.1, 0.05, True)
    assert (config.epsilon_start, config.epsilon_anneal_frames, config.greedy_masked) == (0.1, 0, False)
    tuned = LearnerConfig()
    differ = {f.name for f in dataclasses.fields(LearnerConfig) if getattr(tuned, f.name) != getattr(config, f.name)}
    assert differ == {"buffer_size", "target_update_interval", "epsilon_start", "epsilon_anneal_frames",
                      "greedy_masked", "image_lr_scale", "clutter_weight"}
    with pytest.raises(ValueError, match="gamma must be in"):
        dataclasses.replace(config, gamma=1.5)
    learner = make_learner("eddqn", make_q_network("eddqn", network=PLAIN), config=config)
    assert learner.loss.value_estimator.gamma.item() == pytest.approx(0.95)
    assert learner.optimizer.defaults["lr"] == 1e-3 and learner.optimizer.defaults["betas"] == (0.9, 0.999)
    assert learner.target_updater.value_network_update_interval == 10
    assert len(learner.optimizer.param_groups) == 1  # the paper's one rate for the whole network


def test_branch_i_learns_at_its_share_of_the_rate_and_follows_the_schedule():
    net = make_q_network("ddqn", network=PLAIN)
    learner = make_learner("ddqn", net, config=LearnerConfig(lr=1e-3, image_lr_scale=0.1))
    rest, image = learner.optimizer.param_groups
    branch = {id(p) for p in net.module.encoder.image_branch.parameters()}
    assert {id(p) for p in image["params"]} == branch and not branch & {id(p) for p in rest["params"]}
    assert (rest["lr"], image["lr"]) == (1e-3, pytest.approx(1e-4))
    learner.set_lr(5e-4)  # a decaying rate (learner.lr_final) keeps the ratio
    assert (rest["lr"], image["lr"]) == (5e-4, pytest.approx(5e-5))


def test_make_loss_picks_the_target_rule_and_rejects_unknown_names():
    table = TensorDictModule(nn.Linear(3, 4, bias=False), in_keys=["obs"], out_keys=["action_value"])
    assert type(make_loss("eddqn", table)) is EDDQNLoss
    assert type(make_loss("ddqn", table)) is DDQNStarLoss
    assert type(make_loss("dqn", table)) is DQNStarLoss
    with pytest.raises(ValueError, match=r"^algo must be one of eddqn, ddqn, dqn, drqn100, drqn1000; got 'ddpg'$"):
        make_loss("ddpg", table)


def test_bootstrap_has_no_dropout_and_the_policy_mode_is_restored():
    net = make_q_network("eddqn", network=PLAIN)
    policy = make_policy(net)  # eval mode
    loss = make_loss("eddqn", net)
    g = torch.Generator().manual_seed(0)
    batch = TensorDict(
        image=torch.rand(8, 1, 84, 84, generator=g),
        decision_map=torch.rand(8, 10, 10, generator=g),
        action=torch.randint(4, (8,), generator=g),
        next=TensorDict(
            image=torch.rand(8, 1, 84, 84, generator=g),
            decision_map=torch.rand(8, 10, 10, generator=g),
            action_mask=torch.ones(8, 4, dtype=torch.bool),
            reward=torch.zeros(8, 1),
            done=torch.zeros(8, 1, dtype=torch.bool),
            terminated=torch.zeros(8, 1, dtype=torch.bool),
            batch_size=[8],
        ),
        batch_size=[8],
    )
    targets = [loss.value_estimator.value_estimate(batch.clone()) for _ in range(2)]
    torch.testing.assert_close(targets[0], targets[1])
    loss(batch)
    assert not net.training and not policy.training


# ---------------------------------------------------------------- DRQN*: sequences from a slice sampler


def _obs(g: torch.Generator) -> TensorDict:
    return TensorDict(
        image=torch.rand(1, 84, 84, generator=g) * 2 - 1,
        decision_map=torch.rand(10, 10, generator=g) * 2 - 1,
        action_mask=torch.rand(4, generator=g) < 0.7,
    )


def _episode(net: DRQNet, length: int, seed: int) -> TensorDict:
    """A rollout as a collector would record it: the hidden state travels through ("next", ...)."""
    g = torch.Generator().manual_seed(seed)
    hidden = net.lstm.lstm.hidden_size
    td = _obs(g)
    td.update(
        is_init=torch.ones(1, dtype=torch.bool),
        done=torch.zeros(1, dtype=torch.bool),
        terminated=torch.zeros(1, dtype=torch.bool),
        recurrent_state_h=torch.zeros(1, hidden),
        recurrent_state_c=torch.zeros(1, hidden),
    )
    steps = []
    for t in range(length):
        td = net(td)
        td["action"] = torch.randint(4, (), generator=g)
        last = t == length - 1
        td["next"].update(_obs(g))
        td["next"].update(
            reward=torch.full((1,), -0.04),
            done=torch.tensor([last]),
            terminated=torch.tensor([last]),
            is_init=torch.zeros(1, dtype=torch.bool),
        )
        steps.append(td.exclude("action_value", "features", "lstm_features").clone())
        td = step_mdp(td)
    return torch.stack(steps)


def _stepwise_q(net: DRQNet, obs_seq: TensorDict, h0: torch.Tensor, c0: torch.Tensor) -> torch.Tensor:
    """Q-values of a step-by-step run from the stored initial state: the reference for the sequence pass."""
    h, c, out = h0, c0, []
    for t in range(obs_seq.shape[0]):
        td = obs_seq[t].clone()
        td.update(recurrent_state_h=h, recurrent_state_c=c, is_init=torch.zeros(1, dtype=torch.bool))
        td = net(td)
        h, c = td["next", "recurrent_state_h"], td["next", "recurrent_state_c"]
        out.append(td["action_value"])
    return torch.stack(out)


def test_drqn_targets_run_the_target_lstm_from_the_stored_state():
    net = DRQNet(100, network=PLAIN).eval()
    episode = _episode(net, length=6, seed=0)
    loss = make_loss("drqn100", net, config=LearnerConfig(gamma=GAMMA)).eval()
    with torch.no_grad():
        for p in loss.target_value_network_params.values(True, True):
            p.add_(0.05 * torch.randn_like(p))  # θ̂ ≠ θ
    window = episode[2:5].unsqueeze(0)  # a slice that starts mid-episode, [batch 1, time 3]
    batch = window.clone()
    loss(batch)

    h0, c0 = window[0, 0]["recurrent_state_h"], window[0, 0]["recurrent_state_c"]
    keys = ["image", "decision_map"]
    q = _stepwise_q(net, window[0].select(*keys), h0, c0)
    chosen = q.gather(-1, window[0]["action"].view(-1, 1))
    # Target: θ̂ run over [s_0, s'_0, s'_1, s'_2] from s_0's stored state, masked max over s'_t.
    sequence = torch.cat([window[0, :1].select(*keys), window[0]["next"].select(*keys)])
    with loss.target_value_network_params.to_module(loss.value_network):
        q_next = _stepwise_q(net, sequence, h0, c0)[1:]
    mask = window[0]["next", "action_mask"]
    v = q_next.masked_fill(~mask, float("-inf")).max(-1, keepdim=True).values
    terminated = window[0]["next", "terminated"]
    y = window[0]["next", "reward"] + GAMMA * (~terminated) * v
    torch.testing.assert_close(batch["td_error"][0], (chosen - y) ** 2, rtol=1e-4, atol=1e-5)


def test_drqn_learns_on_slice_sampler_batches_and_rejects_flat_ones():
    net = DRQNet(100, network=PLAIN).eval()
    data = torch.cat([_episode(net, length=5, seed=s) for s in range(3)])
    buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(800),
        sampler=SliceSampler(slice_len=4, end_key=("next", "done"), strict_length=True),
        batch_size=8,
    )
    buffer.extend(data)
    batch = buffer.sample().reshape(2, 4)
    # each slice is one episode's consecutive steps
    assert torch.equal(batch["decision_map"][:, 1:], batch["next", "decision_map"][:, :-1])
    learner = make_learner("drqn100", net)
    assert torch.isfinite(learner.update(batch))
    with pytest.raises(ValueError, match=r"reshape the SliceSampler batch to \(num_slices, slice_len\)"):
        learner.loss(batch.reshape(-1))


# ---------------------------------------------------------------- the Q-value decay recipe, end to end


def run_q_value_decay(out: Path, *overrides: str) -> dict:
    run = subprocess.run(
        [sys.executable, "recipes/q_value_decay.py", "rounds=2", "samples=8", f"run.dir={out}", *overrides],
        cwd=Path(__file__).resolve().parents[1],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MPLBACKEND": "Agg", "WANDB_MODE": "offline"},
    )
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads((out / "summary.json").read_text())


def test_q_value_decay_recipe_writes_box_plots_and_values(tmp_path):
    both = run_q_value_decay(tmp_path)
    assert (tmp_path / "q_value_decay_ddqn.png").stat().st_size > 0
    assert (tmp_path / "q_value_decay_eddqn.png").stat().st_size > 0
    for algo in ("ddqn", "eddqn"):
        assert len(both[algo]["median_per_round"]) == 3  # the initial values and two rounds
    # the same initial network for both: round 0 is identical
    assert both["ddqn"]["median_per_round"][0] == both["eddqn"]["median_per_round"][0]
    assert both["ddqn"]["self_loop_fixed_point"] == pytest.approx(-0.04 / 0.05)
    assert both["eddqn"]["self_loop_fixed_point"] == pytest.approx(-0.04 / 1.95)
    with open(tmp_path / "q_values.csv") as f:
        assert len(list(csv.reader(f))) == 1 + 2 * 3 * 8
    # An algorithm's panel is the same whichever algorithms ran before it (the same random draws for each).
    alone = run_q_value_decay(tmp_path / "eddqn_alone", "algos=[eddqn]")
    assert alone["eddqn"]["median_per_round"] == both["eddqn"]["median_per_round"]
    assert both["ddqn"]["median_per_round"][1:] != both["eddqn"]["median_per_round"][1:]  # the rules differ


def test_q_value_decay_recipe_refuses_a_bad_value_with_one_line(tmp_path):
    root = Path(__file__).resolve().parents[1]
    run = subprocess.run([sys.executable, "recipes/q_value_decay.py", "rounds=0", f"run.dir={tmp_path / 'run'}"],
                         cwd=root, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr[-2000:]
    assert [line for line in run.stderr.splitlines() if line.startswith("error:")] == [
        "error: rounds must be an int >= 1; got 0"]
    assert not (tmp_path / "run").exists()
