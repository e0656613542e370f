"""A non-learning baseline policy: the shortest path to T_cell over m̂, cells not known to be blocked taken as free.

This is the classic free-space assumption of navigation in unknown terrain (Koenig & Likhachev's D* Lite setting):
plan over what is known, assume the rest is open, re-plan after every step. It reads the same decision map the
Q-network's map branch reads and nothing else (no camera, no world), so it measures what the agent's sensing
allows: where it takes more steps than the BFS optimum over the *true* grid (the evaluation's reference), the
extra steps are the price of the obstacles m̂ does not show yet, and no map-only policy can avoid them on average.
docs/results.md ("What the sensing allows") compares it with the trained models.

Each step: a breadth-first distance from T_cell over the cells of m̂ that are neither known obstacles nor outside
T_sa, then the valid move to the neighbour closest to T_cell; ties go to a cell not on the route (a revisit costs
−0.25), then to the lower action index (forward, backward, left, right). Hand-written: no library plans on m̂.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey

from modules.q_network import (
    ACTION_STEPS,
    AHEAD,
    CODE_TOLERANCE,
    MAP_CODES,
    MAP_SIZE,
    NUM_ACTIONS,
    WEDGE_SHAPE,
    DualBranchEncoder,
    MapPlanes,
    camera_distances,
    wedge_to_map,
)

OBSTACLE, OUTSIDE, CURRENT, ROUTE, TARGET = MAP_CODES[:5]  # the sixth, available, is what the rest is
UNREACHABLE = MAP_SIZE * MAP_SIZE


def _is(decision_map: np.ndarray, code: float) -> np.ndarray:
    return np.abs(decision_map - code) < CODE_TOLERANCE


def distances_to_target(decision_map: np.ndarray) -> np.ndarray:
    """(10, 10) fewest moves from each cell of m̂ to T_cell through cells not known to be blocked or outside T_sa
    (``UNREACHABLE`` where none leads); the UAV's own cell counts as passable."""
    passable = ~(_is(decision_map, OBSTACLE) | _is(decision_map, OUTSIDE))
    dist = np.full((MAP_SIZE, MAP_SIZE), UNREACHABLE, dtype=np.int64)
    targets = np.argwhere(_is(decision_map, TARGET))
    if len(targets) == 0:  # T_cell is the UAV's own cell (boxed in): nothing to plan towards
        return dist
    queue = deque([tuple(targets[0])])
    dist[queue[0]] = 0
    while queue:
        r, c = queue.popleft()
        for dr, dc in ACTION_STEPS:
            nr, nc = r + dr, c + dc
            if 0 <= nr < MAP_SIZE and 0 <= nc < MAP_SIZE and passable[nr, nc] and dist[nr, nc] == UNREACHABLE:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


def plan_action(decision_map: np.ndarray, action_mask: np.ndarray, dist: np.ndarray | None = None) -> int:
    """The move of one decision map (see the module docstring); ``dist``: the distances to plan on, where they are
    not `distances_to_target`'s (`CameraMapPlanner`)."""
    dist = distances_to_target(decision_map) if dist is None else dist
    here = np.argwhere(_is(decision_map, CURRENT))[0]
    route = _is(decision_map, ROUTE)
    best, best_key = None, None
    for action, (dr, dc) in enumerate(ACTION_STEPS):
        r, c = here[0] + dr, here[1] + dc
        if not action_mask[action] or not (0 <= r < MAP_SIZE and 0 <= c < MAP_SIZE):
            continue
        key = (dist[r, c], bool(route[r, c]), action)
        if best_key is None or key < best_key:
            best, best_key = action, key
    return int(np.flatnonzero(action_mask)[0]) if best is None else best


class FreeSpacePlanner(TensorDictModuleBase):
    """Writes ``action`` (and ``explored`` / ``corrected``, all false, for the mission tables) from
    ``decision_map`` and ``action_mask``; works on a single observation or a batch of them."""

    def __init__(self, decision_map_key: NestedKey = "decision_map", action_mask_key: NestedKey = "action_mask",
                 action_key: NestedKey = "action") -> None:
        super().__init__()
        self.in_keys = [decision_map_key, action_mask_key]
        self.out_keys = [action_key, "explored", "corrected"]

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        maps = tensordict.get(self.in_keys[-2]).detach().cpu().numpy().reshape(-1, MAP_SIZE, MAP_SIZE)
        masks = tensordict.get(self.in_keys[-1]).detach().cpu().numpy().reshape(-1, NUM_ACTIONS)
        dists = self.distances(tensordict, maps)
        actions = torch.tensor([plan_action(m, k, None if dists is None else dists[i])
                                for i, (m, k) in enumerate(zip(maps, masks))], dtype=torch.int64)
        shape = tensordict.batch_size
        tensordict.set(self.out_keys[0], actions.reshape(shape).to(tensordict.device))
        tensordict.set("explored", torch.zeros(shape, dtype=torch.bool, device=tensordict.device))
        tensordict.set("corrected", torch.zeros(shape, dtype=torch.bool, device=tensordict.device))
        return tensordict

    def distances(self, tensordict: TensorDictBase, maps: np.ndarray) -> np.ndarray | None:
        """The distances to plan on, ``(N, 10, 10)``; None: `distances_to_target` of m̂ alone."""
        return None


