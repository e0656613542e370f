"""Table network_structure and Table drqn_structure: layer shapes, parameter counts, recurrent state."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import step_mdp
from torchrl.modules import set_recurrent_mode

from modules import DRQNet, DualBranchQNet, NetworkConfig, make_q_network
from modules.q_network import DISTANCE_CAP, MAP_CODES, MapPlanes, table_order

PAPER_TABLE = NetworkConfig.paper()  # Table network_structure as listed
PLAIN = NetworkConfig(visit_plane=False, uav_readout=False, distance_plane=False, camera_map=False,
                      plan_prior=False)  # the conv branch, nothing added


def _obs(*batch: int, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        image=torch.rand(*batch, 1, 84, 84, generator=g) * 2 - 1,
        decision_map=torch.rand(*batch, 10, 10, generator=g) * 2 - 1,
        batch_size=batch,
    )


def test_image_branch_layer_shapes_follow_keras_valid_padding():
    # Keras defaults: conv stride 1 'valid' (out = in - k + 1), pool 2 with stride 2 (out = floor(in / 2)).
    # 84 -conv8-> 77 -pool-> 38 -conv4-> 35 -pool-> 17 -conv3-> 15 -pool-> 7; 7 * 7 * 64 = 3136.
    # Each stage pools before its ReLU (exactly the table's conv -> ReLU -> pool: next test).
    expected = [
        (32, 77, 77), (32, 38, 38), (32, 38, 38),
        (64, 35, 35), (64, 17, 17), (64, 17, 17),
        (64, 15, 15), (64, 7, 7), (64, 7, 7),
        (3136,), (256,), (256,), (256,), (10,), (10,),
    ]  # fmt: skip
    branch = DualBranchQNet(network=PLAIN).module.encoder.image_branch
    x = torch.zeros(1, 1, 84, 84)
    shapes = []
    for layer in branch:
        x = layer(x)
        shapes.append(tuple(x.shape[1:]))
    assert shapes == expected


def test_pooling_before_relu_gives_the_tables_values_and_gradients_bit_for_bit():
    torch.manual_seed(0)
    branch = DualBranchQNet(network=PLAIN).module.encoder.image_branch.eval()
    table = table_order(branch)
    assert [type(m).__name__ for m in list(table)[:3]] == ["Conv2d", "ReLU", "MaxPool2d"]
    x = torch.randn(4, 1, 84, 84)  # about half of every conv output negative: ReLU matters at each stage
    grads = []
    for net in (branch, table):
        net.zero_grad()
        out = net(x)
        (out * torch.arange(1.0, 11.0)).sum().backward()
        grads.append((out.detach(), [p.grad.clone() for p in branch.parameters()]))
    (ours, our_grads), (theirs, their_grads) = grads
    assert torch.equal(ours, theirs)
    assert all(torch.equal(a, b) for a, b in zip(our_grads, their_grads, strict=True))
    assert ours.abs().sum() > 0 and our_grads[0].abs().sum() > 0  # not trivially equal (all zero)
    # The parameters keep their indices, so checkpoints written with the table's order load unchanged.
    assert list(branch.state_dict()) == list(table.state_dict())


def test_map_branch_concatenation_and_output_shapes():
    net = DualBranchQNet(network=PAPER_TABLE).module
    obs = _obs(3)
    assert net.encoder.map_branch(obs["decision_map"]).shape == (3, 100)
    assert net.encoder(obs["image"], obs["decision_map"]).shape == (3, 110)
    assert net(obs["image"], obs["decision_map"]).shape == (3, 4)


def test_parameter_count_matches_the_table_by_hand():
    conv1 = 8 * 8 * 1 * 32 + 32  # 2,080
    conv2 = 4 * 4 * 32 * 64 + 64  # 32,832
    conv3 = 3 * 3 * 64 * 64 + 64  # 36,928
    dense256 = 3136 * 256 + 256  # 803,072
    dense10 = 256 * 10 + 10  # 2,570
    map_dense = 100 * 100 + 100  # 10,100
    map_prelu = 100  # one slope per unit, as Keras' PReLU
    output = 110 * 4 + 4  # 444
    expected = conv1 + conv2 + conv3 + dense256 + dense10 + map_dense + map_prelu + output
    assert expected == 888_126
    assert sum(p.numel() for p in DualBranchQNet(network=PAPER_TABLE).parameters()) == expected


IMAGE_BRANCH = 2_080 + 32_832 + 36_928 + 803_072 + 2_570  # 877,482, as above


def conv_map_branch(planes: int) -> int:
    conv1 = 3 * 3 * planes * 32 + 32
    conv2 = 3 * 3 * 32 * 64 + 64
    dense = 64 * 10 * 10 * 100 + 100  # 'same' padding keeps 10 x 10, so 6,400 features
    prelus = 32 + 64 + 100  # one slope per channel, then per unit
    return conv1 + conv2 + dense + prelus


def test_conv_map_branch_parameter_count_and_shapes_by_hand():
    assert conv_map_branch(6) == 1_760 + 18_496 + 640_100 + 196 == 660_552
    net = DualBranchQNet(network=PLAIN)  # the default: the text's size-preserving convolutions
    assert sum(p.numel() for p in net.parameters()) == IMAGE_BRANCH + 660_552 + (110 * 4 + 4)
    branch = net.module.encoder.map_branch
    x = branch.planes(torch.zeros(2, 10, 10))
    assert x.shape == (2, 6, 10, 10)
    for layer in branch.convs[:4]:
        x = layer(x)
        assert x.shape[-2:] == (10, 10)  # size-preserving
    assert branch(torch.zeros(2, 10, 10)).shape == (2, 100)
    # Map-only with the visit plane: 7 planes, the head reads 100 features.
    map_only = DualBranchQNet(network=NetworkConfig(image_branch=False, uav_readout=False, distance_plane=False,
                                                    plan_prior=False))
    assert map_only.in_keys == ["decision_map", "visits"]
    assert sum(p.numel() for p in map_only.parameters()) == conv_map_branch(7) + (100 * 4 + 4) == 661_244


def test_map_convs_set_the_conv_branch_depth():
    # 7 planes → 32 → 64 → 64 → 64: weights 7·9·32 + 32 (bias) + 32 (PReLU), 32·9·64 + 64 + 64, then two of
    # 64·9·64 + 64 + 64, and the dense 6 400 → 100 (+ 100 bias, 100 PReLU).
    deep = NetworkConfig(image_branch=False, uav_readout=False, distance_plane=False, plan_prior=False,
                         map_convs=[32, 64, 64, 64])
    assert deep.map_convs == (32, 64, 64, 64)  # a YAML list is kept as a tuple
    branch = DualBranchQNet(network=deep).module.encoder.map_branch
    assert sum(p.numel() for p in branch.parameters()) == 2_080 + 18_560 + 2 * 36_992 + 640_200 == 734_824
    x = branch.planes(torch.zeros(2, 10, 10), torch.zeros(2, 10, 10))
    for layer in branch.convs[:8]:
        x = layer(x)
        assert x.shape[-2:] == (10, 10)  # every layer is size-preserving
    assert x.shape[1] == 64 and branch(torch.zeros(2, 10, 10), torch.zeros(2, 10, 10)).shape == (2, 100)
    assert NetworkConfig(map_convs=[32, 64]) == NetworkConfig()  # the default is the two layers above


def test_map_planes_are_one_hot_per_cell_kind():
    import envs.navigation as nav

    assert MAP_CODES == tuple(nav.MAP_CODE.values())  # the network reads the codes the env writes
    m = torch.full((1, 10, 10), nav.MAP_CODE["available"])
    m[0, 5, 4] = nav.MAP_CODE["current"]
    m[0, 0, 0] = nav.MAP_CODE["target"]
    m[0, 4, 4] = nav.MAP_CODE["obstacle"]
    m[0, 6, 4] = nav.MAP_CODE["route"]
    m[0, :, 9] = nav.MAP_CODE["outside"]
    visits = torch.zeros(1, 10, 10)
    visits[0, 6, 4] = 2
    visits[0, 5, 4] = 20  # clipped at VISIT_CAP = 8
    planes = MapPlanes(visit_plane=True)(m, visits)[0]
    assert planes[:6].sum(0).eq(1).all()  # exactly one kind per cell
    order = list(nav.MAP_CODE)  # obstacle, outside, current, route, target, available
    assert planes[order.index("current"), 5, 4] == 1 and planes[order.index("target"), 0, 0] == 1
    assert planes[order.index("obstacle"), 4, 4] == 1 and planes[order.index("route"), 6, 4] == 1
    assert planes[order.index("outside"), :, 9].sum() == 10
    assert planes[6, 6, 4] == 0.25 and planes[6, 5, 4] == 1.0 and planes[6].sum() == 1.25


def test_distance_plane_counts_free_space_moves_to_t_cell_round_walls():
    import envs.navigation as nav

    m = torch.full((1, 10, 10), nav.MAP_CODE["available"])
    m[0, 0, 0] = nav.MAP_CODE["target"]
    m[0, :9, 1] = nav.MAP_CODE["obstacle"]  # a wall down column 1, open only at row 9
    m[0, 5, 4] = nav.MAP_CODE["current"]
    m[0, 2, 6] = nav.MAP_CODE["route"]  # route cells are passable
    m[0, 3, 6] = nav.MAP_CODE["outside"]  # cells outside T_sa are not
    plane = MapPlanes(distance_plane=True)(m)[0, 6] * 10  # 0.1 per move
    assert plane[0, 0] == 0 and plane[5, 0] == 5  # straight up column 0
    assert plane[9, 1] == 10 and plane[0, 2] == 9 + 2 + 9  # round the wall's end: down 9, left 2, up 9
    assert plane[5, 4] == 4 + 4 + 9  # the UAV: down 4, left 4, up 9
    assert plane[0, 1] == DISTANCE_CAP and plane[3, 6] == DISTANCE_CAP  # obstacle, outside: never reached
    assert plane[0, 9] == 9 + 9 + 9 and plane[2, 6] == 1 + 7 + 5 + 9  # (2, 6): a step aside of (3, 6) first


def test_distance_plane_is_the_free_space_planners_breadth_first_distance():
    import numpy as np

    import envs.navigation as nav
    from modules.free_space_planner import distances_to_target

    rng = np.random.default_rng(0)
    codes = np.array(list(nav.MAP_CODE.values()), dtype=np.float32)
    maps = []
    for _ in range(200):
        m = codes[rng.choice([0, 1, 3, 5], size=(10, 10), p=[0.3, 0.1, 0.1, 0.5])]
        m[rng.integers(10), rng.integers(10)] = nav.MAP_CODE["target"]
        m[5, 4] = nav.MAP_CODE["current"]
        maps.append(m)
    got = MapPlanes(distance_plane=True)(torch.tensor(np.stack(maps)))[:, 6] * 10
    want = np.minimum(np.stack([distances_to_target(m) for m in maps]), DISTANCE_CAP)
    assert np.array_equal(got.round().numpy().astype(int), want)
    assert (want < DISTANCE_CAP).mean() > 0.2 and (want == DISTANCE_CAP).mean() > 0.2  # both kinds occur
    net = DualBranchQNet(network=NetworkConfig(image_branch=False, uav_readout=False, distance_plane=True,
                                               plan_prior=False))
    assert net.in_keys == ["decision_map", "visits"]  # computed from m̂: no new observation key
    assert sum(p.numel() for p in net.parameters()) == conv_map_branch(8) + (100 * 4 + 4)


def test_uav_readout_appends_the_last_conv_features_at_the_uavs_cell():
    import envs.navigation as nav

    # 8 planes: kinds, visits, distances
    net = DualBranchQNet(network=NetworkConfig(image_branch=False, plan_prior=False))
    branch = net.module.encoder.map_branch
    assert net.module.encoder.out_features == 100 + 64
    # The same weights as without the readout; only the head reads 64 more features: 164 · 4 + 4.
    assert sum(p.numel() for p in net.parameters()) == conv_map_branch(8) + (164 * 4 + 4)
    m = torch.full((2, 10, 10), nav.MAP_CODE["available"])
    m[0, 5, 4] = m[1, 2, 7] = nav.MAP_CODE["current"]
    m[:, 0, 0] = nav.MAP_CODE["target"]
    visits = torch.rand(2, 10, 10)
    out = branch(m, visits)
    grid = branch.convs[:4](branch.planes(m, visits))
    assert torch.allclose(out[:, :100], branch.convs[4:](grid))
    assert torch.allclose(out[0, 100:], grid[0, :, 5, 4]) and torch.allclose(out[1, 100:], grid[1, :, 2, 7])


def test_bad_network_options_are_one_line_errors():
    with pytest.raises(ValueError, match=r"algo.map_branch must be one of conv, dense; got 'foo'"):
        NetworkConfig(map_branch="foo")
    with pytest.raises(ValueError, match=r"algo.image_branch must be true or false; got 'maybe'"):
        NetworkConfig(image_branch="maybe")
    for bad in ([], [0], [32.5], "64"):
        with pytest.raises(ValueError, match=r"algo.map_convs must be a non-empty list of positive channel counts"):
            NetworkConfig(map_convs=bad)
    with pytest.raises(ValueError, match=r"visit_plane needs algo.map_branch=conv"):
        DualBranchQNet(network=NetworkConfig(map_branch="dense", visit_plane=True, uav_readout=False,
                                             distance_plane=False, plan_prior=False))
    with pytest.raises(ValueError, match=r"algo.uav_readout needs algo.map_branch=conv"):
        DualBranchQNet(network=NetworkConfig(map_branch="dense", visit_plane=False, uav_readout=True,
                                             distance_plane=False, plan_prior=False))
    with pytest.raises(ValueError, match=r"algo.distance_plane needs algo.map_branch=conv"):
        DualBranchQNet(network=NetworkConfig.paper(distance_plane=True))
    with pytest.raises(ValueError, match=r"algo.distance_plane must be true or false; got 'yes'"):
        NetworkConfig(distance_plane="yes")
    for name, value in (("camera_map", True), ("value_iterations", 10)):
        with pytest.raises(ValueError, match=rf"algo.{name} needs algo.map_branch=conv"):
            DualBranchQNet(network=NetworkConfig.paper(**{name: value}))
    for bad in (-1, 101, 2.5, True):
        with pytest.raises(ValueError, match=r"algo.value_iterations must be an int in \[0, 100\]"):
            NetworkConfig(value_iterations=bad)


def test_drqn_parameter_count_by_hand():
    encoder = IMAGE_BRANCH + 660_552  # the same branches (default conv map branch), without the output layer
    for hidden in (100, 1000):
        # nn.LSTM: 4 gates, each with input weights, recurrent weights and two bias vectors.
        lstm = 4 * (110 * hidden + hidden * hidden + 2 * hidden)
        head = hidden * 4 + 4
        net = make_q_network(f"drqn{hidden}", network=PLAIN)
        assert net.lstm.lstm.hidden_size == hidden
        assert sum(p.numel() for p in net.parameters()) == encoder + lstm + head


def test_q_network_reads_and_writes_the_contract_keys():
    net = DualBranchQNet(network=PLAIN)
    assert net.in_keys == ["image", "decision_map"]
    assert net.out_keys == ["action_value"]
    custom = DualBranchQNet(in_keys=("frame", "local_map"), out_key="q", network=PLAIN)
    out = custom(TensorDict(frame=torch.zeros(2, 1, 84, 84), local_map=torch.zeros(2, 10, 10), batch_size=[2]))
    assert out["q"].shape == (2, 4)


def test_time_distributed_batches_give_the_per_sample_values():
    net = DualBranchQNet(network=PLAIN).eval()
    obs = _obs(2, 3)
    batched = net(obs.clone())["action_value"]
    assert batched.shape == (2, 3, 4)
    single = net(obs[1, 2].clone())["action_value"]
    assert single.shape == (4,)
    torch.testing.assert_close(batched[1, 2], single, rtol=1e-5, atol=1e-6)


def test_dropout_only_in_train_mode():
    net = DualBranchQNet(network=PLAIN)
    obs = _obs(4)
    net.eval()
    assert torch.equal(net(obs.clone())["action_value"], net(obs.clone())["action_value"])
    net.train()
    torch.manual_seed(0)
    assert not torch.equal(net(obs.clone())["action_value"], net(obs.clone())["action_value"])


def test_unknown_algo_is_a_one_line_value_error():
    with pytest.raises(ValueError, match=r"algo must be one of eddqn, ddqn, dqn, drqn100, drqn1000; got 'drqn10'"):
        make_q_network("drqn10")


def _first_step(hidden: int, seed: int) -> TensorDict:
    td = _obs(seed=seed)
    td["is_init"] = torch.ones(1, dtype=torch.bool)
    td["recurrent_state_h"] = torch.zeros(1, hidden)
    td["recurrent_state_c"] = torch.zeros(1, hidden)
    return td


def test_drqn_carries_hidden_state_across_steps_and_resets_at_is_init():
    net = DRQNet(100, network=PLAIN).eval()
    step0 = net(_first_step(100, seed=0))
    assert step0["next", "recurrent_state_h"].abs().sum() > 0
    step1 = step_mdp(step0, exclude_action=False)  # carries ("next", recurrent_state_*) to the root
    step1.update(_obs(seed=1))
    step1["is_init"] = torch.zeros(1, dtype=torch.bool)
    carried = net(step1.clone())["action_value"]
    fresh = net(_first_step(100, seed=1))["action_value"]
    assert not torch.allclose(carried, fresh)  # the state from step 0 changed step 1's Q-values
    reset = step1.clone()
    reset["is_init"] = torch.ones(1, dtype=torch.bool)  # a new episode with a stale hidden state
    torch.testing.assert_close(net(reset)["action_value"], fresh)


def test_drqn_sequence_pass_matches_step_by_step_rollout():
    net = DRQNet(100, network=PLAIN).eval()
    steps, td = [], _first_step(100, seed=0)
    for t in range(4):
        td = net(td)
        steps.append(td.clone())
        td = step_mdp(td, exclude_action=False)
        td.update(_obs(seed=t + 1))
        td["is_init"] = torch.zeros(1, dtype=torch.bool)
    sequence = torch.stack(steps).unsqueeze(0)  # [batch 1, time 4]
    stepwise = sequence["action_value"].clone()
    with set_recurrent_mode(True):
        whole = net(sequence.exclude("action_value", "next"))["action_value"]
    torch.testing.assert_close(whole, stepwise, rtol=1e-5, atol=1e-6)


def test_drqn_primer_registers_the_recurrent_states():
    primer = DRQNet(1000, network=PLAIN).make_tensordict_primer()
    assert primer.primers["recurrent_state_h"].shape == (1, 1000)
    assert primer.primers["recurrent_state_c"].shape == (1, 1000)


def test_value_iteration_carries_values_one_cell_per_backup():
    import envs.navigation as nav
    from modules.q_network import ValueIteration

    torch.manual_seed(0)
    k = 3
    net = DualBranchQNet(network=NetworkConfig(image_branch=False, value_iterations=k, plan_prior=False))
    branch = net.module.encoder.map_branch
    assert isinstance(branch.value_iteration, ValueIteration) and branch.value_iteration.iterations == k
    # The head reads 10 Q channels at the UAV's cell beside the dense 100 and the readout's 64.
    assert net.module.encoder.out_features == 100 + 64 + ValueIteration.ACTIONS
    # Its own weights: reward 3×3 conv (8 planes: kinds, visits, distances → 32) + PReLU + 1×1 conv (32 → 1),
    # backup 3×3 (2 → 10, no bias).
    vi = sum(p.numel() for p in branch.value_iteration.parameters())
    assert vi == (8 * 9 * 32 + 32) + 32 + (32 + 1) + 2 * 9 * 10
    m = torch.full((3, 10, 10), nav.MAP_CODE["available"])
    m[:, 9, 0] = nav.MAP_CODE["current"]
    m[:, 0, 9] = nav.MAP_CODE["target"]
    m[1, 9, 5] = nav.MAP_CODE["obstacle"]  # 5 cells from the UAV: inside the reach of the reward conv + k + 1 backups
    m[2, 9, 6] = nav.MAP_CODE["obstacle"]  # 6 cells: beyond it
    planes = branch.planes(m, torch.zeros(3, 10, 10))
    out = branch.value_iteration(planes, planes[:, MapPlanes.CURRENT:MapPlanes.CURRENT + 1])
    assert not torch.allclose(out[1], out[0]) and torch.equal(out[2], out[0])


def test_the_move_readout_hands_the_q_head_the_distance_each_move_leads_to():
    from modules.q_network import ConvMapBranch

    codes = torch.full((2, 10, 10), MAP_CODES[5])  # available
    codes[:, 2, 4] = MAP_CODES[4]  # T_cell at (2, 4)
    codes[0, 5, 4] = MAP_CODES[2]  # UAV 0 at (5, 4): forward (4, 4) is 2 moves from T_cell, the other three 4
    codes[1, 0, 0] = MAP_CODES[2]  # UAV 1 in the far-left corner: forward and left leave m̂
    codes[0, 3, 4] = MAP_CODES[0]  # a known obstacle on UAV 0's straight line: (4, 4) now 4 moves round it
    branch = ConvMapBranch(NetworkConfig(image_branch=False, move_readout=True, plan_prior=False))
    planes = branch.planes(codes, torch.zeros(2, 10, 10))  # no visits yet
    moves = branch.at_moves(planes[:, -1], planes[:, 2]) * 10  # moves, in ACTION_STEPS' order (F, B, L, R)
    assert moves[0].tolist() == pytest.approx([4, 6, 4, 4])  # (4, 4) 4, (6, 4) 6, (5, 3) 4, (5, 5) 4
    assert moves[1].tolist() == pytest.approx([30, 5, 30, 5])  # off m̂: the cap; (1, 0) 1 + 4, (0, 1) 2 + 3
    assert branch.out_features == 100 + 64 + 4
    with pytest.raises(ValueError, match="algo.move_readout reads the distance plane"):
        NetworkConfig(move_readout=True, distance_plane=False)
