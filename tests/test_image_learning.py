"""Branch I can learn: a task whose right move depends only on the camera frame, learned through the main job's
network and learner (issue "The camera is dead"), and the probe that tells whether a network reads its frames."""

import pytest
import torch
from tensordict import TensorDict

from modules import LearnerConfig, NetworkConfig, make_learner, make_q_network
from modules.image_effect import image_effect

LEFT, RIGHT = 2, 3  # the moves of modules.q_network's action order (forward, backward, left, right)


def _frames(bright_left: torch.Tensor, g: torch.Generator) -> torch.Tensor:
    """(N, 1, 84, 84) frames in [-1, 1]: one half bright (0.6), the other dark (-0.6), plus noise."""
    n = bright_left.shape[0]
    frames = torch.full((n, 1, 84, 84), -0.6)
    frames[bright_left, :, :, :42] = 0.6
    frames[~bright_left, :, :, 42:] = 0.6
    return (frames + 0.2 * torch.randn(frames.shape, generator=g)).clamp(-1, 1)


def _states(n: int, g: torch.Generator) -> tuple[TensorDict, torch.Tensor]:
    """The same decision map for every state (T_cell ahead, nothing known), so only the frame tells them apart."""
    bright_left = torch.rand(n, generator=g) < 0.5
    decision_map = torch.ones(n, 10, 10)  # available everywhere
    decision_map[:, 5, 4] = 90 / 127.5 - 1  # the UAV
    decision_map[:, 0, 4] = 200 / 127.5 - 1  # T_cell
    # clutter as the env would write it for these frames: the bright half is open (1), the dark half near (0)
    clutter = torch.cat([bright_left[:, None].expand(n, 5), ~bright_left[:, None].expand(n, 5)], dim=1).float()
    td = TensorDict(image=_frames(bright_left, g), decision_map=decision_map, visits=torch.zeros(n, 10, 10),
                    action_mask=torch.ones(n, 4, dtype=torch.bool), clutter=clutter, batch_size=[n])
    return td, bright_left


def _bandit_batch(n: int, g: torch.Generator) -> TensorDict:
    """One-step episodes: the move towards the bright half pays +1, any other -1 (terminal, so the target is r)."""
    td, bright_left = _states(n, g)
    action = torch.randint(4, (n,), generator=g)
    right_move = torch.where(bright_left, LEFT, RIGHT)
    td["action"] = action
    nxt, _ = _states(n, g)
    nxt.update(reward=torch.where(action == right_move, 1.0, -1.0).unsqueeze(-1),
               done=torch.ones(n, 1, dtype=torch.bool), terminated=torch.ones(n, 1, dtype=torch.bool))
    td["next"] = nxt
    return td


@pytest.fixture(scope="module")
def trained():
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(0)
    # The frame reaches the moves through the Q-head here: no camera map, no plan prior.
    net = make_q_network("ddqn", network=NetworkConfig(visit_plane=True, uav_readout=True, camera_map=False,
                                                       plan_prior=False))
    learner = make_learner("ddqn", net, config=LearnerConfig(precision="fp32"))
    # 60 updates: greedy moves were all right from the 20th on and the probe's dq/spread 0.23 at the 60th (0.11 at
    # the 20th, 0.25 from the 80th; the bar is 0.1), measured every 10 updates to the 100th on the 2.0 GHz AMD EPYC.
    # One image update costs ~1 s on one core there, so the 150 of before were 90 s of margin.
    for _ in range(60):
        learner.update(_bandit_batch(32, g))
    return net.eval(), g


def test_the_image_path_learns_a_move_that_only_the_frame_decides(trained):
    net, g = trained
    states, bright_left = _states(256, g)
    with torch.no_grad():
        greedy = net(states.clone())["action_value"].argmax(-1)
    accuracy = (greedy == torch.where(bright_left, LEFT, RIGHT)).float().mean()
    assert accuracy >= 0.95, f"greedy move right on {accuracy:.1%} of frames"


def test_the_probe_sees_a_network_that_reads_its_frames(trained):
    net, g = trained
    states, _ = _states(256, g)
    foreign = image_effect(net, states, "foreign")
    # Rolling the frames swaps bright halves for about half of the states: their best move flips.
    assert 0.3 <= foreign.action_changed <= 0.7
    assert foreign.dead_units <= 2
    assert foreign.dq_over_spread >= 0.1


def test_the_probe_reads_zero_for_a_network_whose_frames_do_not_matter():
    torch.manual_seed(0)
    # Branch I reaches the Q-values only through the head here: no camera map, no plan prior.
    net = make_q_network("ddqn", network=NetworkConfig(visit_plane=True, uav_readout=True, camera_map=False,
                                                       plan_prior=False))
    head = net.module.head
    with torch.no_grad():
        head.weight[:, :10] = 0.0  # the head ignores branch I's ten features
    states, _ = _states(64, torch.Generator().manual_seed(1))
    effect = image_effect(net, states, "blank")
    assert effect.mean_abs_dq == 0.0 and effect.action_changed == 0.0
    assert effect.states == 64 and effect.q_spread > 0


