"""The camera writes the map (`algo.camera_map`): the env's wedge labels, the prediction laid into m̂, the planes
branch M reads, the occupancy loss."""

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict

import envs.navigation as nav
from envs import ForestEnv
from envs.navigation import SIGHT_LINES, wedge_hidden
from modules import LearnerConfig, NetworkConfig, make_loss, make_q_network
from modules.q_network import WEDGE_SHAPE, MapPlanes, wedge_to_map


def test_the_network_and_the_env_lay_the_wedge_out_alike():
    assert WEDGE_SHAPE == nav.WEDGE_SHAPE == (5, 11)
    # Row k is k + 1 cells ahead, column j is j - 5 to the right; the 90° wedge: |right| <= ahead (35 cells).
    assert nav.WEDGE.sum() == 3 + 5 + 7 + 9 + 11
    assert nav.WEDGE[0].tolist() == [False] * 4 + [True] * 3 + [False] * 4


def test_wedge_cells_follow_the_heading():
    free = np.ones((40, 40), dtype=bool)
    navigator = nav.Navigator((10, 10), (30, 30), probe=lambda c: False, free=free)  # a tie: forward is +x
    cells, seen = navigator.wedge_cells()
    assert tuple(navigator.forward) == (1, 0) and tuple(navigator.right) == (0, -1)  # right of +x is -y
    assert tuple(cells[0, 5]) == (11, 10)  # one ahead
    assert tuple(cells[4, 0]) == (15, 15) and tuple(cells[4, 10]) == (15, 5)  # five ahead, five left / right
    # T_sa is the square x, y in 10 .. 30 (ŝ and ĝ at opposite corners): the wedge's right half (y < 10) is out.
    assert seen[4, :6].all() and not seen[4, 6:].any() and seen.sum() == 2 + 3 + 4 + 5 + 6


def test_a_blocked_cell_hides_the_cells_behind_it_from_the_camera():
    blocked = np.zeros((6, 11), dtype=bool)
    blocked[1, 5] = True  # one cell straight ahead (row: cells ahead, column: 5 + cells to the right)
    hidden = wedge_hidden(blocked)  # rows: 1..5 ahead
    for ahead, right in ((2, 0), (5, 0), (2, 1), (2, -1)):  # the lines to these cross its square
        assert hidden[ahead - 1, right + 5], (ahead, right)
    for ahead, right in ((1, 0), (1, 1), (2, 2), (5, 5)):  # the cell itself, and lines that pass beside it
        assert not hidden[ahead - 1, right + 5], (ahead, right)
    assert not wedge_hidden(np.zeros((6, 11), dtype=bool)).any()


def test_ahead_occupancy_is_what_the_probe_answers_in_the_wedge():
    assert (ForestEnv(render=False).reset()["ahead_occupancy"] == -1).all()  # not asked for: no label anywhere
    env = ForestEnv(render=False, occupancy_labels=True)
    td = env.reset()
    core = env.core
    for _ in range(30):
        labels = td["ahead_occupancy"].numpy()
        cells, seen = core.navigator.wedge_cells()
        assert not (labels >= 0)[~seen].any()  # labelled only in the wedge ∩ T_sa, and there unless hidden
        nav = core.navigator
        for k, j in zip(*np.nonzero(seen)):  # hidden exactly where the probe finds a blocked cell on the sight line
            between = [nav.position + a * nav.forward + (r - 5) * nav.right
                       for a, r in zip(*np.nonzero(SIGHT_LINES[k, j]))]
            assert (labels[k, j] < 0) == any(core.probe(c) for c in between), (k, j)
        assert all(labels[i, j] == float(core.probe(cells[i, j])) for i, j in zip(*np.nonzero(labels >= 0)))
        td = env.step(td.set("action", td["action_mask"].float().multinomial(1)[0]))["next"]
        if td["done"].item():
            td = env.reset()
    assert td["ahead_occupancy"].shape == (5, 11)


