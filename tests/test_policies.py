"""Policy Setting (ε-greedy over valid moves, Algorithm 1) and the action-control correction."""

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Categorical

from envs import Outcome
from modules import ActionControl, ValidEGreedyModule, action_counts, make_policy

T, F = True, False


def _stub_q_network() -> TensorDictModule:
    """Q-values read straight from the "q" key, so each test chooses the greedy action by hand."""
    return TensorDictModule(nn.Identity(), in_keys=["q"], out_keys=["action_value"])


def test_correction_takes_the_valid_move_closest_to_t_cell():
    td = TensorDict(
        action=torch.tensor([1, 0, 3, 2]),
        action_mask=torch.tensor([[T, F, T, T], [T, T, F, F], [F, T, T, F], [F, F, T, F]]),
        # Row 0: move 1 (0.5 away) is the closest but blocked; of the valid 0, 2, 3 the closest is 2 (1.0).
        # Row 1: move 0 is valid -> kept. Row 2: move 3 invalid; valid 1 (4.0), 2 (2.5) -> 2.
        # Row 3: move 2 is valid -> kept even though it is the farthest.
        target_distance=torch.tensor(
            [[3.0, 0.5, 1.0, 2.0], [2.0, 1.0, 0.1, 0.1], [0.0, 4.0, 2.5, 1.0], [1.0, 1.0, 9.0, 1.0]]
        ),
        explored=torch.tensor([F, F, F, F]),
        batch_size=[4],
    )
    out = ActionControl(enabled=True)(td.clone())
    assert out["action"].tolist() == [2, 0, 2, 2]
    assert out["corrected"].tolist() == [T, F, T, F]


def test_correction_switched_off_keeps_the_prediction():
    td = TensorDict(
        action=torch.tensor([1]),
        action_mask=torch.tensor([[T, F, T, T]]),
        target_distance=torch.tensor([[3.0, 0.5, 1.0, 2.0]]),
        batch_size=[1],
    )
    out = ActionControl(enabled=False)(td)
    assert out["action"].tolist() == [1]
    assert out["corrected"].tolist() == [F]


def test_correction_leaves_exploration_and_dead_ends_alone():
    td = TensorDict(
        action=torch.tensor([1, 2]),
        action_mask=torch.tensor([[T, F, T, T], [F, F, F, F]]),
        target_distance=torch.tensor([[3.0, 0.5, 1.0, 2.0], [1.0, 2.0, 3.0, 4.0]]),
        explored=torch.tensor([T, F]),  # row 0 is "exploring == False" in Algorithm 1; row 1 has no valid move
        batch_size=[2],
    )
    out = ActionControl(enabled=True)(td)
    assert out["action"].tolist() == [1, 2]
    assert out["corrected"].tolist() == [F, F]


def test_epsilon_greedy_never_emits_a_masked_action():
    torch.manual_seed(0)
    n = 5000
    mask = torch.rand(n, 4) < 0.5
    mask[torch.arange(n), torch.randint(4, (n,))] = True  # at least one valid move per step
    greedy = torch.zeros(n, dtype=torch.long)
    module = ValidEGreedyModule(Categorical(4), epsilon=1.0)
    out = module(TensorDict(action=greedy, action_mask=mask, batch_size=[n]))
    assert out["explored"].all()
    assert mask.gather(-1, out["action"].unsqueeze(-1)).all()
    # every valid move is drawn, not only one
    assert torch.bincount(out["action"], minlength=4).min() > n / 8


def test_epsilon_greedy_explores_at_rate_epsilon_and_keeps_the_greedy_action_otherwise():
    torch.manual_seed(1)
    n = 20_000
    mask = torch.zeros(n, 4, dtype=torch.bool)
    mask[:, 2] = True  # a random valid draw can only be 2
    greedy = torch.full((n,), 2, dtype=torch.long)  # equal to the draw: the flag must not rely on a change
    module = ValidEGreedyModule(Categorical(4), epsilon=0.1)
    out = module(TensorDict(action=greedy.clone(), action_mask=mask, batch_size=[n]))
    rate = out["explored"].float().mean().item()
    assert abs(rate - 0.1) < 0.01  # binomial sd is 0.002
    assert torch.equal(out["action"], greedy)
    none = ValidEGreedyModule(Categorical(4), epsilon=0.0)(
        TensorDict(action=torch.tensor([1, 3]), action_mask=torch.ones(2, 4, dtype=torch.bool), batch_size=[2])
    )
    assert none["action"].tolist() == [1, 3]
    assert not none["explored"].any()