def test_the_probe_counts_zeros_and_dead_units_by_hand():
    """Branch I's last layer set so that unit k outputs max(0, k - 4 + x) for a frame of constant x ∈ {0, 1}:
    units 0-3 are 0 on both frames (dead), unit 4 only on the x = 0 frame, so 9 of 20 outputs are zero."""
    torch.manual_seed(0)
    net = make_q_network("ddqn", network=NetworkConfig(image_activation="relu", visit_plane=True, uav_readout=True))
    branch = net.module.encoder.image_branch
    with torch.no_grad():
        for layer in branch:
            if isinstance(layer, torch.nn.Conv2d | torch.nn.Linear):
                layer.weight.zero_()
                layer.bias.zero_()
        branch[0].bias.fill_(1.0)  # conv 1 writes 1 everywhere, so x reaches the last layer through the weights
        branch[0].weight[:, 0, 0, 0] = 1.0  # 1 + x at the top-left pixel of each window
        for conv in (3, 6):
            branch[conv].weight[:, :, 0, 0] = torch.eye(64)[:, : branch[conv].in_channels]  # channel-wise copy
        branch[10].weight[:, 0] = 1.0  # the first flattened feature: 1 + x
        last = branch[13]
        last.weight[:, 0] = 1.0
        last.bias.copy_(torch.arange(10.0) - 5.0)  # (1 + x) + k - 5 = k - 4 + x
    states, _ = _states(2, torch.Generator().manual_seed(2))
    states["image"] = torch.stack([torch.zeros(1, 84, 84), torch.ones(1, 84, 84)])
    effect = image_effect(net, states)
    assert effect.dead_units == 4
    assert effect.zero_share == pytest.approx(9 / 20)


def test_clutter_is_the_nearest_depth_per_strip_at_flight_level_by_hand():
    import numpy as np

    from envs.core import CLUTTER_STRIPS, clutter
    from modules.q_network import CLUTTER_STRIPS as NETWORK_STRIPS

    assert CLUTTER_STRIPS == NETWORK_STRIPS
    depth = np.full((84, 84), 20.0, dtype=np.float32)  # nothing within the 20 m far plane
    depth[35, 3] = 5.0  # a trunk 5 m away in strip 0 (columns 0-7), inside the band (rows 33-41)
    depth[40, 80] = 2.0  # 2 m away in the last strip (columns 76-83)
    depth[60, 50] = 1.0  # the ground below the horizon: not flight level
    np.testing.assert_allclose(clutter(depth, 20.0), [0.25, 1, 1, 1, 1, 1, 1, 1, 1, 0.1])


def test_the_clutter_loss_is_the_td_loss_plus_the_weighted_mse_of_the_clutter_head():
    from modules import make_loss

    torch.manual_seed(0)
    g = torch.Generator().manual_seed(3)
    net = make_q_network("ddqn", network=NetworkConfig(visit_plane=True, uav_readout=True))
    batch = _bandit_batch(8, g)
    plain = make_loss("ddqn", net, config=LearnerConfig(clutter_weight=0.0)).eval()  # eval: dropout off
    aux = make_loss("ddqn", net, config=LearnerConfig(clutter_weight=0.5)).eval()
    out = aux(batch.clone())
    with torch.no_grad():
        features = net.module.encoder.image_branch.eval()(batch["image"])
        expected = ((aux.clutter_head(features) - batch["clutter"]) ** 2).mean()
    torch.testing.assert_close(out["loss_clutter"].detach(), expected)
    torch.testing.assert_close(out["loss"].detach(), plain(batch.clone())["loss"].detach() + 0.5 * expected)
    assert "loss_clutter" not in aux(batch.exclude("clutter"))  # a batch without the key: the TD loss alone
    # a checkpoint of the loss holds the clutter head besides what it held before, nothing twice
    assert set(aux.state_dict()) - set(plain.state_dict()) == {"clutter_head.weight", "clutter_head.bias"}
    assert set(plain.state_dict()) <= set(aux.state_dict())
    out["loss"].backward()  # the head's error reaches branch I's first convolution
    assert net.module.encoder.image_branch[0].weight.grad.abs().sum() > 0
    grid_only = make_loss("ddqn", make_q_network("ddqn", network=NetworkConfig(image_branch=False)),
                          config=LearnerConfig(clutter_weight=1.0))
    assert grid_only.clutter_weight == 0.0 and not hasattr(grid_only, "clutter_head")  # no branch I, no clutter