def test_wedge_to_map_lays_the_prediction_around_the_uav():
    current = torch.zeros(2, 10, 10)
    current[0, 5, 4] = 1  # where every decision map starts
    current[1, 1, 8] = 1  # near the top right corner: most of the wedge is off m̂
    wedge = torch.arange(1.0, 56.0).view(1, 5, 11).expand(2, 5, 11)  # cell (k, j) holds 11k + j + 1
    plane = wedge_to_map(wedge, current)
    # One ahead of (5, 4) is row 4: right offsets -1, 0, 1 are wedge columns 4, 5, 6 (values 5, 6, 7).
    assert plane[0, 4].tolist() == [0, 0, 0, 5, 6, 7, 0, 0, 0, 0]
    # Five ahead is row 0: right offsets -4 .. 5 (columns 0 .. 9) are wedge columns 1 .. 10 of row 4 (46 .. 55).
    assert plane[0, 0].tolist() == list(range(46, 56))
    assert plane[0, 5:].eq(0).all() and plane[0].ne(0).sum() == 3 + 5 + 7 + 9 + 10
    # From (1, 8) only one row lies ahead (row 0), offsets -1 .. 1 inside m̂ (columns 7, 8, 9) = values 5, 6, 7.
    assert plane[1, 0].tolist() == [0] * 7 + [5, 6, 7] and plane[1].ne(0).sum() == 3
    # With a reach of 3 (`algo.camera_reach`) only rows 4, 3, 2 of UAV 0 (1-3 ahead) hold predictions: 3 + 5 + 7.
    near = wedge_to_map(wedge, current, reach=3)
    assert torch.equal(near[0, 2:], plane[0, 2:]) and near[0, :2].eq(0).all() and near[0].ne(0).sum() == 15
    with pytest.raises(ValueError, match=r"algo.camera_reach must be an int in \[1, 5\] \(cells ahead\); got 6"):
        NetworkConfig(camera_map=True, camera_reach=6)


def test_cells_the_camera_sees_blocked_are_planned_round():
    m = torch.full((1, 10, 10), nav.MAP_CODE["available"])
    m[0, 5, 4] = nav.MAP_CODE["current"]
    m[0, 1, 4] = nav.MAP_CODE["target"]  # four straight ahead
    wedge = torch.zeros(1, 5, 11)
    wedge[0, 1, 3:8] = 0.9  # two ahead (row 3), columns 2 .. 6 of m̂: a wall of five, seen but not yet sensed
    planes = MapPlanes(distance_plane=True, camera_plane=True)(m, None, wedge)[0]
    assert planes.shape[0] == 6 + 1 + 1
    assert torch.allclose(planes[6, 3, 2:7], torch.full((5,), 0.9)) and planes[6].sum().item() == pytest.approx(4.5)
    distance = (planes[7] * 10).round()
    # Without the camera the UAV is 4 moves from T_cell; round a wall over columns 2 .. 6: over to column 7
    # (3 moves), up 4 rows, back to column 4 (3 moves).
    assert distance[5, 4] == 3 + 4 + 3
    blind = (MapPlanes(distance_plane=True)(m)[0, 6] * 10).round()
    assert blind[5, 4] == 4
    wedge[0, 1, 3:8] = 0.4  # below the 0.5 threshold: no wall in the distances, the plane still shows it
    assert (MapPlanes(distance_plane=True, camera_plane=True)(m, None, wedge)[0, 7, 5, 4] * 10).round() == 4


def _batch(n: int, labels: torch.Tensor) -> TensorDict:
    def obs():
        m = torch.full((n, 10, 10), nav.MAP_CODE["available"])
        m[:, 5, 4] = nav.MAP_CODE["current"]
        m[:, 0, 0] = nav.MAP_CODE["target"]
        return {"image": torch.zeros(n, 1, 84, 84), "decision_map": m, "visits": torch.zeros(n, 10, 10),
                "action_mask": torch.ones(n, 4, dtype=torch.bool), "ahead_occupancy": labels}
    nxt = {**obs(), "reward": torch.zeros(n, 1), "done": torch.zeros(n, 1, dtype=torch.bool),
           "terminated": torch.zeros(n, 1, dtype=torch.bool)}
    return TensorDict({**obs(), "action": torch.zeros(n, dtype=torch.int64), "next": TensorDict(nxt, [n])}, [n])