class CameraMapPlanner(FreeSpacePlanner):
    """The planner over m̂ and a camera's prediction of its wedge ahead (`algo.camera_map`'s map): an available cell
    predicted blocked (p ≥ `PREDICTED_BLOCKED`) costs ``camera_detour`` extra moves (a wall where None), up to
    ``camera_reach`` cells ahead, unless the proximity sensor found it free (``sensed_free``): the rule of the
    network's own distance plane (`MapPlanes`). Against
    `FreeSpacePlanner` on the same flights it measures what a camera's predictions are worth to a policy that plans
    over them without error (benchmarks/planning_gap.py).

    ``wedge`` reads the prediction ``(N, 5, 11)`` from the step's tensordict, from ``wedge_key``: `head_wedge` (a
    trained network's occupancy head on ``image``) or `noisy_labels` (the env's ``ahead_occupancy`` labels at a
    chosen recall and false-positive rate: a camera of a given quality)."""

    def __init__(self, wedge: Callable[[torch.Tensor], torch.Tensor], wedge_key: NestedKey,
                 camera_detour: int | None = None, camera_reach: int = AHEAD, sensed_free: bool = False) -> None:
        super().__init__()
        self.wedge, self.camera_detour, self.camera_reach = wedge, camera_detour, camera_reach
        self.sensed_free = sensed_free
        self.in_keys = [wedge_key, *self.in_keys]

    def distances(self, tensordict: TensorDictBase, maps: np.ndarray) -> np.ndarray:
        wedge = self.wedge(tensordict.get(self.in_keys[0])).reshape(-1, *WEDGE_SHAPE).float().cpu()
        codes = torch.from_numpy(maps)
        kinds = torch.stack([(codes - code).abs() < CODE_TOLERANCE for code in MAP_CODES], dim=1)
        ahead = wedge_to_map(wedge, kinds[:, MapPlanes.CURRENT], self.camera_reach)
        return camera_distances(kinds, ahead, self.camera_detour, self.sensed_free).numpy()


def head_wedge(encoder: DualBranchEncoder) -> Callable[[torch.Tensor], torch.Tensor]:
    """A trained network's occupancy head as `CameraMapPlanner`'s ``wedge``: frames in, P(blocked) out."""
    if encoder.ahead_head is None:
        raise ValueError("the camera map's planner needs a network trained with algo.camera_map=true (it has no "
                         "occupancy head)")

    @torch.no_grad()
    def predict(image: torch.Tensor) -> torch.Tensor:
        frames = image.reshape(-1, *image.shape[-3:]).to(next(encoder.parameters()).device)
        _, hidden = encoder.image_branch(frames, with_hidden=True, hidden=encoder.camera_head)
        return torch.sigmoid(encoder.ahead_head(hidden).float())

    return predict


def noisy_labels(recall: float, false_positive: float, seed: int = 0) -> Callable[[torch.Tensor], torch.Tensor]:
    """A camera of chosen quality as `CameraMapPlanner`'s ``wedge``: the env's ``ahead_occupancy`` labels (1 blocked,
    0 free, −1 unseen), each blocked cell reported with probability ``recall`` and each free one with probability
    ``false_positive``, independently at every step (``seed``: its own generator, apart from the policy's ε)."""
    for name, value in (("recall", recall), ("false_positive", false_positive)):
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{name} must lie in [0, 1]; got {value!r}")
    generator = torch.Generator().manual_seed(seed)

    def predict(labels: torch.Tensor) -> torch.Tensor:
        labels = labels.cpu()
        draw = torch.rand(labels.shape, generator=generator)
        return ((labels == 1) & (draw < recall)) | ((labels == 0) & (draw < false_positive))

    return predict