def test_epsilon_revisit_explores_more_only_after_a_revisit_and_never_emits_a_masked_action():
    # ε = 0.1, ε_revisit = 0.5: steps after a revisit (outcome 2) explore at 0.5 in all (a second draw at
    # p = (0.5 - 0.1) / 0.9 = 4/9 where the first kept the greedy move), other steps at 0.1.
    torch.manual_seed(2)
    n = 40_000
    outcome = torch.tensor([2, 1, 0, 3] * (n // 4))  # revisit, valid, reset, blocked
    mask = torch.ones(n, 4, dtype=torch.bool)
    mask[:, 3] = False
    module = ValidEGreedyModule(Categorical(4), 0.1, epsilon_revisit=0.5, revisit_code=int(Outcome.REVISIT))
    out = module(TensorDict(action=torch.zeros(n, dtype=torch.long), action_mask=mask, outcome=outcome,
                            batch_size=[n]))
    explored = out["explored"].float()
    assert abs(explored[outcome == 2].mean().item() - 0.5) < 0.015  # binomial sd 0.005
    for other in (0, 1, 3):
        assert abs(explored[outcome == other].mean().item() - 0.1) < 0.01
    assert mask.gather(-1, out["action"].unsqueeze(-1)).all()
    assert (out["action"][~out["explored"]] == 0).all()  # the greedy move wherever nothing was drawn
    assert abs(float(module.eps) - 0.1) < 1e-7  # the second draw's rate does not leak into ε
    # Without the option the module neither reads nor needs the outcome.
    plain = ValidEGreedyModule(Categorical(4), 0.1)
    assert "outcome" not in plain.in_keys and "outcome" in module.in_keys
    with pytest.raises(ValueError, match=r"epsilon_revisit must be in \[epsilon \(0.1\), 1\] or null; got 0.05"):
        ValidEGreedyModule(Categorical(4), 0.1, epsilon_revisit=0.05)
    with pytest.raises(ValueError, match=r"epsilon_revisit needs revisit_code"):
        ValidEGreedyModule(Categorical(4), 0.1, epsilon_revisit=0.5)  # the code is the env's, never guessed


def test_epsilon_greedy_single_env_step_leaves_the_env_spec_unmasked():
    spec = Categorical(4)
    module = ValidEGreedyModule(spec, epsilon=1.0)
    out = module(TensorDict(action=torch.tensor(0), action_mask=torch.tensor([F, F, F, T]), batch_size=[]))
    assert out["action"].item() == 3
    assert out["explored"].item()
    assert spec.mask is None


def _policy_input() -> TensorDict:
    return TensorDict(
        q=torch.tensor([[0.0, 5.0, 1.0, 2.0], [4.0, 0.0, 0.0, 3.0]]),
        action_mask=torch.tensor([[T, F, T, T], [F, T, T, T]]),
        target_distance=torch.tensor([[2.0, 0.0, 3.0, 1.0], [0.0, 2.0, 1.5, 2.0]]),
        batch_size=[2],
    )


def test_mission_policy_unmasked_argmax_then_correction():
    # Greedy over all moves: 1 and 0, both invalid; corrected to the valid moves closest to T_cell: 3 and 2.
    policy = make_policy(_stub_q_network(), epsilon=0.0, correction=True, greedy_masked=False)
    out = policy(_policy_input())
    assert out["action"].tolist() == [3, 2]
    assert out["corrected"].tolist() == [T, T]
    assert action_counts(out) == {"predictions": 2, "corrections": 2, "random": 0}


def test_training_policy_executes_the_prediction_uncorrected():
    policy = make_policy(_stub_q_network(), epsilon=0.0, correction=False, greedy_masked=False)
    out = policy(_policy_input())
    assert out["action"].tolist() == [1, 0]
    assert action_counts(out) == {"predictions": 2, "corrections": 0, "random": 0}


def test_masked_argmax_makes_the_correction_idle():
    # QValueModule masks first: argmax over valid moves is 3 (2.0) and 3 (3.0), never corrected.
    policy = make_policy(_stub_q_network(), epsilon=0.0, correction=True, greedy_masked=True)
    out = policy(_policy_input())
    assert out["action"].tolist() == [3, 3]
    assert not out["corrected"].any()


def test_action_counts_add_up_to_the_steps():
    td = TensorDict(explored=torch.tensor([T, F, F, F, T]), corrected=torch.tensor([F, T, F, F, F]), batch_size=[5])
    counts = action_counts(td)
    assert counts == {"predictions": 3, "corrections": 1, "random": 2}
    assert counts["predictions"] + counts["random"] == 5 and counts["corrections"] <= counts["predictions"]


def test_epsilon_anneals_linearly_over_the_frames_it_acts_on():
    # 1.0 -> 0.1 over 1 000 frames: after 250 frames ε = 1 - 0.9 * 250 / 1000 = 0.775; from 1 000 on, 0.1.
    explorer = ValidEGreedyModule(Categorical(4), 0.1, epsilon_start=1.0, anneal_frames=1000)
    td = TensorDict(action=torch.zeros(250, dtype=torch.int64), action_mask=torch.ones(250, 4, dtype=torch.bool),
                    batch_size=[250])
    explorer(td.clone())
    assert abs(float(explorer.eps) - 0.775) < 1e-6
    for _ in range(4):
        explorer(td.clone())
    assert abs(float(explorer.eps) - 0.1) < 1e-7  # clipped at the end value
    constant = ValidEGreedyModule(Categorical(4), 0.1, epsilon_start=1.0, anneal_frames=0)  # the paper: 0.1
    constant(td.clone())
    assert abs(float(constant.eps) - 0.1) < 1e-7
    resumed = ValidEGreedyModule(Categorical(4), 0.1, epsilon_start=1.0, anneal_frames=1000)
    resumed.step(500)  # what a resume does with the frames already collected
    assert abs(float(resumed.eps) - 0.55) < 1e-6