def test_occupancy_loss_is_the_cross_entropy_over_labelled_cells_by_hand():
    q = make_q_network("ddqn", network=NetworkConfig(camera_map=True))
    head = q.module.encoder.ahead_head
    with torch.no_grad():
        head.weight.zero_()
        head.bias.fill_(1.0)  # every logit is 1 (set before the losses copy their target networks)
    loss = make_loss("ddqn", q, config=LearnerConfig(clutter_weight=0.0, ahead_weight=2.0, ahead_pos_weight=1.0))
    labels = torch.full((2, 5, 11), -1.0)
    labels[:, 0, 4:7] = torch.tensor([1.0, 0.0, 0.0])  # 3 labelled cells a sample: one blocked, two free
    batch = _batch(2, labels)
    out = loss.eval()(batch)  # eval: no dropout, so the value part repeats
    value_only = make_loss("ddqn", q, config=LearnerConfig(clutter_weight=0.0, ahead_weight=0.0)).eval()(batch)
    # Blocked: -log σ(1) = log(1 + e^-1) = 0.3133; free: -log(1 - σ(1)) = log(1 + e) = 1.3133; mean over 6 cells.
    want = (math.log1p(math.exp(-1)) + 2 * math.log1p(math.e)) / 3
    assert out["loss_ahead"].item() == pytest.approx(want, abs=1e-5)
    assert "loss_ahead" not in value_only.keys()
    assert (out["loss"] - value_only["loss"]).item() == pytest.approx(2.0 * want, abs=1e-5)
    out["loss"].backward()
    assert head.weight.grad.abs().sum() > 0 and head.bias.grad[[4, 5, 6]].ne(0).all()
    assert head.bias.grad[7:].eq(0).all()  # unlabelled cells (-1) teach nothing
    # pos_weight 3 weighs the blocked cell's term 3×: (3 · 0.3133 + 2 · 1.3133) / 3 = 1.1889.
    weighted = make_loss("ddqn", q, config=LearnerConfig(clutter_weight=0.0, ahead_pos_weight=3.0)).eval()(batch)
    assert weighted["loss_ahead"].item() == pytest.approx(
        (3 * math.log1p(math.exp(-1)) + 2 * math.log1p(math.e)) / 3, abs=1e-5)


def test_without_the_flag_or_branch_i_nothing_changes():
    grid = NetworkConfig(image_branch=False, camera_map=True)  # grid-only: no camera, nothing to predict
    assert make_q_network("ddqn", network=grid).module.encoder.ahead_head is None
    plain = make_q_network("ddqn", network=NetworkConfig(camera_map=False))
    assert plain.module.encoder.ahead_head is None
    assert "loss_ahead" not in make_loss("ddqn", plain)(_batch(2, torch.zeros(2, 5, 11))).keys()
    with pytest.raises(ValueError, match=r"ahead_weight must be a number >= 0; got -1"):
        LearnerConfig(ahead_weight=-1)
    with pytest.raises(ValueError, match=r"ahead_pos_weight must be a number > 0; got 0"):
        LearnerConfig(ahead_pos_weight=0)
    with pytest.raises(ValueError, match=r"algo.camera_map must be true or false; got 'on'"):
        NetworkConfig(camera_map="on")


def test_a_cell_the_camera_calls_blocked_costs_a_detour_not_a_wall():
    from modules.q_network import DISTANCE_CAP, free_space_distances

    passable = torch.ones(1, 10, 10, dtype=torch.bool)
    target = torch.zeros(1, 10, 10, dtype=torch.bool)
    target[0, 0, 0] = True
    extra = torch.zeros(1, 10, 10)
    extra[0, 0, 1] = 4.0  # entering (0, 1) costs 1 + 4 moves
    plain, soft = free_space_distances(passable, target), free_space_distances(passable, target, extra)
    assert plain[0, 0, 3] == 3 and plain[0, 0, 2] == 2
    # From (0, 2): through (0, 1) 2 + 4 = 6, round it by row 1 in 4; from (0, 3): 3 + 4 = 7 or 5 round it.
    assert soft[0, 0, 2] == 4 and soft[0, 0, 3] == 5 and soft[0, 0, 1] == 1
    wall = torch.zeros(1, 10, 10)
    wall[0, :, 1] = 4.0  # a predicted wall across m̂: the far side still reaches T_cell, 4 moves dearer
    assert free_space_distances(passable, target, wall)[0, 0, 9] == 9 + 4 < DISTANCE_CAP
    with pytest.raises(ValueError, match=r"algo.camera_detour must be an int in \[1, 30\] or null; got 0"):
        NetworkConfig(camera_detour=0)


