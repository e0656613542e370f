"""The plan prior (`algo.plan_prior`, modules/plan_prior.py): Q = the plan's return from each move's cell + a learned
correction that starts at zero."""

import numpy as np
import pytest
import torch

from modules import NetworkConfig, make_q_network
from modules.free_space_planner import plan_action
from modules.plan_prior import PlanReturn
from modules.q_network import MAP_CODES

AVAILABLE, CURRENT, TARGET, OBSTACLE, ROUTE = MAP_CODES[5], MAP_CODES[2], MAP_CODES[4], MAP_CODES[0], MAP_CODES[3]


def test_the_plan_return_is_the_reward_tables_return_of_the_planned_route():
    # Defaults: valid -0.04, reached 1, γ 0.95. d = 0: the move reaches T_cell (1). d = 1: -0.04 + 0.95 · 1 = 0.91.
    # d = 2: -0.04 - 0.95 · 0.04 + 0.95² = -0.078 + 0.9025 = 0.8245. d = 30 (unreachable): 1.8 · 0.95^30 - 0.8.
    plan = PlanReturn()
    plane = torch.tensor([0.0, 0.1, 0.2, 3.0])  # the distance plane's scale: 0.1 per move
    assert plan(plane).tolist() == pytest.approx([1.0, 0.91, 0.8245, 1.8 * 0.95 ** 30 - 0.8], abs=1e-6)
    # Another table and γ: valid -0.1, reached 2, γ 0.5, d = 2: -0.1 - 0.05 + 0.25 · 2 = 0.35.
    assert PlanReturn(0.5, -0.1, 2.0)(torch.tensor([0.2])).item() == pytest.approx(0.35)
    with pytest.raises(ValueError, match=r"learner.gamma in \[0, 1\); got 1.0"):
        PlanReturn(gamma=1.0)


def test_an_untrained_network_with_the_plan_prior_is_the_planner():
    net = make_q_network("ddqn", network=NetworkConfig(image_branch=False, plan_prior=True,
                                                       plan_tie_break=True)).module
    codes = torch.full((2, 10, 10), AVAILABLE)
    codes[:, 2, 4] = TARGET
    codes[:, 5, 4] = CURRENT
    codes[0, 6, 4] = ROUTE  # map 0: the UAV came from below
    codes[1, 3, 4] = OBSTACLE  # map 1: known obstacles on the straight line and above the left cell
    codes[1, 4, 3] = OBSTACLE
    visits = torch.zeros(2, 10, 10)
    with torch.no_grad():
        q = net(codes, visits)
    # Map 0: forward (4, 4) 2 moves from T_cell, backward (6, 4) 4 (on the route: the prior charges no revisit, a
    # penalty that outweighs the discounted route lengths when T_cell is far, only the tie-break 0.01), left (5, 3)
    # 4, right (5, 5) 4.
    d0 = torch.tensor([2.0, 4.0, 4.0, 4.0])
    # Map 1: forward (4, 4) 4 round (3, 4) by (4, 5), (3, 5), (2, 5); backward (6, 4) 6; left (5, 3) 6, back through
    # the UAV's cell (5 from T_cell: its way up is walled); right (5, 5) 4.
    d1 = torch.tensor([4.0, 6.0, 6.0, 4.0])
    route = torch.tensor([0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert q.flatten().tolist() == pytest.approx((1.8 * 0.95 ** torch.cat([d0, d1]) - 0.8 - route).tolist(),
                                                 abs=1e-5)
    # The greedy move is the free-space planner's on both maps.
    for i in range(2):
        m = codes[i].numpy()
        assert int(q[i].argmax()) == plan_action(m, np.ones(4, dtype=bool))
    assert torch.count_nonzero(net.head.weight) == 0 and torch.count_nonzero(net.head.bias) == 0
    # The head reads the dense 100, the readout's 64, the distances the prior reads and the route at the moves.
    assert net.encoder.out_features == 100 + 64 + 8


def test_the_plan_prior_needs_the_distance_plane_and_a_feed_forward_network():
    with pytest.raises(ValueError, match="algo.plan_prior plans over the distance plane"):
        NetworkConfig(plan_prior=True, distance_plane=False)
    with pytest.raises(ValueError, match="algo.plan_prior is for the feed-forward networks"):
        make_q_network("drqn100", network=NetworkConfig(plan_prior=True))
    with pytest.raises(ValueError, match="algo.plan_prior must be true or false"):
        NetworkConfig(plan_prior="yes")


def test_the_correction_is_scaled_by_plan_residual():
    codes = torch.full((1, 10, 10), AVAILABLE)
    codes[0, 2, 4], codes[0, 5, 4] = TARGET, CURRENT
    outputs = {}
    for scale in (1.0, 0.25, 0.0):
        net = make_q_network("ddqn", network=NetworkConfig(image_branch=False, plan_prior=True,
                                                           plan_residual=scale)).module
        torch.nn.init.constant_(net.head.bias, 0.4)  # a correction of +0.4 to every move
        with torch.no_grad():
            outputs[scale] = net(codes, torch.zeros(1, 10, 10))[0]
    plan = 1.8 * 0.95 ** torch.tensor([2.0, 4.0, 4.0, 4.0]) - 0.8
    assert outputs[0.0].tolist() == pytest.approx(plan.tolist(), abs=1e-5)
    assert (outputs[0.25] - plan).tolist() == pytest.approx([0.1] * 4, abs=1e-5)
    assert (outputs[1.0] - plan).tolist() == pytest.approx([0.4] * 4, abs=1e-5)
    with pytest.raises(ValueError, match=r"algo.plan_residual must be a number in \[0, 1\]; got 2"):
        NetworkConfig(plan_prior=True, plan_residual=2)


def test_a_tie_in_the_plan_goes_off_the_route_and_never_against_a_shorter_one():
    # T_cell (5, 8), the UAV at (5, 4): forward (4, 4) and backward (6, 4) are both 5 moves away, right (5, 5) 3,
    # left (5, 3) 5. Map 0: backward is on the route; map 1: right (3 moves) is on it.
    codes = torch.full((2, 10, 10), AVAILABLE)
    codes[:, 5, 8], codes[:, 5, 4] = TARGET, CURRENT
    codes[0, 6, 4] = ROUTE
    codes[1, 5, 5] = ROUTE
    plan = 1.8 * 0.95 ** torch.tensor([5.0, 5.0, 5.0, 3.0]) - 0.8
    for tie_break, map0 in ((True, [0.0, 0.01, 0.0, 0.0]), (False, [0.0] * 4)):
        net = make_q_network("ddqn", network=NetworkConfig(image_branch=False, plan_tie_break=tie_break)).module
        with torch.no_grad():
            q = net(codes, torch.zeros(2, 10, 10))
        assert q[0].tolist() == pytest.approx((plan - torch.tensor(map0)).tolist(), abs=1e-6)
        assert int(q[1].argmax()) == 3  # 3 moves on the route beat 5 off it: 0.01 < Q(3) - Q(5) = 0.155
    # With forward and backward both on the route, left (5 moves, off it) ranks above them; right (3) stays first.
    codes[0, 4, 4] = ROUTE
    net = make_q_network("ddqn", network=NetworkConfig(image_branch=False, plan_tie_break=True)).module
    with torch.no_grad():
        q = net(codes[:1], torch.zeros(1, 10, 10))[0]
    assert q.argmax().item() == 3 and q[2] > q[0] == q[1]
    with pytest.raises(ValueError, match="algo.plan_tie_break must be true or false"):
        NetworkConfig(plan_tie_break="yes")
