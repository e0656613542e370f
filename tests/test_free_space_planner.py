"""The free-space planner baseline (modules/free_space_planner.py): BFS over m̂, unknown cells taken as free."""

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import step_mdp

from envs import ForestEnv
from envs.navigation import MAP_CODE
from modules import DualBranchEncoder, NetworkConfig
from modules.free_space_planner import (
    UNREACHABLE,
    CameraMapPlanner,
    FreeSpacePlanner,
    distances_to_target,
    head_wedge,
    noisy_labels,
    plan_action,
)
from modules.q_network import WEDGE_SHAPE
from tests.conftest import SMALL_FOREST


def _map(target=(2, 4), obstacles=(), route=()) -> np.ndarray:
    """An open m̂ with the UAV at its start cell (row 5, column 4), in the env's codes."""
    m = np.full((10, 10), MAP_CODE["available"], dtype=np.float32)
    for cell in obstacles:
        m[cell] = MAP_CODE["obstacle"]
    for cell in route:
        m[cell] = MAP_CODE["route"]
    m[target] = MAP_CODE["target"]
    m[5, 4] = MAP_CODE["current"]
    return m


def test_distances_are_manhattan_on_an_open_map_and_go_round_a_known_obstacle():
    open_dist = distances_to_target(_map())
    rows, cols = np.indices((10, 10))
    assert (open_dist == np.abs(rows - 2) + np.abs(cols - 4)).all()
    walled = distances_to_target(_map(obstacles=[(4, 4)]))
    # (5, 4) → (5, 3) → (4, 3) → (3, 3) → (2, 3) → (2, 4): round the wall, 5 moves instead of 3.
    assert walled[5, 4] == 5 and walled[4, 4] == UNREACHABLE
    outside = _map()
    outside[:, 6:] = MAP_CODE["outside"]
    outside[3, :6] = MAP_CODE["obstacle"]  # T_cell cut off from the UAV by obstacles and the edge of T_sa
    assert distances_to_target(outside)[5, 4] == UNREACHABLE


def test_the_planned_move_is_the_shortest_way_round_preferring_cells_off_the_route():
    mask = np.array([False, True, True, True])  # forward is a known obstacle
    assert plan_action(_map(), np.ones(4, dtype=bool)) == 0  # straight ahead when nothing is in the way
    assert plan_action(_map(obstacles=[(4, 4)]), mask) == 2  # left and right tie at 5: the lower index
    assert plan_action(_map(obstacles=[(4, 4)], route=[(5, 3)]), mask) == 3  # left is a revisit: go right


def test_the_module_writes_actions_for_a_batch_and_counts_every_step_as_a_prediction():
    maps = torch.from_numpy(np.stack([_map(), _map(obstacles=[(4, 4)], route=[(5, 3)])]))
    masks = torch.tensor([[True] * 4, [False, True, True, True]])
    td = FreeSpacePlanner()(TensorDict(decision_map=maps, action_mask=masks, batch_size=[2]))
    assert td["action"].tolist() == [0, 3]
    assert not td["explored"].any() and not td["corrected"].any()


def test_the_planner_solves_every_decision_map_of_a_forest_in_at_least_the_true_optimum():
    env = ForestEnv(**SMALL_FOREST, render=False, seed=3)
    env.set_seed(0)
    planner = FreeSpacePlanner()
    try:
        for _ in range(40):
            td = env.reset()
            optimum, steps = env.map_optimum(), 0
            while True:
                td = env.step(planner(td))
                steps += 1
                if bool(td["next", "done"]):
                    break
                td = step_mdp(td)
            assert bool(td["next", "terminated"]), "a reachable T_cell was not reached"
            assert steps >= optimum  # the optimum knows the true grid; the planner only m̂
    finally:
        env.close()


def _camera_planner(detour, blocked_ahead=((0, 5),)):
    """A `CameraMapPlanner` over a head that predicts the wedge cells `blocked_ahead` ((ahead − 1, right + 5))
    blocked whatever the frame: its weights zero, its bias ±10."""
    encoder = DualBranchEncoder(network=NetworkConfig(camera_map=True))
    with torch.no_grad():
        encoder.ahead_head.weight.zero_()
        encoder.ahead_head.bias.fill_(-10.0)
        for row, col in blocked_ahead:
            encoder.ahead_head.bias[row * WEDGE_SHAPE[1] + col] = 10.0
    return CameraMapPlanner(head_wedge(encoder.eval()), "image", camera_detour=detour)


def test_the_camera_planner_goes_round_a_predicted_obstacle_by_what_its_detour_costs():
    # The UAV at (5, 4), T_cell 3 cells ahead at (2, 4); the head predicts the cell straight ahead, (4, 4), blocked.
    # As a wall: left and right tie at 1 + 4 moves, the lower index (left). At a detour of 4 moves, forward costs
    # 1 + 4 + 2 = 7 against left's 1 + 4: left. At a detour of 1, forward costs 1 + 1 + 2 = 4: forward.
    td = TensorDict(image=torch.zeros(1, 1, 84, 84), decision_map=torch.from_numpy(_map()).unsqueeze(0),
                    action_mask=torch.ones(1, 4, dtype=torch.bool), batch_size=[1])
    assert FreeSpacePlanner()(td.clone())["action"].item() == 0
    assert _camera_planner(None)(td.clone())["action"].item() == 2
    assert _camera_planner(4)(td.clone())["action"].item() == 2
    assert _camera_planner(1)(td.clone())["action"].item() == 0
    # A prediction off the route changes nothing: the cell 1 ahead and 1 to the left.
    assert _camera_planner(None, blocked_ahead=((0, 4),))(td.clone())["action"].item() == 0


def test_the_camera_planner_needs_a_network_with_an_occupancy_head():
    with pytest.raises(ValueError, match="algo.camera_map=true"):
        head_wedge(DualBranchEncoder(network=NetworkConfig(camera_map=False)))


def test_a_noisy_camera_reports_blocked_cells_at_its_recall_and_free_ones_at_its_false_positive_rate():
    labels = torch.tensor([1.0] * 5000 + [0.0] * 5000 + [-1.0] * 1000)
    seen = noisy_labels(recall=0.7, false_positive=0.1, seed=3)(labels)
    assert abs(seen[:5000].float().mean().item() - 0.7) < 0.03  # binomial sd 0.0065
    assert abs(seen[5000:10000].float().mean().item() - 0.1) < 0.02  # sd 0.0042
    assert not seen[10000:].any()  # nothing is reported where the camera cannot see
    assert noisy_labels(1.0, 0.0)(labels).tolist() == (labels == 1).tolist()  # the oracle
    with pytest.raises(ValueError, match="recall must lie in"):
        noisy_labels(1.5, 0.0)