def test_the_distance_plane_charges_a_predicted_cell_its_own_detour():
    from modules.q_network import MAP_CODES, MapPlanes

    codes = torch.full((1, 10, 10), MAP_CODES[5])  # available
    codes[0, 5, 4], codes[0, 2, 4] = MAP_CODES[2], MAP_CODES[4]  # the UAV at (5, 4), T_cell 3 ahead at (2, 4)
    ahead = torch.zeros(1, 5, 11)
    ahead[0, 0, 5] = 0.9  # the cell straight ahead, (4, 4), predicted blocked
    planes = MapPlanes(distance_plane=True, camera_plane=True, camera_detour=4)(codes, None, ahead)
    camera, dist = planes[0, 6], planes[0, 7] * 10
    assert camera[4, 4] == pytest.approx(0.9) and camera[3, 4] == 0  # (3, 4) is 2 ahead: predicted free
    # Into (4, 4): its 2 moves on to T_cell + its detour of 4 = 6. From the UAV's cell: through it 1 + 6 = 7, round
    # it by (5, 3) or (5, 5) 1 + 4 = 5. (3, 4) is past it: 1.
    assert dist[4, 4].item() == pytest.approx(6) and dist[5, 4].item() == pytest.approx(5)
    assert dist[3, 4].item() == pytest.approx(1)


def test_what_the_proximity_sensor_found_free_overrules_the_camera():
    from modules.q_network import MAP_CODES, MapPlanes, sensed_cells

    codes = torch.full((1, 10, 10), MAP_CODES[5])  # available
    codes[0, 5, 4], codes[0, 2, 4] = MAP_CODES[2], MAP_CODES[4]  # the UAV at (5, 4), T_cell 3 ahead at (2, 4)
    codes[0, 4, 6] = MAP_CODES[3]  # a route cell at (4, 6): its neighbours (3, 6), (4, 5), (4, 7), (5, 6) were asked
    # Sensed: the UAV's cell and its four neighbours, the route cell and its four: 10 cells.
    sensed = sensed_cells(MapPlanes()(codes).bool())
    assert sensed[0].sum().item() == 10 and sensed[0, 4, 4] and sensed[0, 4, 5] and sensed[0, 3, 6]
    assert not sensed[0, 3, 4] and not sensed[0, 3, 5]
    ahead = torch.zeros(1, 5, 11)
    ahead[0, 0, 5] = 0.9  # (4, 4), straight ahead: predicted blocked, but the sensor asked it on arrival
    ahead[0, 1, 5] = 0.9  # (3, 4), two ahead: predicted blocked and never asked
    trusting = MapPlanes(distance_plane=True, camera_plane=True, camera_detour=4, sensed_free=True)
    dist = trusting(codes, None, ahead)[0, 7] * 10
    # (3, 4) keeps its detour: 1 move on + 4. (4, 4) is free, and from it the way round (3, 4) by (4, 5), (3, 5),
    # (2, 5) is 4 moves, against 1 + 1 + 4 = 6 through it; the UAV's cell is one more.
    assert dist[3, 4].item() == pytest.approx(1 + 4) and dist[4, 4].item() == pytest.approx(4)
    assert dist[5, 4].item() == pytest.approx(5)
    blind = MapPlanes(distance_plane=True, camera_plane=True, camera_detour=4)(codes, None, ahead)[0, 7] * 10
    assert blind[4, 4].item() == pytest.approx(4 + 4)  # the camera's guess counted: (4, 4) charged its detour too
    with pytest.raises(ValueError, match="algo.sensed_free must be true or false; got 'yes'"):
        NetworkConfig(sensed_free="yes")


def test_the_conv_head_reads_the_last_conv_stage_and_trains_it():
    q = make_q_network("ddqn", network=NetworkConfig(camera_map=True, camera_head="conv"))
    head, branch = q.module.encoder.ahead_head, q.module.encoder.image_branch
    assert head.in_features == 64 * 7 * 7  # 84 → conv 8 → 77 → pool 38 → conv 4 → 35 → 17 → conv 3 → 15 → 7
    labels = torch.full((2, 5, 11), -1.0)
    labels[:, 1, 5] = 1.0
    out = make_loss("ddqn", q, config=LearnerConfig(clutter_weight=0.0, ahead_weight=1.0)).eval()(_batch(2, labels))
    out["loss_ahead"].backward()
    assert head.weight.grad.abs().sum() > 0 and branch[0].bias.grad.abs().sum() > 0  # through to the first conv
    with pytest.raises(ValueError, match=r"algo.camera_head must be one of dense, conv; got 'cnn'"):
        NetworkConfig(camera_head="cnn")
