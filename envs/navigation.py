"""The paper's grid method: global map M, decision map m̂, T_cell, constraints and the reward table (Eq. 1).

Pure numpy, no pybullet and no torch, so it is tested on hand-built grids. The only contact with the world is
the `probe`: a callable that says whether an object lies within 1 m of a cell ("Policy for obstacle avoidance");
computer-vision mode answers it from the world's geometry, multirotor mode from the simulator's sensors.

Conventions (sections "Mapping and Navigation" and "Reward Design"):
- Cells are integer (x, y) on a 1 m grid. The search area T_sa is the axis-aligned square whose diagonal joins the
  start ŝ and the goal ĝ, so T_sa = d²/2 for a start-goal distance d (5 000 m² at 100 m, 80 000 m² at 400 m).
- A decision map m̂ is a 10 × 10 window laid out in the *heading frame*: "forward" is the grid axis closest to the
  bearing from the UAV to ĝ when m̂ is generated, and the camera faces it. Row 0 of m̂ is the farthest row ahead
  (5 cells), row 9 the farthest behind (4 cells); column 0 is 4 cells to the left, column 9 is 5 to the right.
  The UAV starts m̂ at row 5, column 4, so it has at least four steps in every direction, as the paper asks.
- T_cell is the cell of m̂, inside T_sa and not a known obstacle, closest to ĝ (ĝ itself when m̂ holds it).
  With a `free` grid (the world's true occupancy, which only the generator knows) T_cell is chosen among the
  cells *reachable* from the UAV through free cells of m̂ ∩ T_sa, so every decision map can be solved; without
  it (the paper's literal rule) about a quarter of the forest's T_cells cannot be reached or are obstacles
  (docs/results.md). The agent still learns of obstacles only through the probe.
  Reaching T_cell ends the decision-map episode; the next m̂ is generated around the new position. M's known
  obstacles P_o persist across decision maps for the whole mission; how often each cell was entered (the visit
  plane's input) is counted per decision map.
- The route P_r (`route_memory`): "m̂ records the UAV navigation within the local environment, while [M] is the
  representation of this navigation within the search area". With `decision_map` (canopy's default) m̂ shows,
  and the revisit penalty counts, the route flown since this m̂ was generated; with `mission` (the earlier,
  literal reading) every cell flown since the mission began. The two differ only when decision maps chain (a
  mission): a training episode from a random start is one decision map either way, so with `mission` a mission
  shows the policy states it never trained on, e.g. the whole way it came drawn as route cells with no visits,
  and the way out of a dead end priced as revisits (docs/results.md, "The route a decision map shows").
- Sensing: with `sense_neighbours` the probe is asked about the four neighbours of each cell the UAV arrives
  at, and M records what it answers now ("observed obstacles are initially recorded in m̂"; "any object
  detected within a distance of less than 1 m"): a known obstacle the probe finds free again is cleared, so a
  savanna animal that once stood on a neighbour, or on ĝ itself, does not stay an obstacle while the UAV waits
  beside it (one S400 ended at the cap oscillating next to a ĝ an animal had crossed). Static worlds are
  unchanged: their probe answers the same. Without it only a cell the UAV bumps into is recorded.
- Failed decision maps (mission rules, departures from the paper, off by default): with `loop_limit` a decision
  map also ends as a failure once the UAV enters one of its cells more than that many times (it is looping: the
  step limit would only repeat the loop), and with `retarget_failed` the T_cells of failed decision maps are left
  out of the T_cell choice until a decision map succeeds *and* brings the UAV closer to ĝ than it had been before
  that map (so ĝ, too, is only set aside for a detour). Without the second rule, the next m̂ is generated around
  the cell the loop ended on, towards the same T_cell with the same known obstacles: the same state, so the same
  loop (docs/results.md, "Failed decision maps in missions"). Putting the failed T_cells back on any success let
  a dead end cycle: fail its T_cells, hop to a cell a few steps away, put them back, fail them again (17 failed
  maps of 36 in one F100, docs/results.md, "A cycle of decision maps"); asking for progress as well is the leave
  rule of the Bug algorithms (Lumelsky and Stepanov, 1987), and ends such a cycle. With `retarget_stalled` a
  decision map that *reaches* its T_cell without bringing the UAV closer to ĝ than before sets that T_cell aside
  too: behind a wall wider than m̂ the reachable cell closest to ĝ is a neighbour, reached every time, and the
  UAV rocked between two such cells to the decision-map cap (139 one-step maps in one P400, docs/results.md, "A
  stall at a wall"); with the rule it walks along the wall, as a Bug algorithm's boundary following does.
- Constraints: a move outside T_sa or outside m̂ is *invalid* and a move into an obstacle (one the probe finds
  within 1 m) is *blocked*; both are hard constraints (the move is voided) with rewards -0.75 and -1.5. The
  action mask leaves known P_o cells out, but a move into one is still sensed again when it is tried (a boxed-in
  UAV is offered every move): a savanna animal that blocked a cell and walked on must not wall the UAV in for
  the rest of the mission (it did: 190 decision maps of 100 blocked moves each in one S400). Revisiting a route
  cell is a soft constraint (-0.25). A free cell costs -0.04; T_cell pays +1.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np
from scipy import ndimage

from envs.metrics import shortest_path

MAP_SIZE = 10
AHEAD, LEFT_SPAN = 5, 4  # m̂ spans forward offsets -4..+5 and right offsets -4..+5
START_ROW, START_COL = AHEAD, LEFT_SPAN

# Grid axes a heading can point along: 0 +x, 1 +y, 2 -x, 3 -y.
HEADING_VECTORS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=np.int64)


def _moves(heading: int) -> np.ndarray:
    forward = HEADING_VECTORS[heading]
    right = np.array([forward[1], -forward[0]], dtype=np.int64)  # clockwise from forward
    return np.stack([forward, -forward, -right, right])


# MOVES[heading, action]: the grid step of each action in each heading frame (read-only, shared).
MOVES = np.stack([_moves(h) for h in range(4)])
MOVES.setflags(write=False)

# The camera's view wedge in the UAV's frame: rows 1..AHEAD cells ahead, columns -AHEAD..+AHEAD cells to the right,
# inside the 90° field of view where |right| <= ahead. `Navigator.wedge_cells` and the `ahead_occupancy` labels
# are laid out this way (WEDGE_SHAPE), and so is the network's prediction of them (modules/q_network.py).
WEDGE_SHAPE = (AHEAD, 2 * AHEAD + 1)
WEDGE_AHEAD = np.arange(1, AHEAD + 1)[:, None].repeat(WEDGE_SHAPE[1], 1)
WEDGE_RIGHT = np.arange(-AHEAD, AHEAD + 1)[None, :].repeat(AHEAD, 0)
WEDGE = np.abs(WEDGE_RIGHT) <= WEDGE_AHEAD
for _a in (WEDGE_AHEAD, WEDGE_RIGHT, WEDGE):
    _a.setflags(write=False)


def _sight_lines() -> np.ndarray:
    """(AHEAD, 2·AHEAD + 1, AHEAD + 1, 2·AHEAD + 1) bool: for each wedge cell, the cells (0..AHEAD ahead, -AHEAD..
    +AHEAD right) that the line from the UAV's cell centre to its centre crosses in the inner 80 % of their square,
    both ends left out. A blocked one hides the cell from the camera (a line grazing a corner does not)."""
    out = np.zeros((*WEDGE_SHAPE, AHEAD + 1, WEDGE_SHAPE[1]), dtype=bool)
    t = np.linspace(0.0, 1.0, 16 * AHEAD + 1)[1:-1]
    for k, j in zip(*np.nonzero(WEDGE)):
        ahead, right = t * WEDGE_AHEAD[k, j], t * WEDGE_RIGHT[k, j]
        for a in range(AHEAD + 1):
            for r in range(-AHEAD, AHEAD + 1):
                crossed = ((np.abs(ahead - a) < 0.4) & (np.abs(right - r) < 0.4)).any()
                out[k, j, a, r + AHEAD] = crossed and (a, r) not in ((0, 0), (WEDGE_AHEAD[k, j], WEDGE_RIGHT[k, j]))
    return out


SIGHT_LINES = _sight_lines()
SIGHT_LINES.setflags(write=False)


def wedge_hidden(blocked: np.ndarray) -> np.ndarray:
    """Which wedge cells (`WEDGE_SHAPE`) a blocked cell hides from the UAV: `blocked` is ``(AHEAD + 1, 2·AHEAD + 1)``,
    row a the cells a ahead (0: beside the UAV), column r + AHEAD the cells r to the right."""
    return (SIGHT_LINES & np.asarray(blocked, dtype=bool)).any(axis=(2, 3))


def move_vector(heading: int, action: int) -> np.ndarray:
    """The grid step of `action` when "forward" is `HEADING_VECTORS[heading]` (right is clockwise from it)."""
    return MOVES[int(heading), int(action)].copy()


class Action(IntEnum):
    """The four moves, one cell each, in the heading frame."""

    FORWARD = 0
    BACKWARD = 1
    LEFT = 2
    RIGHT = 3


class Outcome(IntEnum):
    """What a step turned out to be; one case of Eq. (1) each (RESET marks a fresh observation)."""

    RESET = 0
    VALID = 1
    REVISIT = 2
    BLOCKED = 3
    INVALID = 4
    REACHED = 5


ROUTE_MEMORIES = ("decision_map", "mission")  # what P_r in m̂ covers (see the module docstring)

# Cell codes of m̂ as grey levels (the paper's Fig. map_m: black obstacles, dark grey the UAV, medium grey the
# route, light grey T_cell), then scaled to [-1, 1] by v / 127.5 - 1.
MAP_PIXEL = {"obstacle": 0, "outside": 40, "current": 90, "route": 150, "target": 200, "available": 255}
MAP_CODE = {name: value / 127.5 - 1.0 for name, value in MAP_PIXEL.items()}


@dataclass(frozen=True)
class RewardTable:
    """Reward design, Eq. (1): one value per outcome."""

    reached: float = 1.0
    blocked: float = -1.5
    invalid: float = -0.75
    visited: float = -0.25
    valid: float = -0.04

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not np.isfinite(value):
                raise ValueError(f"reward {f.name} must be a finite number; got {value!r}")

    def __call__(self, outcome: Outcome) -> float:
        return {Outcome.REACHED: self.reached, Outcome.BLOCKED: self.blocked, Outcome.INVALID: self.invalid,
                Outcome.REVISIT: self.visited, Outcome.VALID: self.valid, Outcome.RESET: 0.0}[outcome]


@dataclass(frozen=True)
class SearchArea:
    """Inclusive cell bounds of T_sa."""

    x0: int
    y0: int
    x1: int
    y1: int

    @classmethod
    def from_diagonal(cls, start: tuple[int, int], goal: tuple[int, int]) -> SearchArea:
        return cls(min(start[0], goal[0]), min(start[1], goal[1]), max(start[0], goal[0]), max(start[1], goal[1]))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.x1 - self.x0 + 1, self.y1 - self.y0 + 1)

    @property
    def area(self) -> int:
        return self.shape[0] * self.shape[1]

    def contains(self, cell: np.ndarray) -> bool:
        return bool(self.x0 <= cell[0] <= self.x1 and self.y0 <= cell[1] <= self.y1)


def search_area_m2(distance: float) -> float:
    """T_sa = π²/2 for a path (start-goal distance) π: the square whose diagonal is the path."""
    return distance * distance / 2.0


@dataclass(frozen=True)
class StepResult:
    outcome: Outcome
    reward: float
    reached_target: bool  # T_cell reached: the decision-map episode ends with success
    reached_goal: bool  # ĝ reached: the mission ends with success
    truncated: bool  # the decision map's step limit ran out


class Navigator:
    """Global map, decision maps and rewards for one mission from `start` to `goal`."""

    def __init__(self, start: tuple[int, int], goal: tuple[int, int], probe: Callable[[np.ndarray], bool],
                 rewards: RewardTable | None = None, max_steps: int = 100, area: SearchArea | None = None, *,
                 free: np.ndarray | None = None, sense_neighbours: bool = False, loop_limit: int | None = None,
                 retarget_failed: bool = False, retarget_stalled: bool = False, route_memory: str = "mission",
                 sense_ahead: int = 0, sense_ahead_in_sight: bool = False,
                 sense_ahead_noise: tuple[float, float] = (1.0, 0.0), rng: np.random.Generator | None = None) -> None:
        if max_steps < 1:
            raise ValueError(f"max_steps must be a positive int; got {max_steps!r}")
        if loop_limit is not None and loop_limit < 1:
            raise ValueError(f"loop_limit must be null or a positive int; got {loop_limit!r}")
        self.start = np.asarray(start, dtype=np.int64)
        self.goal = np.asarray(goal, dtype=np.int64)
        self.area = area or SearchArea.from_diagonal(tuple(self.start), tuple(self.goal))
        for name, cell in (("start", self.start), ("goal", self.goal)):
            if not self.area.contains(cell):
                raise ValueError(f"{name} {tuple(cell)} lies outside the search area {self.area}")
        self.probe = probe
        self.rewards = rewards or RewardTable()
        self.max_steps = max_steps
        self.free = None if free is None else np.asarray(free, dtype=bool)  # true occupancy, world [x, y]
        self.sense_neighbours = bool(sense_neighbours)
        if isinstance(sense_ahead, bool) or not 0 <= sense_ahead <= AHEAD:
            raise ValueError(f"sense_ahead must be an int in [0, {AHEAD}]; got {sense_ahead!r}")
        self.sense_ahead = int(sense_ahead)
        self.sense_ahead_in_sight = bool(sense_ahead_in_sight)
        recall, false_positive = (float(v) for v in sense_ahead_noise)
        if not (0.0 <= recall <= 1.0 and 0.0 <= false_positive <= 1.0):
            raise ValueError(f"sense_ahead_noise must be (recall, false positive rate) in [0, 1]; "
                             f"got {sense_ahead_noise!r}")
        self.sense_ahead_noise = (recall, false_positive)
        self._noise_rng = rng if rng is not None else np.random.default_rng(0)
        self.loop_limit = loop_limit
        self.retarget_failed = bool(retarget_failed)
        self.retarget_stalled = bool(retarget_stalled)
        if route_memory not in ROUTE_MEMORIES:
            raise ValueError(f"route_memory must be one of {', '.join(ROUTE_MEMORIES)}; got {route_memory!r}")
        self.route_memory = route_memory
        self.failed_targets: set[tuple[int, int]] = set()  # T_cells failed (or stalled) at since the last progress
        self.closest = float("inf")  # the least distance to ĝ the UAV has stood at in this mission
        # Global map M over T_sa: known obstacles P_o, the route P_r (see route_memory) and visits per route cell.
        self.obstacles = np.zeros(self.area.shape, dtype=bool)
        self._sensed = np.zeros(self.area.shape, dtype=bool)  # answered by the proximity sensor (sense_ahead_noise)
        self._camera_log_odds = np.zeros(self.area.shape)  # the noisy camera's fused looks (sense_ahead_noise)
        self.route = np.zeros(self.area.shape, dtype=bool)
        self.visits = np.zeros(self.area.shape, dtype=np.int64)
        self.position = self.start.copy()
        self._arrive(self.position)
        self.decision_maps = 0
        self.new_decision_map()

    # --- global map -----------------------------------------------------------------------------------------
    def _index(self, cell: np.ndarray) -> tuple[int, int]:
        return int(cell[0] - self.area.x0), int(cell[1] - self.area.y0)

    def _arrive(self, cell: np.ndarray) -> None:
        """The UAV is at `cell`: it joins the route and, with `sense_neighbours`, its blocked neighbours join P_o."""
        self.route[self._index(cell)] = True
        self.visits[self._index(cell)] += 1
        self.closest = min(self.closest, math.hypot(*(int(v) for v in cell - self.goal)))
        if self.sense_neighbours:  # known obstacles too: an animal that blocked a neighbour may have walked on
            for step in HEADING_VECTORS:
                self._sense(cell + step)
        if self.sense_ahead and hasattr(self, "forward"):
            self._look_ahead(cell)

    def _look_ahead(self, cell: np.ndarray) -> None:
        """`sense_ahead`: the cells of the camera's view wedge from `cell` (1..sense_ahead ahead, within the 90°
        field of view: |right offset| <= forward offset), probed as if the camera's view were a perfect obstacle
        detector, occlusion ignored: the most that seeing ahead could tell the map (docs/results.md). Like sensing on
        arrival it records what the probe answers now, so a cell an animal has left is seen free again. With
        `sense_ahead_in_sight`, only the cells no blocked cell hides on the line of sight (`wedge_hidden`): a
        perfect camera that remembers what it saw. With `sense_ahead_noise` (recall r, false-positive rate f) other
        than (1, 0), a camera of that quality: each look reports an obstacle blocked with probability r and a free
        cell blocked with probability f, and M fuses the looks as an occupancy grid does (the log-odds of the
        reports, log(r/f) for a blocked report and log((1-r)/(1-f)) for a free one, summed per cell: blocked while
        positive); a cell the proximity sensor answered (bumped into, or a neighbour sensed on arrival) keeps
        that answer. Draws are independent between looks, so fusing them is kinder than to a real head, whose
        errors repeat on the same tree."""
        cells, seen = self.wedge_cells(cell)
        seen = seen & (WEDGE_AHEAD <= self.sense_ahead)
        if self.sense_ahead_in_sight:
            beside = np.asarray(cell) + WEDGE_RIGHT[0][:, None] * self.right  # the row level with the UAV
            blocked = np.array([[bool(self.probe(c)) for c in row] for row in np.vstack([beside[None], cells])])
            seen &= ~wedge_hidden(blocked)
        if self.sense_ahead_noise == (1.0, 0.0):
            for c in cells[seen]:
                self._sense(c)
            return
        recall, false_positive = (min(max(v, 1e-6), 1 - 1e-6) for v in self.sense_ahead_noise)
        for c in cells[seen]:
            index = self._index(c) if self.area.contains(c) else None
            if index is None or self._sensed[index]:
                continue
            reported = self._noise_rng.random() < (recall if self.probe(c) else false_positive)
            self._camera_log_odds[index] += (math.log(recall / false_positive) if reported
                                             else math.log((1 - recall) / (1 - false_positive)))
            self.obstacles[index] = self._camera_log_odds[index] > 0

    def wedge_cells(self, cell: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The camera's view wedge from `cell` (default: the UAV's), laid out as `WEDGE_SHAPE` (row k is k + 1
        cells ahead, column j is j - AHEAD cells to the right): the global cells ``(5, 11, 2)`` and which of them
        lie in the 90° field of view and inside T_sa ``(5, 11)``."""
        cell = self.position if cell is None else np.asarray(cell)
        cells = cell + WEDGE_AHEAD[..., None] * self.forward + WEDGE_RIGHT[..., None] * self.right
        inside, _, _ = self._area_index(cells)
        return cells, WEDGE & inside

    def _sense(self, cell: np.ndarray) -> bool:
        """Record in P_o what the probe answers now for `cell` (inside T_sa): blocked, or free again where an animal
        has walked on. Returns whether it is blocked (False outside T_sa, where nothing is recorded)."""
        if not self.area.contains(cell):
            return False
        blocked = bool(self.probe(cell))
        self.obstacles[self._index(cell)] = blocked
        self._sensed[self._index(cell)] = True
        return blocked

    def is_known_obstacle(self, cell: np.ndarray) -> bool:
        return bool(self.obstacles[self._index(cell)])

    def is_route(self, cell: np.ndarray) -> bool:
        return bool(self.route[self._index(cell)])

    # --- decision map -----------------------------------------------------------------------------------------
    def new_decision_map(self) -> None:
        """Re-centre m̂ on the UAV, set the heading toward ĝ and pick T_cell."""
        self.origin = self.position.copy()
        bearing = self.goal - self.position
        # Heading: the grid axis closest to the bearing (ties go to the lower index, so the result is stable).
        self.heading = int(np.argmax(HEADING_VECTORS @ bearing)) if bearing.any() else 0
        self._moves = MOVES[self.heading]  # each action's grid step in this heading frame
        self.forward, self.right = self._moves[Action.FORWARD], self._moves[Action.RIGHT]  # right: clockwise
        self.steps = 0
        # m̂'s cells and their indices into M are fixed until the next decision map: computed once here, because
        # every step's observation reads them (the env step's hot path).
        rows = AHEAD - np.arange(MAP_SIZE)  # forward offset of each row
        cols = np.arange(MAP_SIZE) - LEFT_SPAN  # right offset of each column
        self._window = self.origin + rows[:, None, None] * self.forward + cols[None, :, None] * self.right
        self._window.setflags(write=False)
        self._window_index = self._area_index(self._window)
        # Visit counts are the decision map's own (the route P_r stays in M): a mission's long history would
        # saturate them into states a decision-map episode in training never shows.
        self.visits[:] = 0
        self.visits[self._index(self.position)] = 1
        if self.route_memory == "decision_map":  # m̂'s route starts afresh where this map begins
            self.route[:] = False
            self.route[self._index(self.position)] = True
        self.decision_maps += 1
        self._closest_before = self.closest  # progress, for retarget_failed: getting closer to ĝ than this
        if self.sense_ahead:
            self._look_ahead(self.position)  # the new heading's view
        self._choose_target()

    def in_window(self, cells: np.ndarray) -> np.ndarray:
        """Which of `cells` (..., 2) lie inside m̂ (a bool, or a bool array)."""
        rel = cells - self.origin
        f, r = rel @ self.forward, rel @ self.right
        return (f >= -(MAP_SIZE - AHEAD - 1)) & (f <= AHEAD) & (r >= -LEFT_SPAN) & (r <= MAP_SIZE - LEFT_SPAN - 1)

    def _area_index(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For an array of cells (..., 2): inside T_sa, and their indices into M (clipped for cells outside)."""
        a = self.area
        inside = (cells[..., 0] >= a.x0) & (cells[..., 0] <= a.x1) & (cells[..., 1] >= a.y0) & (cells[..., 1] <= a.y1)
        ix = np.clip(cells[..., 0] - a.x0, 0, a.shape[0] - 1)
        iy = np.clip(cells[..., 1] - a.y0, 0, a.shape[1] - 1)
        return inside, ix, iy

    def _lookup(self, cells: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For an array of cells (..., 2), m̂'s own by default: inside T_sa, known obstacle, on the route."""
        inside, ix, iy = self._window_index if cells is None else self._area_index(cells)
        return inside, inside & self.obstacles[ix, iy], inside & self.route[ix, iy]

    def passable(self, free: np.ndarray | None = None) -> np.ndarray:
        """(10, 10) cells of m̂ the UAV could enter: inside T_sa, not a known obstacle and, with a `free` grid
        (default: the navigator's own), truly free."""
        free = self.free if free is None else free
        cells = self._window
        inside, obstacle, _ = self._lookup()
        ok = inside & ~obstacle
        if free is not None:
            x, y = cells[..., 0], cells[..., 1]
            on_world = (x >= 0) & (y >= 0) & (x < free.shape[0]) & (y < free.shape[1])
            ok &= on_world & free[np.clip(x, 0, free.shape[0] - 1), np.clip(y, 0, free.shape[1] - 1)]
        return ok

    def reachable(self) -> np.ndarray:
        """(10, 10) cells of m̂ connected to the UAV through `passable` cells (4-connected; the UAV's own included)."""
        ok = self.passable()
        here = self.map_index(self.position)
        ok[here] = True
        labels, _ = ndimage.label(ok)  # 4-connectivity is scipy's default structure in 2-D
        return labels == labels[here]

    def steps_to(self, cell: np.ndarray, free: np.ndarray | None = None) -> int | None:
        """Fewest moves from the UAV to `cell` through `passable(free)` cells of m̂ (BFS), or None if it cannot be
        reached. With the true `free` grid this is the optimum inside m̂ ∩ T_sa (the evaluation's reference)."""
        ok = self.passable(free)
        start, goal = self.map_index(self.position), self.map_index(cell)
        if not (0 <= goal[0] < MAP_SIZE and 0 <= goal[1] < MAP_SIZE):
            return None
        ok[start] = True
        # m̂'s rows and columns are grid axes, so the mission metrics' 4-connected A* runs on m̂ as it is.
        path = shortest_path(~ok, start, goal)
        return None if path is None else len(path) - 1

    def _choose_target(self) -> None:
        cells = self._window.reshape(-1, 2)
        inside, obstacle, _ = (a.reshape(-1) for a in self._lookup())
        ok = inside & ~obstacle & ~(cells == self.position).all(1)
        if self.free is not None:  # only cells the UAV can actually get to
            ok &= self.reachable().reshape(-1)
        if self.failed_targets:  # not a T_cell this mission already failed at, while another cell is left
            fresh = ok & np.array([(int(x), int(y)) not in self.failed_targets for x, y in cells])
            ok = fresh if fresh.any() else ok
        if not ok.any():  # boxed in: T_cell stays put and the step limit ends the episode
            self.target = self.position.copy()
            return
        d_goal = np.linalg.norm((cells - self.goal).astype(float), axis=1)
        d_here = np.linalg.norm((cells - self.position).astype(float), axis=1)
        order = np.lexsort((d_here, d_goal))  # closest to ĝ, then closest to the UAV
        self.target = cells[order[ok[order]][0]].copy()

    def decision_map(self) -> np.ndarray:
        """m̂ as float32 (10, 10) in [-1, 1], codes per `MAP_CODE`."""
        inside, obstacle, route = self._lookup()
        out = np.full((MAP_SIZE, MAP_SIZE), MAP_CODE["available"], dtype=np.float32)
        out[route] = MAP_CODE["route"]
        out[obstacle] = MAP_CODE["obstacle"]
        out[~inside] = MAP_CODE["outside"]
        out[self.map_index(self.target)] = MAP_CODE["target"]
        out[self.map_index(self.position)] = MAP_CODE["current"]
        return out

    def visit_map(self) -> np.ndarray:
        """(10, 10) float32: how many times the UAV has entered each cell of m̂ in this decision map (0 off T_sa)."""
        inside, ix, iy = self._window_index
        return np.where(inside, self.visits[ix, iy], 0).astype(np.float32)

    def map_index(self, cell: np.ndarray) -> tuple[int, int]:
        """(row, col) of a global cell inside m̂."""
        rel = cell - self.origin
        return AHEAD - int(rel @ self.forward), int(rel @ self.right) + LEFT_SPAN

    # --- actions --------------------------------------------------------------------------------------------
    def move_vector(self, action: int) -> np.ndarray:
        return self._moves[int(action)].copy()

    def allowed(self, cell: np.ndarray) -> bool:
        """P_a ∪ P_r: inside m̂ and T_sa, not a known obstacle (unknown cells count as available)."""
        return self.in_window(cell) and self.area.contains(cell) and not self.is_known_obstacle(cell)

    def action_mask(self) -> np.ndarray:
        """P_a ∪ P_r per action. When no move is allowed (boxed in by known obstacles, e.g. cells an animal
        blocked and left), every move is offered: the UAV must try one, and each is still punished."""
        cells = self.position + self._moves
        inside, obstacle, _ = self._lookup(cells)
        mask = self.in_window(cells) & inside & ~obstacle
        return mask if mask.any() else np.ones(len(Action), dtype=bool)

    def target_distance(self) -> np.ndarray:
        """Euclidean distance from the cell each action leads to, to T_cell (Algorithm 1, correction step)."""
        delta = (self.position + self._moves - self.target).astype(np.float64)
        return np.sqrt((delta * delta).sum(1)).astype(np.float32)

    def step(self, action: int) -> StepResult:
        """Apply one move: constraints, then Eq. (1)."""
        if int(action) not in (0, 1, 2, 3):
            raise ValueError(f"action must be one of 0 (forward), 1 (backward), 2 (left), 3 (right); got {action!r}")
        cell = self.position + self.move_vector(action)
        if not (self.in_window(cell) and self.area.contains(cell)):
            outcome = Outcome.INVALID
        elif self._sense(cell):  # sensed now, a known obstacle too: what stood there may have walked on
            outcome = Outcome.BLOCKED
            if (cell == self.target).all():  # T_cell turned out to be an obstacle: head for the next best cell
                self._choose_target()
        else:  # free now, recorded so by _sense: a moving obstacle (an animal) may have left the cell
            # ĝ ends the decision map (and the mission) even where it is not T_cell: an animal on ĝ moved T_cell
            # beside it, then walked on. Else the episode went on past ĝ and the next reset began a new mission.
            at_target = (cell == self.target).all() or (cell == self.goal).all()
            outcome = Outcome.REACHED if at_target else (Outcome.REVISIT if self.is_route(cell) else Outcome.VALID)
            self.position = cell
            self._arrive(cell)
        self.steps += 1
        reached = outcome is Outcome.REACHED
        looping = self.loop_limit is not None and self.visits[self._index(self.position)] > self.loop_limit
        truncated = not reached and (self.steps >= self.max_steps or looping)
        if reached and self.closest < self._closest_before:  # progress: the set-aside T_cells come back
            self.failed_targets.clear()
        # Else a failed map's T_cell, and one reached no closer to ĝ (a local minimum of the T_cell rule), is set aside.
        elif (truncated and self.retarget_failed) or (reached and self.retarget_stalled):
            self.failed_targets.add((int(self.target[0]), int(self.target[1])))
        return StepResult(outcome=outcome, reward=self.rewards(outcome), reached_target=reached,
                          reached_goal=bool((self.position == self.goal).all()), truncated=truncated)
