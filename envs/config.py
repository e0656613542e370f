"""Typed configuration of the UAV environment, checked before pybullet is touched."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from numbers import Integral

from envs.checks import check_int, check_number, is_number
from envs.multirotor import MultirotorConfig
from envs.navigation import AHEAD, ROUTE_MEMORIES, RewardTable
from envs.worlds import DOMAINS

MODES = ("computer_vision", "multirotor")  # teleports vs quadrotor physics (envs/modes.py)


LOOP_LIMIT = 3
"""The missions' rule for a failed decision map (pipeline/evaluation/mission.py): a mission ends a decision map as
failed once the UAV enters one of its cells a fourth time (`EnvConfig.loop_limit`) and does not aim at that map's
T_cell again until a decision map succeeds and gets the UAV closer to ĝ than it had been (`retarget_failed`):
without these a looping policy spends the whole step limit and then meets the same decision map again
(docs/results.md, "Failed decision maps in missions"). Both are departures from the paper; `loop_limit=None,
retarget_failed=False` is its rule."""
RETARGET_FAILED = True
RETARGET_STALLED = True
"""Missions also set aside a T_cell reached without getting closer to ĝ (`EnvConfig.retarget_stalled`): behind a
wall wider than m̂ the closest reachable cell is a neighbour, reached every map (envs.navigation). A departure
from the paper; protocol records flown before it existed read it as false (pipeline.evaluation.jobs)."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines an environment; the defaults are the paper's training setting.

    Worlds are crop-stable: the forest of one seed is the same wherever two worlds overlap, so a larger world
    (a 400 m mission) contains the training area of a smaller one and extends it into unseen parts.
    """

    domain: str = "forest"  # world generator, one of envs.worlds.DOMAINS
    seed: int = 0  # world seed: same seed, same world; another seed is another (unseen) region
    mission_distance: float = 100.0  # start-goal distance d (m); the search area T_sa is d²/2
    world_size: int | None = None  # side of the world (m); None fits T_sa plus a view margin on each side
    mode: str = "computer_vision"  # computer_vision: the UAV teleports from cell to cell; multirotor: it flies
    random_start: bool = True  # every episode is a fresh mission from a random free cell (CV training)
    maps_per_mission: int = 1  # with random_start: decision maps chained from one random start before the next
    near_goal_starts: float = 0.0  # with random_start: the fraction of missions that start within 4 cells of ĝ on
    # both axes, so ĝ is the first T_cell (a mission's last decision map; uniform starts give it ~0.5 % of the time)
    detour_starts: float = 0.0  # with random_start: the fraction of missions whose first m̂ needs a detour (its BFS
    # optimum exceeds the Manhattan distance to T_cell by >= 4 steps: the dead ends missions lose steps in; ~4 %
    # of uniform starts in forest 0)
    start: tuple[int, int] | None = None  # fixed start cell ŝ (with random_start=False); None: the SW corner
    goal: tuple[int, int] | None = None  # fixed goal cell ĝ; None: d away from ŝ along the NE diagonal
    max_steps: int = 100  # step limit per decision map; running out ends the episode as a failure (truncated)
    reachable_target: bool = True  # T_cell among cells reachable through truly free cells (False: the paper's rule)
    sense_neighbours: bool = True  # on arrival, blocked neighbour cells are recorded in M (False: only bumped ones)
    sense_ahead: int = 0  # cells ahead whose obstacles in the camera's 90° wedge are recorded on arrival (an oracle
    # of what seeing ahead could tell the map, for measuring what vision can add; 0: off)
    sense_ahead_in_sight: bool = False  # with sense_ahead: only the wedge cells in the line of sight (a perfect camera
    # that remembers what it saw); False: hidden cells too
    sense_ahead_noise: tuple[float, float] = (1.0, 0.0)  # with sense_ahead: (recall, false-positive rate) of the
    # camera that writes M: obstacles recorded at that rate, free cells recorded blocked at this one; (1, 0): perfect
    loop_limit: int | None = None  # a decision map also fails once the UAV enters one of its cells more than this many
    # times (a loop); None: only max_steps ends it (the paper). Missions set 3 (pipeline.evaluation.mission)
    retarget_failed: bool = False  # failed maps' T_cells are not chosen again until a map succeeds and gets closer
    # to ĝ than the UAV had been (paper: False)
    retarget_stalled: bool = False  # so are the T_cells of maps that succeed without getting closer (a wall wider
    # than m̂: envs.navigation; paper: False)
    route_memory: str = "decision_map"  # the route m̂ shows and revisits count: this decision map's, or the whole
    # mission's ("mission", the earlier literal reading); the same in training from random starts (envs.navigation)
    render: bool = True  # False: grid-only, no pybullet; pixels are a constant black frame (a map-only ablation)
    occupancy_labels: bool = False  # compute `ahead_occupancy` from the world each step (the labels of the camera's
    # occupancy head: algo.camera_map turns it on); False: every cell -1, no label (a grid-only step 155 → 97 µs,
    # benchmarks/env_throughput.py)
    width: int = 84  # native camera width (px)
    height: int = 84  # native camera height (px)
    fov: float = 90.0  # vertical field of view (degrees)
    view_distance: float = 20.0  # far plane (m); scenery is streamed within it
    altitude: float = 1.2  # flight altitude (m), under the canopy, above the undergrowth's base
    proximity: float = 1.0  # an object closer than this (m) marks a cell blocked ("Policy for obstacle avoidance")
    rewards: RewardTable = field(default_factory=RewardTable)
    multirotor: MultirotorConfig = field(default_factory=MultirotorConfig)  # flight settings (multirotor mode)

    def __post_init__(self) -> None:
        if self.domain not in DOMAINS:
            raise ValueError(f"domain must be one of {', '.join(DOMAINS)}; got {self.domain!r}")
        if self.route_memory not in ROUTE_MEMORIES:
            raise ValueError(f"route_memory must be one of {', '.join(ROUTE_MEMORIES)}; got {self.route_memory!r}")
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}; got {self.mode!r}")
        check_int("seed", self.seed)
        for name in ("random_start", "reachable_target", "sense_neighbours", "retarget_failed", "retarget_stalled",
                     "render", "occupancy_labels", "sense_ahead_in_sight"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false; got {getattr(self, name)!r}")
        check_number("mission_distance", self.mission_distance, positive=True)
        if self.mission_distance < 2:
            raise ValueError(f"mission_distance must be at least 2 m; got {self.mission_distance!r}")
        for name in ("max_steps", "width", "height", "maps_per_mission"):
            check_int(name, getattr(self, name), 1)
        if self.world_size is not None:
            check_int("world_size", self.world_size, 1)
        check_int("loop_limit", self.loop_limit, 1, nullable=True)
        check_int("sense_ahead", self.sense_ahead, 0)
        if self.sense_ahead > AHEAD:  # m̂ reaches AHEAD cells ahead
            raise ValueError(f"sense_ahead must be an int in [0, {AHEAD}]; got {self.sense_ahead!r}")
        noise = self.sense_ahead_noise
        if len(noise) != 2 or not all(is_number(v) and 0 <= v <= 1 for v in noise):
            raise ValueError(f"sense_ahead_noise must be [recall, false positive rate], each in [0, 1]; got "
                             f"{list(noise)!r}")
        object.__setattr__(self, "sense_ahead_noise", tuple(float(v) for v in noise))  # a YAML list: the tuple
        check_number("near_goal_starts", self.near_goal_starts, 0, 1)
        check_number("detour_starts", self.detour_starts, 0, 1)
        for name in ("view_distance", "altitude", "proximity"):
            check_number(name, getattr(self, name), positive=True)
        if not 0 < self.fov < 180:
            raise ValueError(f"fov must be in (0, 180) degrees; got {self.fov!r}")
        if not isinstance(self.rewards, RewardTable):
            raise ValueError(f"rewards must be a RewardTable; got {type(self.rewards).__name__}")
        if not isinstance(self.multirotor, MultirotorConfig):
            raise ValueError(f"multirotor must be a MultirotorConfig; got {type(self.multirotor).__name__}")
        size = self.size
        if self.square_side > size:
            raise ValueError(f"world_size {size} m cannot hold the search area of a {self.mission_distance} m "
                             f"mission (side {self.square_side} m); use world_size >= {self.square_side}")
        for name in ("start", "goal"):
            cell = getattr(self, name)
            if cell is None:
                continue
            if len(cell) != 2 or not all(isinstance(c, Integral) for c in cell):
                raise ValueError(f"{name} must be a cell (x, y) of ints; got {cell!r}")
            if not all(0 <= c < size for c in cell):
                raise ValueError(f"{name} {tuple(cell)} lies outside the world [0, {size}) x [0, {size})")

        if self.random_start and (self.start is not None or self.goal is not None):
            raise ValueError("start and goal fix a mission; they need random_start=False")
        if self.start is not None and self.goal is None:
            implied = tuple(int(c) + self.square_side - 1 for c in self.start)
            if not all(c < size for c in implied):
                raise ValueError(f"goal {implied} ({self.mission_distance} m from start {tuple(self.start)}) lies "
                                 f"outside the world [0, {size}) x [0, {size})")

    @property
    def square_side(self) -> int:
        """Side of T_sa in cells: the square whose diagonal is the start-goal segment, so side² ≈ d²/2.

        ŝ and ĝ sit in opposite corner cells, `square_side - 1` cells apart along each axis.
        """
        return max(2, round(self.mission_distance / math.sqrt(2)))

    @property
    def margin(self) -> int:
        return int(math.ceil(self.view_distance))

    @property
    def size(self) -> int:
        return self.world_size if self.world_size is not None else self.square_side + 2 * self.margin

    def replace(self, **changes) -> EnvConfig:
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> EnvConfig:
        """Build from a plain mapping (e.g. a hydra node); unknown keys fail with the allowed ones named."""
        allowed = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - allowed)
        if unknown:
            raise ValueError(f"unknown env option(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")
        values = dict(values)
        if isinstance(values.get("rewards"), dict):
            values["rewards"] = RewardTable(**values["rewards"])
        if isinstance(values.get("multirotor"), dict):
            values["multirotor"] = MultirotorConfig.from_dict(values["multirotor"])
        for name in ("start", "goal"):
            if values.get(name) is not None:
                values[name] = tuple(values[name])
        return cls(**values)
