"""The dual-branch action-value network of Section "Network Structure" (Table network_structure).

Two inputs, as the paper's "double state input": the grey-scale frame ``s_t`` (branch I) and the
decision map ``m̂_t`` (branch M); the branches are concatenated (110 features) and a dense layer gives the
four Q-values (forward, backward, left, right).

Strides and padding are not in the paper. The authors' code is Keras, so Keras' defaults are used:
``Conv2D`` with stride 1 and ``'valid'`` padding, ``MaxPooling2D`` with stride equal to the pool size
(2). On an 84×84 frame this gives 84 → 77 → 38 → 35 → 17 → 15 → 7, i.e. 7·7·64 = 3136 features before
the first dense layer. Keras' ``PReLU`` learns one slope per unit by default, so the map branch's PReLU
has 100 parameters. Weight initialisation is left at PyTorch's defaults (the paper does not state one).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import torch
from tensordict.nn import TensorDictModule
from torch import nn

from modules.configs import IMAGE_ACTIVATIONS, MAP_BRANCHES, NetworkConfig  # noqa: F401  (re-exported)
from modules.plan_prior import ROUTE_TIE_BREAK, PlanReturn

NUM_ACTIONS = 4
"""forward, backward, left, right (Section "Network Structure", last paragraph)."""

IMAGE_FEATURES = 10
"""Output of branch I: "a feature map of size 10" (cluttered / non-cluttered features)."""

CLUTTER_STRIPS = 10
"""The env's ``clutter`` key has one value per vertical strip of the frame (`envs.core.CLUTTER_STRIPS`, checked
equal in the tests; modules do not import envs)."""

MAP_FEATURES = 100
"""Output of branch M: 100 features (the table's dense layer; the text: the decision map keeps its size)."""






class ImageBranch(nn.Sequential):
    """Branch I of Table network_structure: three conv + max-pool stages, flatten, dense 256, dense 10.

    Dropout 0.5 follows the first dense layer ("A dropout of 0.5 follows the first dense layer of size
    256"). Expects ``(N, 1, H, W)``. ``activation`` is the last layer's (`IMAGE_ACTIVATIONS`; the table: ReLU).

    Each stage pools before its ReLU. The two commute exactly (ReLU is monotone, so the largest of four values
    stays the largest; non-overlapping 2×2 windows route each gradient to the same element either way), so the
    values and gradients are the table's conv → ReLU → pool bit for bit, but the ReLU and its backward run on a
    quarter of the elements, which saves ~20 % of an fp32 CPU update (the 32 × 77 × 77 first stage; docs/results.md).
    :func:`table_order` gives the table's order on the same weights.
    """

    def __init__(self, image_size: int = 84, dropout: float = 0.5, activation: str = "relu") -> None:
        if activation not in IMAGE_ACTIVATIONS:
            raise ValueError(f"algo.image_activation must be one of {', '.join(IMAGE_ACTIVATIONS)}; got {activation!r}")
        convs = nn.Sequential(
            nn.Conv2d(1, 32, kernel_size=8),
            nn.MaxPool2d(2),
            nn.ReLU(),
            nn.Conv2d(32, 64, kernel_size=4),
            nn.MaxPool2d(2),
            nn.ReLU(),
            nn.Conv2d(64, 64, kernel_size=3),
            nn.MaxPool2d(2),
            nn.ReLU(),
            nn.Flatten(),
        )
        # Sized by a dry run rather than by hand so that another image_size also works.
        with torch.no_grad():
            flat = convs(torch.zeros(1, 1, image_size, image_size)).shape[-1]
        super().__init__(
            *convs,
            nn.Linear(flat, 256),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Linear(256, IMAGE_FEATURES),
            {"relu": nn.ReLU, "prelu": lambda: nn.PReLU(IMAGE_FEATURES), "none": nn.Identity}[activation](),
        )
        # What the occupancy head can read (`NetworkConfig.camera_head`): the ReLU after the dense 256, or the last
        # conv stage flattened (64 × 7 × 7 at 84 × 84: where in the frame things are, before the dense layer mixes it).
        self.hidden_index = {"dense": len(convs) + 1, "conv": len(convs) - 1}
        self.hidden_width = {"dense": 256, "conv": flat}

    def forward(self, frames: torch.Tensor, with_hidden: bool = False, hidden: str = "dense"):
        """Branch I's 10 features; with ``with_hidden`` also the layer the occupancy head reads (``hidden``: the 256
        features before the dropout, or the flattened conv stage; `DualBranchEncoder`). One pass either way."""
        at, kept = self.hidden_index[hidden], None
        for i, layer in enumerate(self):
            frames = layer(frames)
            if i == at:
                kept = frames
        return (frames, kept) if with_hidden else frames


def branch_features(output: torch.Tensor | tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
    """Branch I's 10 features from what its forward returned (features, or features and hidden): for forward hooks."""
    return output[0] if isinstance(output, tuple) else output


def image_branch_of(module: nn.Module) -> ImageBranch | None:
    """Branch I inside `module` (a Q-network, DRQN* or a loss around one), or None when it has none."""
    return getattr(encoder_of(module), "image_branch", None)


def ahead_head_of(module: nn.Module) -> nn.Linear | None:
    """The camera's occupancy head inside `module` (`algo.camera_map`), or None when it has none."""
    return getattr(encoder_of(module), "ahead_head", None)


def encoder_of(module: nn.Module) -> DualBranchEncoder | None:
    """The `DualBranchEncoder` inside `module` (a Q-network, DRQN* or a loss around one), or None."""
    return next((m for m in module.modules() if isinstance(m, DualBranchEncoder)), None)


def table_order(branch: ImageBranch) -> nn.Sequential:
    """The same layers (the same weights) in Table network_structure's order, conv → ReLU → pool per stage: the
    reference :class:`ImageBranch`'s order is checked against (tests) and timed against (benchmarks/learner.py)."""
    layers = list(branch)
    for conv in (0, 3, 6):
        layers[conv + 1], layers[conv + 2] = layers[conv + 2], layers[conv + 1]
    return nn.Sequential(*layers)


MAP_SIZE = 10
"""m̂ is 10 × 10 cells."""

MAP_CODES = tuple(v / 127.5 - 1.0 for v in (0, 40, 90, 150, 200, 255))
"""The cell codes of m̂ (obstacle, outside T_sa, UAV, route, T_cell, available: the grey levels of the paper's
Fig. map_m scaled to [-1, 1]); the env writes them (``envs.navigation.MAP_CODE``, checked equal in the tests;
modules do not import envs)."""

CODE_TOLERANCE = 0.1
"""A value is a cell of kind k when it lies within this of ``MAP_CODES[k]`` (the codes lie >= 0.3 apart)."""

VISIT_CAP = 8
"""Visit counts are clipped here and scaled to [0, 1] for the visit plane."""

AHEAD = 5
"""m̂ reaches 5 cells ahead of where its UAV starts (row 0); the camera's wedge is predicted 1..AHEAD cells ahead."""

WEDGE_SHAPE = (AHEAD, 2 * AHEAD + 1)
"""The env's ``ahead_occupancy`` layout (`envs.navigation.WEDGE_SHAPE`, checked equal in the tests): row k is k + 1
cells ahead of the UAV, column j is j - AHEAD cells to its right; the 90° wedge is |right| <= ahead."""

ACTION_STEPS = ((-1, 0), (1, 0), (0, -1), (0, 1))
"""The (row, column) step of each action in m̂ (forward, backward, left, right): row 0 is the farthest ahead, column 0
the farthest left."""

PREDICTED_BLOCKED = 0.5
"""With ``camera_map`` and ``distance_plane``: an available cell the camera predicts blocked with at least this
probability counts as blocked in the in-network distances."""


def wedge_to_map(wedge: torch.Tensor, current: torch.Tensor, reach: int = AHEAD) -> torch.Tensor:
    """The camera's wedge ``(N, 5, 11)`` (`WEDGE_SHAPE`, relative to the UAV) laid into m̂ ``(N, 10, 10)`` around the
    UAV's cell (``current``: its one-hot plane, ``(N, 10, 10)``); 0 outside the 90° wedge, farther than ``reach``
    cells ahead and beyond m̂'s edge."""
    n = wedge.shape[0]
    at = current.reshape(n, -1).to(torch.uint8).argmax(1)
    row, col = (at // MAP_SIZE).view(n, 1, 1), (at % MAP_SIZE).view(n, 1, 1)
    cells = torch.arange(MAP_SIZE, device=wedge.device)
    ahead = row - cells.view(1, -1, 1)  # (N, 10, 1): how far ahead of the UAV each row of m̂ lies
    right = cells.view(1, 1, -1) - col  # (N, 1, 10)
    seen = (ahead >= 1) & (ahead <= min(int(reach), AHEAD)) & (right.abs() <= ahead)
    index = ((ahead - 1).clamp(0, AHEAD - 1) * WEDGE_SHAPE[1] + (right + AHEAD).clamp(0, WEDGE_SHAPE[1] - 1))
    values = wedge.reshape(n, -1).gather(1, index.expand(n, MAP_SIZE, MAP_SIZE).reshape(n, -1))
    return values.view(n, MAP_SIZE, MAP_SIZE) * seen


DISTANCE_CAP = 30
"""The distance plane counts moves up to this many (0.1 per move, so it spans [0, 3]); farther and unreachable
cells read 3."""


def free_space_distances(passable: torch.Tensor, target: torch.Tensor,
                         extra: torch.Tensor | None = None) -> torch.Tensor:
    """Fewest 4-connected moves from each cell to T_cell through ``passable`` cells, ``(N, 10, 10)`` bools in,
    ``(N, 10, 10)`` floats out, ``DISTANCE_CAP`` where none leads (or farther). The breadth-first distance of
    `modules.free_space_planner.distances_to_target`, batched in torch as repeated min-plus relaxation (one move per
    pass; it stops when a pass changes nothing), so it runs inside the network on any device. ``extra``
    ``(N, 10, 10)`` adds that many moves to entering a cell (the camera's predicted obstacles, `MapPlanes`)."""
    cap = float(DISTANCE_CAP)
    dist = torch.where(target & passable, 0.0, cap).to(torch.float32)
    blocked = ~passable
    for _ in range(MAP_SIZE * MAP_SIZE):  # a shortest route crosses each cell once: at most that many passes
        padded = nn.functional.pad(dist if extra is None else dist + extra, (1, 1, 1, 1), value=cap)
        neighbours = torch.minimum(torch.minimum(padded[:, :-2, 1:-1], padded[:, 2:, 1:-1]),
                                   torch.minimum(padded[:, 1:-1, :-2], padded[:, 1:-1, 2:]))
        relaxed = torch.minimum(dist, neighbours + 1.0).clamp(max=cap).masked_fill(blocked, cap)
        if torch.equal(relaxed, dist):
            break
        dist = relaxed
    return dist



def sensed_cells(kinds: torch.Tensor) -> torch.Tensor:
    """The cells of m̂ ``(N, 10, 10)`` that the proximity sensor answered: the UAV's cell, its route and their four
    neighbours (with `env.sense_neighbours` each arrival asks about the four; a blocked one joins M as an obstacle,
    so an available cell among them is one the sensor found free)."""
    visited = (kinds[:, MapPlanes.CURRENT] | kinds[:, MapPlanes.ROUTE]).to(torch.float32).unsqueeze(1)
    cross = visited.new_tensor([[0.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 0.0]]).view(1, 1, 3, 3)
    return nn.functional.conv2d(visited, cross, padding=1).squeeze(1) > 0


def camera_distances(kinds: torch.Tensor, ahead: torch.Tensor, camera_detour: int | None,
                     sensed_free: bool = False) -> torch.Tensor:
    """`free_space_distances` with the camera's predicted obstacles: ``kinds`` the cell kinds of m̂ ``(N, 6, 10, 10)``
    (bools in `MAP_CODES`' order), ``ahead`` its predicted P(blocked) laid into m̂ ``(N, 10, 10)`` (`wedge_to_map`).
    An available cell predicted blocked (p ≥ `PREDICTED_BLOCKED`) is a wall (``camera_detour`` None) or costs that
    many extra moves to enter, and shows its own detour too: what a move into it costs to T_cell (not capped); with
    ``sensed_free``, not where the proximity sensor found the cell free (`sensed_cells`): the sensor's answer
    overrules the camera's guess. The rule of the network's distance plane (`MapPlanes`) and of
    `modules.free_space_planner.CameraMapPlanner`."""
    obstacle, outside, available, target = (MapPlanes.OBSTACLE, MapPlanes.OUTSIDE, MapPlanes.AVAILABLE,
                                            MapPlanes.TARGET)
    passable = ~(kinds[:, obstacle] | kinds[:, outside])
    seen_blocked = kinds[:, available] & (ahead >= PREDICTED_BLOCKED)
    if sensed_free:
        seen_blocked = seen_blocked & ~sensed_cells(kinds)
    if camera_detour is None:
        return free_space_distances(passable & ~seen_blocked, kinds[:, target])
    extra = seen_blocked.to(torch.float32) * float(camera_detour)
    return free_space_distances(passable, kinds[:, target], extra) + extra


class MapBranch(nn.Sequential):
    """Branch M as Table network_structure lists it: the 100 decision-map values → dense 100 → PReLU.

    Expects ``(N, 10, 10)`` codes; ``nn.PReLU(100)`` reads dimension 1 as the unit axis.
    """

    def __init__(self, map_cells: int = MAP_FEATURES) -> None:
        super().__init__(nn.Flatten(), nn.Linear(map_cells, MAP_FEATURES), nn.PReLU(MAP_FEATURES))


class MapPlanes(nn.Module):
    """Decision-map codes ``(N, 10, 10)`` → one plane per cell kind ``(N, 6, 10, 10)`` (+ the visit plane, + the
    distance plane).

    The grey codes are categories, not intensities (route is not "between" obstacle and target), so a linear
    layer over them mixes kinds; one-hot planes let a convolution ask "is my neighbour an obstacle" directly.
    """

    OBSTACLE, OUTSIDE, CURRENT, ROUTE, TARGET, AVAILABLE = 0, 1, 2, 3, 4, 5  # plane indices, in MAP_CODES' order

    def __init__(self, visit_plane: bool = False, distance_plane: bool = False, camera_plane: bool = False,
                 camera_detour: int | None = None, camera_reach: int = AHEAD, sensed_free: bool = False) -> None:
        super().__init__()
        self.camera_detour, self.camera_reach, self.sensed_free = camera_detour, camera_reach, sensed_free
        self.register_buffer("codes", torch.tensor(MAP_CODES, dtype=torch.float32).view(1, -1, 1, 1),
                             persistent=False)
        self.visit_plane, self.distance_plane, self.camera_plane = visit_plane, distance_plane, camera_plane
        self.planes = len(MAP_CODES) + int(visit_plane) + int(distance_plane) + int(camera_plane)

    def forward(self, decision_map: torch.Tensor, visits: torch.Tensor | None = None,
                ahead: torch.Tensor | None = None) -> torch.Tensor:
        """``ahead``: with ``camera_plane``, the camera's predicted occupancy of its wedge ``(N, 5, 11)``, laid into m̂
        around the UAV's cell (`wedge_to_map`)."""
        kinds = (decision_map.unsqueeze(1) - self.codes).abs() < CODE_TOLERANCE
        planes = [kinds.to(decision_map.dtype)]
        if self.visit_plane:
            planes.append((visits.clamp(0, VISIT_CAP) / VISIT_CAP).unsqueeze(1))
        if self.camera_plane:
            ahead = wedge_to_map(ahead, kinds[:, self.CURRENT], self.camera_reach)
            planes.append(ahead.to(decision_map.dtype).unsqueeze(1))
        if self.distance_plane:
            if self.camera_plane:  # what the camera sees blocked is planned around before the UAV bumps into it
                dist = camera_distances(kinds, ahead, self.camera_detour, self.sensed_free).clamp(max=DISTANCE_CAP)
            else:
                dist = free_space_distances(~(kinds[:, self.OBSTACLE] | kinds[:, self.OUTSIDE]), kinds[:, self.TARGET])
            planes.append((dist / 10.0).to(decision_map.dtype).unsqueeze(1))
        return torch.cat(planes, dim=1) if len(planes) > 1 else planes[0]


class ConvMapBranch(nn.Module):
    """Branch M as the text describes it: planes → 3×3 conv 32 → PReLU → 3×3 conv 64 → PReLU ('same' padding, so
    the 10 × 10 size is preserved) → dense 100 → PReLU. Expects ``(N, 10, 10)`` codes (and visits).
    ``network.map_convs`` gives one conv layer per entry; with ``network.uav_readout`` the last conv layer's
    features at the UAV's cell follow the dense 100 (``out_features`` 164 by default instead of 100)."""

    def __init__(self, network: NetworkConfig | None = None) -> None:
        super().__init__()
        network = NetworkConfig() if network is None else network
        channels = network.map_convs
        camera = network.camera_map and network.image_branch
        self.planes = MapPlanes(network.visit_plane, network.distance_plane, camera_plane=camera,
                                camera_detour=network.camera_detour, camera_reach=network.camera_reach,
                                sensed_free=network.sensed_free)
        layers: list[nn.Module] = []
        for c_in, c_out in zip((self.planes.planes, *channels[:-1]), channels):
            layers += [nn.Conv2d(c_in, c_out, kernel_size=3, padding=1), nn.PReLU(c_out)]
        self.convs = nn.Sequential(
            *layers, nn.Flatten(),
            nn.Linear(channels[-1] * MAP_SIZE * MAP_SIZE, MAP_FEATURES), nn.PReLU(MAP_FEATURES),
        )
        self.conv_layers = len(layers)
        self.uav_readout = network.uav_readout
        self.move_readout = network.move_readout or network.plan_prior  # the prior reads the same four distances
        self.plan_prior = network.plan_prior  # ... and whether each move revisits the route (for the correction)
        self.value_iteration = (ValueIteration(self.planes.planes, network.value_iterations)
                                if network.value_iterations else None)
        self.out_features = (MAP_FEATURES + (channels[-1] if network.uav_readout else 0)
                             + (ValueIteration.ACTIONS if self.value_iteration is not None else 0)
                             + (len(ACTION_STEPS) if self.move_readout else 0)
                             + (len(ACTION_STEPS) if self.plan_prior else 0))

    def forward(self, decision_map: torch.Tensor, visits: torch.Tensor | None = None,
                ahead: torch.Tensor | None = None) -> torch.Tensor:
        planes = self.planes(decision_map, visits, ahead)
        uav = planes[:, MapPlanes.CURRENT:MapPlanes.CURRENT + 1]
        planned = [] if self.value_iteration is None else [self.value_iteration(planes, uav)]
        if self.move_readout:
            planned.append(self.at_moves(planes[:, -1], uav[:, 0]))  # the distance plane is MapPlanes' last
        if self.plan_prior:
            planned.append(self.at_moves(planes[:, MapPlanes.ROUTE], uav[:, 0], outside=0.0))
        if not self.uav_readout:
            return torch.cat([self.convs(planes), *planned], dim=-1) if planned else self.convs(planes)
        grid = self.convs[:self.conv_layers](planes)  # (N, C, 10, 10)
        at_uav = (grid * uav).sum((-2, -1))  # (N, C)
        return torch.cat([self.convs[self.conv_layers:](grid), at_uav, *planned], dim=-1)


    @staticmethod
    def at_moves(plane: torch.Tensor, uav: torch.Tensor, outside: float = DISTANCE_CAP / 10.0) -> torch.Tensor:
        """``plane`` ``(N, 10, 10)`` at the cells the four moves lead to from the UAV's (``uav``: its one-hot plane),
        ``(N, 4)`` in `ACTION_STEPS`' order; a move off m̂ reads ``outside`` (default: unreachable, ``DISTANCE_CAP``
        scaled as the distance plane is)."""
        padded = nn.functional.pad(plane, (1, 1, 1, 1), value=outside)
        here = nn.functional.pad(uav, (1, 1, 1, 1))
        return torch.stack([(padded * here.roll((dr, dc), dims=(-2, -1))).sum((-2, -1)) for dr, dc in ACTION_STEPS],
                           dim=-1)


class ValueIteration(nn.Module):
    """A value-iteration module over m̂ (Tamar et al. 2016, "Value Iteration Networks"): a reward map from the
    planes (3×3 conv → PReLU → 1×1 conv), then ``iterations`` Bellman backups ``Q = conv3×3([R, V])``,
    ``V = max over Q's channels``, the same weights every time, so that a value travels one cell per backup; the Q
    channels are read at the UAV's cell (the module's attention step). The learned counterpart of the distance
    plane: 20 backups cover any route through a 10 × 10 map that bends a few times."""

    ACTIONS = 10  # Q channels (Tamar et al.: more than the moves, so the backup can mix directions)
    HIDDEN = 32

    def __init__(self, planes: int, iterations: int) -> None:
        super().__init__()
        self.iterations = int(iterations)
        self.reward = nn.Sequential(nn.Conv2d(planes, self.HIDDEN, 3, padding=1), nn.PReLU(self.HIDDEN),
                                    nn.Conv2d(self.HIDDEN, 1, 1))
        self.backup = nn.Conv2d(2, self.ACTIONS, 3, padding=1, bias=False)

    def forward(self, planes: torch.Tensor, uav: torch.Tensor) -> torch.Tensor:
        reward = self.reward(planes)
        value = torch.zeros_like(reward)
        for _ in range(self.iterations):
            q = self.backup(torch.cat([reward, value], dim=1))
            value = q.amax(dim=1, keepdim=True)
        q = self.backup(torch.cat([reward, value], dim=1))
        return (q * uav).sum((-2, -1))  # (N, ACTIONS) at the UAV's cell


class DualBranchEncoder(nn.Module):
    """Branches I and M and their concatenation: ``(…, 1, H, W), (…, 10, 10) → (…, 110)`` (``(…, 174)`` with the
    readout at the UAV's cell).

    Inputs come positionally in the order of ``NetworkConfig.in_keys()``: ``[image,] decision_map[, visits]``.
    Any number of leading dimensions is accepted (one step, a batch, or a ``[batch, time]`` slice for DRQN*),
    which is what Keras' ``TimeDistributed`` wrapper does in Table drqn_structure. Without branch I the output
    is the map branch's 100 features.
    """

    def __init__(self, image_size: int = 84, dropout: float = 0.5, network: NetworkConfig | None = None) -> None:
        super().__init__()
        self.network = network = NetworkConfig() if network is None else network
        self.image_branch = (ImageBranch(image_size, dropout, network.image_activation) if network.image_branch
                             else None)
        # The camera's occupancy head: logits of the wedge's cells being blocked, from the layer of branch I that
        # `network.camera_head` names.
        self.camera_map = network.camera_map and network.image_branch
        self.camera_head = network.camera_head
        self.ahead_head = (nn.Linear(self.image_branch.hidden_width[self.camera_head], AHEAD * WEDGE_SHAPE[1])
                           if self.camera_map else None)
        if network.map_branch == "conv":
            self.map_branch = ConvMapBranch(network)
        else:
            for name in ("visit_plane", "distance_plane", "uav_readout", "camera_map", "value_iterations",
                         "move_readout", "plan_prior"):
                if getattr(network, name):
                    raise ValueError(f"algo.{name} needs algo.map_branch=conv (the dense branch reads the codes only)")
            self.map_branch = MapBranch()
        self.out_features = (getattr(self.map_branch, "out_features", MAP_FEATURES)
                             + (IMAGE_FEATURES if network.image_branch else 0))

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        inputs = list(inputs)
        image = inputs.pop(0) if self.image_branch is not None else None
        decision_map = inputs.pop(0)
        lead = decision_map.shape[:-2]
        maps = [t.reshape(-1, MAP_SIZE, MAP_SIZE) for t in [decision_map, *inputs]]
        if image is None:
            return self.map_branch(*maps).reshape(*lead, self.out_features)
        frames = image.reshape(-1, *image.shape[-3:])
        if not self.camera_map:
            features = [self.image_branch(frames), self.map_branch(*maps)]
        else:
            seen, hidden = self.image_branch(frames, with_hidden=True, hidden=self.camera_head)
            # The prediction is a sensor reading for branch M (detached: only the occupancy loss trains the head).
            ahead = torch.sigmoid(self.ahead_head(hidden).float()).view(-1, *WEDGE_SHAPE).detach()
            if len(maps) == 1:  # no visit plane
                maps.append(None)
            features = [seen, self.map_branch(*maps, ahead)]
        return torch.cat(features, dim=-1).reshape(*lead, self.out_features)


class DualBranchTorchNet(nn.Module):
    """The whole of Table network_structure as a plain torch module (tensors in, Q-values out): encoder, then a
    dense layer to the 4 Q-values (no activation). `DualBranchQNet` wraps it as a TensorDictModule reading keys.

    With ``network.plan_prior`` the dense layer starts at zero and adds to ``plan_return`` of the distances the
    moves lead to (the encoder's last eight features are those four and whether each move revisits the route, which
    only the correction reads; `modules.plan_prior`)."""

    def __init__(self, image_size: int = 84, dropout: float = 0.5, num_actions: int = NUM_ACTIONS,
                 network: NetworkConfig | None = None, plan_return: nn.Module | None = None) -> None:
        super().__init__()
        self.encoder = DualBranchEncoder(image_size, dropout, network)
        self.head = nn.Linear(self.encoder.out_features, num_actions)
        self.plan_return = None
        if self.encoder.network.plan_prior:
            self.plan_return = PlanReturn() if plan_return is None else plan_return
            nn.init.zeros_(self.head.weight)  # the correction starts at nothing: the network starts as the planner
            nn.init.zeros_(self.head.bias)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        features = self.encoder(*inputs)
        q = self.head(features)
        if self.plan_return is None:
            return q
        distances = features[..., -2 * len(ACTION_STEPS):-len(ACTION_STEPS)].float()  # then the route at the moves
        prior = self.plan_return(distances)
        if self.encoder.network.plan_tie_break:
            prior = prior - ROUTE_TIE_BREAK * features[..., -len(ACTION_STEPS):].float()
        return self.encoder.network.plan_residual * q + prior.to(q.dtype)


class DualBranchQNet(TensorDictModule):
    """DQN* / DDQN* / EDDQN action-value network (Table network_structure) as a TensorDictModule around
    `DualBranchTorchNet`.

    Reads ``in_keys`` (image, decision map) and writes ``out_key`` (``"action_value"``, shape ``(…, 4)``),
    so that TorchRL's ``QValueActor`` / ``QValueModule`` can pick the action, with or without the
    ``action_mask`` (see :func:`modules.policy.make_policy`).
    """

    def __init__(
        self,
        in_keys: Sequence[str] | None = None,
        out_key: str = "action_value",
        *,
        image_size: int = 84,
        dropout: float = 0.5,
        num_actions: int = NUM_ACTIONS,
        network: NetworkConfig | None = None,
        plan_return: nn.Module | None = None,
    ) -> None:
        network = NetworkConfig() if network is None else network
        in_keys = network.in_keys() if in_keys is None else tuple(in_keys)
        if len(in_keys) != len(network.in_keys()):
            raise ValueError(f"in_keys must name {len(network.in_keys())} keys for {network} "
                             f"({', '.join(network.in_keys())}); got {list(in_keys)}")
        super().__init__(DualBranchTorchNet(image_size, dropout, num_actions, network, plan_return),
                         in_keys=list(in_keys), out_keys=[out_key])


@contextmanager
def training_mode(module: nn.Module, training: bool) -> Iterator[None]:
    """Run a block with ``module`` in train (dropout on) or eval mode, then restore the previous mode.

    The authors' Keras code fits with dropout on and computes targets and actions with ``predict``
    (dropout off); the policy and the loss share one network, so the mode is set per pass, not once.
    """
    previous = [m.training for m in module.modules()]
    module.train(training)
    try:
        yield
    finally:
        for m, was_training in zip(module.modules(), previous, strict=True):
            m.training = was_training
