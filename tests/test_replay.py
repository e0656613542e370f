"""n-step transitions in the replay (`learner.n_steps`, TorchRL's MultiStepTransform), worked out by hand."""

import torch
from tensordict import TensorDict

from pipeline.training.replay import MultiStepTargets, make_replay_buffer

F, T = False, True


def _stretch() -> TensorDict:
    """Eight consecutive steps of one env: obs t, reward t + 1; T_cell reached at step 3 (terminated), the step
    limit at step 6 (truncated)."""
    steps = 8
    terminated = torch.tensor([F, F, F, T, F, F, F, F]).unsqueeze(-1)
    truncated = torch.tensor([F, F, F, F, F, F, T, F]).unsqueeze(-1)
    return TensorDict(obs=torch.arange(steps).float(),
                      next=TensorDict(obs=torch.arange(1, steps + 1).float(),
                                      reward=torch.arange(1, steps + 1).float().unsqueeze(-1),
                                      terminated=terminated, truncated=truncated, done=terminated | truncated,
                                      batch_size=[steps]),
                      batch_size=[steps])


# n = 3, γ = 0.5; a window stops at the first end of an episode:
#   obs 0: 1 + 0.5·2 + 0.25·3 = 2.75, next obs 3, 3 steps, not terminal
#   obs 1: 2 + 0.5·3 + 0.25·4 = 4.5,  next obs 4 (T_cell reached at step 3), 3 steps, terminal
#   obs 2: 3 + 0.5·4 = 5.0,           next obs 4, 2 steps, terminal
#   obs 3: 4,                         next obs 4, 1 step,  terminal
#   obs 4: 5 + 0.5·6 + 0.25·7 = 9.75, next obs 7 (the step limit at step 6), 3 steps, truncated, not terminal
# obs 5-7 wait for the next stretch.
REWARDS, NEXT_OBS, STEPS = [2.75, 4.5, 5.0, 4.0, 9.75], [3.0, 4.0, 4.0, 4.0, 7.0], [3, 3, 2, 1, 3]
TERMINATED, TRUNCATED = [F, T, T, T, F], [F, F, F, F, T]


def test_n_step_transitions_by_hand_end_where_the_episode_does():
    batch = _stretch()
    out = MultiStepTargets(3, 0.5).inv(batch)
    assert set(batch.keys(True, True)) == set(_stretch().keys(True, True))  # the collected batch is left as it was
    assert out["obs"].tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert out["next", "reward"].squeeze(-1).tolist() == REWARDS
    assert out["next", "obs"].tolist() == NEXT_OBS
    assert out["steps_to_next_obs"].squeeze(-1).tolist() == STEPS
    # The window's end flags: obs 1 and 2 bootstrap from nothing (T_cell reached inside their window), where
    # TorchRL's transform alone keeps step 1's and 2's own `terminated` (False) and adds γ^k·v(terminal obs).
    assert out["next", "terminated"].squeeze(-1).tolist() == TERMINATED
    assert out["next", "truncated"].squeeze(-1).tolist() == TRUNCATED
    assert not any("at_window_end" in str(k) for k in out.keys(True, True))


def test_the_replay_stores_n_step_transitions_and_the_estimator_discounts_by_gamma_to_the_k():
    from tensordict.nn import TensorDictModule
    from torch import nn

    from modules.losses import DDQNStarLoss

    replay = make_replay_buffer(16, 5, n_steps=3, gamma=0.5)
    replay.extend(_stretch())
    assert len(replay) == 5  # the last three steps wait for the next stretch
    stored = replay[:]
    assert stored["next", "terminated"].squeeze(-1).tolist() == TERMINATED
    # y = R + γ^k·(1 − terminated)·v(s'), with v(s') = 1
    table = TensorDictModule(nn.Linear(1, 4, bias=False), in_keys=["obs"], out_keys=["action_value"])
    loss = DDQNStarLoss(table, gamma=0.5)
    table.module.weight.data.fill_(0.0)  # the online argmax: move 0
    for weight in loss.target_value_network_params.values(True, True):
        weight.data.fill_(1.0)  # Q̂(s', a) = 1 for every s' and move
    batch = TensorDict(obs=torch.ones(5, 1), action=torch.zeros(5, dtype=torch.long),
                       action_mask=torch.ones(5, 4, dtype=torch.bool),
                       next=TensorDict(obs=torch.ones(5, 1), action_mask=torch.ones(5, 4, dtype=torch.bool),
                                       reward=stored["next", "reward"], terminated=stored["next", "terminated"],
                                       done=stored["next", "done"], batch_size=[5]),
                       steps_to_next_obs=stored["steps_to_next_obs"], batch_size=[5])
    y = loss.value_estimator.value_estimate(batch, target_params=loss.target_value_network_params).squeeze(-1)
    torch.testing.assert_close(y, torch.tensor([2.75 + 0.125, 4.5, 5.0, 4.0, 9.75 + 0.125]))

